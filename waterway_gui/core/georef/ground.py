"""Ground models: a flat plane (water/take-off level) or a DEM reprojected to the working CRS."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import rasterio
from rasterio.errors import RasterioIOError
from rasterio.transform import from_origin
from rasterio.warp import Resampling, reproject

from ..errors import MosaicError
from ..survey.pose import GroundPlane, Pose

__all__ = ["GroundPlane", "DemGround", "load_dem"]


class DemGround:
    """Elevation raster in the working CRS, sampled bilinearly; holes filled with ``fill_z``."""

    def __init__(self, z: np.ndarray, transform, fill_z: float, path: Path | None = None) -> None:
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
