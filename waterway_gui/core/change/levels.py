"""The threshold index: what every threshold at or above a floor needs, built once per detection
by the labelling pass, so that the exact figures, regions and deliverables of a new threshold
come without another pass over D.

The regions at threshold t are the 8-connected components of ``F > h t`` (F: D opened and closed
as a grey image, :func:`.regions.cleaned`; h: the hysteresis) with at least ``min_px`` pixels of
which a quarter reach t. These sets are nested: every region at a threshold at or above the
floor lies in one piece of ``F > h floor`` (per row block, as the labelling pass sees them). The
index keeps those pieces that can hold a region (enough pixels, enough above the floor), each as
its box of F and D: a few per cent of the pixels at the usual thresholds, at most about
``INDEX_PX`` by the choice of the floor. A threshold is then answered from the pieces alone:
each piece thresholded and labelled, the labels joined across the block borders, the regions
kept and measured, and traced block by block as the labelling pass traces them, so that the
figures, the region list and the rasters are those of a full re-detection at that threshold.
"""

from __future__ import annotations

import json
import threading
import time
import zipfile
from collections import OrderedDict
from collections.abc import Iterator
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import cv2
import numpy as np
import rasterio
import rasterio.features
from isal import isal_zlib
from scipy.ndimage import find_objects
from shapely.ops import unary_union

from ..atomic import atomic_path
from ..survey.geodesy import WorkingCRS
from . import regions as rg
from .canvas import Canvas, layout
from .options import ChangeOptions, Region
from .shapes import RegionShape, make_region, order_regions, polygon_of, region_shape

# Pixels of D above the floor's grow level the index holds at most (F and D as float32: 8 bytes
# each), unless the run's own threshold needs more.
INDEX_PX = 8_000_000
FORMAT = 1


def choose_floor(hist: np.ndarray, threshold: float, hysteresis: float, pixels: float | None = None) -> float:
    """The index's floor: the lowest threshold whose grow level leaves at most ``pixels``
    (default ``INDEX_PX``) analysed pixels above it by D's histogram (quarter-DN bins), never
    above ``threshold``. The clean-up and the pieces' boxes change the count: the index is raised
    from its pieces until they fit (:func:`build`)."""
    edges = rg.hist_edges()
    above = np.cumsum(hist[::-1])[::-1]          # above[i]: pixels with D at or above edges[i]
    fits = np.flatnonzero(above <= (INDEX_PX if pixels is None else pixels))
    if len(fits) == 0:
        return float(threshold)
    return min(float(edges[fits[0]]) / hysteresis, float(threshold))


def settings_of(opts: ChangeOptions, gsd: float) -> dict:
    """The detect options a threshold index holds for (its regions' rule)."""
    return {"hysteresis": float(opts.hysteresis), "min_px": float(opts.min_area_m2 / (gsd * gsd)),
            "open_r": int(opts.morph_radius_px), "merge_r": max(opts.close_radius_px, int(round(opts.merge_m / (2 * gsd)))),
            "classes": int(opts.classes)}


@dataclass
class Figures:
    """The exact figures of one threshold, as a full re-detection would give them."""

    threshold: float
    grow_threshold: float
    changed_area_m2: float
    common_area_m2: float
    regions: list[Region]
    class_bounds: list[float]
    count: int = 0              # the number of regions (also when the list is not asked for)


@dataclass
class _Level:
    """The pieces labelled at one threshold (on the canvas): each label's region (a root of the
    join across the row blocks) and whether that is kept; the kept labels' pieces and boxes
    (canvas top, left, height, width) once the regions are asked."""

    t: float
    low: float
    lab: np.ndarray             # canvas labels (0: none)
    root: np.ndarray            # per label
    kept: np.ndarray
    area: np.ndarray            # per root
    keep: np.ndarray
    hist: np.ndarray            # D's histogram over the kept regions
    piece: np.ndarray | None = None     # per kept label (:meth:`ThresholdIndex._boxes`)
    box: np.ndarray | None = None


# What the shapes kept between moves may hold (their polygons' vertices, about 100 bytes each
# as the region list's coordinates): a region that comes back as it was is not traced again.
SHAPE_CACHE_VERTICES = 600_000
# Labels are traced together while their window grows by at most this many pixels besides
# their boxes (a polygonize call costs about what scanning that many pixels does).
GROUP_SLACK_PX = 20_000


