"""Ground models: a flat plane (water/take-off level) or a DEM reprojected to the working CRS,
both answering the :class:`Ground` protocol that every step casting rays on the ground takes."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Protocol

import cv2
import numpy as np
import rasterio
from affine import Affine
from rasterio.errors import RasterioIOError
from rasterio.transform import from_origin
from rasterio.warp import Resampling, reproject

from ..errors import MosaicError

if TYPE_CHECKING:
    from .camera import Camera
    from .pose import Pose

__all__ = ["DemGround", "Ground", "GroundPlane", "ground_points", "load_dem"]


class Ground(Protocol):
    """What the steps need of the ground: its elevation at grid coordinates, where rays from a
    camera hit it, and one representative elevation ``z`` (a plane's, a DEM's median)."""

    z: float

    def elevation(self, e: np.ndarray, n: np.ndarray) -> np.ndarray:
        """Ground elevation at grid coordinates."""
        ...

    def intersect(self, pose: Pose, rays: np.ndarray) -> np.ndarray:
        """Ground points (..., 3) hit by ``rays`` from ``pose``'s camera centre."""
        ...


class GroundPlane:
    """A plane at elevation ``z`` (take-off or water level) at the grid point ``origin``: level,
    or sloping by ``slope`` (dz/dE, dz/dN; the simulator's sloping ground)."""

    def __init__(self, z: float, slope: tuple[float, float] = (0.0, 0.0),
                 origin: tuple[float, float] = (0.0, 0.0)) -> None:
        self.z = float(z)
        self.slope = (float(slope[0]), float(slope[1]))
        self.origin = (float(origin[0]), float(origin[1]))

    @property
    def tilted(self) -> bool:
        return self.slope != (0.0, 0.0)

    def elevation(self, e: np.ndarray, n: np.ndarray) -> np.ndarray:
        """Ground elevation at grid coordinates."""
        if not self.tilted:
            return np.full(np.shape(e), self.z)
        return (self.z + self.slope[0] * (np.asarray(e, float) - self.origin[0])
                + self.slope[1] * (np.asarray(n, float) - self.origin[1]))

    def intersect(self, pose: Pose, rays: np.ndarray) -> np.ndarray:
        """Ground points (..., 3) hit by the rays from the camera centre (NaN if parallel/up)."""
        a, b = self.slope
        # the plane a*e + b*n - z = a*e0 + b*n0 - z0: along a ray its height above the plane
        # falls at the rate rz - a*rx - b*ry
        dz = rays[..., 2] - a * rays[..., 0] - b * rays[..., 1]
        above = pose.C[2] - float(self.elevation(pose.C[0], pose.C[1]))
        t = np.where(dz < -1e-9, -above / np.where(dz < -1e-9, dz, -1.0), np.nan)
        return pose.C + rays * t[..., None]


class DemGround:
    """Elevation raster in the working CRS, sampled bilinearly; holes filled with ``fill_z``."""

    def __init__(self, z: np.ndarray, transform: Affine, fill_z: float, path: Path | None = None) -> None:
        self.zgrid = np.where(np.isfinite(z), z, fill_z).astype(np.float32)
        self.transform = transform
        self.z = float(np.nanmedian(z)) if np.isfinite(z).any() else fill_z
        self.path = path

    def elevation(self, e: np.ndarray, n: np.ndarray) -> np.ndarray:
        """Ground elevation at grid coordinates (edge values beyond the DEM)."""
        e, n = np.asarray(e, float), np.asarray(n, float)
        inv = ~self.transform
        col = (inv.a * e + inv.b * n + inv.c - 0.5).astype(np.float32).reshape(-1, max(e.shape[-1:] or [1]))
        row = (inv.d * e + inv.e * n + inv.f - 0.5).astype(np.float32).reshape(col.shape)
        z = cv2.remap(self.zgrid, col, row, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
        return z.reshape(e.shape)

    def intersect(self, pose: Pose, rays: np.ndarray, iterations: int = 8) -> np.ndarray:
        """Ray-terrain intersection by fixed-point iteration from the median-elevation plane."""
        z = np.full(rays.shape[:-1], self.z)
        dz = np.where(rays[..., 2] < -1e-9, rays[..., 2], np.nan)
        pts = pose.C + rays * ((z - pose.C[2]) / dz)[..., None]
        for _ in range(iterations):
            z = self.elevation(pts[..., 0], pts[..., 1]).astype(float)
            pts = pose.C + rays * ((z - pose.C[2]) / dz)[..., None]
        return pts


def ground_points(pose: Pose, camera: Camera, ground: Ground, u: np.ndarray,
                  v: np.ndarray) -> np.ndarray:
    """Ground coordinates (..., 3) of pixels ``(u, v)`` of a frame."""
    return ground.intersect(pose, pose.rays(camera, u, v))


def load_dem(path: str | Path, epsg: int, bounds: tuple[float, float, float, float],
             fill_z: float, res: float | None = None) -> DemGround:
    """Read a DEM in any CRS and reproject it onto the working CRS over ``bounds`` (+ margin)."""
    path = Path(path)
    try:
        with rasterio.open(path) as src:
            if src.crs is None:
                raise MosaicError("DEM has no CRS", path)
            if src.count < 1:
                raise MosaicError("DEM has no band", path)
            xmin, ymin, xmax, ymax = bounds
            cell = res or 1.0
            w, h = int(np.ceil((xmax - xmin) / cell)) + 1, int(np.ceil((ymax - ymin) / cell)) + 1
            if w * h > 100_000_000:
                raise MosaicError(f"DEM grid over the survey too large ({w}x{h})", path)
            transform = from_origin(xmin, ymax, cell, cell)
            dst = np.full((h, w), np.nan, np.float32)
            reproject(rasterio.band(src, 1), dst, src_nodata=src.nodata, dst_transform=transform,
                      dst_crs=f"EPSG:{epsg}", dst_nodata=np.nan, resampling=Resampling.bilinear)
    except RasterioIOError as exc:
        raise MosaicError(f"cannot read DEM ({exc})", path) from exc
    if not np.isfinite(dst).any():
        raise MosaicError("DEM does not cover the survey area", path)
    return DemGround(dst, transform, fill_z, path)
