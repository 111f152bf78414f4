"""Changed regions from a thresholded change magnitude, by horizontal row blocks: bounded memory,
and every block's work a task that :mod:`..compute` runs where it says (worker processes or a
Dask cluster), while this process only merges figures and writes the rasters.

Three passes over the row blocks:
1. the analysed pixels of the block (from the state bits, with a halo), marked in the state
   raster (a raw scratch each worker writes its own rows of), and the histogram of D over them
   (for the threshold);
2. the cleaned mask at the grow level of the hysteresis, labelled per block, with each label's
   area, D sum, D maximum, seed count and histogram of D (the labels of the block's first and
   last rows join regions across block borders by a graph connected-components pass), and the
   block's labels themselves, compressed (mostly background: a few hundred kB a 4 Mpx block);
3. from those labels, the regions kept, the final mask, the colour classes and the polygons of
   the block (nothing labelled or opened again).

Pass 2 also finds the threshold index's pieces (:mod:`.levels`): flat erosion and dilation commute
with a threshold, so the opened and closed mask at any grow level is ``F > level`` for the cleaned
magnitude F (D opened and closed as a grey image, -1 where not analysed); the connected pieces of
``F`` above a floor level, each with F on its box, answer every threshold at or above the floor
without a pass.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field, replace
from pathlib import Path

import cv2
import numpy as np
import rasterio
from isal import isal_zlib
from rasterio.windows import Window
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from shapely import from_wkb, to_wkb
from shapely.ops import unary_union

from ..atomic import atomic_path
from ..compute import Compute, run_tasks
from ..ortho.cog import RawScratch
from ..ortho.cogwriter import DirectCog, TileRows
from ..progress import Progress
from ..runfolder import RunFolder
from . import masks as mk
from .rasters import MASK_NODATA, change_tags, classes_spec, mask_spec
from .shapes import component_polygons

STRIP_PIXELS = 4_000_000
BINS = 1024                      # histogram of D over [0, 256): quarter-DN bins
D_RANGE = (0.0, 256.0)


def row_blocks(height: int, width: int) -> list[tuple[int, int]]:
    """Row ranges of the row blocks for a raster of this size: about ``STRIP_PIXELS`` each (at
    least 128 rows), in whole rows of a COG's 512 px tiles where that keeps a block within twice
    ``STRIP_PIXELS`` (a pass over D's COG, as a re-threshold makes, then decodes each tile once,
    where a 361-row block of a 5 MP bench DOM's width decodes one or two rows of tiles)."""
    rows = max(128, int(STRIP_PIXELS // max(width, 1)))
    aligned = max(512, int(round(rows / 512)) * 512)
    if rows > 128 and aligned * width <= 2 * STRIP_PIXELS:
        rows = aligned
    return [(r, min(r + rows, height)) for r in range(0, height, rows)]


def hist_edges() -> np.ndarray:
    """The edges of the D histograms (the threshold and the colour classes are read off them)."""
    return np.linspace(*D_RANGE, BINS + 1)


def bin_of(d: np.ndarray) -> np.ndarray:
    """Histogram bin of each D (as ``np.histogram`` with :func:`hist_edges` puts it; the edges
    are multiples of 1/4, so the product is exact)."""
    return np.clip(np.floor(d * (BINS / D_RANGE[1])), 0, BINS - 1).astype(np.int64)


@dataclass
class RegionContext:
    """What every row block task of one pass shares: the rasters, what is analysed, the levels."""

    d_path: str
    state_path: str             # a RawScratch's VRT: pass 1 marks the analysed pixels in it
    width: int
    height: int
    transform: tuple
    edge_px: int = 0
    exclude: int = 0
    water_packed: np.ndarray | None = None     # calm water on a decimated grid (bits)
    water_shape: tuple[int, int] = (0, 0)
    factor: int = 1
    low: float = 0.0            # grow level of the hysteresis
    seed: float = 0.0           # seed level (the threshold)
    open_r: int = 0
    merge_r: int = 0
    histogram: bool = True      # pass 1: D's histogram (False: count the analysed pixels only)
    bounds: list[float] = field(default_factory=list)   # colour class bounds (pass 3)
    d_copy: str | None = None   # a RawScratch's VRT pass 1 copies D into for the later passes
    floor: float | None = None  # pass 2: the threshold index's lowest seed level (None: no index)
    floor_low: float = 0.0      # and its grow level
    min_px: float = 0.0         # regions' least area (pass 2 drops smaller pieces of the index)


class _Opened:
    """D and the state raster of a context, open for one task. Not kept between tasks: a worker
    holding them open would keep the run's scratch files from being removed (on Windows)."""

    def __init__(self, ctx: RegionContext) -> None:
        self.ctx = ctx
        self.d = rasterio.open(ctx.d_path)
        self.state = rasterio.open(ctx.state_path)
        r = ctx.open_r
        self.open_k = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * r + 1,) * 2) if r > 0 else None
        m = ctx.merge_r
        self.close_k = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * m + 1,) * 2) if m > 0 else None

    def valid_rows(self, r0: int, r1: int) -> np.ndarray:
        """The analysed pixels of rows r0..r1, worked out from the state bits (pass 1)."""
        ctx, water = self.ctx, None
        if ctx.water_packed is not None:
            n = ctx.water_shape[0] * ctx.water_shape[1]
            water = np.unpackbits(ctx.water_packed, count=n).reshape(ctx.water_shape).astype(bool)
        return mk.valid_rows_fn(self.state, water, ctx.factor, ctx.edge_px, ctx.exclude)(r0, r1)

    def analysed_rows(self, r0: int, r1: int) -> np.ndarray:
        """The analysed pixels of rows r0..r1 as pass 1 marked them."""
        st = self.state.read(1, window=Window(0, r0, self.state.width, r1 - r0))
        return (st & mk.STATE_ANALYSED) > 0

    def d_rows(self, r0: int, r1: int) -> np.ndarray:
        return self.d.read(1, window=Window(0, r0, self.d.width, r1 - r0))

    def __enter__(self) -> _Opened:
        return self

    def __exit__(self, *exc) -> None:
        self.d.close()
        self.state.close()


