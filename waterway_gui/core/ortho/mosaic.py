"""Seamless DOM mosaics: most-nadir frame per cell, narrow feathering, gain balancing. Blocks of
tiles are composed as tasks where the run's :class:`~..compute.Compute` says (:mod:`.compose`),
written here block by block straight into a Cloud-Optimized GeoTIFF (:mod:`.cogwriter`; a JPEG
DOM through a scratch GeoTIFF that GDAL copies, :mod:`.cog`), memory bounded by a row of blocks
here and each worker's frame cache."""

from __future__ import annotations

import contextlib
import json
import logging
import threading
import time
from collections.abc import Callable
from concurrent.futures import Executor, Future, ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np
from shapely.geometry import box, mapping
from shapely.ops import unary_union

from ..atomic import write_text_atomic
from ..compute import Compute, run_tasks
from ..diskspace import dom_peak_bytes, require_free_space
from ..errors import Cancelled, MosaicError, SurveyError
from ..georef.footprint import default_gsd, footprint
from ..memory import tree_rss_mb
from ..progress import Progress
from ..settings import check_choices, choice, is_finite, require
from ..survey.camera import Camera
from ..survey.ground import Ground
from ..survey.pose import Pose
from ..survey.reader import Survey
from . import cog
from .cogwriter import CogSink, writes_direct
from .compose import (
    BLOCK_TILES,
    CACHE_BYTES,
    TILE,
    MosaicContext,
    coarse_frame,
    compose_block,
    drop_frame_caches,
    frame_memory,
)
from .rectify import Grid

log = logging.getLogger(__name__)

# What a DOM may be stored as: lossless DEFLATE (the default), or JPEG in YCbCr (lossy, a sixth
# to an eighth of the size: the test survey's DOMs 0.17-0.18, a 5 MP survey's 186 -> 27 MB at
# 47.5 dB PSNR; offered as ODM's --orthophoto-compression offers it).
DOM_COMPRESSIONS = ("deflate", "jpeg")


@dataclass
class MosaicOptions:
    """Mosaicking parameters."""

    gsd: float | None = None          # metres; default: median native GSD, rounded
    feather_px: float = 6.0           # width of the blend across a seam
    balance: bool = True              # per-frame gain balancing from the overlaps
    devignette: bool = True           # estimate and remove the radial light fall-off
    overviews: tuple[int, ...] = (2, 4, 8, 16, 32)  # kept while the level is >= 64 px; () none
    # "deflate" (lossless) or "jpeg" (YCbCr, lossy, ~8x smaller)
    compression: str = choice("deflate", DOM_COMPRESSIONS, "DOM compression")
    jpeg_quality: int = 90
    acquisition: str | None = None    # ISO time / interval; default: from the frames' EXIF
    block_tiles: int = BLOCK_TILES    # a task composes block_tiles x block_tiles tiles of 512 px

    def __post_init__(self) -> None:
        check_choices(self)
        require(self.gsd is None or (is_finite(self.gsd) and self.gsd > 0), "gsd", "a number > 0 (metres)", self.gsd)
        require(is_finite(self.feather_px) and self.feather_px >= 0, "feather_px", "a number >= 0", self.feather_px)
        require(all(k >= 2 for k in self.overviews), "overviews", "factors of 2 or more", self.overviews)
        require(1 <= self.jpeg_quality <= 100, "jpeg_quality", "from 1 to 100", self.jpeg_quality)
        require(self.block_tiles >= 1, "block_tiles", "a whole number >= 1", self.block_tiles)


@dataclass
class MosaicResult:
    """What a mosaic run produced and how long its parts took."""

    path: Path
    grid: Grid
    gains: np.ndarray
    footprints_path: Path | None
    timings: dict[str, float] = field(default_factory=dict)
    frames_used: list[int] = field(default_factory=list)
    vignetting: tuple[float, float] | None = None
    # The COG still being finished (build_mosaic's ``cog_executor``); ``path`` holds the
    # new COG once it is done.
    pending: PendingCopy | None = None


