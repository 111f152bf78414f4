"""The floors the benches measure the product's steps against (the least any implementation
must do), and the surveys and DOMs they share: the orthophoto step's (decode and warp each frame
once, write each DOM once; ``bench/ortho_floor.py``) and the detect step's (read both DOMs, D,
write D once, and that pass writing the deliverables too; ``bench/detect_floor.py``);
``bench/whole_run.py`` and ``bench/disk_peak.py`` use them as well."""

from __future__ import annotations

import multiprocessing
import sys
import time
from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor
from pathlib import Path

import cv2
import numpy as np
import rasterio
from rasterio.windows import Window
from shapely.ops import unary_union

sys.path.insert(0, str(Path(__file__).parent))

from bigframes import big_survey  # noqa: E402

from waterway_gui.core.change import ChangeOptions, rasters  # noqa: E402
from waterway_gui.core.change.methods import quantize  # noqa: E402
from waterway_gui.core.compute import Compute, single_threaded  # noqa: E402
from waterway_gui.core.georef.blocks import make_ground  # noqa: E402
from waterway_gui.core.georef.footprint import default_gsd, footprint  # noqa: E402
from waterway_gui.core.ortho import cog  # noqa: E402
from waterway_gui.core.ortho.mosaic import MosaicOptions, survey_mosaics  # noqa: E402
from waterway_gui.core.ortho.rectify import Grid, warp_frame  # noqa: E402
from waterway_gui.core.runfolder import RunFolder  # noqa: E402
from waterway_gui.core.sim.evaluate import survey_with_true_pos  # noqa: E402
from waterway_gui.core.survey.reader import read_survey  # noqa: E402


def _decode_warp(item) -> tuple[tuple[int, int, int, int] | None, np.ndarray | None, np.ndarray | None, float, float]:
    """One frame decoded and warped onto the grid (a worker's task): window, pixels, validity
    and the seconds of each."""
    path, pose, camera, ground, grid = item
    t0 = time.perf_counter()
    img = cv2.cvtColor(cv2.imread(str(path), cv2.IMREAD_COLOR), cv2.COLOR_BGR2RGB)
    t1 = time.perf_counter()
    win = grid.window_of(footprint(pose, camera, ground).bounds)
    if win is None:
        return None, None, None, t1 - t0, 0.0
    pix, valid = warp_frame(img, pose, camera, ground, grid, win)
    return win, pix.astype(np.uint8), valid, t1 - t0, time.perf_counter() - t1


def ortho_floor(surveys: dict, grid: Grid, out: Path, workers: int = 2) -> dict[str, float]:
    """Decode + warp each frame once into a canvas (``workers`` single-threaded processes, as
    the product's, so the floor uses the cores the step does), then write it once."""
    t = {"decode": 0.0, "warp": 0.0, "decode+warp wall": 0.0, "write": 0.0}
    ctx = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(workers, mp_context=ctx, initializer=single_threaded) as pool:
        list(pool.map(int, range(workers)))           # started before the clock: the step's are too
        for name, (s, poses, ground) in surveys.items():
            canvas = np.zeros((3, grid.height, grid.width), np.uint8)
            t0 = time.perf_counter()
            items = [(x.path, pose, s.camera, ground, grid) for x, pose in zip(s.exposures, poses)]
            for win, pix, valid, td, tw in pool.map(_decode_warp, items):
                t["decode"] += td
                t["warp"] += tw
                if win is not None:
                    c0, r0, w, h = win
                    sub = canvas[:, r0:r0 + h, c0:c0 + w]
                    sub[:, valid] = np.moveaxis(pix, 2, 0)[:, valid]
            t["decode+warp wall"] += time.perf_counter() - t0
            t0 = time.perf_counter()
            prof = dict(driver="GTiff", width=grid.width, height=grid.height, count=3, dtype="uint8",
                        crs=f"EPSG:{grid.epsg}", transform=grid.transform, tiled=True, blockxsize=512,
                        blockysize=512, compress="deflate", predictor=2, zlevel=cog.DOM_LEVEL, photometric="RGB",
                        BIGTIFF="IF_SAFER", num_threads="ALL_CPUS")
            with rasterio.Env(GDAL_NUM_THREADS="ALL_CPUS"), rasterio.open(out / f"floor_{name}.tif", "w", **prof) as dst:
                for r in range(0, grid.height, 2048):
                    h = min(2048, grid.height - r)
                    dst.write(canvas[:, r:r + h], window=Window(0, r, grid.width, h))
                levels = [f for f in (2, 4, 8, 16, 32) if max(grid.width, grid.height) / f >= 64]
                dst.build_overviews(levels, rasterio.enums.Resampling.average)
            t["write"] += time.perf_counter() - t0
            del canvas
    # The floor itself: the decoding and warping spread perfectly over the workers, then the
    # writes (the canvas's assembly here, one core, is this measurement's cost, not a floor's).
    t["floor"] = (t["decode"] + t["warp"]) / workers + t["write"]
    return t


def load(folder: Path) -> dict:
    """Both epochs of a survey with their true POS: (survey, poses, ground) by epoch."""
    surveys = {}
    for name in ("before", "after"):
        s = survey_with_true_pos(read_survey(folder / name), folder / "truth" / f"{name}_poses.json")
        poses = s.poses()
        surveys[name] = (s, poses, make_ground(s, None, None, poses))
    return surveys


def common_grid(surveys: dict) -> Grid:
    """One grid for both epochs at the before flight's native GSD, as the pipeline makes it."""
    s0, p0, g0 = surveys["before"]
    fps = [footprint(p, s.camera, g) for s, ps, g in surveys.values() for p in ps]
    return Grid.from_bounds(s0.crs.epsg, unary_union(fps).bounds, default_gsd(p0, s0.camera, g0))


