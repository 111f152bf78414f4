"""Direct georeferencing of single frames: output grid, footprints, back-projection by remap."""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from affine import Affine

from ..survey.camera import Camera
from ..survey.ground import Ground, GroundPlane
from ..survey.pose import Pose


@dataclass(frozen=True)
class Grid:
    """A north-up raster grid in the working CRS (cell centres at half-integer offsets)."""

    epsg: int
    xmin: float
    ymax: float
    gsd: float
    width: int
    height: int

    @classmethod
    def from_bounds(cls, epsg: int, bounds: tuple[float, float, float, float], gsd: float) -> Grid:
        """The grid covering ``bounds`` snapped to multiples of ``gsd``."""
        xmin = np.floor(bounds[0] / gsd) * gsd
        ymax = np.ceil(bounds[3] / gsd) * gsd
        width = int(np.ceil((bounds[2] - xmin) / gsd))
        height = int(np.ceil((ymax - bounds[1]) / gsd))
        return cls(epsg, float(xmin), float(ymax), float(gsd), width, height)

    @property
    def transform(self) -> Affine:
        return Affine(self.gsd, 0.0, self.xmin, 0.0, -self.gsd, self.ymax)

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        return (self.xmin, self.ymax - self.height * self.gsd, self.xmin + self.width * self.gsd, self.ymax)

    def cell_centres(self, col0: int, row0: int, w: int, h: int, step: int = 1) -> tuple[np.ndarray, np.ndarray]:
        """Grid coordinates (E, N) of the cell centres of a window, of every ``step``-th cell
        along each axis (a lattice: the same values as the window's every ``step``-th)."""
        e = self.xmin + (col0 + np.arange(0, w, step) + 0.5) * self.gsd
        n = self.ymax - (row0 + np.arange(0, h, step) + 0.5) * self.gsd
        return np.meshgrid(e, n)

    def window_of(self, bounds: tuple[float, float, float, float]) -> tuple[int, int, int, int] | None:
        """(col0, row0, w, h) of the cells overlapping ``bounds``, clipped; None if outside."""
        c0 = max(int(np.floor((bounds[0] - self.xmin) / self.gsd)), 0)
        c1 = min(int(np.ceil((bounds[2] - self.xmin) / self.gsd)), self.width)
        r0 = max(int(np.floor((self.ymax - bounds[3]) / self.gsd)), 0)
        r1 = min(int(np.ceil((self.ymax - bounds[1]) / self.gsd)), self.height)
        if c1 <= c0 or r1 <= r0:
            return None
        return c0, r0, c1 - c0, r1 - r0


def _lerp_rows(a: np.ndarray, n: int, step: int) -> np.ndarray:
    """(n, k) float32 linear interpolation down the rows of ``a`` (m, k), samples every ``step``
    rows; the lattice must reach past the last row ((m - 1) * step >= n). Broadcast into one
    buffer: each lattice interval gives ``step`` output rows."""
    if (a.shape[0] - 1) * step < n:
        raise ValueError(f"a lattice of {a.shape[0]} rows every {step} does not cover {n} rows")
    a = a.astype(np.float32)
    f = (np.arange(step, dtype=np.float32) / step)[None, :, None]
    out = np.empty((a.shape[0] - 1, step, a.shape[1]), np.float32)
    np.multiply(f, (a[1:] - a[:-1])[:, None, :], out=out)
    out += a[:-1, None, :]
    return out.reshape(-1, a.shape[1])[:n]


def _upsample(lattice: np.ndarray, h: int, w: int, step: int) -> np.ndarray:
    """(h, w) float32 bilinear interpolation of a lattice of samples every ``step`` cells: image
    coordinates within two float32 steps of the dense interpolation matrices it replaces (3e-4
    px at 5500 px, 1.4e-3 px at 20000), 5x faster on a 512 px tile and 20x on a 20 MP frame's
    window."""
    cols = np.ascontiguousarray(_lerp_rows(np.asarray(lattice).T, w, step).T)
    return _lerp_rows(cols, h, step)


def _project_cells(pose: Pose, camera: Camera, ground: Ground, grid: Grid, window) -> tuple:
    col0, row0, w, h = window
    e, n = grid.cell_centres(col0, row0, w, h)
    z = ground.elevation(e, n)
    return pose.project(camera, np.stack([e, n, z], axis=-1))


def warp_frame(image: np.ndarray, pose: Pose, camera: Camera, ground: Ground, grid: Grid,
               window: tuple[int, int, int, int], as_float: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """Back-project a frame into a grid window: ``(pixels HxWxC, valid mask HxW)``, the pixels
    float32, or the image's own type when not ``as_float``.

    Every output cell is projected into the image (camera model with distortion, ground from the
    plane or the DEM) and sampled bilinearly with OpenCV's remap.
    """
    col0, row0, w, h = window
    step = 8
    if isinstance(ground, GroundPlane) and w > 2 * step and h > 2 * step:
        # Over a plane the image coordinates vary smoothly: project a coarse lattice of cells and
        # interpolate (error well below 0.01 px for lens-like distortion), 50x fewer projections.
        cw, ch = (w - 1) // step + 2, (h - 1) // step + 2
        e, n = grid.cell_centres(col0, row0, cw * step, ch * step, step)
        u, v, front = pose.project(camera, np.stack([e, n, ground.elevation(e, n)], axis=-1))
        if not front.all():
            u, v, front = _project_cells(pose, camera, ground, grid, window)
        else:
            u, v = _upsample(u, h, w, step), _upsample(v, h, w, step)
            front = np.ones((h, w), bool)
    else:
        u, v, front = _project_cells(pose, camera, ground, grid, window)
    valid = front & (u >= -0.5) & (v >= -0.5) & (u <= camera.width - 0.5) & (v <= camera.height - 0.5)
    mx = np.where(valid, u, -10).astype(np.float32)
    my = np.where(valid, v, -10).astype(np.float32)
    out = cv2.remap(image, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    if out.ndim == 2:
        out = out[..., None]
    return (out.astype(np.float32) if as_float else out), valid