def hist_task(ctx: RegionContext, rows: tuple[int, int]) -> tuple[np.ndarray, int]:
    """Pass 1: the analysed pixels of a row block, marked in the state raster (its rows are this
    task's alone), their count and the histogram of D over them; D's rows copied into
    ``ctx.d_copy`` when given."""
    r0, r1 = rows
    with _Opened(ctx) as o:
        v = o.valid_rows(r0, r1)
        st = o.state.read(1, window=Window(0, r0, ctx.width, r1 - r0))
        d = o.d_rows(r0, r1) if ctx.histogram or ctx.d_copy else None
    marked = (st & ~np.uint8(mk.STATE_ANALYSED)) | (v * np.uint8(mk.STATE_ANALYSED))
    RawScratch.write_rows(ctx.state_path, marked, r0, ctx.width, "uint8")
    if ctx.d_copy:
        RawScratch.write_rows(ctx.d_copy, d.astype(np.float32, copy=False), r0, ctx.width, "float32")
    if not ctx.histogram:
        return np.zeros(BINS, np.int64), int(v.sum())
    return np.bincount(bin_of(d[v]), minlength=BINS), int(v.sum())


def cleaned(d: np.ndarray, valid: np.ndarray, open_k: np.ndarray | None,
            close_k: np.ndarray | None) -> np.ndarray:
    """F: D on the analysed pixels (-1 elsewhere) opened and closed as a grey image (cv2's default
    borders). ``(F > level) & valid`` is the binary opening and closing of ``(D > level) & valid``
    (:func:`grow_mask`) for every level >= 0, as flat erosion and dilation commute with
    thresholding."""
    f = np.where(valid, d, np.float32(-1.0)).astype(np.float32, copy=False)
    if open_k is not None:
        f = cv2.morphologyEx(f, cv2.MORPH_OPEN, open_k)
    if close_k is not None:
        f = cv2.morphologyEx(f, cv2.MORPH_CLOSE, close_k)
    return f


