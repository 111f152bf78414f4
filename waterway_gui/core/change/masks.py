"""What is analysed: both DOMs valid, inside the AOI, not water (given or calm in both epochs),
away from the coverage edge, and optionally not a shadow-only or vegetation-only difference.

Per-pixel facts are kept as bits of a state raster written beside the magnitude, so the
re-threshold and the region step read them again without recomputing anything.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

import cv2
import numpy as np
import rasterio
from rasterio.enums import ColorInterp, Resampling
from rasterio.errors import RasterioIOError
from rasterio.features import geometry_mask
from rasterio.vrt import WarpedVRT
from rasterio.windows import Window
from shapely.geometry import mapping, shape

from ..errors import ChangeDetectionError

STATE_VALID, STATE_WATER, STATE_SHADOW, STATE_VEGETATION = 1, 2, 4, 8
# Set by the region passes' first pass where a pixel is analysed (valid, away from the coverage's
# edge, neither calm water nor excluded), so that the later passes read it instead of redoing it.
STATE_ANALYSED = 16


def open_raster(path: str | Path):
    """Open a raster for reading; a clear error if it is unreadable, has no CRS or no band."""
    try:
        ds = rasterio.open(path)
    except RasterioIOError as exc:
        raise ChangeDetectionError(f"cannot open raster ({exc})", path) from exc
    if ds.crs is None:
        ds.close()
        raise ChangeDetectionError("raster has no CRS", path)
    if ds.count < 1:
        ds.close()
        raise ChangeDetectionError("raster has no band", path)
    return ds


class DomBands:
    """A DOM as the change detection reads it: its colour bands alone (an alpha band is its
    validity mask, which ``read_masks`` gives as GDAL derives it), and in a float DOM every
    non-finite value read as 0 (NaN as nodata, masked out by GDAL but spread by every blur and
    bilinear tap into its valid neighbours otherwise). Everything else is the dataset's."""

    def __init__(self, ds) -> None:
        self.dataset = ds
        self.indexes = [i + 1 for i, c in enumerate(ds.colorinterp) if c != ColorInterp.alpha] or [1]
        self.count = len(self.indexes)
        self.dtypes = tuple(ds.dtypes[i - 1] for i in self.indexes)
        self.has_alpha = self.count < ds.count
        self._float = any(np.dtype(t).kind == "f" for t in self.dtypes)

    def __getattr__(self, name: str):
        return getattr(self.dataset, name)

    def __enter__(self) -> DomBands:
        return self

    def __exit__(self, *exc) -> None:
        self.dataset.close()

    def read(self, indexes=None, **kwargs) -> np.ndarray:
        """The colour bands (or ``indexes``) as ``DatasetReader.read`` reads them, finite."""
        out = self.dataset.read(self.indexes if indexes is None else indexes, **kwargs)
        if self._float:
            np.nan_to_num(out, copy=False, nan=0.0, posinf=0.0, neginf=0.0)
        return out


def dataset_of(ds):
    """The rasterio dataset under a :class:`DomBands` (GDAL's warper takes only that)."""
    return ds.dataset if isinstance(ds, DomBands) else ds


def open_dom(path: str | Path, **kwargs) -> DomBands:
    """A DOM opened for the change detection (:func:`open_raster`'s checks, then
    :class:`DomBands`); ``kwargs`` go to ``rasterio.open`` (an overview level)."""
    if kwargs:
        return DomBands(rasterio.open(path, **kwargs))
    return DomBands(open_raster(path))


def check_dom_pair(bef: DomBands, aft: DomBands, before_path: str | Path, after_path: str | Path) -> None:
    """Two DOMs the detection can compare: the before DOM on a grid in metres (its grid is the
    change map's: areas in m2, the GSD in m) and as many colour bands in each (an alpha band is
    a mask, not a colour); the after DOM may be in any CRS (warped onto the before grid)."""
    crs = bef.crs
    if not crs.is_projected or (crs.linear_units or "").lower() not in ("metre", "meter", "m"):
        raise ChangeDetectionError(f"the before DOM is in {crs.to_string()}, not a projected CRS in metres: the "
                                   "change map is made on its grid (areas in m2); give it in its projected CRS "
                                   "(the run's before_dom.tif) and the after DOM in any", before_path)
    if bef.count != aft.count:
        raise ChangeDetectionError(f"colour band counts differ ({bef.count} in the before DOM, {aft.count} here)",
                                   after_path)