def build(surveys: dict, grid: Grid, out: Path, compute: Compute | None = None) -> dict[str, float]:
    """The DOMs of both epochs into ``out``, as the pipeline's DOM step makes them
    (``survey_mosaics``: each DOM but the last copied into its COG while the next is composed);
    the parts' seconds summed over the epochs ("overviews": the copies on the critical path,
    "copy_wait": waiting for the others)."""
    jobs = {name: dict(survey=s, poses=poses, ground=ground, out=out / f"dom_{name}.tif",
                       options=MosaicOptions(gsd=grid.gsd), grid=grid, compute=compute)
            for name, (s, poses, ground) in surveys.items()}
    parts: dict[str, float] = {}
    for res in survey_mosaics(jobs).values():
        for k, v in res.timings.items():
            if k not in ("seconds", "copy"):
                parts[k] = parts.get(k, 0.0) + v
    return parts


def build_doms(cache: Path, mp: float = 5.0, strips: int = 5, frames: int = 7) -> tuple[Path, Path]:
    """The before and after DOMs of the benchmark survey, made once into ``cache``."""
    out = cache / f"doms_{mp:g}mp_{strips}x{frames}"
    paths = out / "dom_before.tif", out / "dom_after.tif"
    if not all(p.exists() for p in paths):
        surveys = load(big_survey(cache / f"survey_{mp:g}mp_{strips}x{frames}", mp, strips, frames))
        out.mkdir(parents=True, exist_ok=True)
        build(surveys, common_grid(surveys), out)
    return paths


def detect_floor(before: Path, after: Path, out: Path) -> float:
    """Read both DOMs once, compute D and write it once as the step stores it (seconds)."""
    t0 = time.perf_counter()
    w = np.array(ChangeOptions().weights, np.float32)[:, None, None]
    with rasterio.Env(GDAL_NUM_THREADS="ALL_CPUS"), rasterio.open(before) as b, rasterio.open(after) as a:
        prof = dict(driver="GTiff", width=b.width, height=b.height, count=1, dtype="float32", crs=b.crs,
                    transform=b.transform, tiled=True, blockxsize=512, blockysize=512, compress="lerc",
                    max_z_error=rasters.MAGNITUDE_MAX_ERROR, num_threads="ALL_CPUS", BIGTIFF="IF_SAFER")
        with rasterio.open(out, "w", **prof) as dst:
            for r in range(0, b.height, 1024):
                win = Window(0, r, b.width, min(1024, b.height - r))
                x = b.read(window=win).astype(np.float32)
                y = a.read(window=win).astype(np.float32)
                dst.write(quantize(np.sqrt((w * (y - x) ** 2).sum(axis=0))), 1, window=win)
    return time.perf_counter() - t0


def detect_floor_deliverables(before: Path, after: Path, out: Path, step_run: Path) -> float:
    """The floor's pass writing also the after DOM (RGB and mask) and, as scratch rasters, the
    mask and classes the step delivered in ``step_run`` (the same pixels, so that they compress
    as the step's do: a threshold of the floor's unsmoothed D is speckle that DEFLATE takes
    several times longer over), then the four COGs of the step (seconds)."""
    t0 = time.perf_counter()
    run, step = RunFolder(out), RunFolder(step_run)
    out.mkdir(parents=True, exist_ok=True)
    w = np.array(ChangeOptions().weights, np.float32)[:, None, None]
    with rasterio.Env(GDAL_NUM_THREADS="ALL_CPUS", GDAL_TIFF_INTERNAL_MASK=True), \
            rasterio.open(before) as b, rasterio.open(after) as a, \
            rasterio.open(step.change_mask) as step_mask, rasterio.open(step.change_color) as step_classes, \
            cog.scratch_path(run.after_dom_coreg) as tmp_dom, cog.scratch_path(run.change_magnitude) as tmp_d:
        prof = dict(driver="GTiff", width=b.width, height=b.height, crs=b.crs, transform=b.transform, tiled=True,
                    blockxsize=256, blockysize=256, BIGTIFF="IF_SAFER", **cog.SCRATCH)
        with rasterio.open(tmp_d, "w", count=1, dtype="float32", nodata=-1.0, **prof) as dd, \
                rasterio.open(tmp_dom, "w", count=3, dtype="uint8", photometric="RGB", **prof) as dom, \
                rasterio.open(run.change_mask, "w", count=1, dtype="uint8", nodata=255, **prof) as mask, \
                rasterio.open(run.change_color, "w", count=1, dtype="uint8", nodata=0, **prof) as classes:
            classes.write_colormap(1, step_classes.colormap(1))
            for r in range(0, b.height, 1024):
                win = Window(0, r, b.width, min(1024, b.height - r))
                x, y = b.read(window=win), a.read(window=win)
                ok = (b.read_masks(1, window=win) > 0) & (a.read_masks(1, window=win) > 0)
                d = quantize(np.sqrt((w * (y.astype(np.float32) - x) ** 2).sum(axis=0)))
                d[~ok] = -1.0
                dd.write(d, 1, window=win)
                dom.write(y, window=win)
                dom.write_mask((ok * 255).astype(np.uint8), window=win)
                mask.write(step_mask.read(1, window=win), 1, window=win)
                classes.write(step_classes.read(1, window=win), 1, window=win)
        with ThreadPoolExecutor(2) as pool:
            jobs = [pool.submit(cog.convert, tmp_dom, run.after_dom_coreg,
                                cog.dom_spec(), None, True, True),
                    pool.submit(cog.convert, tmp_d, run.change_magnitude, rasters.magnitude_spec(run, "DN"), None, False,
                                True)]
            for j in jobs:
                j.result()
        rasters.finalize_change_rasters(run)
    return time.perf_counter() - t0
