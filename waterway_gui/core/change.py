"""Multi-band difference change detection (Yu, Li, Duan, eqs. 9-11) on two co-registered DOMs.

ΔI_i = I2_i − I1_i per band, D = sqrt(Σ w_i ΔI_i²), threshold (manual, Otsu or k·σ),
morphological clean-up, minimum area, gradient-coloured classes and region polygons.
"""

from __future__ import annotations

import csv
import io
import json
import warnings
from dataclasses import asdict, dataclass, field
from pathlib import Path

import cv2
import numpy as np
import rasterio
from rasterio.enums import Resampling
from rasterio.errors import RasterioIOError
from rasterio.features import geometry_mask
from rasterio.vrt import WarpedVRT
from rasterio.windows import Window
from shapely.geometry import mapping, shape

from .atomic import atomic_path, write_text_atomic
from .errors import ChangeDetectionError
from .geodesy import WorkingCRS
from .progress import Progress
from .registration import block_shifts

# Light yellow to deep red: the paper's gradient-based segmented colouring (Fig. 8).
CLASS_COLOURS = np.array([[255, 245, 160], [254, 204, 92], [253, 141, 60], [227, 26, 28],
                          [128, 0, 38]], np.uint8)
WINDOW = 1024


@dataclass
class ChangeOptions:
    """Parameters of the detect step."""

    threshold: float | str = "otsu"     # a value of D, "otsu", or "ksigma"
    k_sigma: float = 2.5
    weights: tuple[float, ...] = (1.0, 1.0, 1.0)
    min_area_m2: float = 4.0
    morph_radius_px: int = 2
    normalize: bool = True
    coregister: bool = True
    local_coregister: bool = True       # also remove local (non-affine) misregistration
    field_block: int = 128              # px, block of the local shift field
    aoi: str | None = None              # GeoJSON polygon(s) to keep
    water_mask: str | None = None       # GeoJSON polygon(s) or raster (nonzero = water) to drop
    auto_water: bool = True             # also drop areas that are smooth water in both epochs
    water_texture: float = 4.0          # local grey std (DN) below which a pixel looks like water
    water_min_area_m2: float = 400.0
    smooth_sigma_px: float = 1.0        # low-pass both epochs before differencing (0 = plain)
    edge_px: int = 4                    # ignore this many px along the edge of the common coverage
    classes: int = 5


@dataclass
class Region:
    """One changed area."""

    id: int
    area_m2: float
    perimeter_m: float
    centroid_e: float
    centroid_n: float
    lat: float
    lon: float
    mean_d: float
    max_d: float
    bbox: tuple[float, float, float, float]
    geometry: dict = field(repr=False, default_factory=dict)


@dataclass
class ChangeResult:
    """Figures of a detect run."""

    threshold: float
    threshold_method: str
    class_bounds: list[float]
    coreg_shift_px: tuple[float, float]
    coreg_residual_px: float | None
    gains: list[list[float]]
    changed_area_m2: float
    common_area_m2: float
    regions: list[Region]

    def summary(self) -> dict:
        d = asdict(self)
        d["regions"] = len(self.regions)
        return d


def fuse_difference(before: np.ndarray, after: np.ndarray, weights) -> np.ndarray:
    """D = sqrt(Σ w_i (I2_i − I1_i)²) over bands (eq. 9-10); weights are normalised to sum 1."""
    w = np.asarray(weights, np.float64)
    if before.shape != after.shape or len(w) != before.shape[0] or np.any(w < 0) or w.sum() <= 0:
        raise ChangeDetectionError(f"bad weights {list(weights)} for {before.shape[0]} bands")
    w = w / w.sum()
    d2 = np.zeros(before.shape[1:], np.float32)
    for i in range(before.shape[0]):
        diff = after[i].astype(np.float32) - before[i].astype(np.float32)
        d2 += np.float32(w[i]) * diff * diff
    return np.sqrt(d2)