def _groups(box: np.ndarray, labels: list[int]) -> list[tuple[list[int], tuple[int, int, int, int]]]:
    """The labels in groups of near ones (in canvas order), each with the canvas window (top,
    left, bottom, right) holding its labels' boxes whole."""
    out: list = []
    for s in sorted(labels, key=lambda s: (box[s][0], box[s][1])):
        top, left, h, w = (int(v) for v in box[s])
        bottom, right = top + h, left + w
        if out:
            group, (y0, x0, y1, x1) = out[-1]
            union = (min(y0, top), min(x0, left), max(y1, bottom), max(x1, right))
            grown = (union[2] - union[0]) * (union[3] - union[1]) - (y1 - y0) * (x1 - x0) - h * w
            if grown <= GROUP_SLACK_PX:
                group.append(s)
                out[-1] = (group, union)
                continue
        out.append(([s], (top, left, bottom, right)))
    return out


@dataclass
class ThresholdIndex:
    """The pieces of one detection and what its figures need besides (see the module)."""

    meta: dict
    blocks: np.ndarray          # (n, 2) row ranges of the row blocks
    pieces: np.ndarray          # (m, 6): block, row, column, height, width, offset into f and d
    f: np.ndarray
    d: np.ndarray
    hist: np.ndarray            # D's histogram over the analysed pixels
    bits: np.ndarray            # every block's analysed pixels (packed, compressed), one after the other
    bit_offsets: np.ndarray
    build_s: float = 0.0        # what building it took (finding the pieces in the blocks, joining, raising)
    _shapes: OrderedDict = field(default_factory=OrderedDict, repr=False)
    _shape_vertices: int = field(default=0, repr=False)
    _last: _Level | None = field(default=None, repr=False)
    _lock: threading.Lock = field(default_factory=threading.Lock, repr=False)

    @property
    def floor(self) -> float:
        """The lowest threshold the index answers."""
        return float(self.meta["floor"])

    def covers(self, t: float) -> bool:
        """Whether threshold ``t`` is answered here (else a full re-threshold is needed)."""
        return float(t) >= self.floor

    def holds_for(self, opts: ChangeOptions, gsd: float) -> bool:
        """Whether the index was built with the regions' rule of these options."""
        return self.meta["settings"] == settings_of(opts, gsd)

    def save(self, path: Path) -> None:
        """Written whole under a temporary name, then renamed into place; the same bytes for the
        same index (an .npz whose members carry no time: a re-detect's outputs compare by content)."""
        arrays = {"meta": np.array(json.dumps(self.meta, sort_keys=True)), "blocks": self.blocks,
                  "pieces": self.pieces, "f": self.f, "d": self.d, "hist": self.hist, "bits": self.bits,
                  "bit_offsets": self.bit_offsets}
        with atomic_path(path) as tmp, zipfile.ZipFile(tmp, "w", zipfile.ZIP_STORED, allowZip64=True) as z:
            for name, a in arrays.items():
                with z.open(zipfile.ZipInfo(f"{name}.npy", date_time=(1980, 1, 1, 0, 0, 0)), "w",
                            force_zip64=True) as fh:
                    np.lib.format.write_array(fh, np.asanyarray(a), allow_pickle=False)

    @classmethod
    def load(cls, path: Path) -> ThresholdIndex | None:
        """The index in ``path``; None when there is none or it is of another format."""
        try:
            with np.load(path) as z:
                meta = json.loads(str(z["meta"]))
                if meta.get("format") != FORMAT:
                    return None
                return cls(meta, z["blocks"], z["pieces"], z["f"], z["d"], z["hist"], z["bits"], z["bit_offsets"])
        except (OSError, ValueError, KeyError, zipfile.BadZipFile):
            return None

    # -- one threshold ---------------------------------------------------------------------

    @cached_property
    def canvas(self) -> Canvas:
        """The pieces laid out in one image (made at the first threshold asked)."""
        return layout(self.pieces, self.blocks, self.f, self.d)

    @cached_property
    def wcrs(self) -> WorkingCRS:
        return WorkingCRS(self.meta["epsg"] or 4326)

    def _label(self, t: float) -> _Level:
        t = float(t)
        if self._last is not None and self._last.t == t:
            return self._last
        low = t * self.meta["settings"]["hysteresis"]     # as the detect step computes it
        cv = self.canvas
        mask = cv.f > low
        # Labels alone (cv2's statistics cost 5x the labelling: its centroids); areas counted.
        k, lab = cv2.connectedComponents(mask.view(np.uint8), connectivity=8, ltype=cv2.CV_32S)
        flat = lab.ravel()
        root = self._join(flat, k - 1)
        n_root = int(root.max()) + 1
        area = np.bincount(root, weights=np.bincount(flat, minlength=k), minlength=n_root)
        strong = np.flatnonzero((cv.d > t).ravel() & mask.ravel())
        seeds = np.bincount(root[flat[strong]], minlength=n_root)
        min_px = self.meta["settings"]["min_px"]
        keep = (area >= max(min_px, 1)) & (seeds >= max(1.0, min_px / 4))
        keep[root[0]] = False
        kept = keep[root]
        hist = np.bincount(cv.bins[kept[lab]], minlength=rg.BINS).astype(float)
        self._last = _Level(t, low, lab, root, kept, area, keep, hist)
        return self._last

    def _boxes(self, lv: _Level) -> None:
        """Every kept label's piece and box on the canvas (top, left, height, width)."""
        if lv.piece is not None:
            return
        k = len(lv.kept)
        lv.box = np.zeros((k, 4), np.int64)
        lv.piece = np.full(k, -1, np.int64)
        subs = np.flatnonzero(lv.kept)
        if len(subs) == 0:
            return
        found = find_objects(lv.lab, int(subs.max()))
        for s in subs:
            rs, cs = found[s - 1]
            lv.box[s] = (rs.start, cs.start, rs.stop - rs.start, cs.stop - cs.start)
        lv.piece[subs] = self.canvas.piece_of(lv.box[subs, 0], lv.box[subs, 1])

    def _join(self, flat: np.ndarray, n: int) -> np.ndarray:
        """The region (a root) of every label: labels of consecutive blocks joined where they
        touch across the border (8-connected), as the labelling pass joins its blocks'."""
        width = self.meta["width"]
        cv = self.canvas
        rows = [[np.zeros(width, np.int64), np.zeros(width, np.int64)] for _ in self.blocks]
        for side, parts in ((0, cv.tops), (1, cv.bottoms)):
            for b, (at, cols) in parts.items():
                rows[b][side][cols] = flat[at]
        return rg.join_borders([r[0] for r in rows], [r[1] for r in rows], n, width)

    def _where(self, lv: _Level, s: int) -> tuple[int, int, int, tuple[slice, slice]]:
        """Label ``s``'s block, its box's raster row and column, and the box on the canvas."""
        p = int(lv.piece[s])
        b, r, c, _, _, _ = self.pieces[p]
        y0, x0 = self.canvas.origin[p]
        top, left, bh, bw = lv.box[s]
        return int(b), int(r + top - y0), int(c + left - x0), (slice(top, top + bh), slice(left, left + bw))

    def _first_pixel(self, lv: _Level, s: int) -> int:
        """The raster index of label ``s``'s first pixel (row by row)."""
        _, row, col, (rs, cs) = self._where(lv, s)
        return int(row * self.meta["width"] + col + int(np.argmax(lv.lab[rs.start, cs] == s)))

    def _traces(self, lv: _Level, labels: list[int]) -> dict[int, list]:
        """The polygons of these labels on the ground, each traced as the writing pass traces a
        component of its row block: near ones together, by one polygonize of the canvas window
        that holds their boxes (:func:`_groups`). The same polygons to the bit as one by one on
        each box (GDAL traces the same pixels the same way), for a third to a half of the time:
        each call of rasterio's polygonize costs about a millisecond of its own."""
        out: dict[int, list] = {}
        sel = np.zeros(len(lv.kept), bool)
        with rasterio.Env():
            for group, (y0, x0, y1, x1) in _groups(lv.box, labels):
                sel[group] = True
                window = lv.lab[y0:y1, x0:x1]
                for g, v in rasterio.features.shapes(window, mask=sel[window], connectivity=8):
                    s = int(v)
                    b, row, col, _ = self._where(lv, s)
                    # From the window's pixel corners to the block's, then on the ground.
                    dx = col - (int(lv.box[s][1]) - x0)
                    dy = int(row - self.blocks[b][0]) - (int(lv.box[s][0]) - y0)
                    out.setdefault(s, []).append(polygon_of(g, dx, dy, self._block_transform(b)))
                sel[group] = False
        return out

    def _block_transform(self, b: int) -> rasterio.Affine:
        m = self.meta
        r0, r1 = self.blocks[b]
        return rg.block_transform(tuple(m["transform"]), m["width"], (int(r0), int(r1)))

    def _shape(self, lv: _Level, subs: list[int], traces: dict[int, list]) -> RegionShape:
        """A kept region's polygon from its labels' traces, joined block by block as the
        writing pass joins them, with its D sum and maximum."""
        m = self.meta
        per_block: dict[int, list] = {}
        dmax, dsum = -np.inf, 0.0
        for s in subs:
            b, _, _, box = self._where(lv, s)
            dv = self.canvas.d[box][lv.lab[box] == s]
            dmax, dsum = max(dmax, float(dv.max())), dsum + float(dv.sum(dtype=np.float64))
            per_block.setdefault(b, []).extend(traces[s])
        geoms = [p[0] if len(p) == 1 else unary_union(p) for _, p in sorted(per_block.items())]
        s_ = region_shape(geoms[0] if len(geoms) == 1 else unary_union(geoms), self.wcrs,
                          0.5 * abs(m["transform"][0]))
        s_.max_d, s_.dsum = dmax, dsum
        return s_

    def _remember(self, key: tuple[int, int], shape_: RegionShape) -> None:
        """Keep a traced shape for later moves, the least recently used ones let go beyond
        ``SHAPE_CACHE_VERTICES``."""
        self._shapes[key] = shape_
        self._shape_vertices += shape_.vertices
        while self._shape_vertices > SHAPE_CACHE_VERTICES and len(self._shapes) > 1:
            _, old = self._shapes.popitem(last=False)
            self._shape_vertices -= old.vertices

    def _regions(self, lv: _Level) -> list[Region]:
        """The kept regions with their figures, most significant first."""
        self._boxes(lv)
        subs = np.flatnonzero(lv.kept)
        firsts = {int(s): self._first_pixel(lv, int(s)) for s in subs}
        by_root: dict[int, list[int]] = {}
        for s in sorted(firsts, key=firsts.get):       # raster order: the writing pass's order
            by_root.setdefault(int(lv.root[s]), []).append(s)
        # Nested sets: the same first pixel and size are the same pixels, the same shape.
        keys = {r: (firsts[ss[0]], int(lv.area[r])) for r, ss in by_root.items()}
        missing = [r for r in by_root if keys[r] not in self._shapes]
        traces = self._traces(lv, [s for r in missing for s in by_root[r]])
        out = []
        for r, ss in by_root.items():
            shape_ = self._shapes.get(keys[r])
            if shape_ is None:
                shape_ = self._shape(lv, ss, traces)
                self._remember(keys[r], shape_)
            else:
                self._shapes.move_to_end(keys[r])
            out.append(make_region(shape_, lv.area[r], shape_.dsum, shape_.max_d, lv.t))
        return order_regions(out)

    def _bounds(self, lv: _Level) -> list[float]:
        return rg.class_bounds(lv.hist, lv.low, self.meta["settings"]["classes"])

    def figures(self, t: float, regions: bool = True) -> tuple[Figures, _Level]:
        """The exact figures at threshold ``t`` (at or above the floor) and the labelling behind
        them; without ``regions`` the region list is left empty (its polygons are most of the
        work) and ``count`` says how many there are. The last threshold's labelling is kept: the
        region list asked after the figures of the same value labels nothing again."""
        if not self.covers(t):
            raise ValueError(f"threshold {t} is below the index's floor {self.floor}")
        with self._lock:
            lv = self._label(t)
            gsd = abs(self.meta["transform"][0])
            changed = float(lv.area[lv.keep].sum())
            # Areas as the detect step works them out, to the last bit.
            return Figures(lv.t, lv.low, changed * gsd * gsd, self.meta["analysed"] * gsd * gsd,
                           self._regions(lv) if regions else [], self._bounds(lv), int(lv.keep.sum())), lv

    def warm(self, t: float) -> None:
        """Label and trace threshold ``t`` (the run's own, when the index is opened) so that the
        first moves of the slider find the regions they leave as they were."""
        if self.covers(t):
            self.figures(t, regions=True)

    def raised(self, floor: float) -> ThresholdIndex:
        """The index from a higher floor (``floor`` at or above this one's): the pieces of ``F
        above the new floor's grow level`` within these, each in its own box, those of a whole
        too small or too weakly seeded at the new floor left out."""
        lv = self._label(floor)
        self._boxes(lv)
        cv = self.canvas
        rows, fs, ds, at = [], [], [], 0
        for s_ in np.flatnonzero(lv.kept):
            b, row, col, box = self._where(lv, int(s_))
            bh, bw = int(lv.box[s_][2]), int(lv.box[s_][3])
            fs.append(np.where(lv.lab[box] == s_, cv.f[box], np.float32(-1)).ravel())
            ds.append(cv.d[box].ravel())
            rows.append((b, row, col, bh, bw, at))
            at += bh * bw
        meta = {**self.meta, "floor": float(floor), "pixels": at}
        empty = np.zeros(0, np.float32)
        return ThresholdIndex(meta, self.blocks, np.array(rows, np.int64).reshape(-1, 6),
                              np.concatenate(fs) if fs else empty, np.concatenate(ds) if ds else empty, self.hist,
                              self.bits, self.bit_offsets)

    def block_outputs(self, lv: _Level, bounds: list[float]) -> Iterator[rg.BlockOutput]:
        """Every row block's final mask and colour classes at ``lv``'s threshold, in row order."""
        width = self.meta["width"]
        cv = self.canvas
        by_block: dict[int, list[int]] = {}
        for p, b in enumerate(self.pieces[:, 0]):
            by_block.setdefault(int(b), []).append(p)
        for k, (r0, r1) in enumerate(self.blocks):
            packed = isal_zlib.decompress(self.bits[self.bit_offsets[k]:self.bit_offsets[k + 1]].tobytes())
            n = int(r1 - r0) * width
            valid = np.unpackbits(np.frombuffer(packed, np.uint8), count=n).reshape(int(r1 - r0), width).astype(bool)
            final = np.zeros(valid.shape, bool)
            classes = np.zeros(valid.shape, np.uint8)
            for p in by_block.get(k, []):
                _, r, c, h, w, _ = self.pieces[p]
                y0, x0 = cv.origin[p]
                on = (slice(y0, y0 + h), slice(x0, x0 + w))
                kept = lv.kept[lv.lab[on]]
                if not kept.any():
                    continue
                box = (slice(r - r0, r - r0 + h), slice(c, c + w))
                final[box] |= kept
                dv = cv.d[on][kept]
                classes[box][kept] = np.clip(np.searchsorted(bounds, dv, side="right"), 1, len(bounds) - 1)
            mask = np.where(valid, final.astype(np.uint8), 255).astype(np.uint8)
            yield rg.BlockOutput((int(r0), int(r1)), mask, classes if final.any() else None, [], int(final.sum()))