@dataclass
class PendingCopy:
    """A mosaic's COG being finished beside other work: ``result()`` waits for it (its seconds,
    or what it raised); ``abort()`` makes it stop at its next check (the caller failed)."""

    future: Future
    abort: Callable[[], None]

    def result(self) -> float:
        return self.future.result()


def estimate_vignetting(paths: list[Path], frames: list[int], camera: Camera,
                        size: int = 96) -> tuple[float, float] | None:
    """Radial fall-off V(r) = exp(a r^2 + b r^4) from the median of many frames (content averages
    out); returns (a, b), or None if not measurable (:func:`.compose.flat_field` corrects it)."""
    if len(frames) < 8:
        return None
    thumbs = []
    for i in frames:
        img = cv2.imread(str(paths[i]), cv2.IMREAD_REDUCED_GRAYSCALE_4)
        if img is None:
            raise SurveyError("cannot decode image", paths[i])
        thumbs.append(cv2.resize(img, (size, int(size * camera.height / camera.width)),
                                 interpolation=cv2.INTER_AREA).astype(np.float32))
    med = np.median(np.stack(thumbs), axis=0)
    h, w = med.shape
    v, u = np.mgrid[0:h, 0:w]
    half_diag = 0.5 * np.hypot(w, h)
    r2 = (((u + 0.5) * camera.width / w - 0.5 - camera.cx) ** 2 +
          ((v + 0.5) * camera.height / h - 0.5 - camera.cy) ** 2) / (half_diag * camera.width / w) ** 2
    ok = med > 5
    A = np.column_stack([np.ones(ok.sum()), r2[ok], r2[ok] ** 2])
    c = np.linalg.lstsq(A, np.log(med[ok]), rcond=None)[0]
    a, b = float(c[1]), float(c[2])
    vig = np.exp(a * r2 + b * r2 * r2)
    if not np.isfinite(vig).all() or vig.min() > 0.97 or vig.min() < 0.3:
        return None
    return a, b


def _coarse_gains(ctx: MosaicContext, frames: list[int], compute: Compute | None,
                  progress: Progress) -> np.ndarray:
    """Per-frame, per-band gains that equalise brightness in the overlaps (log least squares),
    from the frames warped onto a 2 m grid (each decoded at reduced size, as a task)."""
    grid = ctx.grid
    factor = max(int(round(2.0 / grid.gsd)), 1)
    coarse = Grid(grid.epsg, grid.xmin, grid.ymax, grid.gsd * factor,
                  int(np.ceil(grid.width / factor)), int(np.ceil(grid.height / factor)))
    warped = {}
    for k, (i, pix, valid) in enumerate(run_tasks(compute, coarse_frame, ctx, [(i, coarse) for i in frames],
                                                  progress, work_px=grid.width * grid.height)):
        progress.update(0.1 * k / len(frames), "balancing exposure")
        warped[i] = (pix, valid)
    idx = {f: k for k, f in enumerate(frames)}
    rows, rhs = [], []
    for a in frames:
        for b in frames:
            if b <= a:
                continue
            both = warped[a][1] & warped[b][1]
            if both.sum() < 20:
                continue
            ma = warped[a][0][both].mean(axis=0)
            mb = warped[b][0][both].mean(axis=0)
            r = np.zeros(len(frames))
            r[idx[a]], r[idx[b]] = 1.0, -1.0
            rows.append(r * np.sqrt(both.sum()))
            rhs.append((np.log(mb + 1) - np.log(ma + 1)) * np.sqrt(both.sum()))
    bands = warped[frames[0]][0].shape[2]
    if not rows:
        return np.ones((len(ctx.poses), bands))
    A = np.array(rows)
    lam = 0.05 * np.sqrt(np.mean(np.sum(A * A, axis=1)))
    A = np.vstack([A, lam * np.eye(len(frames))])
    B = np.vstack([np.array(rhs), np.zeros((len(frames), bands))])
    logg = np.linalg.lstsq(A, B, rcond=None)[0]
    gains = np.ones((len(ctx.poses), bands))
    gains[frames] = np.exp(logg)
    return gains


