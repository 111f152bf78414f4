"""The threshold slider on a large detection (default 11314 x 11314 px, 128 Mpx): the exact
figures per slider move read from the threshold index, the release's deliverables (mask, colour
COG, polygons, CSV, GeoJSON) written from it, against the re-threshold of the previous version
(git revision BASE, in a child process on the same run folder) and the passes over D this
version makes below the index's floor.
Usage: python bench/threshold_slider.py [SIZE] [--base REV] [--moves N]
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np
import rasterio
from rasterio.transform import from_origin
from rasterio.windows import Window

sys.path.insert(0, str(Path(__file__).parent))

from rss import PeakRss  # noqa: E402
from scratch import scratch_dir  # noqa: E402

from waterway_gui.core.actions import rethreshold  # noqa: E402
from waterway_gui.core.change import ChangeOptions  # noqa: E402
from waterway_gui.core.change.detect import load_index  # noqa: E402
from waterway_gui.core.compute import bound_gdal_cache  # noqa: E402
from waterway_gui.core.runfolder import RunFolder  # noqa: E402

BAND = 1024
GSD = 0.1
OPTS = ChangeOptions(method="difference")


def make_run(folder: Path, size: int) -> Path:
    """A run folder with a simulated D (a smooth textured background around 6 DN, about 400
    changes of 15-90 DN and 1-30 m across, per 128 Mpx, quantised as detect quantises D) and its mask (a
    strip along the edges not analysed)."""
    rng = np.random.default_rng(0)
    run = folder / "run"
    run.mkdir()
    prof = dict(driver="GTiff", width=size, height=size, count=1, crs="EPSG:32650",
                transform=from_origin(600000, 3300000, GSD, GSD), tiled=True, blockxsize=512, blockysize=512)
    n = max(int(400 * (size / 11314) ** 2), 10)
    cy, cx = rng.uniform(0, size, n), rng.uniform(0, size, n)
    ry, rx = np.exp(rng.uniform(np.log(5), np.log(150), n)), np.exp(rng.uniform(np.log(5), np.log(150), n))
    dv = rng.uniform(15, 90, n)
    edge = size // 40
    with rasterio.open(run / "change_magnitude.tif", "w", dtype="float32", nodata=-1.0, compress="deflate",
                       predictor=3, **prof) as dd, \
            rasterio.open(run / "change_mask.tif", "w", dtype="uint8", nodata=255, compress="deflate", **prof) as mm:
        dd.update_tags(method="difference", unit="DN")
        for r in range(0, size, BAND):
            h = min(BAND, size - r)
            small = rng.gamma(2.0, 3.0, (h // 16 + 2, size // 16 + 2)).astype(np.float32)
            d = cv2.resize(small, (size + 32, h + 32), interpolation=cv2.INTER_CUBIC)[:h, :size]
            d += rng.gamma(1.5, 1.5, d.shape).astype(np.float32)
            yy, xx = np.mgrid[r:r + h, 0:size]
            for k in np.flatnonzero((cy + ry > r) & (cy - ry < r + h)):
                c0, c1 = int(max(cx[k] - rx[k], 0)), int(min(cx[k] + rx[k] + 1, size))
                sub = ((yy[:, c0:c1] - cy[k]) / ry[k]) ** 2 + ((xx[:, c0:c1] - cx[k]) / rx[k]) ** 2 < 1
                d[:, c0:c1][sub] += dv[k]
            d = np.clip(np.rint(np.maximum(d, 0) * 128) / 128, 0, 255).astype(np.float32)
            valid = np.ones(d.shape, bool)
            valid[:, :edge] = valid[:, -edge:] = False
            if r < edge:
                valid[:edge - r] = False
            if r + h > size - edge:
                valid[size - edge - r:] = False
            d[~valid] = -1.0
            win = Window(0, r, size, h)
            dd.write(d, 1, window=win)
            mm.write(np.where(valid, 0, 255).astype(np.uint8), 1, window=win)
    return run


def baseline(run: Path, rev: str, t: float) -> dict | None:
    """The previous version's re-threshold of a copy of ``run`` at ``t``, in a child process
    (its imports not counted)."""
    repo = Path(__file__).resolve().parents[1]
    src = Path(tempfile.mkdtemp(prefix="waterway_base_"))
    try:
        subprocess.run(f"git -C {repo} archive {rev} waterway_gui | tar -x -C {src}", shell=True, check=True)
    except subprocess.CalledProcessError:
        return None
    copy = run.parent / "base_run"
    shutil.rmtree(copy, ignore_errors=True)
    copy.mkdir()
    for name in ("change_magnitude.tif", "change_mask.tif"):
        os.link(run / name, copy / name)
    code = (f"import sys, time, json; sys.path.insert(0, {str(src)!r});"
            "from waterway_gui.core.compute import bound_gdal_cache; bound_gdal_cache();"
            "from waterway_gui.core.actions import rethreshold; from waterway_gui.core.change import ChangeOptions;"
            f"t0 = time.perf_counter(); r = rethreshold({str(copy)!r}, {t!r}, ChangeOptions(method='difference'));"
            "print(json.dumps({'s': time.perf_counter() - t0, 'area': r.changed_area_m2, 'regions': len(r.regions)}))")
    try:
        out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
        return json.loads(out.stdout.strip().splitlines()[-1])
    except (subprocess.CalledProcessError, ValueError, IndexError) as e:
        print("baseline failed:", getattr(e, "stderr", e))
        return None
    finally:
        shutil.rmtree(src, ignore_errors=True)
        shutil.rmtree(copy, ignore_errors=True)


def moves(index, thr: float, n: int) -> dict[bool, float]:
    """The slider's moves timed on ``index``: a walk without and with the region table, the
    application's sequence (figures, then the table) on another walk, and jumps anywhere; the
    walk's medians."""
    if hasattr(index, "warm"):
        t0 = time.perf_counter()
        index.warm(thr)
        print(f"index warmed at the run's threshold (what opening the run does on a thread): "
              f"{time.perf_counter() - t0:.2f} s")

    def timed(values, regions, what):
        times, counts = [], []
        for t in values:
            t0 = time.perf_counter()
            fig, _ = index.figures(float(t), regions)
            times.append(time.perf_counter() - t0)
            counts.append(fig.count)
        times = np.array(times)
        print(f"{what} ({len(values)}, {min(counts)}-{max(counts)} regions): median {1000 * np.median(times):.0f} ms, "
              f"p90 {1000 * np.percentile(times, 90):.0f} ms, max {1000 * times.max():.0f} ms", flush=True)
        return times

    rng = np.random.default_rng(1)
    lo = max(index.floor, 0.5 * thr)
    walk = np.round(np.clip(thr + np.cumsum(rng.choice([-0.5, -0.2, -0.1, 0.1, 0.2, 0.5], n)), lo,
                            2.5 * thr), 1)
    span = f"moves of 0.1-0.5 DN from {thr:.1f}, {walk.min():.1f}-{walk.max():.1f}"
    medians = {False: float(np.median(timed(walk, False, f"figures per slider move, changed area, region count "
                                                          f"and legend ({span})"))),
               True: float(np.median(timed(walk, True, f"figures per slider move, and the region table ({span})")))}
    # A move as the application makes it: the figures, then the region table of the same value
    # (another walk: values the table has not been asked at before).
    rng = np.random.default_rng(2)
    walk2 = np.round(np.clip(thr + np.cumsum(rng.choice([-0.5, -0.2, -0.1, 0.1, 0.2, 0.5], n)), lo,
                             2.5 * thr), 1)
    both = []
    for t in walk2:
        t0 = time.perf_counter()
        index.figures(float(t), False)
        index.figures(float(t), True)
        both.append(time.perf_counter() - t0)
    both = np.array(both)
    print(f"a move as the application makes it, figures then the region table ({len(walk2)} moves, "
          f"{walk2.min():.1f}-{walk2.max():.1f}): median {1000 * np.median(both):.0f} ms, "
          f"p90 {1000 * np.percentile(both, 90):.0f} ms, max {1000 * both.max():.0f} ms", flush=True)
    jumps = np.round(np.random.default_rng(3).uniform(lo, 2.5 * thr, 20), 1)
    timed(jumps, True, f"jumps anywhere in {lo:.1f}-{2.5 * thr:.1f} with the region table (most regions traced again)")
    return medians


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("size", nargs="?", type=int, default=11314)
    ap.add_argument("--base", default="c091dd7", help="git revision of the previous version's re-threshold")
    ap.add_argument("--moves", type=int, default=40)
    args = ap.parse_args()
    bound_gdal_cache()
    folder = scratch_dir()
    t0 = time.perf_counter()
    run = make_run(folder, args.size)
    print(f"simulated D: {args.size} x {args.size} px ({args.size ** 2 / 1e6:.0f} Mpx) in {time.perf_counter() - t0:.1f} s")
    names = RunFolder(run)

    with PeakRss() as rss:
        t0 = time.perf_counter()
        res = rethreshold(run, "auto", OPTS)
        full_s = time.perf_counter() - t0
    thr = res.threshold
    index = load_index(names)
    m = index.meta
    print(f"auto threshold {thr:.2f} ({res.threshold_method}): {len(res.regions)} regions, "
          f"{res.changed_area_m2:.1f} m2")
    print(f"first re-threshold, by passes over D (D's COG decoded cold, worker processes started; builds the "
          f"index): {full_s:.2f} s, peak RSS of the process tree {rss.mb:.0f} MB")
    print(f"threshold index: floor {index.floor:.2f}, {m['pixels'] / 1e6:.2f} Mpx in {len(index.pieces)} pieces "
          f"({names.change_levels.stat().st_size / 1e6:.0f} MB on disk), built in {res.index['build_s']:.2f} s "
          "(pieces and join; the grey clean-up replaces the binary one in the labelling pass)")
    t0 = time.perf_counter()
    index = load_index(names)
    print(f"index loaded in {time.perf_counter() - t0:.2f} s")

    medians = moves(index, thr, args.moves)
    t = float(np.round(thr + 2.3, 1))
    fast_t = []
    for k in range(2):
        t0 = time.perf_counter()
        fast = rethreshold(run, t + 0.1 * k, OPTS, index=index)
        fast_t.append(time.perf_counter() - t0)
    t0 = time.perf_counter()
    fresh = rethreshold(run, t, OPTS)
    fresh_s = time.perf_counter() - t0
    print(f"release to deliverables from the index (mask and colour COGs, polygons, CSV, GeoJSON, review fields): "
          f"{fast_t[0]:.2f} s (index in memory), {fresh_s:.2f} s (index read from the run folder); "
          f"{len(fast.regions)} regions")
    names.change_levels.unlink()
    t0 = time.perf_counter()
    slow = rethreshold(run, t, OPTS)
    slow_s = time.perf_counter() - t0
    same = (slow.changed_area_m2 == fresh.changed_area_m2 and len(slow.regions) == len(fresh.regions)
            and all(a.area_m2 == b.area_m2 and a.mean_d == b.mean_d for a, b in zip(slow.regions, fresh.regions)))
    print(f"the same threshold by passes over D (this version below the index's floor, the index built again): "
          f"{slow_s:.2f} s; figures and regions equal: {same}")
    base = baseline(run, args.base, t)
    if base is not None:
        print(f"previous version's re-threshold ({args.base}): {base['s']:.2f} s, {base['regions']} regions, "
              f"{base['area']:.1f} m2 (equal: {base['regions'] == len(fresh.regions) and abs(base['area'] - fresh.changed_area_m2) < 1e-6})")
        print(f"ratio to it: figures per move x{base['s'] / medians[False]:.0f} faster "
              f"(x{base['s'] / medians[True]:.0f} with the region table), deliverables x{base['s'] / fresh_s:.1f} "
              f"faster; passes over D x{slow_s / base['s']:.2f} its time (the index built in them)")


if __name__ == "__main__":
    main()