def load_polygons(path: str, ds) -> list[dict]:
    """Polygons of a GeoJSON file (EPSG:4326 or a named CRS) in the raster's CRS."""
    from pyproj import Transformer
    from shapely.ops import transform as shp_transform

    try:
        doc = json.loads(Path(path).read_text())
    except (OSError, ValueError) as exc:
        raise ChangeDetectionError(f"not a readable GeoJSON ({exc})", path) from exc
    src_crs = doc.get("crs", {}).get("properties", {}).get("name", "EPSG:4326")
    tr = Transformer.from_crs(src_crs, ds.crs, always_xy=True)
    feats = doc.get("features", [doc] if doc.get("type") in ("Polygon", "MultiPolygon") else [])
    try:
        geoms = [mapping(shp_transform(tr.transform, shape(f.get("geometry", f)))) for f in feats]
    except (AttributeError, KeyError, ValueError, TypeError) as exc:
        raise ChangeDetectionError(f"malformed GeoJSON geometry ({exc})", path) from exc
    if not geoms:
        raise ChangeDetectionError("no polygon in GeoJSON", path)
    return geoms


def keep_fn(aoi: str | None, water_mask: str | None, ds) -> Callable[[Window], np.ndarray]:
    """Window function: True where the AOI (if any) keeps and the water mask (if any) does not
    remove a pixel."""
    geoms_aoi = load_polygons(aoi, ds) if aoi else None
    water_vec = water_mask and str(water_mask).lower().endswith((".json", ".geojson"))
    geoms_water = load_polygons(water_mask, ds) if water_vec else None

    def keep(win: Window) -> np.ndarray:
        h, w = int(win.height), int(win.width)
        out = np.ones((h, w), bool)
        wt = rasterio.windows.transform(win, ds.transform)
        if geoms_aoi is not None:
            out &= geometry_mask(geoms_aoi, out_shape=(h, w), transform=wt, invert=True)
        if geoms_water is not None:
            out &= geometry_mask(geoms_water, out_shape=(h, w), transform=wt, invert=False)
        elif water_mask:
            with open_raster(water_mask) as src, WarpedVRT(src, crs=ds.crs, transform=ds.transform, width=ds.width,
                                                           height=ds.height, resampling=Resampling.nearest) as v:
                out &= ~(v.read(1, window=win) > 0)
        return out

    return keep


def smooth_surface(bands: np.ndarray, texture: float) -> np.ndarray:
    """Pixels whose 7x7 grey standard deviation is below ``texture`` (calm water looks so)."""
    if texture <= 0:
        return np.zeros(bands.shape[1:], bool)
    grey = bands.mean(axis=0, dtype=np.float32)
    m = cv2.blur(grey, (7, 7))
    m2 = cv2.blur(grey * grey, (7, 7))
    # The variance against texture², without the square root (a negative rounding is calm too).
    m *= m
    m2 -= m
    return m2 < np.float32(texture) ** 2


def _chromaticity(bands: np.ndarray) -> np.ndarray:
    s = bands[:3].sum(axis=0) + 1e-3
    return bands[:3] / s


def shadow_only(before: np.ndarray, after: np.ndarray, value: float = 70.0, chroma: float = 0.04) -> np.ndarray:
    """A shadow that moved with the sun: dark (max band below ``value``) in at least one epoch,
    while the chromaticity (r, g, b over their sum) hardly changes. Such a pixel changed in
    brightness only and is not a change of the ground."""
    dark = (before[:3].max(axis=0) < value) | (after[:3].max(axis=0) < value)
    dc = np.abs(_chromaticity(before) - _chromaticity(after)).max(axis=0)
    return dark & (dc < chroma)


