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
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))

from bigframes import big_survey  # noqa: E402
from floors import build, common_grid, load, ortho_floor  # noqa: E402
from rss import PeakRss  # noqa: E402
from scratch import scratch_dir  # noqa: E402

from waterway_gui.core.compute import Compute  # noqa: E402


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
    ft = ortho_floor(surveys, grid, out, workers)
    ftotal = ft["floor"]
    print(f"floor: {ftotal:.1f} s = (decode {ft['decode']:.1f} + warp {ft['warp']:.1f} summed) / {workers} workers + write "
          f"{ft['write']:.1f} (measured with its canvas: decode + warp {ft['decode+warp wall']:.1f} s wall)")
    print(f"ratio DOM step / floor: {total / ftotal:.2f}x")


if __name__ == "__main__":
    main()