def grow_mask(d: np.ndarray, valid: np.ndarray, level: float, open_k: np.ndarray | None,
              close_k: np.ndarray | None) -> np.ndarray:
    """The analysed pixels of D above ``level``, opened and closed (uint8, 1 inside)."""
    m = ((d > level) & valid).astype(np.uint8)
    if open_k is not None:
        m = cv2.morphologyEx(m, cv2.MORPH_OPEN, open_k)
    if close_k is not None:
        m = cv2.morphologyEx(m, cv2.MORPH_CLOSE, close_k)
    return m


def _labels(ctx: RegionContext, o: _Opened, r0: int, r1: int
            ) -> tuple[int, np.ndarray, np.ndarray, np.ndarray, slice]:
    """Cleaned grow-level mask of rows r0..r1 (opened, closed with a halo), labelled; with D and
    the analysed pixels of the rows with their halo, and the block's rows among them."""
    halo = 2 * max(ctx.open_r, ctx.merge_r)
    h0, h1 = max(r0 - halo, 0), min(r1 + halo, ctx.height)
    valid = o.analysed_rows(h0, h1)
    d = o.d_rows(h0, h1)
    s = slice(r0 - h0, r0 - h0 + (r1 - r0))
    mask = (grow_mask(d, valid, ctx.low, o.open_k, o.close_k)[s] > 0) & valid[s]
    n, lab = cv2.connectedComponents(mask.astype(np.uint8), connectivity=8, ltype=cv2.CV_32S)
    return n - 1, lab, d, valid, s


@dataclass
class BlockPieces:
    """The threshold index's part of one row block: the 8-connected pieces of ``F > floor_low``
    that may belong to a region at a threshold at or above the floor (a piece inside the block
    too small or too weakly seeded at the floor is left out), each in its box with F (-1 outside
    the piece) and D."""

    box: np.ndarray             # (m, 4) int64: row and column in the block, height, width
    area: np.ndarray            # pixels per piece
    seeds: np.ndarray           # pixels per piece with D above the floor
    first: np.ndarray           # piece (1..m, 0 none) of each pixel of the block's first and last rows
    last: np.ndarray
    f: np.ndarray               # every piece's box of F, raveled one after the other (float32)
    d: np.ndarray               # and of D
    analysed: bytes             # the block's analysed pixels, packed bits, compressed
    seconds: float = 0.0        # what finding them took (the index's build time)


def block_pieces(ctx: RegionContext, o: _Opened, d: np.ndarray, valid: np.ndarray, s: slice) -> BlockPieces:
    """The index's pieces of one block (rows ``s`` of D and the analysed pixels ``d``, ``valid``
    read with a halo). F is computed on each kept piece's box only, with the margin the clean-up
    sees across (twice the opening's and the closing's radii): the same values as F of the whole
    rows, at a fraction of the cost."""
    started = time.perf_counter()
    pm = (grow_mask(d, valid, ctx.floor_low, o.open_k, o.close_k)[s] > 0) & valid[s]
    margin = 2 * (ctx.open_r + ctx.merge_r)

    def f_box(a0: int, a1: int, b0: int, b1: int) -> np.ndarray:
        a0, a1 = a0 + s.start, a1 + s.start
        c0, c1 = max(a0 - margin, 0), min(a1 + margin, d.shape[0])
        e0, e1 = max(b0 - margin, 0), min(b1 + margin, d.shape[1])
        return cleaned(d[c0:c1, e0:e1], valid[c0:c1, e0:e1], o.open_k, o.close_k)[a0 - c0:a1 - c0, b0 - e0:b1 - e0]

    return pieces_from(pm, d[s], ctx.floor, ctx.min_px, f_box, isal_zlib.compress(np.packbits(valid[s]).data, 1),
                       started)


