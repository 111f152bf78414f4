"""The per-window tasks of the detect step, as :mod:`..compute` runs them (worker processes or
a Dask cluster): a task gets the paths of both DOMs and how the after DOM is warped onto the
before grid, opens them once per worker, and returns the arrays of one window; the step writes
them. Everything here is importable by name and picklable."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import numpy as np
from rasterio import Affine
from rasterio.windows import Window

from ..georef.registration import block_shifts
from . import masks as mk
from .coreg import AffineView, after_on_grid, read_warped
from .methods import IrMad, fuse_difference, quantize
from .options import ChangeOptions


@dataclass
class DetectContext:
    """What every window task of a detection shares."""

    before: str
    after: str
    vrt_args: dict                 # WarpedVRT arguments: the after DOM on the before grid
    opts: ChangeOptions
    field: np.ndarray | None = None
    gains: np.ndarray | None = None   # (bands, 2) gain and offset of the after epoch
    mad: IrMad | None = None


@dataclass
class WindowResult:
    """One window of the difference: D, the state bits, the resampled after DOM and its mask."""

    window: tuple[int, int, int, int]
    d: np.ndarray
    state: np.ndarray
    after: np.ndarray
    after_valid: np.ndarray
    d_stats: tuple[int, float, float, float, float]   # valid D's count, sum, sum of squares, min, max


class Reader:
    """Both epochs of a window as the method sees them: after DOM resampled through the local
    shift field, both low-passed, with their validity and the state bits."""

    def __init__(self, bef, vrt, field, opts: ChangeOptions, keep) -> None:
        self.bef, self.vrt, self.field, self.opts, self.keep = bef, vrt, field, opts, keep

    def read(self, win: Window) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Before and after bands (smoothed) and the state bits; the after DOM as resampled onto
        the before grid, unsmoothed, and its validity stay in ``last_after``."""

        opts = self.opts
        b = self.bef.read(window=win).astype(np.float32)
        a, va = read_warped(self.vrt, win, self.field, opts.field_block)
        self.last_after = (a, va)
        valid = (self.bef.read_masks(1, window=win) > 0) & va & self.keep(win)
        st = valid.astype(np.uint8) * mk.STATE_VALID
        if opts.auto_water:
            water = mk.smooth_surface(b, opts.water_texture) & mk.smooth_surface(a, opts.water_texture)
            st |= water.astype(np.uint8) * mk.STATE_WATER
        if opts.smooth_sigma_px > 0:
            b, a = _blurred(b, opts.smooth_sigma_px), _blurred(a, opts.smooth_sigma_px)
        # Only the bits an option excludes are computed (nothing else reads them).
        if b.shape[0] >= 3 and opts.ignore_shadows:
            st |= mk.shadow_only(b, a).astype(np.uint8) * mk.STATE_SHADOW
        if b.shape[0] >= 3 and opts.ignore_vegetation:
            st |= mk.vegetation_both(b, a).astype(np.uint8) * mk.STATE_VEGETATION
        return b, a, st


def _blurred(bands: np.ndarray, sigma: float) -> np.ndarray:
    """Every band Gaussian-blurred into one new array (no per-band copies stacked)."""
    import cv2

    out = np.empty_like(bands)
    for x, y in zip(bands, out):
        cv2.GaussianBlur(x, (0, 0), sigma, dst=y)
    return out


class _Opened:
    """The datasets of one context, open in this process."""

    def __init__(self, ctx: DetectContext) -> None:
        self.ctx = ctx
        self.bef = mk.open_dom(Path(ctx.before))
        self.aft = mk.open_dom(ctx.after)
        self.vrt = after_on_grid(self.aft, ctx.vrt_args)
        self.reader = Reader(self.bef, self.vrt, ctx.field, ctx.opts,
                             mk.keep_fn(ctx.opts.aoi, ctx.opts.water_mask, self.bef))

    @cached_property
    def half(self) -> tuple | None:
        """Both DOMs at half resolution: (the before DOM's first overview, the after DOM's, the
        after DOM seen on the former's grid, the overview's pixel size in before pixels (x, y)),
        when both DOMs have a first overview of factor 2 and share a CRS (an
        :class:`AffineView`); None otherwise."""
        if not (isinstance(self.vrt, AffineView) and self.bef.overviews(1)[:1] == [2]
                and self.aft.overviews(1)[:1] == [2]):
            return None
        bo = mk.open_dom(self.ctx.before, overview_level=0)
        ao = mk.open_dom(self.ctx.after, overview_level=0)
        sx, sy = self.bef.width / bo.width, self.bef.height / bo.height
        src = self.ctx.vrt_args.get("src_transform") or self.aft.transform
        view = AffineView(ao, self.bef.transform * Affine.scale(sx, sy), bo.width, bo.height,
                          src * Affine.scale(self.aft.width / ao.width, self.aft.height / ao.height))
        return bo, ao, view, (sx, sy)

    def close(self) -> None:
        half = self.__dict__.get("half")     # only when it was opened
        for ds in (self.vrt, self.aft, self.bef, *(half[:2] if half else ())):
            ds.close()