def _blocks(grid: Grid, frames: list[int], fps: dict, block_tiles: int = BLOCK_TILES) -> list:
    """The output in blocks of tiles, each tile with the frames whose footprint meets it."""
    span = TILE * block_tiles
    out = []
    for r0 in range(0, grid.height, span):
        for c0 in range(0, grid.width, span):
            bw, bh = min(span, grid.width - c0), min(span, grid.height - r0)
            tiles = []
            for r in range(r0, r0 + bh, TILE):
                for c in range(c0, c0 + bw, TILE):
                    tile = (c, r, min(TILE, grid.width - c), min(TILE, grid.height - r))
                    tb = grid.transform @ (c, r + tile[3]), grid.transform @ (c + tile[2], r)
                    tbox = box(tb[0][0], tb[0][1], tb[1][0], tb[1][1])
                    tiles.append((tile, [i for i in frames if fps[i].intersects(tbox)]))
            out.append(((c0, r0, bw, bh), tiles))
    return out


def compressed_scratch(grid: Grid) -> bool:
    """Whether a JPEG DOM's scratch copy on ``grid`` is compressed: it is uncompressed (the
    fastest) unless that would take more than 0.5 GB of scratch disk."""
    return grid.width * grid.height > 170e6


def dom_writing(grid: Grid, compression: str) -> str:
    """How a DOM on ``grid`` is written, as :func:`~..diskspace.dom_peak_bytes` names it:
    "direct" (lossless, straight into its COG), else a "raw" or "zstd" scratch GDAL copies."""
    if writes_direct(cog.dom_spec(compression), "uint8", 3):
        return "direct"
    return "zstd" if compressed_scratch(grid) else "raw"


def require_dom_space(folder: str | Path, grid: Grid, count: int = 1, name: str = "",
                      compression: str = "deflate") -> None:
    """Refuse (:class:`EnvironmentProblem` naming ``folder``) ``count`` DOMs on ``grid`` that
    cannot fit in the free disk space there, before any is begun."""
    need = count * dom_peak_bytes(grid.width, grid.height, dom_writing(grid, compression))
    what = f"the DOM {name}" if count == 1 and name else f"{count} DOM{'s' if count > 1 else ''}"
    require_free_space(folder, need, f"{what} ({grid.width} x {grid.height} px)")


