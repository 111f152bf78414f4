"""The detect step: co-register the after DOM onto the before DOM, compute D window by window
with the chosen method, threshold it (with hysteresis), and write the magnitude, mask, colour
map and region list. ``apply_threshold`` redoes the last part when the inspector moves the
threshold, without recomputing D."""

from __future__ import annotations

import contextlib
import logging
import threading
import time
from concurrent.futures import ThreadPoolExecutor, wait
from dataclasses import replace
from pathlib import Path

import numpy as np
import rasterio
from rasterio.enums import Resampling
from rasterio.windows import Window

from ..compute import Compute, hold, release, run_tasks
from ..diskspace import detect_peak_bytes, require_free_space, rethreshold_peak_bytes
from ..errors import Cancelled, ChangeDetectionError, WaterwayError
from ..memory import release_heap
from ..ortho import cog
from ..ortho.cogwriter import CogSink, NodataOverviews
from ..progress import Progress
from ..runfolder import RunFolder
from ..survey.geodesy import WorkingCRS
from . import levels as lv
from . import masks as mk
from . import rasters, shapes
from . import regions as rg
from .coreg import (
    after_on_grid,
    assemble_field,
    estimate_coregistration,
    field_windows,
    residual_misregistration,
    warped_view,
)
from .methods import METHODS, IrMad, fit_gains, fit_irmad
from .options import ChangeOptions, ChangeResult, Region
from .outputs import palette, write_legend, write_regions
from .tasks import (
    DetectContext,
    close_all,
    difference_window,
    exclude_bits,
    field_window,
    fit_window,
)
from .thresholds import resolve

log = logging.getLogger(__name__)

WINDOW = 1024
FIT_PIXELS = 1_000_000      # full-resolution pixels sampled to fit the radiometric model
FIT_WINDOWS = 16
FIT_SIDE = 512             # the part of each sampled window read for the fit
UNITS = {"difference": "DN", "irmad": "0.1 sigma (IR-MAD)"}
# What the step adds to its own process and its children other than the workers while the workers
# run, MB, beside what the process holds as the step starts (the budget's worker choice counts
# it, :meth:`.memory.Budget.workers`): GDAL's block cache (128 MB), the writers, the passes' results
# and the threshold index's pieces (at most about levels.INDEX_PX px of F and D once), and the COG
# copy child of D beside them (about 180 MB). Measured on the 5 MP bench pair: the main process
# 270-410 MB in the passes from 250-320 at the start, the copy 165-190 MB. It scales with the
# raster (row blocks of it, the index's pieces, the copy of D): a map below GROWS_FULL_PX counts
# its share (a 0.5 Mpx map adds next to nothing, and counting 400 MB for it left one worker of two
# in a process that already held 430-560 MB).
GROWS_MB = 400
GROWS_FULL_PX = 100_000_000


def grows_mb(before_path: str | Path) -> float:
    """What detect adds to its process for the before DOM at ``before_path`` (:data:`GROWS_MB`
    scaled by its pixels up to :data:`GROWS_FULL_PX`); a file that cannot be opened counts
    nothing here (the step's own reading names it)."""
    try:
        with rasterio.open(before_path) as src:
            px = float(src.width) * float(src.height)
    except Exception:   # noqa: BLE001 - any unreadable input is reported by the step itself
        return 0.0
    return GROWS_MB * min(1.0, px / GROWS_FULL_PX)


def check_options(opts: ChangeOptions, bands: int | None = None, where: str | Path | None = None) -> None:
    """A clear error for an unknown method or weights that do not fit the bands."""
    if opts.method not in METHODS:
        raise ChangeDetectionError(f"unknown change method {opts.method!r} (choose from {', '.join(METHODS)})")
    if not 0.5 < opts.probability < 1.0:
        raise ChangeDetectionError(f"change probability must lie in (0.5, 1), not {opts.probability}")
    if not 1 <= opts.classes <= 250:
        raise ChangeDetectionError(f"the change map has 1 to 250 colour classes, not {opts.classes}")
    if not 0.0 < opts.hysteresis <= 1.0:
        raise ChangeDetectionError(f"hysteresis fraction must lie in (0, 1], not {opts.hysteresis}")
    if bands is not None and len(opts.weights) != bands:
        raise ChangeDetectionError(f"{len(opts.weights)} weights for {bands} bands", where)


