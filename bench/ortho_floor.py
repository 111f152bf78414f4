"""The orthophoto step against its floor, in one process: two epochs of 5 MP frames with their
true POS into two DOMs on one grid, as the pipeline's DOM step builds them, against the least
any implementation must do: decode each JPEG once and warp it once onto the grid (timed in two
single-threaded worker processes, as the step's, and counted as if spread perfectly over them),
and write each DOM once as a tiled DEFLATE GeoTIFF with overviews, at the DOM's DEFLATE level
(GDAL compressing on every core).

Usage: python bench/ortho_floor.py [--mp 5] [--strips 5] [--frames 7] [--workers N]
       [--scheduler ADDRESS] [--cache DIR]
Prints seconds per part, frames per second, the floor ratio and the peak RSS of this process.
"""

from __future__ import annotations

import argparse
import multiprocessing
import sys
import time
from pathlib import Path

import cv2
import numpy as np
import rasterio
from rasterio.windows import Window
from shapely.ops import unary_union

sys.path.insert(0, str(Path(__file__).parent))

from bigframes import big_survey  # noqa: E402
from rss import PeakRss  # noqa: E402
from scratch import scratch_dir  # noqa: E402

from waterway_gui.core.compute import Compute, single_threaded  # noqa: E402
from waterway_gui.core.georef.blocks import make_ground  # noqa: E402
from waterway_gui.core.georef.footprint import default_gsd, footprint  # noqa: E402
from waterway_gui.core.ortho import cog  # noqa: E402
from waterway_gui.core.ortho.mosaic import MosaicOptions, survey_mosaics  # noqa: E402
from waterway_gui.core.ortho.rectify import Grid, warp_frame  # noqa: E402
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


def floor(surveys, grid: Grid, out: Path, workers: int = 2) -> dict[str, float]:
    """Decode + warp each frame once into a canvas (``workers`` single-threaded processes, as
    the product's, so the floor uses the cores the step does), then write it once."""
    from concurrent.futures import ProcessPoolExecutor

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


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--mp", type=float, default=5.0)
    ap.add_argument("--strips", type=int, default=5)
    ap.add_argument("--frames", type=int, default=7)
    ap.add_argument("--workers", type=int, default=None)
    ap.add_argument("--scheduler", default=None)
    ap.add_argument("--cache", default="/tmp/waterway_bench_5mp", help="folder for the survey (kept, reused)")
    ap.add_argument("--no-floor", action="store_true")
    a = ap.parse_args()
    root = Path(a.cache)
    surveys = load(big_survey(root / f"survey_{a.mp:g}mp_{a.strips}x{a.frames}", a.mp, a.strips, a.frames))
    grid = common_grid(surveys)
    s0 = surveys["before"][0]
    n = sum(len(s.exposures) for s, _, _ in surveys.values())
    out = scratch_dir(root)
    print(f"{n} frames of {s0.camera.width}x{s0.camera.height} ({s0.camera.width * s0.camera.height / 1e6:.1f} MP) "
          f"-> two DOMs of {grid.width}x{grid.height} at {grid.gsd * 100:.2f} cm")
    compute = Compute(a.scheduler, a.workers)
    with PeakRss() as peak:
        t0 = time.perf_counter()
        parts = build(surveys, grid, out, compute)
        total = time.perf_counter() - t0
    print(f"DOM step ({compute.describe()}): {total:.1f} s, {n / total:.2f} frames/s; parts (summed over "
          "workers): " + ", ".join(f"{k} {v:.1f}" for k, v in parts.items() if k != "total"))
    print(f"peak RSS {peak.mb:.0f} MB (this process and its workers; {peak.base_mb:.0f} MB before the step)")
    if a.no_floor:
        return
    workers = a.workers or 2
    ft = floor(surveys, grid, out, workers)
    ftotal = ft["floor"]
    print(f"floor: {ftotal:.1f} s = (decode {ft['decode']:.1f} + warp {ft['warp']:.1f} summed) / {workers} workers + write "
          f"{ft['write']:.1f} (measured with its canvas: decode + warp {ft['decode+warp wall']:.1f} s wall)")
    print(f"ratio DOM step / floor: {total / ftotal:.2f}x")


if __name__ == "__main__":
    main()