def build_mosaic(image_paths: list[Path], poses: list[Pose], camera: Camera, ground: Ground, epsg: int,
                 out_path: str | Path, options: MosaicOptions | None = None, grid: Grid | None = None,
                 include: list[int] | None = None, progress: Progress | None = None,
                 compute: Compute | None = None, footprints_path: str | Path | None = None,
                 cog_executor: Executor | None = None) -> MosaicResult:
    """Orthorectify and mosaic frames into a Cloud-Optimized GeoTIFF with mask and overviews.

    ``grid`` fixes the output grid (e.g. shared by two epochs); otherwise it covers all
    footprints at ``options.gsd``. The blocks are composed where ``compute`` says (default: local
    worker processes) and written here, to a temporary name renamed when complete. With a
    ``cog_executor`` the COG's last part (the direct COG's overviews and layout; a JPEG DOM's
    GDAL copy, at a low priority) is left to it and returned as the result's ``pending`` future:
    the caller composes the next mosaic meanwhile and waits for it.
    """
    opts = options or MosaicOptions()
    progress = progress or Progress()
    frames = list(range(len(poses))) if include is None else list(include)
    if not frames:
        raise MosaicError("no frame to mosaic")
    timings = {"decode": 0.0, "warp": 0.0, "blend": 0.0, "write": 0.0, "overviews": 0.0, "balance": 0.0}
    t_start = time.perf_counter()
    fps, frames, grid = _footprints_and_grid(poses, camera, ground, epsg, frames, opts, grid)
    out_path = Path(out_path)
    require_dom_space(out_path.parent, grid, 1, out_path.name, opts.compression)
    compute = compute or Compute()
    ctx, task_mb = _context(image_paths, poses, camera, ground, grid, frames, opts, compute, progress, out_path,
                            timings)
    levels = [f for f in opts.overviews if max(grid.width, grid.height) / f >= 64]
    blocks = _blocks(grid, frames, fps, max(int(opts.block_tiles), 1))
    spec = cog.dom_spec(opts.compression, opts.jpeg_quality, len(levels),
                        opts.acquisition or _acquisition([image_paths[i] for i in frames]))
    pending = None
    with contextlib.ExitStack() as scratch:
        sink = scratch.enter_context(CogSink(out_path, grid.width, grid.height, 3, "uint8", f"EPSG:{epsg}",
                                             grid.transform, spec, compressed_scratch(grid)))
        try:
            decodes = _compose_blocks(sink, ctx, blocks, compute, progress, task_mb, timings)
        finally:
            drop_frame_caches()
        sink.close_blocks()
        pending = _finish_cog(sink, scratch, cog_executor, progress, timings)
    timings["decodes_per_frame"] = decodes / len(frames)
    timings["total"] = time.perf_counter() - t_start
    fp_path = None
    if footprints_path is not None:
        fp_path = Path(footprints_path)
        write_footprints(fp_path, {image_paths[i].name: fps[i] for i in frames}, epsg)
    res = MosaicResult(out_path, grid, ctx.gains, fp_path, timings, frames)
    res.vignetting = ctx.vignetting
    if cog_executor is None:
        progress.update(1.0, "mosaic written")
    else:
        res.pending = pending
        progress.update(0.95, "mosaic composed; its Cloud-Optimized GeoTIFF is being written", force=True)
    return res


def _footprints_and_grid(poses: list[Pose], camera: Camera, ground: Ground, epsg: int, frames: list[int],
                         opts: MosaicOptions, grid: Grid | None) -> tuple[dict, list[int], Grid]:
    """The frames' footprints on the ground (those that land on it), the frames kept, and the
    output grid (``grid``, else one covering every footprint at ``opts.gsd``)."""
    fps = {i: footprint(poses[i], camera, ground) for i in frames}
    fps = {i: p for i, p in fps.items() if not p.is_empty and p.area > 0}
    if not fps:
        raise MosaicError("no frame footprint intersects the ground (check attitude and altitude)")
    frames = sorted(fps)
    if grid is None:
        gsd = opts.gsd or default_gsd([poses[i] for i in frames], camera, ground)
        grid = Grid.from_bounds(epsg, unary_union(list(fps.values())).bounds, gsd)
    if grid.width * grid.height > 2_000_000_000:
        raise MosaicError(f"mosaic grid too large ({grid.width}x{grid.height} cells)")
    return fps, frames, grid


