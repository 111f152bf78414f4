"""The per-frame and per-block tasks of a mosaic, as :mod:`..compute` runs them (in worker
processes or on a Dask cluster): everything a task needs travels in one :class:`MosaicContext`,
sent to each worker once; the frames a worker decodes stay in its own bounded cache.

A block is a square of output tiles (``BLOCK_TILES`` x ``BLOCK_TILES``): a task costs a few
frames' decoding and warping, its result (pixels and mask) a few tens of MB.
"""

from __future__ import annotations

import time
from collections import OrderedDict
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np

from ..errors import SurveyError
from ..memory import WORKER_BASE_MB, available_mb
from ..survey.camera import Camera
from ..survey.pose import Pose
from .rectify import Grid, warp_frame

TILE = 512
BLOCK_TILES = 4
CACHE_BYTES = 640 * 2**20    # decoded frames a worker keeps (5 MP: 40 frames; 20 MP: 10)


def frame_memory(camera: Camera, budget_mb: float | None, workers: int, resident_mb: float,
                 block_tiles: int = BLOCK_TILES) -> tuple[int, float]:
    """The frame cache of each worker (bytes) and the working set of one block task with it
    (MB), under a memory budget of ``budget_mb`` for the whole process tree (None: no budget,
    the full cache) with ``workers`` workers beside ``resident_mb`` held already. The cache
    shrinks to what the budget leaves (at least two decoded frames: a block is mostly covered by
    one or two); a smaller one decodes some frames again, slower but within the budget."""
    frame_mb = camera.width * camera.height * 3 / 2**20
    # A frame decoded and its warp (pixels and float maps), the block's float accumulators.
    task_mb = 2.5 * frame_mb + (block_tiles * TILE) ** 2 * 24 / 2**20
    full_mb = CACHE_BYTES / 2**20
    if budget_mb is None:
        return CACHE_BYTES, task_mb + full_mb
    room = min(float(budget_mb), 0.9 * available_mb()) - resident_mb
    cache_mb = min(full_mb, max(2 * frame_mb, room / max(workers, 1) - WORKER_BASE_MB - task_mb))
    return int(cache_mb * 2**20), task_mb + cache_mb


def flat_field(camera: Camera, coeffs: tuple[float, float]) -> np.ndarray:
    """The correction 1/V(r) of the radial fall-off V = exp(a r^2 + b r^4), full frame size."""
    a, b = coeffs
    # The squared offsets along each axis, summed by broadcasting: the values of a full float32
    # pixel grid, without making one (a worker makes this per mosaic: 20 MP 1.25-2.0 -> 0.46 s).
    du2 = (np.arange(camera.width, dtype=np.float32) - camera.cx) ** 2
    dv2 = (np.arange(camera.height, dtype=np.float32) - camera.cy) ** 2
    R2 = (dv2[:, None] + du2[None, :]) / (0.5 * np.hypot(camera.width, camera.height)) ** 2
    return np.exp(-(a * R2 + b * R2 * R2)).astype(np.float32)


def devignette(img: np.ndarray, flat: np.ndarray, rows: int = 64) -> np.ndarray:
    """``img`` (H x W x C uint8) times the flat field ``flat`` (H x W), rounded and saturated.

    OpenCV's multiply by row strips: the same values as ``convertScaleAbs(img * flat)`` in
    float32, 5x faster on a 20 MP frame (no full-size float copy), which a worker pays per decode.
    """
    out = np.empty_like(img)
    for r in range(0, img.shape[0], rows):
        f = flat[r:r + rows]
        out[r:r + rows] = cv2.multiply(img[r:r + rows], cv2.merge([f] * img.shape[2]), dtype=cv2.CV_8U)
    return out


@dataclass
class MosaicContext:
    """What every mosaic task shares: frames, their poses, the camera, the ground, the grid."""

    paths: list[Path]
    poses: list[Pose]
    camera: Camera
    ground: object
    grid: Grid
    vignetting: tuple[float, float] | None = None
    gains: np.ndarray | None = None       # per frame and band; None while they are measured
    feather_m: float = 0.0
    cache_bytes: int = CACHE_BYTES


@dataclass
class BlockResult:
    """One composed block: its window, pixels (H x W x 3), coverage and where the time went."""

    window: tuple[int, int, int, int]
    rgb: np.ndarray
    covered: np.ndarray
    timings: dict[str, float] = field(default_factory=dict)


