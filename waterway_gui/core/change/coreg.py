"""Co-registration of the after DOM onto the before DOM's grid: a global affine correction of its
georeferencing from tile-wise phase correlation, then a local shift field for what an affine map
cannot take up (relief, lens, residual POS errors), and the residual that remains."""

from __future__ import annotations

import warnings

import cv2
import numpy as np
from rasterio.enums import ColorInterp, Resampling
from rasterio.windows import Window

from ..georef.registration import block_shifts

COREG_MAX_PX = 16_000_000     # the decimated grid of the global co-registration, at most


def colour_bands(vrt) -> list[int]:
    """Colour band indexes of a warped view opened with an alpha band."""
    return list(range(1, vrt.count))


def _band_mean(ds, bands, h: int, w: int) -> np.ndarray:
    """The mean of ``bands`` of ``ds`` read at (h, w) by averaging, one band at a time (float32)."""
    bands = list(bands)
    acc = np.zeros((h, w), np.float32)
    for k in bands:
        acc += ds.read(k, out_shape=(h, w), resampling=Resampling.average)
    acc /= np.float32(len(bands))
    return acc


def estimate_coregistration(before, after_vrt, factor: int) -> tuple[np.ndarray | None, float | None, int]:
    """Affine correction of the after DOM's georeferencing from tile-wise phase correlation.

    Tiles of a decimated read are phase-correlated; an affine map from where a feature lies in
    the after DOM to where it lies in the before DOM is fitted by iteratively reweighted least
    squares. Returns the 2x3 ground affine (None if too few tiles), the median residual of the
    tiles after the fit (full-resolution px) and the tile count used.
    """
    # The decimated grid at most COREG_MAX_PX (bounded memory whatever the DOMs' size: at 635
    # Mpx a quarter-resolution read of both DOMs' bands in float32 held 1.3 GB); the local
    # field refines what this coarse affine leaves.
    factor = max(int(factor), int(np.ceil(np.sqrt(before.width * before.height / COREG_MAX_PX))))
    h, w = max(before.height // factor, 1), max(before.width // factor, 1)
    b = _band_mean(before, range(1, before.count + 1), h, w)
    a = _band_mean(after_vrt, colour_bands(after_vrt), h, w)
    valid = (before.read_masks(1, out_shape=(h, w)) > 0) & (after_vrt.read_masks(1, out_shape=(h, w)) > 0)
    sh = block_shifts(b, a, valid, block=64, min_response=0.05, sigma=0.7)
    del a, b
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
        a, va = read_warped(after_vrt, win, field, block, grey=True)
        valid = (before.read_masks(1, window=win) > 0) & va
        if valid.mean() < 0.99:
            continue
        sh = block_shifts(before.read(window=win).mean(axis=0), a[0],
                          valid, block=block, min_response=0.2, min_texture=5.0)
        if len(sh):
            shifts.append(np.hypot(sh[0, 2], sh[0, 3]))
    return float(np.median(shifts)) if shifts else None


def field_windows(height: int, width: int, block: int) -> list[tuple[int, int, int, int]]:
    """The windows (col, row, w, h) the local shift field is measured in, whole blocks each."""
    gh, gw = max(height // block, 1), max(width // block, 1)
    step = max(1, 1024 // block) * block
    return [(c0, r0, min(step, gw * block - c0), min(step, gh * block - r0))
            for r0 in range(0, gh * block, step) for c0 in range(0, gw * block, step)]


def assemble_field(height: int, width: int, block: int, windows, shifts) -> np.ndarray:
    """Local misregistration field (gh, gw, 2) in pixels from the (x, y, dx, dy) shifts found in
    each window, outliers against the neighbourhood removed and holes (water, no texture) filled."""
    gh, gw = max(height // block, 1), max(width // block, 1)
    field = np.full((gh, gw, 2), np.nan)
    for (c0, r0, _, _), found in zip(windows, shifts):
        for x, y, dx, dy in found:
            field[int((r0 + y) // block), int((c0 + x) // block)] = (dx, dy)
    return _clean_field(field)


def _neighbourhood(a: np.ndarray) -> np.ndarray:
    """The 3 x 3 neighbourhood of every cell as a (9, h, w) stack, edges repeated."""
    p = np.pad(a, 1, mode="edge")
    h, w = a.shape
    return np.stack([p[i:i + h, j:j + w] for i in range(3) for j in range(3)])


def _clean_field(field: np.ndarray) -> np.ndarray:
    known = np.isfinite(field[..., 0])
    if known.sum() == 0:
        return np.zeros_like(field)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN neighbourhoods are expected
        for k in range(2):
            med = np.nanmedian(_neighbourhood(field[..., k]), axis=0)
            bad = np.isfinite(field[..., k]) & (np.abs(field[..., k] - med) > 0.75)
            field[bad] = np.nan
        known = np.isfinite(field[..., 0])
        # Fill holes by repeated neighbourhood means, then smooth lightly.
        for _ in range(max(field.shape[:2])):
            if known.all():
                break
            for k in range(2):
                fill = np.nanmean(_neighbourhood(field[..., k]), axis=0)
                field[~known, k] = fill[~known]
            known = np.isfinite(field[..., 0])
    field = np.nan_to_num(field)
    for k in range(2):
        field[..., k] = cv2.blur(field[..., k].astype(np.float32), (3, 3), borderType=cv2.BORDER_REPLICATE)
    return field


def _interp_weights(f: np.ndarray, n: int) -> tuple[int, np.ndarray]:
    """Bilinear weights of positions ``f`` (1-D, in cells, clamped to [0, n-1]) over the cells
    they touch: the first cell touched and a (cells, len(f)) float32 matrix."""
    f = np.clip(f, 0, n - 1)
    i0 = np.minimum(np.floor(f).astype(int), max(n - 2, 0))
    i1 = np.minimum(i0 + 1, n - 1)
    t = (f - i0).astype(np.float32)
    lo = int(i0.min())
    W = np.zeros((int(i1.max()) - lo + 1, len(f)), np.float32)
    k = np.arange(len(f))
    W[i0 - lo, k] = 1 - t
    W[i1 - lo, k] += t
    return lo, W


def _field_at(component: np.ndarray, fy: np.ndarray, fx: np.ndarray) -> np.ndarray:
    """Bilinear value of a field component at rows ``fy`` x columns ``fx`` (1-D, in field cells),
    clamped at the edges. Separable: the few cells a window touches, weighted along rows and
    columns by two small matrix products, instead of a per-pixel interpolation."""
    gh, gw = component.shape
    r0, Wy = _interp_weights(fy, gh)
    c0, Wx = _interp_weights(fx, gw)
    cells = component[r0:r0 + Wy.shape[0], c0:c0 + Wx.shape[0]].astype(np.float32)
    return Wy.T @ cells @ Wx


class AffineView:
    """The after DOM seen on the before DOM's grid when both share a CRS: an affine map from
    before-grid pixels to after pixels (the georeferencing correction included), sampled with
    one bilinear remap from a window read of the after file, at a fraction of the GDAL warper's
    cost, and with the local shift field folded into the same remap (one resampling of the after
    DOM instead of two). Read through :func:`read_warped`, as a ``WarpedVRT(add_alpha=True)``
    is; ``count`` and ``dtypes`` are a warped view's (colour bands, then an alpha band)."""

    def __init__(self, src, dst_transform, width: int, height: int, src_transform=None) -> None:
        self.src, self.width, self.height = src, width, height
        self.A = ~(src_transform or src.transform) * dst_transform
        self.count = src.count + 1      # a DomBands' count: its colour bands
        self.dtypes = tuple(src.dtypes) + ("uint8",)

    def sample(self, win: Window, dx: np.ndarray | None = None,
               dy: np.ndarray | None = None, grey: bool = False) -> tuple[np.ndarray, np.ndarray]:
        """Colour bands (float32) and validity of the before-grid cells of ``win``, each shifted
        by (dx, dy) before-grid pixels when given; ``grey``: the bands' mean alone (1, h, w),
        averaged before the remap, which is linear: one remap instead of one per band)."""
        h, w = int(win.height), int(win.width)
        A = self.A
        # u = A.a x + A.b y + A.c - 0.5 (v alike): separable in x and y, plus the shift's part.
        x = np.arange(w, dtype=np.float64) + win.col_off + 0.5
        y = np.arange(h, dtype=np.float64) + win.row_off + 0.5
        ux, uy = A.a * x + A.c - 0.5, A.b * y
        vx, vy = A.d * x, A.e * y + A.f - 0.5
        if dx is not None:
            du = A.a * dx + A.b * dy
            dv = A.d * dx + A.e * dy
            du_lo, du_hi, dv_lo, dv_hi = du.min(), du.max(), dv.min(), dv.max()
        else:
            du = dv = None
            du_lo = du_hi = dv_lo = dv_hi = 0.0
        u_lo, u_hi = ux.min() + uy.min() + du_lo, ux.max() + uy.max() + du_hi
        v_lo, v_hi = vx.min() + vy.min() + dv_lo, vx.max() + vy.max() + dv_hi
        c0, r0 = max(int(np.floor(u_lo)) - 1, 0), max(int(np.floor(v_lo)) - 1, 0)
        c1 = min(int(np.ceil(u_hi)) + 2, self.src.width)
        r1 = min(int(np.ceil(v_hi)) + 2, self.src.height)
        n = self.count - 1
        if c1 <= c0 or r1 <= r0:
            return np.zeros((n, h, w), np.float32), np.zeros((h, w), bool)
        # Map coordinates relative to the box read, in float32: each 1-D part is within a
        # window's size of zero (exact to 1e-4 px), whatever the rotation and the offset.
        mx = (ux - c0 + uy[0]).astype(np.float32)[None, :] + (uy - uy[0]).astype(np.float32)[:, None]
        my = (vx - vx[0]).astype(np.float32)[None, :] + (vy - r0 + vx[0]).astype(np.float32)[:, None]
        if du is not None:
            mx += du
            my += dv
        box = Window(c0, r0, c1 - c0, r1 - r0)
        bands = self.src.read(window=box).astype(np.float32)
        if grey:
            bands = bands.mean(axis=0, keepdims=True)
        mask = (self.src.read_masks(1, window=box) > 0).astype(np.uint8)
        out = np.stack([cv2.remap(b, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE) for b in bands])
        ok = cv2.remap(mask, mx, my, cv2.INTER_NEAREST, borderMode=cv2.BORDER_CONSTANT, borderValue=0) > 0
        # Cells whose source lies beyond the after raster's edge (only where the box met it).
        if c0 == 0:
            ok &= mx >= -0.5
        if r0 == 0:
            ok &= my >= -0.5
        if c1 == self.src.width:
            ok &= mx <= self.src.width - 0.5 - c0
        if r1 == self.src.height:
            ok &= my <= self.src.height - 0.5 - r0
        return out, ok

    def close(self) -> None:
        """Nothing of its own to close (the after dataset is the caller's)."""


def warped_view(aft, vrt_args: dict):
    """GDAL's warped view of the after DOM (``aft``: a dataset or a :class:`~.masks.DomBands`)
    on the before grid, its colour bands then an alpha band: one added, or the DOM's own."""
    from rasterio.vrt import WarpedVRT

    from .masks import dataset_of

    ds = dataset_of(aft)
    own_alpha = ColorInterp.alpha in ds.colorinterp
    return WarpedVRT(ds, **{**vrt_args, "add_alpha": vrt_args.get("add_alpha", False) and not own_alpha})


def after_on_grid(aft, vrt_args: dict):
    """The after DOM on the before grid: an :class:`AffineView` when both DOMs share a CRS, else
    GDAL's warper (a reprojection, :func:`warped_view`). Close it after use."""
    if aft.crs == vrt_args["crs"]:
        return AffineView(aft, vrt_args["transform"], vrt_args["width"], vrt_args["height"],
                          vrt_args.get("src_transform"))
    return warped_view(aft, vrt_args)


def _field_shift(field: np.ndarray, win: Window, block: int) -> tuple[np.ndarray, np.ndarray]:
    """The local shift (dx, dy) of every cell of ``win``, interpolated from the block field."""
    rows = np.arange(win.row_off, win.row_off + win.height, dtype=np.float64)
    cols = np.arange(win.col_off, win.col_off + win.width, dtype=np.float64)
    fy, fx = (rows + 0.5) / block - 0.5, (cols + 0.5) / block - 0.5
    return _field_at(field[..., 0], fy, fx), _field_at(field[..., 1], fy, fx)


def read_warped(vrt, win: Window, field: np.ndarray | None, block: int, halo: int = 16, grey: bool = False):
    """After-DOM bands (float32) and validity for a window, resampled through the local shift
    field: from an :class:`AffineView` in one remap, from a GDAL warped view in a second one
    (``grey``: the bands' mean alone, as a (1, h, w) array)."""
    if isinstance(vrt, AffineView):
        shift = (None, None) if field is None else _field_shift(field, win, block)
        return vrt.sample(win, *shift, grey=grey)
    if field is None:
        bands = vrt.read(colour_bands(vrt), window=win).astype(np.float32)
        return (bands.mean(axis=0, keepdims=True) if grey else bands), vrt.read_masks(1, window=win) > 0
    c0, r0 = max(int(win.col_off) - halo, 0), max(int(win.row_off) - halo, 0)
    c1 = min(int(win.col_off + win.width) + halo, vrt.width)
    r1 = min(int(win.row_off + win.height) + halo, vrt.height)
    big = Window(c0, r0, c1 - c0, r1 - r0)
    bands = vrt.read(colour_bands(vrt), window=big).astype(np.float32)
    if grey:
        bands = bands.mean(axis=0, keepdims=True)
    valid = (vrt.read_masks(1, window=big) > 0).astype(np.uint8)
    dx, dy = _field_shift(field, win, block)
    mx = dx + np.arange(win.col_off - c0, win.col_off - c0 + win.width, dtype=np.float32)[None, :]
    my = dy + np.arange(win.row_off - r0, win.row_off - r0 + win.height, dtype=np.float32)[:, None]
    out = np.stack([cv2.remap(b, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE) for b in bands])
    ok = cv2.remap(valid, mx, my, cv2.INTER_NEAREST, borderMode=cv2.BORDER_CONSTANT, borderValue=0) > 0
    return out, ok