def _context(image_paths: list[Path], poses: list[Pose], camera: Camera, ground: Ground, grid: Grid, frames: list[int],
             opts: MosaicOptions, compute: Compute, progress: Progress, out_path: Path,
             timings: dict) -> tuple[MosaicContext, float]:
    """What every block task shares (vignetting, the frame cache sized from the memory budget,
    the colour balance's gains) and the memory a task needs, MB."""
    t0 = time.perf_counter()
    vig = estimate_vignetting(image_paths, frames, camera) if opts.devignette else None
    timings["vignetting"] = time.perf_counter() - t0
    cache_bytes, task_mb = frame_memory(camera, None if compute.scheduler else compute.memory_mb,
                                        compute.local_workers, tree_rss_mb(), max(int(opts.block_tiles), 1))
    if cache_bytes < CACHE_BYTES:
        log.info("%s: memory budget %.0f MB: a frame cache of %.0f MB a worker (of %.0f MB)", out_path.name,
                 compute.memory_mb, cache_bytes / 2**20, CACHE_BYTES / 2**20)
    ctx = MosaicContext(list(image_paths), list(poses), camera, ground, grid, vig,
                        feather_m=opts.feather_px * grid.gsd, cache_bytes=cache_bytes)
    t0 = time.perf_counter()
    ctx.gains = (_coarse_gains(ctx, frames, compute, progress.for_step(progress.step))
                 if opts.balance and len(frames) > 1 else np.ones((len(poses), 3)))
    timings["balance"] = time.perf_counter() - t0
    return ctx, task_mb


def _compose_blocks(sink: CogSink, ctx: MosaicContext, blocks: list, compute: Compute, progress: Progress,
                    task_mb: float, timings: dict) -> int:
    """Every block composed where ``compute`` says and written into ``sink`` as it comes; the
    frames decoded in all."""
    ntiles = sum(len(b[1]) for b in blocks)
    grid = ctx.grid
    decodes = 0
    done = 0
    for res in run_tasks(compute, compose_block, ctx, blocks, progress, work_px=grid.width * grid.height,
                         task_mb=task_mb):
        done += 1
        progress.update(0.1 + 0.8 * done / len(blocks), f"block {done}/{len(blocks)} ({ntiles} tiles)")
        for k in ("decode", "warp", "blend"):
            timings[k] += res.timings[k]
        decodes += int(res.timings["decodes"])
        t0 = time.perf_counter()
        sink.write(res.rgb, res.covered, res.window[0], res.window[1])
        timings["write"] += time.perf_counter() - t0
    return decodes


def _finish_cog(sink: CogSink, scratch: contextlib.ExitStack, cog_executor: Executor | None, progress: Progress,
                timings: dict) -> PendingCopy | None:
    """The COG's last part written here, or handed to ``cog_executor`` with the scratch's
    removal (its future returned as a :class:`PendingCopy`)."""
    if cog_executor is None:
        progress.update(0.92, "writing the Cloud-Optimized GeoTIFF")
        # The overviews and the file's layout are reported where the overviews were.
        timings["overviews"] = _finish(sink, progress.check)
        return None
    progress.update(0.92, "writing the Cloud-Optimized GeoTIFF beside the next work", force=True)
    aborted = threading.Event()

    def check() -> None:
        progress.check()
        if aborted.is_set():
            raise Cancelled()

    cleanup = scratch.pop_all()
    try:
        future = cog_executor.submit(_finish, sink, check, True, cleanup)
    except BaseException:
        cleanup.close()
        raise
    # A copy cancelled before it ran never enters its cleanup: the scratch goes here.
    future.add_done_callback(lambda f: f.cancelled() and cleanup.close())
    return PendingCopy(future, aborted.set)


def _finish(sink: CogSink, check, background: bool = False, cleanup: contextlib.ExitStack | None = None) -> float:
    """``sink``'s COG finished; returns the seconds taken. ``cleanup`` (the scratch's removal,
    when the work outlives build_mosaic) runs after it."""
    with cleanup or contextlib.nullcontext():
        t0 = time.perf_counter()
        sink.finish(check, background)
        return time.perf_counter() - t0


def _acquisition(paths: list[Path]) -> str | None:
    """The time span of the frames from the EXIF of the first and last one (None if unknown)."""
    from ..survey.metadata import exif_datetime, read_image_meta

    times = []
    for path in (paths[0], paths[-1]) if paths else ():
        try:
            times.append(exif_datetime(read_image_meta(path).exif))
        except SurveyError:
            times.append(None)
    known = sorted(t for t in times if t is not None)
    return cog.acquisition_text(known[0], known[-1]) if known else None