def build(pieces: list[rg.BlockPieces], blocks: list[tuple[int, int]], mag, hist: np.ndarray, analysed: int,
          floor: float, threshold: float, settings: dict, method: str, started: float) -> ThresholdIndex:
    """The index from the labelling pass's pieces of every block: pieces joined across the block
    borders, those of a whole too small or too weakly seeded at the floor left out, raised (block
    by block, :func:`raise_block`) until they fit ``INDEX_PX``. Takes ``pieces`` over: each
    block's arrays are let go as soon as their next form is made, so that what this holds is
    the pieces once, not the pieces, the index and a canvas of them (the demo's 477 MB)."""
    width = mag.width
    bits = [np.frombuffer(p.analysed, np.uint8) for p in pieces]
    seconds = sum(p.seconds for p in pieces)
    pieces = whole_pieces(pieces, width, settings)
    at = _box_px(pieces)
    # Raised until the pieces' boxes fit INDEX_PX (or the floor is the run's threshold), in steps
    # of 0.85 in the pixels above the grow level: each a labelling of the pieces kept, block by block.
    for k in range(1, 21):
        if at <= INDEX_PX or floor >= threshold:
            break
        higher = threshold if k == 20 else choose_floor(hist, threshold, settings["hysteresis"], INDEX_PX * 0.85 ** k)
        if higher > floor:
            floor = higher
            for j, (r0, r1) in enumerate(blocks):
                pieces[j] = raise_block(pieces[j], int(r1 - r0), floor, settings)
            pieces = whole_pieces(pieces, width, settings)
            at = _box_px(pieces)
    rows = [(k, r0 + int(b[0]), int(b[1]), int(b[2]), int(b[3])) for k, (p, (r0, _)) in enumerate(zip(pieces, blocks))
            for b in p.box]
    f, d = np.empty(at, np.float32), np.empty(at, np.float32)
    pos = 0
    for k, p in enumerate(pieces):
        f[pos:pos + len(p.f)], d[pos:pos + len(p.d)] = p.f, p.d
        pos += len(p.f)
        pieces[k] = None
    sizes = np.array([h * w for *_, h, w in rows], np.int64)
    table = np.column_stack([np.array(rows, np.int64).reshape(-1, 5),
                             np.concatenate([[0], np.cumsum(sizes)[:-1]]).astype(np.int64)[:len(rows)]])
    meta = {"format": FORMAT, "floor": float(floor), "settings": settings, "method": method,
            "width": int(mag.width), "height": int(mag.height), "transform": list(mag.transform)[:6],
            "epsg": mag.crs.to_epsg(), "crs": mag.crs.to_wkt(), "analysed": int(analysed), "pixels": at}
    index = ThresholdIndex(meta, np.array(blocks, np.int64).reshape(-1, 2), table.reshape(-1, 6), f, d,
                           np.asarray(hist, float), np.concatenate(bits) if bits else np.zeros(0, np.uint8),
                           np.cumsum([0] + [len(b) for b in bits]).astype(np.int64))
    index.build_s = time.perf_counter() - started + seconds
    return index