def otsu_threshold(hist: np.ndarray, edges: np.ndarray) -> float:
    """Otsu's threshold from a histogram (maximum between-class variance)."""
    p = hist.astype(np.float64) / max(hist.sum(), 1)
    centres = 0.5 * (edges[1:] + edges[:-1])
    w0 = np.cumsum(p)
    m = np.cumsum(p * centres)
    mt = m[-1]
    with np.errstate(divide="ignore", invalid="ignore"):
        between = (mt * w0 - m) ** 2 / (w0 * (1 - w0))
    between[~np.isfinite(between)] = 0
    # Empty bins between the modes make a plateau of equal scores: take its middle.
    first = int(np.argmax(between))
    last = first
    while last + 1 < len(between) and between[last + 1] >= between[first] * (1 - 1e-9):
        last += 1
    return float(edges[(first + last) // 2 + 1])


def log_otsu_threshold(hist: np.ndarray, edges: np.ndarray) -> float:
    """Otsu's threshold of log(1 + D): better suited when changes are rare (long-tailed D)."""
    centres = 0.5 * (edges[1:] + edges[:-1])
    log_edges = np.linspace(0, np.log1p(edges[-1]), 513)
    h = np.histogram(np.log1p(centres), bins=log_edges, weights=hist)[0]
    return float(np.expm1(otsu_threshold(h, log_edges)))


def fit_gains(before: np.ndarray, after: np.ndarray, valid: np.ndarray, iterations: int = 3) -> np.ndarray:
    """Per-band (gain, offset) mapping ``after`` onto ``before`` from pseudo-invariant pixels.

    Start from the identity; pseudo-invariant pixels are those the current mapping leaves below
    the Otsu threshold of D (unchanged ground); refit a least-squares line per band on them and
    iterate. The fit is rejected (identity kept) if it would change the contrast implausibly.
    """
    bands = before.shape[0]
    b = before[:, valid].astype(np.float64)
    a = after[:, valid].astype(np.float64)
    gains = np.array([[1.0, 0.0]] * bands)
    if b.shape[1] < 100:
        return gains
    edges = np.linspace(0, 256, 1025)
    for _ in range(iterations):
        mapped = gains[:, :1] * a + gains[:, 1:]
        d = np.sqrt(((mapped - b) ** 2).mean(axis=0))
        t = otsu_threshold(np.histogram(d, bins=edges)[0], edges)
        pif = d < min(t, np.percentile(d, 75))
        if pif.sum() < 100:
            break
        new = []
        for k in range(bands):
            A = np.column_stack([a[k, pif], np.ones(pif.sum())])
            new.append(np.linalg.lstsq(A, b[k, pif], rcond=None)[0])
        gains = np.array(new)
    if np.any(gains[:, 0] < 0.5) or np.any(gains[:, 0] > 2.0):
        return np.array([[1.0, 0.0]] * bands)
    return gains


def _bands(vrt) -> list[int]:
    """Colour band indexes of a warped view opened with an alpha band."""
    return list(range(1, vrt.count))


def _open(path: str | Path):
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


def _load_polygons(path: str, ds) -> list[dict]:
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


def estimate_coregistration(before, after_vrt, factor: int) -> tuple[np.ndarray | None, float | None, int]:
    """Affine correction of the after DOM's georeferencing from tile-wise phase correlation.

    Tiles of a decimated read are phase-correlated; an affine map from where a feature lies in
    the after DOM to where it lies in the before DOM is fitted by iteratively reweighted least
    squares. Returns the 2x3 ground affine (None if too few tiles), the median residual of the
    tiles after the fit (full-resolution px) and the tile count used.
    """
    h, w = max(before.height // factor, 1), max(before.width // factor, 1)
    b = before.read(out_shape=(before.count, h, w), resampling=Resampling.average).astype(np.float32)
    a = after_vrt.read(_bands(after_vrt), out_shape=(after_vrt.count - 1, h, w), resampling=Resampling.average).astype(np.float32)
    valid = (before.read_masks(1, out_shape=(h, w)) > 0) & (after_vrt.read_masks(1, out_shape=(h, w)) > 0)
    sh = block_shifts(b.mean(axis=0), a.mean(axis=0), valid, block=64, min_response=0.05, sigma=0.7)
    if len(sh) < 6:
        return None, None, len(sh)
    t = before.transform
    sx, sy = w / before.width, h / before.height
    px, py = sh[:, 0] / sx, sh[:, 1] / sy
    qx, qy = (sh[:, 0] + sh[:, 2]) / sx, (sh[:, 1] + sh[:, 3]) / sy
    P = np.column_stack([t.c + px * t.a, t.f + py * t.e])
    Q = np.column_stack([t.c + qx * t.a, t.f + qy * t.e])
    keep = np.ones(len(P), bool)
    for _ in range(4):
        A = np.column_stack([Q[keep], np.ones(keep.sum())])
        M = np.linalg.lstsq(A, P[keep], rcond=None)[0].T
        pred = np.column_stack([Q, np.ones(len(Q))]) @ M.T
        r = np.hypot(*(pred - P).T) / abs(t.a)
        keep = r < max(3.0 * np.median(r[keep]), 1.0 * factor)
        if keep.sum() < 6:
            return None, None, int(keep.sum())
    return M, float(np.median(r[keep])), int(keep.sum())


def residual_misregistration(before, after_vrt, samples: int = 64, block: int = 128,
                             field: np.ndarray | None = None) -> float | None:
    """Median residual shift (px) between the epochs, by full-resolution phase correlation on
    blocks spread over the common coverage."""
    rng = np.random.default_rng(0)
    shifts = []
    for _ in range(samples * 3):
        if len(shifts) >= samples or before.width <= block or before.height <= block:
            break
        c, r = int(rng.integers(0, before.width - block)), int(rng.integers(0, before.height - block))
        win = Window(c, r, block, block)
        a, va = _read_warped(after_vrt, win, field, block)
        valid = (before.read_masks(1, window=win) > 0) & va
        if valid.mean() < 0.99:
            continue
        sh = block_shifts(before.read(window=win).mean(axis=0), a.mean(axis=0),
                          valid, block=block, min_response=0.2, min_texture=5.0)
        if len(sh):
            shifts.append(np.hypot(sh[0, 2], sh[0, 3]))
    return float(np.median(shifts)) if shifts else None


def shift_field(before, after_vrt, block: int, max_shift: float = 8.0) -> np.ndarray:
    """Local misregistration field (gh, gw, 2) in pixels, one phase-correlation shift per block,
    outliers against the neighbourhood removed and holes (water, no texture) filled."""
    gh, gw = max(before.height // block, 1), max(before.width // block, 1)
    field = np.full((gh, gw, 2), np.nan)
    step = max(1, 1024 // block) * block
    for r0 in range(0, gh * block, step):
        for c0 in range(0, gw * block, step):
            win = Window(c0, r0, min(step, gw * block - c0), min(step, gh * block - r0))
            b = before.read(window=win).mean(axis=0)
            a = after_vrt.read(_bands(after_vrt), window=win).mean(axis=0)
            valid = (before.read_masks(1, window=win) > 0) & (after_vrt.read_masks(1, window=win) > 0)
            for x, y, dx, dy, _ in block_shifts(b, a, valid, block=block, min_response=0.15, min_texture=4.0):
                if np.hypot(dx, dy) <= max_shift:
                    field[int((r0 + y) // block), int((c0 + x) // block)] = (dx, dy)
    return _clean_field(field)


def _clean_field(field: np.ndarray) -> np.ndarray:
    from scipy.ndimage import generic_filter

    known = np.isfinite(field[..., 0])
    if known.sum() == 0:
        return np.zeros_like(field)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN neighbourhoods are expected
        return _clean_field_inner(field, generic_filter)


def _clean_field_inner(field: np.ndarray, generic_filter) -> np.ndarray:
    for k in range(2):
        med = generic_filter(field[..., k], np.nanmedian, size=3, mode="nearest")
        bad = np.isfinite(field[..., k]) & (np.abs(field[..., k] - med) > 0.75)
        field[bad] = np.nan
    known = np.isfinite(field[..., 0])
    # Fill holes by repeated neighbourhood means, then smooth lightly.
    for _ in range(max(field.shape[:2])):
        if known.all():
            break
        for k in range(2):
            fill = generic_filter(field[..., k], np.nanmean, size=3, mode="nearest")
            field[~known, k] = fill[~known]
        known = np.isfinite(field[..., 0])
    field = np.nan_to_num(field)
    for k in range(2):
        field[..., k] = cv2.blur(field[..., k].astype(np.float32), (3, 3), borderType=cv2.BORDER_REPLICATE)
    return field


def _read_warped(vrt, win: Window, field: np.ndarray | None, block: int, halo: int = 16):
    """After-DOM bands and validity for a window, resampled through the local shift field."""
    if field is None:
        return vrt.read(_bands(vrt), window=win).astype(np.float32), vrt.read_masks(1, window=win) > 0
    from scipy.ndimage import map_coordinates

    c0, r0 = max(int(win.col_off) - halo, 0), max(int(win.row_off) - halo, 0)
    c1 = min(int(win.col_off + win.width) + halo, vrt.width)
    r1 = min(int(win.row_off + win.height) + halo, vrt.height)
    big = Window(c0, r0, c1 - c0, r1 - r0)
    bands = vrt.read(_bands(vrt), window=big).astype(np.float32)
    valid = (vrt.read_masks(1, window=big) > 0).astype(np.float32)
    rows, cols = np.mgrid[win.row_off:win.row_off + win.height, win.col_off:win.col_off + win.width]
    fy, fx = (rows + 0.5) / block - 0.5, (cols + 0.5) / block - 0.5
    dx = map_coordinates(field[..., 0], [fy, fx], order=1, mode="nearest")
    dy = map_coordinates(field[..., 1], [fy, fx], order=1, mode="nearest")
    mx = (cols - c0 + dx).astype(np.float32)
    my = (rows - r0 + dy).astype(np.float32)
    out = np.stack([cv2.remap(b, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE) for b in bands])
    ok = cv2.remap(valid, mx, my, cv2.INTER_NEAREST, borderMode=cv2.BORDER_CONSTANT, borderValue=0) > 0.5
    return out, ok


def detect_changes(before_path: str | Path, after_path: str | Path, outdir: str | Path,
                   options: ChangeOptions | None = None, progress: Progress | None = None) -> ChangeResult:
    """Run change detection of two DOMs into ``outdir`` (magnitude, mask, colour, polygons, CSV)."""
    opts = options or ChangeOptions()
    progress = progress or Progress()
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    with _open(before_path) as bef, _open(after_path) as aft:
        if bef.count != aft.count:
            raise ChangeDetectionError(f"band counts differ ({bef.count} vs {aft.count})", after_path)
        if len(opts.weights) != bef.count:
            raise ChangeDetectionError(f"{len(opts.weights)} weights for {bef.count} bands")
        gsd = abs(bef.transform.a)
        # add_alpha: the warped view carries the after DOM's nodata mask as its last band.
        vrt_args = dict(crs=bef.crs, transform=bef.transform, width=bef.width, height=bef.height,
                        resampling=Resampling.bilinear, add_alpha=True)
        M, resid, ntiles = None, None, 0
        with WarpedVRT(aft, **vrt_args) as vrt0:
            from rasterio.warp import transform_bounds

            ab = transform_bounds(aft.crs, bef.crs, *aft.bounds)
            bb = bef.bounds
            if ab[0] >= bb[2] or ab[2] <= bb[0] or ab[1] >= bb[3] or ab[3] <= bb[1] or not (
                    vrt0.read_masks(1, out_shape=(max(bef.height // 16, 1), max(bef.width // 16, 1))) > 0).any():
                raise ChangeDetectionError("the two DOMs do not overlap", after_path)
            if opts.coregister:
                progress.update(0.05, "co-registering the epochs")
                M, _, ntiles = estimate_coregistration(bef, vrt0, 4)
        shift = np.zeros(2)
        if M is not None:
            corr = rasterio.Affine(M[0, 0], M[0, 1], M[0, 2], M[1, 0], M[1, 1], M[1, 2])
            vrt_args["src_transform"] = corr @ aft.transform
            centre = bef.transform @ (bef.width / 2, bef.height / 2)
            moved = corr @ centre
            shift = np.array([(centre[0] - moved[0]) / gsd, (moved[1] - centre[1]) / gsd])
        with WarpedVRT(aft, **vrt_args) as vrt:
            field = None
            if opts.coregister and opts.local_coregister:
                progress.update(0.08, "local co-registration")
                field = shift_field(bef, vrt, opts.field_block)
            resid = residual_misregistration(bef, vrt, field=field, block=opts.field_block)
            return _detect(bef, vrt, outdir, opts, progress, gsd, shift, resid, before_path, field)


def _windows(ds):
    for r in range(0, ds.height, WINDOW):
        for c in range(0, ds.width, WINDOW):
            yield Window(c, r, min(WINDOW, ds.width - c), min(WINDOW, ds.height - r))


def _keep_fn(opts: ChangeOptions, ds):
    """Window function: True where the AOI (if any) keeps and the water mask (if any) does not
    remove a pixel."""
    geoms_aoi = _load_polygons(opts.aoi, ds) if opts.aoi else None
    water_vec = opts.water_mask and str(opts.water_mask).lower().endswith((".json", ".geojson"))
    geoms_water = _load_polygons(opts.water_mask, ds) if water_vec else None

    def keep(win: Window) -> np.ndarray:
        h, w = int(win.height), int(win.width)
        out = np.ones((h, w), bool)
        wt = rasterio.windows.transform(win, ds.transform)
        if geoms_aoi is not None:
            out &= geometry_mask(geoms_aoi, out_shape=(h, w), transform=wt, invert=True)
        if geoms_water is not None:
            out &= geometry_mask(geoms_water, out_shape=(h, w), transform=wt, invert=False)
        elif opts.water_mask:
            with _open(opts.water_mask) as src, WarpedVRT(src, crs=ds.crs, transform=ds.transform, width=ds.width,
                                                          height=ds.height, resampling=Resampling.nearest) as v:
                out &= ~(v.read(1, window=win) > 0)
        return out

    return keep


STATE_VALID, STATE_WATER = 1, 2


def _detect(bef, vrt, outdir, opts, progress, gsd, shift, resid, before_path, field=None) -> ChangeResult:
    keep = _keep_fn(opts, bef)
    # Radiometric normalisation from a decimated read.
    gains = np.array([[1.0, 0.0]] * bef.count)
    if opts.normalize:
        f = max(1, int(np.ceil(np.sqrt(bef.width * bef.height / 4e6))))
        h, w = max(bef.height // f, 1), max(bef.width // f, 1)
        b = bef.read(out_shape=(bef.count, h, w), resampling=Resampling.average)
        a = vrt.read(_bands(vrt), out_shape=(vrt.count - 1, h, w), resampling=Resampling.average)
        v = (bef.read_masks(1, out_shape=(h, w)) > 0) & (vrt.read_masks(1, out_shape=(h, w)) > 0)
        v &= keep(Window(0, 0, bef.width, bef.height)) if bef.width * bef.height <= 4e6 else v
        gains = fit_gains(b, a, v)
    prof = dict(driver="GTiff", width=bef.width, height=bef.height, crs=bef.crs, transform=bef.transform,
                tiled=True, blockxsize=256, blockysize=256, compress="deflate")
    mag_path = outdir / "change_magnitude.tif"
    state_path = outdir / ".state.tif"
    wins = list(_windows(bef))
    g = gains.astype(np.float32)
    with atomic_path(mag_path) as tmp_mag:
        with rasterio.open(tmp_mag, "w", count=1, dtype="float32", nodata=-1.0, **prof) as mag, \
                rasterio.open(state_path, "w", count=1, dtype="uint8", **prof) as state:
            for k, win in enumerate(wins):
                progress.update(0.1 + 0.5 * k / len(wins), f"difference window {k + 1}/{len(wins)}")
                b = bef.read(window=win).astype(np.float32)
                a, va = _read_warped(vrt, win, field, opts.field_block)
                a = a * g[:, 0, None, None] + g[:, 1, None, None]
                valid = (bef.read_masks(1, window=win) > 0) & va & keep(win)
                st = valid.astype(np.uint8) * STATE_VALID
                if opts.auto_water:
                    water = _smooth_surface(b, opts.water_texture) & _smooth_surface(a, opts.water_texture)
                    st |= water.astype(np.uint8) * STATE_WATER
                if opts.smooth_sigma_px > 0:
                    b = np.stack([cv2.GaussianBlur(x, (0, 0), opts.smooth_sigma_px) for x in b])
                    a = np.stack([cv2.GaussianBlur(x, (0, 0), opts.smooth_sigma_px) for x in a])
                d = fuse_difference(b, a, opts.weights)
                d[~valid] = -1.0
                mag.write(d, 1, window=win)
                state.write(st, 1, window=win)
    try:
        water_small, factor = (_water_overview(state_path, opts, gsd) if opts.auto_water else (None, 1))
        with rasterio.open(mag_path) as mag, rasterio.open(state_path) as state:
            valid_rows = _valid_rows_fn(state, water_small, factor, opts.edge_px)
            res = _regions_and_outputs(outdir, mag, prof, valid_rows, opts, gsd, progress, before_path)
    finally:
        state_path.unlink(missing_ok=True)
    res.coreg_shift_px = (float(shift[0]), float(shift[1]))
    res.coreg_residual_px = resid
    res.gains = gains.tolist()
    return res


def _water_overview(state_path: Path, opts: ChangeOptions, gsd: float) -> tuple[np.ndarray, int]:
    """Calm water in both epochs, cleaned on a decimated copy (a road is not the river)."""
    with rasterio.open(state_path) as st:
        factor = max(1, int(np.ceil(np.sqrt(st.width * st.height / 16e6))))
        h, w = max(st.height // factor, 1), max(st.width // factor, 1)
        small = st.read(1, out_shape=(h, w), resampling=Resampling.nearest)
    water = (small & STATE_WATER) > 0
    return _clean_water(water, opts.water_min_area_m2 / (gsd * factor) ** 2), factor


def _valid_rows_fn(state, water_small, factor: int, edge_px: int):
    """Rows function: analysed pixels (both DOMs, AOI, not water, away from coverage edges)."""
    k = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * edge_px + 1,) * 2) if edge_px > 0 else None

    def rows(r0: int, r1: int) -> np.ndarray:
        h0, h1 = max(r0 - edge_px, 0), min(r1 + edge_px, state.height)
        st = state.read(1, window=Window(0, h0, state.width, h1 - h0))
        valid = (st & STATE_VALID) > 0
        if k is not None:
            valid = cv2.erode(valid.astype(np.uint8), k, borderType=cv2.BORDER_CONSTANT, borderValue=0) > 0
            # Rows at the raster's top/bottom are true edges; rows at strip cuts are not.
        valid = valid[r0 - h0: r0 - h0 + (r1 - r0)]
        if water_small is not None:
            rr = np.minimum(np.arange(r0, r1) // factor, water_small.shape[0] - 1)
            cc = np.minimum(np.arange(state.width) // factor, water_small.shape[1] - 1)
            valid &= ~water_small[np.ix_(rr, cc)]
        return valid

    return rows


def _d_rows_fn(mag):
    def rows(r0: int, r1: int) -> np.ndarray:
        return mag.read(1, window=Window(0, r0, mag.width, r1 - r0))

    return rows


def _regions_and_outputs(outdir, mag, prof, valid_rows, opts, gsd, progress, source) -> ChangeResult:
    """Histogram and threshold over the analysed pixels, then regions and outputs by strips."""
    from . import regions as rg

    edges = np.linspace(0, 256, 1025)
    hist = np.zeros(1024)
    d_rows = _d_rows_fn(mag)
    parts = rg.strips(mag.height, mag.width)
    analysed = 0
    for r0, r1 in parts:
        v = valid_rows(r0, r1)
        analysed += int(v.sum())
        hist += np.histogram(d_rows(r0, r1)[v], bins=edges)[0]
    if hist.sum() == 0:
        raise ChangeDetectionError("no valid pixel in the common coverage", source)
    thr, method = _threshold(opts, hist, edges)
    progress.update(0.65, f"threshold {thr:.1f} ({method})")
    r = opts.morph_radius_px
    kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * r + 1,) * 2) if r > 0 else None

    def mask_rows(r0: int, r1: int) -> np.ndarray:
        h0, h1 = max(r0 - 2 * r, 0), min(r1 + 2 * r, mag.height)
        m = (d_rows(h0, h1) > thr) & valid_rows(h0, h1)
        if kernel is not None:
            m8 = cv2.morphologyEx(m.astype(np.uint8), cv2.MORPH_OPEN, kernel)
            m = cv2.morphologyEx(m8, cv2.MORPH_CLOSE, kernel).astype(bool) & valid_rows(h0, h1)
        return m[r0 - h0: r0 - h0 + (r1 - r0)]

    stats = rg.extract(mask_rows, valid_rows, d_rows, {**prof, "width": mag.width, "height": mag.height},
                       mag.transform, outdir, opts.min_area_m2 / (gsd * gsd), progress)

    def bounds_fn(h: np.ndarray) -> list[float]:
        if h.sum() == 0:
            top = thr + 1
        else:
            c = np.cumsum(h) / h.sum()
            top = float(edges[min(np.searchsorted(c, 0.99) + 1, len(edges) - 1)])
        return [float(b) for b in np.linspace(thr, max(top, thr + 1e-3), opts.classes + 1)]

    bounds, geoms, changed = rg.write_outputs(stats, valid_rows, d_rows, {**prof, "width": mag.width,
                                              "height": mag.height}, mag.transform, outdir, bounds_fn,
                                              _palette, progress)
    regions = _regions_from(stats, geoms, mag, gsd)
    write_regions(outdir, regions, mag.crs.to_epsg())
    (outdir / "change_legend.json").write_text(json.dumps(
        {"bounds": bounds, "colours": _palette(len(bounds) - 1).tolist()}, indent=1))
    progress.update(1.0, f"{len(regions)} changed regions")
    return ChangeResult(float(thr), method, bounds, (0.0, 0.0), None, [], float(changed * gsd * gsd),
                        float(analysed * gsd * gsd), regions)


def _regions_from(stats: dict, geoms: dict, ds, gsd: float) -> list[Region]:
    wcrs = WorkingCRS(ds.crs.to_epsg() or 4326)
    out = []
    for rid, geom in geoms.items():
        poly = shape(geom)
        c = poly.centroid
        lat, lon = wcrs.to_geographic(c.x, c.y)
        n = stats["area_px"][rid]
        out.append(Region(0, float(poly.area), float(poly.length), float(c.x), float(c.y), float(lat),
                          float(lon), float(stats["dsum"][rid] / n), float(stats["dmax"][rid]),
                          tuple(float(v) for v in poly.bounds), geom))
    out.sort(key=lambda r: -r.area_m2)
    for k, r in enumerate(out, start=1):
        r.id = k
    return out


def apply_threshold(outdir: str | Path, threshold: float | str, options: ChangeOptions | None = None,
                    progress: Progress | None = None) -> ChangeResult:
    """Re-threshold an existing detect output (``change_magnitude.tif``) without recomputing D:
    new mask, colours, regions and polygons. Used when the inspector moves the threshold."""
    outdir = Path(outdir)
    opts = options or ChangeOptions()
    opts = ChangeOptions(**{**asdict(opts), "threshold": threshold})
    progress = progress or Progress()
    old_mask = outdir / "change_mask.tif"
    analysed = outdir / ".analysed.tif"
    with _open(old_mask) as old:
        prof = dict(driver="GTiff", width=old.width, height=old.height, crs=old.crs, transform=old.transform,
                    tiled=True, blockxsize=256, blockysize=256, compress="deflate")
        with rasterio.open(analysed, "w", count=1, dtype="uint8", **prof) as st:
            for _, win in old.block_windows(1):
                st.write(((old.read(1, window=win) != 255) * STATE_VALID).astype(np.uint8), 1, window=win)
    try:
        with _open(outdir / "change_magnitude.tif") as mag, rasterio.open(analysed) as st:
            res = _regions_and_outputs(outdir, mag, prof, _valid_rows_fn(st, None, 1, 0), opts,
                                       abs(mag.transform.a), progress, old_mask)
    finally:
        analysed.unlink(missing_ok=True)
    run_json = outdir / "run.json"
    if run_json.exists():
        # Keep the run's figures in step with the outputs (the report reads them).
        doc = json.loads(run_json.read_text())
        doc.setdefault("figures", {}).update({
            "threshold": res.threshold, "threshold_method": res.threshold_method,
            "regions": len(res.regions), "changed_area_m2": res.changed_area_m2,
            "class_bounds": res.class_bounds})
        doc.setdefault("parameters", {}).setdefault("change", {})["threshold"] = res.threshold
        write_text_atomic(run_json, json.dumps(doc, indent=1, default=str))
    from .deliver import refresh_change_outputs

    refresh_change_outputs(outdir)
    return res


def _smooth_surface(bands: np.ndarray, texture: float) -> np.ndarray:
    """Pixels whose 7x7 grey standard deviation is below ``texture`` (calm water looks so)."""
    grey = bands.mean(axis=0).astype(np.float32)
    m = cv2.blur(grey, (7, 7))
    m2 = cv2.blur(grey * grey, (7, 7))
    return np.sqrt(np.clip(m2 - m * m, 0, None)) < texture


def _clean_water(water: np.ndarray, min_px: float) -> np.ndarray:
    """Keep large smooth areas only (a road or a sand patch is not the river), slightly grown."""
    k = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (5, 5))
    w8 = cv2.morphologyEx(water.astype(np.uint8), cv2.MORPH_CLOSE, k)
    n, labels, stats, _ = cv2.connectedComponentsWithStats(w8, connectivity=8)
    big = np.zeros(n, bool)
    big[1:] = stats[1:, cv2.CC_STAT_AREA] >= min_px
    return cv2.dilate(big[labels].astype(np.uint8), k).astype(bool)


def _threshold(opts: ChangeOptions, hist: np.ndarray, edges: np.ndarray) -> tuple[float, str]:
    if isinstance(opts.threshold, (int, float)) and not isinstance(opts.threshold, bool):
        return float(opts.threshold), "manual"
    if str(opts.threshold).lower() in ("ksigma", "k-sigma", "sigma"):
        c = 0.5 * (edges[1:] + edges[:-1])
        p = hist / hist.sum()
        mu = (p * c).sum()
        sd = np.sqrt((p * (c - mu) ** 2).sum())
        return float(mu + opts.k_sigma * sd), f"mean+{opts.k_sigma:g}sigma"
    if str(opts.threshold).lower() in ("robust", "mad"):
        c = 0.5 * (edges[1:] + edges[:-1])
        cdf = np.cumsum(hist) / hist.sum()
        med = c[np.searchsorted(cdf, 0.5)]
        dev_hist = np.histogram(np.abs(c - med), bins=edges, weights=hist)[0]
        mad = c[np.searchsorted(np.cumsum(dev_hist) / dev_hist.sum(), 0.5)]
        return float(med + opts.k_sigma * 1.4826 * mad), f"median+{opts.k_sigma:g}·MAD"
    if str(opts.threshold).lower() in ("otsu-log", "log-otsu"):
        return log_otsu_threshold(hist, edges), "otsu on log D"
    if str(opts.threshold).lower() in ("auto", "otsu"):
        return otsu_threshold(hist, edges), "otsu"
    try:
        return float(opts.threshold), "manual"
    except ValueError:
        raise ChangeDetectionError(f"threshold must be a number, 'otsu' or 'ksigma', not {opts.threshold!r}") from None


def colour_lut(bounds: list[float], dmax: float = 256.0, size: int = 256) -> np.ndarray:
    """RGBA lookup table over D in [0, dmax): transparent below the threshold, classes above."""
    centres = (np.arange(size) + 0.5) * dmax / size
    lut = np.zeros((size, 4), np.uint8)
    cls = np.clip(np.searchsorted(bounds, centres, side="right") - 1, 0, len(bounds) - 2)
    above = centres > bounds[0]
    palette = _palette(len(bounds) - 1)
    lut[above, :3] = palette[cls[above]]
    lut[above, 3] = 255
    return lut


def _palette(n: int) -> np.ndarray:
    x = np.linspace(0, 1, n)
    xp = np.linspace(0, 1, len(CLASS_COLOURS))
    return np.stack([np.interp(x, xp, CLASS_COLOURS[:, k]) for k in range(3)], axis=1).astype(np.uint8)


def write_regions(outdir: Path, regions: list[Region], epsg: int) -> None:
    """``changes.geojson`` (EPSG:4326) and ``changes.csv`` of the changed regions."""
    from pyproj import Transformer
    from shapely.ops import transform as shp_transform

    tr = Transformer.from_crs(epsg, 4326, always_xy=True)
    feats = []
    for r in regions:
        props = {k: v for k, v in asdict(r).items() if k != "geometry"}
        props["bbox"] = list(r.bbox)
        geom = mapping(shp_transform(tr.transform, shape(r.geometry))) if r.geometry else None
        feats.append({"type": "Feature", "properties": props, "geometry": geom})
    write_text_atomic(outdir / "changes.geojson", json.dumps({"type": "FeatureCollection", "features": feats}))
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["id", "area_m2", "perimeter_m", "centroid_e", "centroid_n", "lat", "lon", "mean_d",
                "max_d", "bbox_xmin", "bbox_ymin", "bbox_xmax", "bbox_ymax"])
    for r in regions:
        w.writerow([r.id, f"{r.area_m2:.2f}", f"{r.perimeter_m:.2f}", f"{r.centroid_e:.2f}",
                    f"{r.centroid_n:.2f}", f"{r.lat:.8f}", f"{r.lon:.8f}", f"{r.mean_d:.2f}",
                    f"{r.max_d:.2f}"] + [f"{v:.2f}" for v in r.bbox])
    write_text_atomic(outdir / "changes.csv", buf.getvalue())