def detect_changes(before_path: str | Path, after_path: str | Path, outdir: str | Path,
                   options: ChangeOptions | None = None, progress: Progress | None = None,
                   compute: Compute | None = None) -> ChangeResult:
    """Run change detection of two DOMs into ``outdir`` (magnitude, mask, colour, polygons, CSV);
    the shift field, the difference and the region passes are computed window by window (row
    block by row block) where ``compute`` says, on one set of workers for the whole step."""
    with hold(compute, grows_mb=grows_mb(before_path)):
        return _detect_changes(before_path, after_path, outdir, options, progress, compute)


def _detect_changes(before_path, after_path, outdir, options, progress, compute) -> ChangeResult:
    opts = options or ChangeOptions()
    progress = progress or Progress()
    check_options(opts)
    outdir = Path(outdir)
    with mk.open_dom(before_path) as bef, mk.open_dom(after_path) as aft:
        mk.check_dom_pair(bef, aft, before_path, after_path)
        check_options(opts, bef.count)
        require_free_space(outdir, detect_peak_bytes(bef.width, bef.height),
                           f"the change detection ({bef.width} x {bef.height} px)")
        outdir.mkdir(parents=True, exist_ok=True)
        gsd = abs(bef.transform.a)
        # add_alpha: the warped view carries the after DOM's nodata mask as its last band.
        vrt_args = dict(crs=bef.crs, transform=bef.transform, width=bef.width, height=bef.height,
                        resampling=Resampling.bilinear, add_alpha=True)
        M = None
        with warped_view(aft, vrt_args) as vrt0:
            _check_overlap(bef, aft, vrt0, after_path)
            if opts.coregister:
                progress.update(0.05, "co-registering the epochs")
                M, _, _ = estimate_coregistration(bef, vrt0, 4)
        shift = np.zeros(2)
        if M is not None:
            corr = rasterio.Affine(M[0, 0], M[0, 1], M[0, 2], M[1, 0], M[1, 1], M[1, 2])
            vrt_args["src_transform"] = corr @ aft.transform
            centre = bef.transform @ (bef.width / 2, bef.height / 2)
            moved = corr @ centre
            shift = np.array([(centre[0] - moved[0]) / gsd, (moved[1] - centre[1]) / gsd])
        ctx = DetectContext(str(before_path), str(after_path), vrt_args, opts)
        vrt = after_on_grid(aft, vrt_args)
        try:
            if opts.coregister and opts.local_coregister:
                progress.update(0.08, "local co-registration")
                wins = field_windows(bef.height, bef.width, opts.field_block)
                shifts = list(run_tasks(compute, field_window, ctx, [(w, opts.field_block, 8.0) for w in wins],
                                        progress, work_px=bef.width * bef.height))
                ctx = replace(ctx, field=assemble_field(bef.height, bef.width, opts.field_block, wins, shifts))
            resid = residual_misregistration(bef, vrt, field=ctx.field, block=opts.field_block)
            res = _detect(bef, vrt, outdir, ctx, progress, gsd, before_path, compute)
        finally:
            vrt.close()
            close_all()
    res.coreg_shift_px = (float(shift[0]), float(shift[1]))
    res.coreg_residual_px = resid
    return res