def _box_px(pieces: list[rg.BlockPieces]) -> int:
    """The pixels of every piece's box."""
    return int(sum(len(p.f) for p in pieces))


def whole_pieces(pieces: list[rg.BlockPieces], width: int, settings: dict) -> list[rg.BlockPieces]:
    """Each block's pieces whose whole (the pieces joined across the block borders) has enough
    pixels and enough above the floor to be a region there; the others let go (their labels in
    the blocks' first and last rows too: a whole is dropped entirely, so no join of the rest
    changes)."""
    counts = [len(p.area) for p in pieces]
    offsets = np.cumsum([0] + counts)
    n = int(offsets[-1])
    root = rg.border_roots([p.first for p in pieces], [p.last for p in pieces], counts, width)[1:]
    area = np.bincount(root, weights=np.concatenate([p.area for p in pieces] + [np.zeros(0)]), minlength=n + 1)
    seeds = np.bincount(root, weights=np.concatenate([p.seeds for p in pieces] + [np.zeros(0)]), minlength=n + 1)
    min_px = settings["min_px"]
    whole = (area >= max(min_px, 1)) & (seeds >= max(1.0, min_px / 4))
    out = []
    for k, p in enumerate(pieces):
        keep = whole[root[offsets[k]:offsets[k + 1]]]
        if keep.all():
            out.append(p)
            continue
        sel = np.repeat(keep, p.box[:, 2] * p.box[:, 3])       # one byte a pixel of the boxes
        new = np.zeros(len(keep) + 1, np.int32)
        new[1:][keep] = np.arange(1, int(keep.sum()) + 1)
        out.append(rg.BlockPieces(p.box[keep], p.area[keep], p.seeds[keep], new[p.first], new[p.last], p.f[sel],
                                  p.d[sel], p.analysed, p.seconds))
        pieces[k] = None
    return out