class FrameCache:
    """Decoded (and flat-fielded) frames, least recently used first out, bounded in bytes."""

    def __init__(self, paths: list[Path], flat: np.ndarray | None = None, capacity_bytes: int = CACHE_BYTES) -> None:
        self.paths, self.flat, self.capacity = paths, flat, capacity_bytes
        self._cache: OrderedDict[int, np.ndarray] = OrderedDict()
        self.decode_s = 0.0
        self.decodes = 0

    def get(self, i: int) -> np.ndarray:
        """RGB uint8 pixels of frame ``i``."""
        if i in self._cache:
            self._cache.move_to_end(i)
            return self._cache[i]
        t0 = time.perf_counter()
        img = decode(self.paths[i])
        if self.flat is not None:
            if self.flat.shape != img.shape[:2]:
                raise SurveyError(f"image size {img.shape[1]}x{img.shape[0]} differs from the survey's", self.paths[i])
            img = devignette(img, self.flat)
        self.decode_s += time.perf_counter() - t0
        self.decodes += 1
        self._cache[i] = img
        while len(self._cache) > 1 and sum(x.nbytes for x in self._cache.values()) > self.capacity:
            self._cache.popitem(last=False)
        return img


def decode(path: Path, reduce: int = 1) -> np.ndarray:
    """RGB uint8 pixels of an image file, optionally decoded at 1/2, 1/4 or 1/8 size (JPEG's own
    reduced decoding: several times faster than decoding in full and shrinking)."""
    flag = {1: cv2.IMREAD_COLOR, 2: cv2.IMREAD_REDUCED_COLOR_2, 4: cv2.IMREAD_REDUCED_COLOR_4,
            8: cv2.IMREAD_REDUCED_COLOR_8}[reduce]
    img = cv2.imread(str(path), flag)
    if img is None:
        raise SurveyError("cannot decode image", path)
    return cv2.cvtColor(img, cv2.COLOR_BGR2RGB)


# The context a cache was made for is kept with it: its id is not reused while it is held.
_worker_caches: dict[int, tuple[MosaicContext, FrameCache]] = {}


def _cache_for(ctx: MosaicContext) -> FrameCache:
    """This worker's frame cache for ``ctx`` (one mosaic at a time: an older one is dropped)."""
    entry = _worker_caches.get(id(ctx))
    if entry is None or entry[0] is not ctx:
        _worker_caches.clear()
        flat = flat_field(ctx.camera, ctx.vignetting) if ctx.vignetting else None
        entry = _worker_caches[id(ctx)] = (ctx, FrameCache(ctx.paths, flat, ctx.cache_bytes))
    return entry[1]


def drop_frame_caches() -> None:
    """Let this process's decoded frames go: a mosaic composed here (its blocks run in this
    process when the budget leaves room for one worker only) kept its frame cache, hundreds of
    MB of 20 MP frames, into the next step (the 20 MP run's detect peaked 270 MB higher for it)."""
    _worker_caches.clear()


def coarse_frame(ctx: MosaicContext, item: tuple[int, Grid]) -> tuple[int, np.ndarray, np.ndarray]:
    """Task: frame ``i`` warped onto a coarse grid (for exposure balancing), decoded at reduced
    size; returns (i, pixels, valid)."""
    i, coarse = item
    factor = coarse.gsd / ctx.grid.gsd
    reduce = max((r for r in (1, 2, 4, 8) if r <= factor), default=1)
    img = decode(ctx.paths[i], reduce)
    if ctx.vignetting:
        small_cam = ctx.camera.scaled(img.shape[1], img.shape[0])
        img = devignette(img, flat_field(small_cam, ctx.vignetting))
    w = max(int(round(ctx.camera.width / factor)), 2)
    h = max(int(round(ctx.camera.height / factor)), 2)
    img = cv2.resize(img, (w, h), interpolation=cv2.INTER_AREA)
    small = ctx.camera.scaled(w, h)
    pix, valid = warp_frame(img, ctx.poses[i], small, ctx.ground, coarse, (0, 0, coarse.width, coarse.height))
    return i, pix, valid