def _check_overlap(bef, aft, vrt0, after_path) -> None:
    from rasterio.warp import transform_bounds

    ab = transform_bounds(aft.crs, bef.crs, *aft.bounds)
    bb = bef.bounds
    small = (max(bef.height // 16, 1), max(bef.width // 16, 1))
    if ab[0] >= bb[2] or ab[2] <= bb[0] or ab[1] >= bb[3] or ab[3] <= bb[1] or not (
            vrt0.read_masks(1, out_shape=small) > 0).any():
        raise ChangeDetectionError("the two DOMs do not overlap", after_path)


def _windows(ds):
    for r in range(0, ds.height, WINDOW):
        for c in range(0, ds.width, WINDOW):
            yield Window(c, r, min(WINDOW, ds.width - c), min(WINDOW, ds.height - r))


def _fit_sample(ctx: DetectContext, wins: list[Window], compute: Compute | None, progress: Progress,
                work_px: int) -> tuple[np.ndarray, np.ndarray]:
    """Valid pixels of the centres of up to ``FIT_WINDOWS`` windows spread over the DOM, at full resolution and
    smoothed exactly as the difference sees them, at most ``FIT_PIXELS`` in all, for fitting the
    radiometric model (the windows read where ``compute`` says)."""
    picks = np.unique(np.linspace(0, len(wins) - 1, min(len(wins), FIT_WINDOWS)).round().astype(int))
    per_window = FIT_PIXELS // len(picks)
    items = []
    for k in picks:
        # The window's central FIT_SIDE x FIT_SIDE px: a quarter of its reading and warping for
        # a sample of a quarter of those pixels.
        w, h = min(int(wins[k].width), FIT_SIDE), min(int(wins[k].height), FIT_SIDE)
        c, r = int(wins[k].col_off) + (int(wins[k].width) - w) // 2, int(wins[k].row_off) + (int(wins[k].height) - h) // 2
        items.append(((c, r, w, h), per_window, int(k)))
    parts = list(run_tasks(compute, fit_window, ctx, items, progress, work_px=work_px))
    return np.concatenate([b for b, _ in parts], axis=1), np.concatenate([a for _, a in parts], axis=1)


def _detect(bef, vrt, outdir: Path, ctx: DetectContext, progress: Progress, gsd: float, before_path,
            compute: Compute | None) -> ChangeResult:
    names = RunFolder(outdir)
    opts = ctx.opts
    wins = list(_windows(bef))
    gains, mad = _radiometric_model(ctx, wins, compute, progress, bef, before_path)
    ctx = replace(ctx, gains=gains, mad=mad)
    # D and the state bits are read back by the region passes' row blocks, with a halo (the
    # first pass also marks the analysed pixels in the state): kept as raw pixels, neither
    # compressed on this thread nor decoded by the passes.
    raw = dict(width=bef.width, height=bef.height, crs=bef.crs, transform=bef.transform)
    # Stored as the after DOM is: JPEG stays JPEG, the rest lossless (RGB bytes written
    # straight into their COG as the windows come, the rest through a scratch GeoTIFF).
    spec = cog.dom_spec("jpeg" if cog.compression_of(ctx.after) == "jpeg" else "deflate")
    mag_spec = rasters.magnitude_spec(names, UNITS[opts.method], method=opts.method)
    # The thread pool last: its copies are waited for before the files they read go.
    with cog.RawScratch(names.change_magnitude, dtype="float32", nodata=-1.0, **raw) as mag, \
            cog.RawScratch(names.root / "change_state", dtype="uint8", **raw) as state, \
            CogSink(names.after_dom_coreg, bef.width, bef.height, vrt.count - 1, vrt.dtypes[0], bef.crs,
                    bef.transform, spec) as dom, \
            NodataOverviews(names.change_magnitude, bef.width, bef.height, bef.crs, bef.transform, -1.0,
                            cog.overview_factors(bef.width, bef.height, mag_spec.overview_count)) as d_overviews, \
            ThreadPoolExecutor(2) as bg:
        water = _difference_pass(ctx, wins, compute, progress, mag, d_overviews, state, dom)
        d_levels = d_overviews.finish(progress.check)
        # The windows' arrays are gone; what they took of the C heap goes back before the regions.
        release_heap()
        res = _regions_beside_cogs(names, bg, dom, mag, mag_spec, d_levels, state, water, opts, gsd, progress,
                                   before_path, compute)
    res.gains = gains.tolist()
    res.irmad = mad.summary() if mad is not None else None
    return res


def _radiometric_model(ctx: DetectContext, wins: list[Window], compute: Compute | None, progress: Progress, bef,
                       before_path) -> tuple[np.ndarray, IrMad | None]:
    """The per-band gains (the difference method with ``normalize``) or the IR-MAD model,
    fitted on a sample of the windows; unit gains and no model otherwise."""
    opts = ctx.opts
    gains = np.array([[1.0, 0.0]] * bef.count)
    mad: IrMad | None = None
    if opts.method == "irmad" or opts.normalize:
        # The paper's plain variant fits nothing: no sample is read for it.
        progress.update(0.09, f"fitting the radiometric model ({opts.method})")
        sb, sa = _fit_sample(ctx, wins, compute, progress, bef.width * bef.height)
        if sb.shape[1] == 0:
            raise ChangeDetectionError("no valid pixel in the common coverage", before_path)
        if opts.method == "irmad":
            mad = fit_irmad(sb, sa)
        else:
            gains = fit_gains(sb, sa)
    return gains, mad


def _difference_pass(ctx: DetectContext, wins: list[Window], compute: Compute | None, progress: Progress, mag,
                     d_overviews, state, dom) -> mk.WaterOverview | None:
    """D, the state bits and the co-registered after DOM window by window (D's overviews and
    the calm water's overview gathered as they come); D's statistics set. Returns the water
    overview (None without ``auto_water``)."""
    opts = ctx.opts
    items = [(int(w.col_off), int(w.row_off), int(w.width), int(w.height)) for w in wins]
    water = mk.WaterOverview(mag.height, mag.width) if opts.auto_water else None
    d_stats = []
    for k, r in enumerate(run_tasks(compute, difference_window, ctx, items, progress,
                                    work_px=mag.width * mag.height)):
        progress.update(0.1 + 0.5 * k / len(wins), f"difference window {k + 1}/{len(wins)}")
        mag.write(r.d, r.window[0], r.window[1])
        d_overviews.add(r.d, r.window[0], r.window[1])
        state.write(r.state, r.window[0], r.window[1])
        if water is not None:
            water.add(r.state, r.window[0], r.window[1])
        dom.write(np.moveaxis(r.after, 0, 2), r.after_valid, r.window[0], r.window[1])
        d_stats.append(r.d_stats)
    mag.close()
    count, total, total_sq, low, high = zip(*d_stats)
    mag.set_statistics(sum(count), sum(total), sum(total_sq), min(low), max(high))
    state.close()
    dom.close_blocks()
    return water


def _regions_beside_cogs(names: RunFolder, bg: ThreadPoolExecutor, dom, mag, mag_spec, d_levels, state,
                         water: mk.WaterOverview | None, opts: ChangeOptions, gsd: float, progress: Progress,
                         before_path, compute: Compute | None) -> ChangeResult:
    """The regions and their outputs, while D and the after DOM on the before DOM's grid (the
    co-registration applied once, final now) become COGs: the after DOM's overviews and layout
    at once on a thread of ``bg``, then D's copy by a low-priority child once that is done or the
    regions are (two copies beside the workers took the peak RSS from 1.7 to 2.1 GB); the
    workers exit when the regions are done."""
    progress.update(0.62, "writing the co-registered after DOM and D")
    regions_done, abort = threading.Event(), threading.Event()

    def check() -> None:
        progress.check()
        if abort.is_set():
            raise Cancelled()

    first = bg.submit(dom.finish, check, True)

    def copy_d() -> Path | None:
        while not (first.done() or regions_done.wait(0.2) or abort.is_set()):
            pass
        if abort.is_set():
            return None
        # The statistics are the step's own (RawScratch.set_statistics), not computed again.
        return cog.convert(mag.path, names.change_magnitude, replace(mag_spec, statistics=False), progress.check,
                           background=not regions_done.is_set(), overview_files=d_levels)

    cogs = [first, bg.submit(copy_d)]
    try:
        water_small, factor = ((water.cleaned(opts.water_min_area_m2, gsd), water.factor)
                               if water is not None else (None, 1))
        with rasterio.open(mag.path) as d:
            rctx = region_context(d, state.path, water_small, factor, opts.edge_px, exclude_bits(opts))
            res = _regions_and_outputs(names.root, d, rctx, opts, gsd, progress, before_path, compute)
        release(compute)
        regions_done.set()
    except BaseException:
        abort.set()
        wait(cogs)   # the scratch copies go only once their children are done with them
        raise
    finally:
        state.remove()
    progress.update(0.96, "finishing the co-registered after DOM and D", force=True)
    try:
        for f in cogs:
            f.result()
    except BaseException:
        abort.set()
        wait(cogs)
        raise
    return res


def _regions_and_outputs(outdir: Path, mag, ctx: rg.RegionContext, opts: ChangeOptions, gsd: float,
                         progress: Progress, source, compute: Compute | None) -> ChangeResult:
    """Histogram and threshold over the analysed pixels, then regions and outputs by row blocks
    (``ctx`` names D and the state raster and says what is analysed), and the threshold index
    the slider's figures are read from (:mod:`.levels`)."""
    edges = rg.hist_edges()
    # D's histogram whatever the threshold: the index's floor and a later "auto" are read off it.
    ctx = replace(ctx, histogram=True)
    hist, analysed = rg.threshold_histogram(ctx, compute, progress)
    if ctx.d_copy:
        ctx = replace(ctx, d_path=ctx.d_copy, d_copy=None)
    if analysed == 0:
        raise ChangeDetectionError("no valid pixel in the common coverage", source)
    # One weight per DOM band (checked by detect_changes): the chi-square degrees of freedom.
    thr, how = resolve(opts.threshold, opts.method, hist, edges, opts.k_sigma, opts.probability, len(opts.weights))
    low = thr * opts.hysteresis
    progress.update(0.65, f"threshold {thr:.1f} ({how}), regions grown to {low:.1f}")
    settings = lv.settings_of(opts, gsd)
    floor = lv.choose_floor(hist, thr, opts.hysteresis)
    ctx = replace(ctx, low=float(low), seed=float(thr), open_r=settings["open_r"], merge_r=settings["merge_r"],
                  floor=floor, floor_low=float(floor * opts.hysteresis), min_px=settings["min_px"])
    stats = rg.extract(ctx, compute, progress, settings["min_px"])
    release_heap()
    progress.update(0.82, "threshold index for the slider")
    started = time.perf_counter()
    index = lv.build(stats.pop("pieces"), stats["parts"], mag, hist, analysed, floor, float(thr), settings,
                     opts.method, started)
    index.save(RunFolder(outdir).change_levels)
    built = {"floor": index.floor, "pixels": int(index.meta["pixels"]), "pieces": len(index.pieces),
             "build_s": round(index.build_s, 3)}
    del index
    release_heap()
    log.info("threshold index: thresholds from %.2f answered from %d px in %d pieces, built in %.2f s",
             built["floor"], built["pixels"], built["pieces"], built["build_s"])

    def bounds_fn(h: np.ndarray) -> list[float]:
        return rg.class_bounds(h, low, opts.classes)

    bounds, geoms, changed = rg.write_outputs(ctx, stats, mag.crs, outdir, bounds_fn, palette, compute, progress)
    regions = _regions_from(stats, geoms, mag, thr)
    res = _written(outdir, regions, bounds, mag.crs, opts, thr, how, low, changed * gsd * gsd,
                   analysed * gsd * gsd, progress)
    res.index = built
    return res


def _written(outdir: Path, regions: list[Region], bounds: list[float], crs, opts: ChangeOptions, thr: float,
             how: str, low: float, changed_m2: float, analysed_m2: float, progress: Progress) -> ChangeResult:
    """The region list and legend written beside the rasters; the step's figures."""
    write_regions(outdir, regions, crs.to_epsg())
    write_legend(outdir, bounds, UNITS[opts.method], opts.method)
    progress.update(0.95, regions_message(len(regions)), force=True)
    return ChangeResult(float(thr), how, bounds, (0.0, 0.0), None, [], float(changed_m2), float(analysed_m2),
                        regions, method=opts.method, grow_threshold=float(low), unit=UNITS[opts.method])


def regions_message(n: int) -> str:
    """What a detection found, as its progress says it."""
    return f"{n} changed region{'' if n == 1 else 's'}"


def region_context(mag, state_path: Path, water_small: np.ndarray | None = None, factor: int = 1,
                   edge_px: int = 0, exclude: int = 0, d_copy: Path | None = None) -> rg.RegionContext:
    """The region tasks' shared context for D (open as ``mag``; ``d_copy``: a raw scratch the
    first pass copies it into) and its state raster."""
    packed = np.packbits(water_small.ravel()) if water_small is not None else None
    shape_ = water_small.shape if water_small is not None else (0, 0)
    return rg.RegionContext(str(mag.name), str(state_path), mag.width, mag.height, tuple(mag.transform)[:6],
                            edge_px, exclude, packed, shape_, factor, d_copy=str(d_copy) if d_copy else None)


def _regions_from(stats: dict, geoms: dict, ds, threshold: float) -> list[Region]:
    """Regions with their figures, most significant first (significance = area × mean D / threshold)."""
    wcrs = WorkingCRS(ds.crs.to_epsg() or 4326)
    half_px = 0.5 * abs(ds.transform.a)
    return shapes.order_regions([shapes.make_region(shapes.region_shape(geom, wcrs, half_px), stats["area_px"][rid],
                                            stats["dsum"][rid], stats["dmax"][rid], threshold)
                             for rid, geom in geoms.items()])


def run_options(names: RunFolder) -> ChangeOptions:
    """The detect options a run folder was made with (run.json), defaults where it has none."""
    known = ChangeOptions.__dataclass_fields__
    try:
        stored = names.load_run().get("parameters", {}).get("change", {}) if names.run_json.exists() else {}
    except WaterwayError:
        stored = {}
    kw = {k: v for k, v in (stored if isinstance(stored, dict) else {}).items() if k in known}
    if isinstance(kw.get("weights"), list):
        kw["weights"] = tuple(kw["weights"])
    try:
        return ChangeOptions(**kw)
    except TypeError:
        return ChangeOptions()


def apply_threshold(outdir: str | Path, threshold: float | str, options: ChangeOptions | None = None,
                    progress: Progress | None = None, compute: Compute | None = None,
                    index: lv.ThresholdIndex | None = None) -> ChangeResult:
    """Re-threshold an existing detect output without recomputing D: new mask, colours, regions
    and polygons. Used when the inspector moves the threshold. Read from the run's threshold
    index (``index``, else the run folder's) when it answers the threshold, else by the row block
    passes over D (which build the index again, from a floor at or below the new threshold)."""
    names = RunFolder(outdir)
    progress = progress or Progress()
    opts = replace(options or run_options(names), threshold=threshold)
    check_options(opts)
    index = index or load_index(names)
    if index is not None:
        res = _from_index(names, index, opts, progress)
        if res is not None:
            _record(names, res)
            return res
    with hold(compute):
        res = _apply_threshold(names, opts, progress, compute)
    _record(names, res)
    return res


def load_index(names: RunFolder) -> lv.ThresholdIndex | None:
    """The run folder's threshold index, if it has one."""
    return lv.ThresholdIndex.load(names.change_levels) if names.change_levels.exists() else None


def threshold_of(index: lv.ThresholdIndex, opts: ChangeOptions) -> tuple[float, str]:
    """The threshold ``opts`` asks for (a value, or a method's, from D's histogram in the index)."""
    return resolve(opts.threshold, index.meta["method"], index.hist, rg.hist_edges(), opts.k_sigma,
                   opts.probability, len(opts.weights))


def _from_index(names: RunFolder, index: lv.ThresholdIndex, opts: ChangeOptions,
                progress: Progress) -> ChangeResult | None:
    """The re-threshold read from the index: None when it does not answer this threshold or was
    built for another rule of the regions."""
    opts = replace(opts, method=index.meta["method"])
    gsd = abs(index.meta["transform"][0])
    thr, how = threshold_of(index, opts)
    if not (index.covers(thr) and index.holds_for(opts, gsd)):
        return None
    m = index.meta
    # What the passes over D would need (their scratch included): the same check as theirs.
    require_free_space(names.root, rethreshold_peak_bytes(m["width"], m["height"]),
                       f"the new threshold ({m['width']} x {m['height']} px)")
    progress.update(0.2, f"threshold {thr:.1f} ({how}) from the threshold index")
    fig, level = index.figures(thr)
    crs = lv.crs_of(index)
    outs = index.block_outputs(level, fig.class_bounds)
    _, changed = rg.write_rasters(names.root, m["width"], m["height"], crs, tuple(m["transform"]),
                                  palette(len(fig.class_bounds) - 1), outs, len(index.blocks), progress)
    return _written(names.root, fig.regions, fig.class_bounds, crs, opts, thr, how, fig.grow_threshold,
                    changed * gsd * gsd, fig.common_area_m2, progress)


def _record(names: RunFolder, res: ChangeResult) -> None:
    """Keep the run's figures in step with the outputs (the report reads them)."""
    if not names.run_json.exists():
        return
    doc = names.load_run()
    doc.setdefault("figures", {}).update({
        "threshold": res.threshold, "threshold_method": res.threshold_method,
        "grow_threshold": res.grow_threshold, "regions": len(res.regions),
        "changed_area_m2": res.changed_area_m2, "class_bounds": res.class_bounds})
    doc.setdefault("parameters", {}).setdefault("change", {})["threshold"] = res.threshold
    names.save_run(doc)


def _apply_threshold(names: RunFolder, opts: ChangeOptions, progress: Progress, compute) -> ChangeResult:
    with contextlib.ExitStack() as scratch:
        # Read off the mask being replaced, closed again before its new version is renamed onto it.
        with mk.open_raster(names.change_mask) as old:
            size, crs, transform = (old.width, old.height), old.crs, old.transform
            require_free_space(names.root, rethreshold_peak_bytes(*size),
                               f"the new threshold ({size[0]} x {size[1]} px)")
            analysed = scratch.enter_context(cog.RawScratch(names.root / "analysed", *size, "uint8", crs, transform))
            for _, win in old.block_windows(1):
                analysed.write(((old.read(1, window=win) != 255) * mk.STATE_VALID).astype(np.uint8),
                               int(win.col_off), int(win.row_off))
        analysed.close()
        # D's COG is decoded once, by the first pass, into a raw copy the other two read.
        with mk.open_raster(names.change_magnitude) as mag, \
                cog.RawScratch(names.change_magnitude, *size, "float32", crs, transform, -1.0) as d_copy:
            d_copy.close()
            opts = replace(opts, method=mag.tags().get("method", opts.method))
            return _regions_and_outputs(names.root, mag, region_context(mag, analysed.path, d_copy=d_copy.path),
                                        opts, abs(mag.transform.a), progress, names.change_mask, compute)