def pieces_from(pm: np.ndarray, db: np.ndarray, floor: float, min_px: float,
                f_box: Callable[[int, int, int, int], np.ndarray], analysed: bytes, started: float,
                first_row: bool = True, last_row: bool = True, row0: int = 0) -> BlockPieces:
    """The pieces of ``pm`` (``F > floor's grow level`` on rows of a block, D ``db`` on them):
    its 8-connected components, those inside the block too small or too weakly seeded at
    ``floor`` left out, each in its box with F (``f_box(top, bottom, left, right)`` in ``pm``'s
    rows, -1 outside the piece) and D. ``first_row``/``last_row``: whether ``pm``'s first and
    last rows are the block's (a piece there may go on across its border); ``row0``: its first
    row in the block."""
    n, plab, st, _ = cv2.connectedComponentsWithStats(pm.view(np.uint8), connectivity=8, ltype=cv2.CV_32S)
    seeded = np.flatnonzero((db > floor) & pm)
    seeds = np.bincount(plab.ravel()[seeded], minlength=n).astype(float)
    area = st[:, cv2.CC_STAT_AREA].astype(float)
    top, left = st[:, cv2.CC_STAT_TOP], st[:, cv2.CC_STAT_LEFT]
    h, w = st[:, cv2.CC_STAT_HEIGHT], st[:, cv2.CC_STAT_WIDTH]
    border = ((top == 0) & first_row) | ((top + h == pm.shape[0]) & last_row)
    strong = (area >= max(min_px, 1)) & (seeds >= max(1.0, min_px / 4))
    keep = border | strong
    keep[0] = False
    kept = np.flatnonzero(keep)
    new = np.zeros(n, np.int32)
    new[kept] = np.arange(1, len(kept) + 1)
    sizes = (h[kept] * w[kept]).astype(np.int64)
    fs, ds = np.empty(int(sizes.sum()), np.float32), np.empty(int(sizes.sum()), np.float32)
    at = 0
    for k, size in zip(kept, sizes):
        a0, b0 = int(top[k]), int(left[k])
        a1, b1 = a0 + int(h[k]), b0 + int(w[k])
        box = (slice(a0, a1), slice(b0, b1))
        np.copyto(fs[at:at + size], np.where(plab[box] == k, f_box(a0, a1, b0, b1), np.float32(-1.0)).ravel())
        ds[at:at + size] = db[box].ravel()
        at += int(size)
    boxes = np.column_stack([top[kept] + row0, left[kept], h[kept], w[kept]]).astype(np.int64)
    width = pm.shape[1]
    none = np.zeros(width, np.int32)
    return BlockPieces(boxes, area[kept], seeds[kept], new[plab[0]] if first_row else none,
                       new[plab[-1]] if last_row else none, fs, ds, analysed, time.perf_counter() - started)


@dataclass
class BlockLabels:
    """Pass 2's figures of one row block, per local label 1..n (index 0 is the background)."""

    n: int
    area: np.ndarray
    dsum: np.ndarray
    dmax: np.ndarray
    seeds: np.ndarray
    first: np.ndarray           # labels of the block's first and last rows
    last: np.ndarray
    hist_label: np.ndarray      # (label, bin, count) of D per label, occupied pairs only
    hist_bin: np.ndarray
    hist_count: np.ndarray
    labels: bytes               # the block's labels (int32, -1 where not analysed), compressed
    pieces: BlockPieces | None = None