def vegetation_both(before: np.ndarray, after: np.ndarray, exg: float = 0.05) -> np.ndarray:
    """Vegetation in both epochs by the excess-green index 2g − r − b of chromaticities: its
    seasonal colour change is not what an inspector of structures looks for."""
    cb, ca = _chromaticity(before), _chromaticity(after)
    return ((2 * cb[1] - cb[0] - cb[2]) > exg) & ((2 * ca[1] - ca[0] - ca[2]) > exg)


def clean_water(water: np.ndarray, min_px: float) -> np.ndarray:
    """Keep large smooth areas only (a road or a sand patch is not the river), slightly grown."""
    k = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (5, 5))
    w8 = cv2.morphologyEx(water.astype(np.uint8), cv2.MORPH_CLOSE, k)
    n, labels, stats, _ = cv2.connectedComponentsWithStats(w8, connectivity=8)
    big = np.zeros(n, bool)
    big[1:] = stats[1:, cv2.CC_STAT_AREA] >= min_px
    return cv2.dilate(big[labels].astype(np.uint8), k).astype(bool)


class WaterOverview:
    """Calm water in both epochs on a decimated grid (at most 16 Mpx, nearest sampling), filled
    window by window from the state bits as the difference is computed, then cleaned on that
    grid (a road is not the river): the state raster is not read again for it."""

    def __init__(self, height: int, width: int) -> None:
        self.factor = max(1, int(np.ceil(np.sqrt(width * height / 16e6))))
        h, w = max(height // self.factor, 1), max(width // self.factor, 1)
        self.rows = np.minimum(((np.arange(h) + 0.5) * height / h).astype(np.int64), height - 1)
        self.cols = np.minimum(((np.arange(w) + 0.5) * width / w).astype(np.int64), width - 1)
        self.water = np.zeros((h, w), bool)

    def add(self, state: np.ndarray, col_off: int, row_off: int) -> None:
        """The state bits of one window at (``col_off``, ``row_off``)."""
        hh, ww = state.shape
        ri = np.flatnonzero((self.rows >= row_off) & (self.rows < row_off + hh))
        ci = np.flatnonzero((self.cols >= col_off) & (self.cols < col_off + ww))
        if len(ri) and len(ci):
            sub = state[np.ix_(self.rows[ri] - row_off, self.cols[ci] - col_off)]
            self.water[np.ix_(ri, ci)] = (sub & STATE_WATER) > 0

    def cleaned(self, min_area_m2: float, gsd: float) -> np.ndarray:
        """The large calm areas, slightly grown, on the decimated grid."""
        return clean_water(self.water, min_area_m2 / (gsd * self.factor) ** 2)


def valid_rows_fn(state, water_small, factor: int, edge_px: int, exclude: int = 0):
    """Rows function: analysed pixels (both DOMs, AOI, not water, away from coverage edges, none
    of the ``exclude`` state bits)."""
    k = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * edge_px + 1,) * 2) if edge_px > 0 else None

    def rows(r0: int, r1: int) -> np.ndarray:
        h0, h1 = max(r0 - edge_px, 0), min(r1 + edge_px, state.height)
        st = state.read(1, window=Window(0, h0, state.width, h1 - h0))
        valid = (st & STATE_VALID) > 0
        if k is not None:
            valid = cv2.erode(valid.astype(np.uint8), k, borderType=cv2.BORDER_CONSTANT, borderValue=0) > 0
        valid &= (st & exclude) == 0
        valid = valid[r0 - h0: r0 - h0 + (r1 - r0)]
        if water_small is not None and r1 > r0:
            rr = np.minimum(np.arange(r0, r1) // factor, water_small.shape[0] - 1)
            cc = np.minimum(np.arange(state.width) // factor, water_small.shape[1] - 1)
            # Each decimated row widened once, then repeated: 4.6x faster than np.ix_ at 11075 px.
            wide = water_small[rr[0]: rr[-1] + 1][:, cc]
            valid &= ~wide[rr - rr[0]]
        return valid

    return rows