def compose_block(ctx: MosaicContext, item: tuple[tuple[int, int, int, int], list[tuple[tuple, list[int]]]]) -> BlockResult:
    """Task: the tiles of one block, each blended from the frames listed for it."""
    window, tiles = item
    col0, row0, w, h = window
    cache = _cache_for(ctx)
    t = {"decode": 0.0, "warp": 0.0, "blend": 0.0}
    d0, n0 = cache.decode_s, cache.decodes
    rgb = np.zeros((h, w, 3), np.uint8)
    covered = np.zeros((h, w), bool)
    for tile, frames in tiles:
        c, r, tw, th = tile
        out, cov = compose_tile(ctx, cache, tile, frames, t)
        rgb[r - row0:r - row0 + th, c - col0:c - col0 + tw] = out
        covered[r - row0:r - row0 + th, c - col0:c - col0 + tw] = cov
    t["decode"] = cache.decode_s - d0
    t["warp"] -= t["decode"]
    t["decodes"] = float(cache.decodes - n0)
    return BlockResult(window, rgb, covered, t)


def compose_tile(ctx: MosaicContext, cache: FrameCache, tile, frames: list[int], t: dict) -> tuple[np.ndarray, np.ndarray]:
    """Blend the frames covering one tile: the most nadir frame wins each cell, with a linear
    feather ``feather_m`` wide across the seams, each frame times its exposure gains."""
    col0, row0, w, h = tile
    grid, gains = ctx.grid, ctx.gains
    t0 = time.perf_counter()
    warped = []
    for i in frames:
        pix, valid = warp_frame(cache.get(i), ctx.poses[i], ctx.camera, ctx.ground, grid, tile, as_float=False)
        if valid.any():
            warped.append((i, pix, valid))
    t1 = time.perf_counter()
    t["warp"] += t1 - t0
    if not warped:
        t["blend"] += time.perf_counter() - t1
        return np.zeros((h, w, 3), np.uint8), np.zeros((h, w), bool)
    if len(warped) == 1:
        i, pix, valid = warped[0]
        out = gained(pix, valid, gains[i])
        t["blend"] += time.perf_counter() - t1
        return out, valid
    # Distance of each cell to each frame's nadir, in float32 relative to the tile's centre.
    ce, cn = grid.cell_centres(col0, row0, w, h)
    ex = (ce[0] - ce[0, w // 2]).astype(np.float32)
    ny = (cn[:, 0] - cn[h // 2, 0]).astype(np.float32)
    dists = []
    for i, _, valid in warped:
        dx = ex - np.float32(ctx.poses[i].C[0] - ce[0, w // 2])
        dy = ny - np.float32(ctx.poses[i].C[1] - cn[h // 2, 0])
        d = np.sqrt(dy[:, None] ** 2 + dx[None, :] ** 2)
        d[~valid] = np.inf
        dists.append(d)
    out, covered = feathered([(pix, valid, gains[i]) for i, pix, valid in warped], dists, ctx.feather_m)
    t["blend"] += time.perf_counter() - t1
    return out, covered


def gained(pix: np.ndarray, valid: np.ndarray, gain: np.ndarray) -> np.ndarray:
    """One frame's pixels (H x W x 3 uint8) times its per-band gains, rounded and saturated,
    0 where not ``valid``: the values of ``convertScaleAbs(pix * gain)`` in float32, 5x faster a
    tile (OpenCV's multiply by a scalar, the mask as a product)."""
    buf = np.empty(pix.shape, np.float32)
    buf[...] = pix
    out = cv2.convertScaleAbs(cv2.multiply(buf, tuple(float(g) for g in np.asarray(gain, np.float32)) + (0.0,)))
    np.multiply(out, valid[..., None], out=out)
    return out


def feathered(frames: list[tuple[np.ndarray, np.ndarray, np.ndarray]], dists: list[np.ndarray],
              feather_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Blend frames (pixels, validity, gains) covering one tile: each cell's weight falls from 1
    for its most nadir frame (least distance ``dists``, inf where not valid) to 0 at
    ``feather_m`` more; returns (pixels uint8, covered). In float32 with reused buffers."""
    h, w = dists[0].shape
    dmin = np.minimum.reduce(dists)
    acc = np.zeros((h, w, 3), np.float32)
    wsum = np.zeros((h, w), np.float32)
    buf = np.empty((h, w, 3), np.float32)
    for (pix, valid, gain), d in zip(frames, dists):
        with np.errstate(invalid="ignore"):   # inf - inf outside both frames: weight 0 below
            wgt = np.clip(1.0 - (d - dmin) / np.float32(feather_m), 0.0, 1.0)
        wgt[~valid] = 0.0
        buf[...] = pix
        buf *= wgt[..., None] * np.asarray(gain, np.float32)
        acc += buf
        wsum += wgt
    covered = wsum > 0
    np.divide(acc, np.where(covered, wsum, np.float32(1))[..., None], out=acc)   # acc is 0 where not
    return cv2.convertScaleAbs(acc), covered