def label_task(ctx: RegionContext, rows: tuple[int, int]) -> BlockLabels:
    """Pass 2: the block's labels and each label's figures (and its part of the threshold index
    when ``ctx.floor`` is set)."""
    with _Opened(ctx) as o:
        n, lab, dh, vh, s = _labels(ctx, o, *rows)
        pieces = block_pieces(ctx, o, dh, vh, s) if ctx.floor is not None else None
    d, valid = dh[s], vh[s]
    sel = lab > 0
    ids = lab[sel]
    dv = d[sel]
    dmax = np.zeros(n + 1)
    np.maximum.at(dmax, ids, dv)
    pair, count = np.unique(ids.astype(np.int64) * BINS + bin_of(dv), return_counts=True)
    return BlockLabels(n, np.bincount(ids, minlength=n + 1).astype(float),
                       np.bincount(ids, weights=dv, minlength=n + 1), dmax,
                       np.bincount(ids, weights=(dv > ctx.seed), minlength=n + 1),
                       lab[0].copy(), lab[-1].copy(), (pair // BINS).astype(np.int32),
                       (pair % BINS).astype(np.int16), count,
                       isal_zlib.compress(np.where(valid, lab, -1).astype("<i4").data, 1), pieces)


@dataclass
class BlockOutput:
    """Pass 3's output of one row block."""

    rows: tuple[int, int]
    mask: np.ndarray                     # 0 unchanged, 1 changed, 255 not analysed
    classes: np.ndarray | None           # colour class 1..n, 0 unchanged (None: nothing changed)
    polygons: list[tuple[bytes, int]]    # (WKB of the region's part in this block, region id)
    changed: int


def final_task(ctx: RegionContext, item: tuple[tuple[int, int], np.ndarray, bytes]) -> BlockOutput:
    """Pass 3: ``item`` = (rows, region id per local label, 0 where the region is not kept, the
    block's labels as pass 2 compressed them)."""
    (r0, r1), gid, packed = item
    lab = np.frombuffer(isal_zlib.decompress(packed), "<i4").reshape(r1 - r0, ctx.width)
    valid = lab >= 0
    lab = np.maximum(lab, 0)
    ids = gid[lab]
    final = ids > 0
    mask = np.where(valid, final.astype(np.uint8), 255).astype(np.uint8)
    if not final.any():
        return BlockOutput((r0, r1), mask, None, [], 0)
    with rasterio.open(ctx.d_path) as ds:
        d = ds.read(1, window=Window(0, r0, ctx.width, r1 - r0))
    bounds = ctx.bounds
    classes = np.zeros(final.shape, np.uint8)
    classes[final] = np.clip(np.searchsorted(bounds, d[final], side="right"), 1, len(bounds) - 1)
    parts = component_polygons(lab, gid, block_transform(ctx.transform, ctx.width, (r0, r1)))
    # One geometry per region and block, as WKB (compact to send; the caller joins the blocks).
    polys = [(to_wkb(p[0] if len(p) == 1 else unary_union(p)), v) for v, p in parts.items()]
    return BlockOutput((r0, r1), mask, classes, polys, int(final.sum()))


def block_transform(ctx_transform: tuple, width: int, rows: tuple[int, int]) -> rasterio.Affine:
    """The transform of a row block (as pass 3 traces its polygons with)."""
    r0, r1 = rows
    return rasterio.windows.transform(Window(0, r0, width, r1 - r0), rasterio.Affine(*ctx_transform))


def class_bounds(final_hist: np.ndarray, low: float, classes: int) -> list[float]:
    """The colour classes' bounds of D: from the grow level ``low`` to the 99th percentile of D
    over the final mask (``final_hist``: its histogram over :func:`hist_edges`)."""
    edges = hist_edges()
    if final_hist.sum() == 0:
        top = low + 1
    else:
        c = np.cumsum(final_hist) / final_hist.sum()
        top = float(edges[min(np.searchsorted(c, 0.99) + 1, len(edges) - 1)])
    return [float(b) for b in np.linspace(low, max(top, low + 1e-3), classes + 1)]


def threshold_histogram(ctx: RegionContext, compute: Compute | None, progress: Progress) -> tuple[np.ndarray, int]:
    """Pass 1 over every row block: the histogram of D over the analysed pixels and their count
    (and D copied into ``ctx.d_copy``, when given, which the later passes read instead)."""
    hist = np.zeros(BINS)
    analysed = 0
    parts = row_blocks(ctx.height, ctx.width)
    for k, (h, n) in enumerate(run_tasks(compute, hist_task, ctx, parts, progress,
                                         work_px=ctx.width * ctx.height)):
        progress.update(0.63 + 0.02 * k / len(parts), "histogram of the change magnitude")
        hist += h
        analysed += n
    return hist, analysed


def join_borders(firsts: list[np.ndarray], lasts: list[np.ndarray], n: int, width: int) -> np.ndarray:
    """The component of every label 0..n of row blocks joined across the block borders:
    ``firsts``/``lasts`` the labels (global, 0 none) of each block's first and last rows; pieces
    meeting across a border at a side or a corner are one (8-connected), 0 (the background) has
    a component of its own."""
    ea, eb = [np.zeros(0, np.int64)], [np.zeros(0, np.int64)]
    for k in range(1, len(firsts)):
        prev, cur = lasts[k - 1], firsts[k]
        for dx in (-1, 0, 1):
            a = prev[max(0, -dx): width - max(0, dx)]
            b = cur[max(0, dx): width - max(0, -dx)]
            both = (a > 0) & (b > 0)
            ea.append(a[both].astype(np.int64))
            eb.append(b[both].astype(np.int64))
    ea_, eb_ = np.concatenate(ea), np.concatenate(eb)
    return connected_components(coo_matrix((np.ones(len(ea_)), (ea_, eb_)), shape=(n + 1, n + 1)), directed=False)[1]


def border_roots(firsts: list[np.ndarray], lasts: list[np.ndarray], counts: list[int], width: int) -> np.ndarray:
    """:func:`join_borders` of blocks labelled each on its own (``firsts``/``lasts`` local
    labels 1..count, 0 none): global label = local + the earlier blocks' counts."""
    offsets = np.cumsum([0] + list(counts))

    def glob(rows: list[np.ndarray]) -> list[np.ndarray]:
        return [np.where(r > 0, r.astype(np.int64) + off, 0) for r, off in zip(rows, offsets)]

    return join_borders(glob(firsts), glob(lasts), int(offsets[-1]), width)


def extract(ctx: RegionContext, compute: Compute | None, progress: Progress, min_px: float) -> dict:
    """Pass 2: label, filter and measure the regions. A region is kept if it has ``min_px``
    pixels of which a quarter (at least one) reach ``ctx.seed`` (hysteresis thresholding:
    seeded at the high level, grown to the low one; one noisy pixel above the seed level does
    not make a region). Returns per-region figures and each block's label-to-region table."""
    parts = row_blocks(ctx.height, ctx.width)
    width = ctx.width
    blocks: list[BlockLabels] = []
    for k, b in enumerate(run_tasks(compute, label_task, ctx, parts, progress, work_px=width * ctx.height)):
        progress.update(0.70 + 0.12 * k / len(parts), "labelling regions")
        blocks.append(b)
    offsets = np.cumsum([0] + [b.n for b in blocks])   # global label = local + offset (0: none)
    root = border_roots([b.first for b in blocks], [b.last for b in blocks], [b.n for b in blocks], width)
    n_root = int(root.max()) + 1
    # Each block's local label -> region (root); its local 0 is the background's root.
    rids = [root[np.concatenate([[0], np.arange(1, b.n + 1) + off])] for b, off in zip(blocks, offsets[:-1])]
    area, dsum, dmax, seeds = (np.zeros(n_root) for _ in range(4))
    for b, rid in zip(blocks, rids):
        area += np.bincount(rid[1:], weights=b.area[1:], minlength=n_root)
        dsum += np.bincount(rid[1:], weights=b.dsum[1:], minlength=n_root)
        seeds += np.bincount(rid[1:], weights=b.seeds[1:], minlength=n_root)
        np.maximum.at(dmax, rid[1:], b.dmax[1:])
    # Label 0 (background) has its own root: never a region.
    keep = (area >= max(min_px, 1)) & (seeds >= max(1.0, min_px / 4))
    keep[root[0]] = False
    final_hist = np.zeros(BINS)
    for b, rid in zip(blocks, rids):
        k = keep[rid[b.hist_label]]
        final_hist += np.bincount(b.hist_bin[k], weights=b.hist_count[k], minlength=BINS)
    gid = [np.where(keep[rid], rid, 0).astype(np.int32) for rid in rids]
    return {"keep": keep, "area_px": area, "dsum": dsum, "dmax": dmax, "parts": parts, "gid": gid,
            "labels": [b.labels for b in blocks], "final_hist": final_hist,
            "pieces": [b.pieces for b in blocks]}


def class_colormap(colours: np.ndarray) -> dict[int, tuple[int, int, int, int]]:
    """The colour table of ``change_color.tif``: class k (1..n) in ``colours[k - 1]``, opaque;
    0 (no change) and every unused value transparent (alpha kept by GDAL's own formats; a TIFF
    has no alpha in its table and the raster's nodata, 0, is what makes no change clear)."""
    table = {v: (0, 0, 0, 0) for v in range(256)}
    for k, rgb in enumerate(colours, start=1):
        table[k] = (int(rgb[0]), int(rgb[1]), int(rgb[2]), 255)
    return table


def write_outputs(ctx: RegionContext, stats: dict, crs: rasterio.crs.CRS, outdir: Path,
                  bounds_fn: Callable[[np.ndarray], list[float]], palette_fn, compute: Compute | None,
                  progress: Progress) -> tuple[list[float], dict, float]:
    """Pass 3: final mask, colour classes and polygons of the kept regions; returns the class
    bounds, the geometry (shapely) per region id and the changed pixel count."""
    bounds = bounds_fn(stats["final_hist"])
    ctx = replace(ctx, bounds=bounds)
    parts = stats["parts"]
    items = list(zip(parts, stats["gid"], stats["labels"]))
    outs = run_tasks(compute, final_task, ctx, items, progress, work_px=ctx.width * ctx.height)
    geoms, changed = write_rasters(outdir, ctx.width, ctx.height, crs, ctx.transform, palette_fn(len(bounds) - 1),
                                   outs, len(parts), progress)
    return bounds, geoms, changed


def write_rasters(outdir: Path, width: int, height: int, crs: rasterio.crs.CRS, transform: tuple,
                  colours: np.ndarray, outputs: Iterable[BlockOutput], blocks: int,
                  progress: Progress) -> tuple[dict, int]:
    """The final mask and the colour classes from every block's output, in row order; returns the
    geometry (shapely) per region id of the blocks' polygons and the changed pixel count. The
    classes are one band of class numbers with a colour table (``colours``) and 0 (no change) as
    nodata, so that every viewer leaves it transparent (a TIFF colour table holds no alpha): a
    quarter of the RGBA raster it replaces to write and compress."""
    geoms: dict[int, list] = {}
    changed = 0
    run = RunFolder(outdir)
    tags = change_tags(run)
    affine = rasterio.Affine(*transform)
    # Both straight into their COGs as the blocks come (each tile compressed once, here), each
    # under a temporary name: both are renamed into place together, once both are complete.
    with atomic_path(run.change_mask) as tmp_mask, atomic_path(run.change_color) as tmp_classes, \
            DirectCog(tmp_mask, width, height, 1, crs, affine, mask_spec(tags),
                      nodata=MASK_NODATA) as mask_cog, \
            DirectCog(tmp_classes, width, height, 1, crs, affine,
                      classes_spec(tags, class_colormap(colours)), nodata=0) as class_cog:
        masks, classes = TileRows(mask_cog), TileRows(class_cog)
        for k, out in enumerate(outputs):
            progress.update(0.83 + 0.11 * k / blocks, "writing the change mask and colour map")
            masks.add(out.mask)
            classes.add(out.classes if out.classes is not None else np.zeros_like(out.mask))
            changed += out.changed
            for g, v in out.polygons:
                geoms.setdefault(v, []).append(from_wkb(g))
        masks.finish(progress.check)
        classes.finish(progress.check)
    return {r: g[0] if len(g) == 1 else unary_union(g) for r, g in geoms.items()}, changed
