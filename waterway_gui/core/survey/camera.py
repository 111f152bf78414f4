"""Pinhole camera with Brown–Conrady distortion (OpenCV convention) and DJI presets.

Pixel coordinates: origin at the centre of the top-left pixel, u to the right, v down.
Camera frame: x right, y down, z along the optical axis.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import numpy as np

from ..errors import CameraError


@dataclass(frozen=True)
class Camera:
    """Intrinsics of one camera at one image size."""

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float
    k1: float = 0.0
    k2: float = 0.0
    k3: float = 0.0
    p1: float = 0.0
    p2: float = 0.0
    name: str = "camera"
    # Where the intrinsics came from (XMP calibration, sensor table, ...); not compared.
    source: str = field(default="", compare=False)

    def __post_init__(self) -> None:
        if self.width <= 0 or self.height <= 0 or not (self.fx > 0 and self.fy > 0):
            raise CameraError(f"invalid intrinsics {self}")

    @property
    def K(self) -> np.ndarray:
        """3x3 calibration matrix."""
        return np.array([[self.fx, 0, self.cx], [0, self.fy, self.cy], [0, 0, 1.0]])

    @property
    def dist(self) -> np.ndarray:
        """Distortion coefficients in OpenCV order (k1, k2, p1, p2, k3)."""
        return np.array([self.k1, self.k2, self.p1, self.p2, self.k3])

    @property
    def has_distortion(self) -> bool:
        return bool(np.any(self.dist != 0))

    def scaled(self, width: int, height: int) -> Camera:
        """The same camera for an image resampled to ``width x height``."""
        sx, sy = width / self.width, height / self.height
        return replace(self, width=width, height=height, fx=self.fx * sx, fy=self.fy * sy,
                       cx=(self.cx + 0.5) * sx - 0.5, cy=(self.cy + 0.5) * sy - 0.5)

    def distort(self, xn: np.ndarray, yn: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Normalised undistorted coordinates to pixel coordinates."""
        r2 = xn * xn + yn * yn
        radial = 1 + r2 * (self.k1 + r2 * (self.k2 + r2 * self.k3))
        xd = xn * radial + 2 * self.p1 * xn * yn + self.p2 * (r2 + 2 * xn * xn)
        yd = yn * radial + self.p1 * (r2 + 2 * yn * yn) + 2 * self.p2 * xn * yn
        return self.fx * xd + self.cx, self.fy * yd + self.cy

    def undistort(self, u: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Pixel coordinates to normalised undistorted coordinates (iterative inverse)."""
        u = np.asarray(u, dtype=np.float64)
        v = np.asarray(v, dtype=np.float64)
        if not self.has_distortion:
            return (u - self.cx) / self.fx, (v - self.cy) / self.fy
        xd, yd = (u - self.cx) / self.fx, (v - self.cy) / self.fy
        xn, yn = xd.copy(), yd.copy()
        # Fixed-point inversion of the Brown-Conrady model; converges for lens-like distortion.
        for _ in range(25):
            r2 = xn * xn + yn * yn
            radial = 1 + r2 * (self.k1 + r2 * (self.k2 + r2 * self.k3))
            dx = 2 * self.p1 * xn * yn + self.p2 * (r2 + 2 * xn * xn)
            dy = self.p1 * (r2 + 2 * yn * yn) + 2 * self.p2 * xn * yn
            xn, yn = (xd - dx) / radial, (yd - dy) / radial
        return xn, yn

    def gsd(self, height_above_ground: float) -> float:
        """Ground sampling distance in metres at nadir for a given height."""
        return height_above_ground / (0.5 * (self.fx + self.fy))

    def to_json(self, path: Path) -> None:
        """Write the intrinsics as a camera JSON file (the format :func:`load_camera` reads)."""
        path.write_text(json.dumps(asdict(self), indent=2))


def load_camera(path: str | Path) -> Camera:
    """Read a camera JSON file (keys as the :class:`Camera` fields) that overrides metadata."""
    p = Path(path)
    try:
        data = json.loads(p.read_text())
        fields = {k: data[k] for k in Camera.__dataclass_fields__ if k in data}
        fields["source"] = f"camera file {p.name}"
        return Camera(**fields)
    except (OSError, ValueError, TypeError, KeyError) as exc:
        raise CameraError(f"not a valid camera file ({exc})", p) from exc


def m3e_wide(scale: float = 1.0) -> Camera:
    """DJI Mavic 3 Enterprise wide camera: 5280x3956, 12.29 mm, 3.28 µm pixels (~3724 px)."""
    full = Camera(5280, 3956, 3724.0, 3724.0, 2639.5, 1977.5, k1=-0.012, k2=0.004, k3=0.0,
                  p1=0.0, p2=0.0, name="DJI M3E wide")
    if scale == 1.0:
        return full
    return full.scaled(int(round(5280 * scale)), int(round(3956 * scale)))


def focal_from_35mm(f35: float, width: int, height: int) -> float:
    """Focal length in pixels from a 35 mm equivalent focal length (diagonal convention)."""
    return f35 * np.hypot(width, height) / np.hypot(36.0, 24.0)
