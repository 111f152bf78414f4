"""Co-registration of the after DOM onto the before DOM's grid: a global affine correction of its
georeferencing from tile-wise phase correlation, then a local shift field for what an affine map
cannot take up (relief, lens, residual POS errors), and the residual that remains."""

from __future__ import annotations

import warnings

import cv2
import numpy as np
from rasterio.enums import Resampling
from rasterio.windows import Window

from ..georef.registration import block_shifts


def colour_bands(vrt) -> list[int]:
    """Colour band indexes of a warped view opened with an alpha band."""
    return list(range(1, vrt.count))


def estimate_coregistration(before, after_vrt, factor: int) -> tuple[np.ndarray | None, float | None, int]:
    """Affine correction of the after DOM's georeferencing from tile-wise phase correlation.

    Tiles of a decimated read are phase-correlated; an affine map from where a feature lies in
    the after DOM to where it lies in the before DOM is fitted by iteratively reweighted least
    squares. Returns the 2x3 ground affine (None if too few tiles), the median residual of the
    tiles after the fit (full-resolution px) and the tile count used.
    """
    h, w = max(before.height // factor, 1), max(before.width // factor, 1)
    b = before.read(out_shape=(before.count, h, w), resampling=Resampling.average).astype(np.float32)
    a = after_vrt.read(colour_bands(after_vrt), out_shape=(after_vrt.count - 1, h, w), resampling=Resampling.average).astype(np.float32)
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
        a, va = read_warped(after_vrt, win, field, block)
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
            a = after_vrt.read(colour_bands(after_vrt), window=win).mean(axis=0)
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


def read_warped(vrt, win: Window, field: np.ndarray | None, block: int, halo: int = 16):
    """After-DOM bands and validity for a window, resampled through the local shift field."""
    if field is None:
        return vrt.read(colour_bands(vrt), window=win).astype(np.float32), vrt.read_masks(1, window=win) > 0
    from scipy.ndimage import map_coordinates

    c0, r0 = max(int(win.col_off) - halo, 0), max(int(win.row_off) - halo, 0)
    c1 = min(int(win.col_off + win.width) + halo, vrt.width)
    r1 = min(int(win.row_off + win.height) + halo, vrt.height)
    big = Window(c0, r0, c1 - c0, r1 - r0)
    bands = vrt.read(colour_bands(vrt), window=big).astype(np.float32)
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