def raise_block(p: rg.BlockPieces, height: int, floor: float, settings: dict) -> rg.BlockPieces:
    """One row block's pieces at a higher ``floor``, from its pieces at a lower one: the sets are
    nested, so the pieces of ``F > floor's grow level`` lie each inside one piece below, and
    labelling the rows the pieces span (F and D put back where the pieces have them) finds them
    as the labelling pass would from that floor (:func:`.regions.pieces_from`). Holds those rows
    of the block once (a block is about ``regions.STRIP_PIXELS``), whatever the survey."""
    started = time.perf_counter()
    if len(p.area) == 0:
        return p
    width = len(p.first)
    y0 = int(p.box[:, 0].min())
    y1 = int((p.box[:, 0] + p.box[:, 2]).max())
    f = np.full((y1 - y0, width), np.float32(-1.0), np.float32)
    d = np.zeros((y1 - y0, width), np.float32)
    at = 0
    for top, left, h, w in p.box:
        box = (slice(int(top) - y0, int(top + h) - y0), slice(int(left), int(left + w)))
        n = int(h * w)
        np.maximum(f[box], p.f[at:at + n].reshape(int(h), int(w)), out=f[box])
        d[box] = p.d[at:at + n].reshape(int(h), int(w))
        at += n
    pm = f > np.float32(floor * settings["hysteresis"])

    def f_box(a0: int, a1: int, b0: int, b1: int) -> np.ndarray:
        return f[a0:a1, b0:b1]

    return rg.pieces_from(pm, d, floor, settings["min_px"], f_box, p.analysed, p.seconds + time.perf_counter() - started,
                          first_row=y0 == 0, last_row=y1 == height, row0=y0)


def crs_of(index: ThresholdIndex) -> rasterio.crs.CRS:
    """The CRS of the detection the index belongs to."""
    return rasterio.crs.CRS.from_wkt(index.meta["crs"])