def write_footprints(path: Path, polygons: dict, epsg: int) -> None:
    """Frame footprints as RFC 7946 GeoJSON: WGS84 longitude/latitude, 7 decimals (1 cm), no
    ``crs`` member; readers working in the projected CRS convert back (``footprints_in_crs``)."""
    import shapely
    from pyproj import Transformer

    tr = Transformer.from_crs(epsg, 4326, always_xy=True)

    def to_lonlat(xy: np.ndarray) -> np.ndarray:
        return np.round(np.column_stack(tr.transform(xy[:, 0], xy[:, 1])), 7)

    feats = [{"type": "Feature", "properties": {"image": name},
              "geometry": mapping(shapely.transform(poly, to_lonlat))}
             for name, poly in polygons.items()]
    write_text_atomic(path, json.dumps({"type": "FeatureCollection", "features": feats}))


def footprints_in_crs(path: Path, epsg: int) -> dict[str, np.ndarray]:
    """Image name -> footprint ring (N x 2) in EPSG:``epsg`` from a footprints file: RFC 7946
    lon/lat, or the coordinates as they are in a file of older versions that names its CRS."""
    from pyproj import Transformer

    from ..runfiles import read_footprint_collection

    doc = read_footprint_collection(path)
    tr = None if "crs" in doc else Transformer.from_crs(4326, epsg, always_xy=True)
    out = {}
    for f in doc.get("features", []):
        g = f.get("geometry") or {}
        if g.get("type") != "Polygon":
            continue
        ring = np.asarray(g["coordinates"][0], dtype=float)
        if tr is not None and len(ring):
            ring = np.column_stack(tr.transform(ring[:, 0], ring[:, 1]))
        out[f["properties"]["image"]] = ring
    return out


def survey_mosaics(jobs: dict[str, dict]) -> dict[str, MosaicResult]:
    """``survey_mosaic(**job)`` for each job in turn, each DOM but the last finished into its
    COG (overviews and layout; a JPEG DOM's GDAL copy) while the next is composed, then
    waited for; a failure aborts the copies still running. Each result's timings get
    ``seconds`` (its composition, and its copy where that was not deferred) and, for a deferred
    copy, ``copy`` (its seconds) and ``copy_wait`` (how long it was waited for)."""
    names = list(jobs)
    out: dict[str, MosaicResult] = {}
    deferred: dict[str, MosaicResult] = {}
    with ThreadPoolExecutor(1) as copies:
        try:
            for name, job in jobs.items():
                t0 = time.perf_counter()
                res = survey_mosaic(**job, cog_executor=copies if name != names[-1] else None)
                res.timings["seconds"] = time.perf_counter() - t0
                out[name] = res
                if res.pending is not None:
                    deferred[name] = res
            for name, res in deferred.items():
                progress = jobs[name].get("progress") or Progress()
                progress.update(0.97, "waiting for its Cloud-Optimized GeoTIFF", force=True)
                t0 = time.perf_counter()
                res.timings["copy"] = res.pending.result()
                res.timings["copy_wait"] = time.perf_counter() - t0
                progress.update(1.0, "mosaic written")
        except BaseException:
            for res in deferred.values():
                res.pending.abort()
            raise
    return out


def survey_mosaic(survey: Survey, poses: list[Pose], ground: Ground, out: str | Path,
                  options: MosaicOptions | None = None, grid=None, include: list[int] | None = None,
                  progress: Progress | None = None, footprints: str | Path | None = None,
                  compute: Compute | None = None, cog_executor: Executor | None = None) -> MosaicResult:
    """Build the DOM of a survey under ``poses`` (``cog_executor``: see :func:`build_mosaic`)."""
    return build_mosaic([x.path for x in survey.exposures], poses, survey.camera, ground,
                        survey.crs.epsg, out, options, grid, include, progress, compute,
                        footprints_path=footprints, cog_executor=cog_executor)