# The context the datasets were opened for is kept with them: its id is not reused meanwhile.
_opened: dict[int, tuple[DetectContext, _Opened]] = {}


def _state(ctx: DetectContext) -> _Opened:
    entry = _opened.get(id(ctx))
    if entry is None or entry[0] is not ctx:
        close_all()
        entry = _opened[id(ctx)] = (ctx, _Opened(ctx))
    return entry[1]


def close_all() -> None:
    """Close the datasets this process opened for window tasks."""
    while _opened:
        _opened.popitem()[1][1].close()


def difference_window(ctx: DetectContext, window: tuple[int, int, int, int]) -> WindowResult:
    """Task: D, state bits and the resampled after DOM of one window."""
    st_ = _state(ctx)
    win = Window(*window)
    b, a, st = st_.reader.read(win)
    if ctx.mad is not None:
        d = np.minimum(ctx.mad.magnitude(b, a), 255.0)
    else:
        g = ctx.gains.astype(np.float32)
        d = fuse_difference(b, a * g[:, 0, None, None] + g[:, 1, None, None], ctx.opts.weights)
    d = quantize(d.astype(np.float32, copy=False))
    d[(st & mk.STATE_VALID) == 0] = -1.0
    a_raw, va = st_.reader.last_after
    dtype = np.dtype(st_.vrt.dtypes[0])
    if np.issubdtype(dtype, np.integer):
        a_raw = np.clip(np.rint(a_raw), np.iinfo(dtype).min, np.iinfo(dtype).max)
    v = d[d >= 0].astype(np.float64)
    stats = (int(v.size), float(v.sum()), float(v @ v), float(v.min()), float(v.max())) if v.size else \
        (0, 0.0, 0.0, float("inf"), float("-inf"))
    return WindowResult(window, d, st, a_raw.astype(dtype), va, stats)


def exclude_bits(opts: ChangeOptions) -> int:
    """The state bits the options leave out of the analysis (shadows, vegetation)."""
    return (mk.STATE_SHADOW if opts.ignore_shadows else 0) | (mk.STATE_VEGETATION if opts.ignore_vegetation else 0)


def fit_window(ctx: DetectContext, item: tuple[tuple[int, int, int, int], int, int]) -> tuple[np.ndarray, np.ndarray]:
    """Task: up to ``n`` valid pixels (neither water nor excluded) of one window, before and
    after, smoothed as the difference sees them, drawn at random with the window's own seed
    ``k`` (the sample does not depend on which worker read which window)."""
    window, n, k = item
    b, a, st = _state(ctx).reader.read(Window(*window))
    excl = mk.STATE_WATER | exclude_bits(ctx.opts)
    idx = np.flatnonzero(((st & mk.STATE_VALID) > 0) & ((st & excl) == 0))
    if len(idx) > n:
        idx = np.random.default_rng(k).choice(idx, n, replace=False)
    return b.reshape(b.shape[0], -1)[:, idx], a.reshape(a.shape[0], -1)[:, idx]


def field_window(ctx: DetectContext, item: tuple[tuple[int, int, int, int], int, float]) -> list[tuple]:
    """Task: the phase-correlation shifts (x, y, dx, dy) of the blocks of one window, in before
    pixels. Measured on both DOMs' half-resolution overviews where they have them (blocks of
    half the size, the same ground): on the 5 MP bench pair (128 Mpx) 11.1 -> 3.8 s in one
    process, and the misregistration the field leaves (400 random blocks, full-resolution phase
    correlation) median 0.42 -> 0.31 px, p90 2.16 -> 2.06 px; against a known field on a real
    frame (tests/test_coreg.py) median / p95 error 0.124 / 0.22 -> 0.147 / 0.29 px."""
    window, block, max_shift = item
    st_ = _state(ctx)
    half = st_.half if block % 2 == 0 else None
    if half is not None:
        bef, _, view, (sx, sy) = half
        c, r, w, h = window
        win, blk = Window(c // 2, r // 2, w // 2, h // 2), block // 2
    else:
        bef, view, (sx, sy), win, blk = st_.bef, st_.vrt, (1.0, 1.0), Window(*window), block
    b = bef.read(window=win).mean(axis=0, dtype=np.float32)
    a, va = read_warped(view, win, None, blk, grey=True)   # the bands' mean and validity, one read
    valid = (bef.read_masks(1, window=win) > 0) & va
    return [(x * sx, y * sy, dx * sx, dy * sy)
            for x, y, dx, dy, _ in block_shifts(b, a[0], valid, block=blk, min_response=0.15, min_texture=4.0)
            if np.hypot(dx * sx, dy * sy) <= max_shift]
