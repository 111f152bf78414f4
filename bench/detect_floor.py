"""The detect step against its floor, in one process: two DOMs (by default the 5 MP pair that
bench/ortho_floor.py builds) through ``actions.detect`` (co-registration, difference, threshold,
regions, every deliverable as a COG), against the least any implementation must do: read both
DOMs once, compute the paper's D = sqrt(sum w_i (I2_i - I1_i)^2) and write D once as a tiled
GeoTIFF stored as the step delivers it (on D's quantum, LERC; GDAL compressing on every core).

A second floor adds what the deliverables issue (#18) asks the step to write: the same pass also
writes the after DOM on the before grid and the step's own mask and classes (their pixels read
from its outputs), and the four are then made the step's COGs as the step makes them (the after DOM and D copied
from scratch rasters in children side by side, the mask and classes converted in place); it
leaves out co-registration, the radiometric model, the state bits and the regions.

Usage: python bench/detect_floor.py [--before B.tif --after A.tif] [--workers N] [--scheduler ADDR]
       [--cache DIR]
Prints seconds per part of the step (from its progress messages), the floor ratio, the peak RSS
of this process and its children (sampled every 0.25 s), and the time of a re-threshold (the
inspector's slider) at a value of D and at the automatic threshold.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import rasterio

sys.path.insert(0, str(Path(__file__).parent))

from floors import build_doms, detect_floor, detect_floor_deliverables  # noqa: E402
from rss import PeakRss, tree_cpu_s  # noqa: E402
from scratch import scratch_dir  # noqa: E402

from waterway_gui.core.actions import detect, rethreshold  # noqa: E402
from waterway_gui.core.change import ChangeOptions  # noqa: E402
from waterway_gui.core.compute import Compute  # noqa: E402
from waterway_gui.core.progress import Progress  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--before")
    ap.add_argument("--after")
    ap.add_argument("--workers", type=int, default=None)
    ap.add_argument("--scheduler", default=None)
    ap.add_argument("--cache", default="/tmp/waterway_bench_5mp")
    a = ap.parse_args()
    if a.before and a.after:
        before, after = Path(a.before), Path(a.after)
    else:
        before, after = build_doms(Path(a.cache))
    out = scratch_dir(before.parent)
    with rasterio.open(before) as ds:
        print(f"DOM pair {ds.width}x{ds.height} ({ds.width * ds.height / 1e6:.0f} Mpx)")
    parts: dict[str, float] = {}
    last = [time.perf_counter(), "start"]

    def cb(step: str, fraction: float, message: str) -> None:
        now = time.perf_counter()
        parts[last[1]] = parts.get(last[1], 0.0) + now - last[0]
        last[0], last[1] = now, " ".join(w for w in message.split()[:4] if not w[0].isdigit())

    compute = Compute(a.scheduler, a.workers)
    with PeakRss() as peak:
        t0, c0 = time.perf_counter(), tree_cpu_s()
        res = detect(before, after, out / "run", ChangeOptions(), Progress(cb, min_interval_s=0.0), compute=compute)
        total, cpu = time.perf_counter() - t0, tree_cpu_s() - c0
    parts[last[1]] = parts.get(last[1], 0.0) + time.perf_counter() - last[0]
    print(f"detect ({compute.describe()}): {total:.1f} s ({cpu:.1f} CPU-s), {len(res.regions)} regions; peak RSS "
          f"{peak.mb:.0f} MB (process and children; {peak.base_mb:.0f} MB before)")
    for k, v in sorted(parts.items(), key=lambda kv: -kv[1]):
        if v >= 0.5:
            print(f"  {v:6.1f} s  {k}")
    c0 = tree_cpu_s()
    tf = detect_floor(before, after, out / "floor_d.tif")
    cf = tree_cpu_s() - c0
    print(f"floor (read both, D, write D): {tf:.1f} s ({cf:.1f} CPU-s); ratio detect / floor: {total / tf:.2f}x "
          f"({cpu / cf:.2f}x in CPU-s)")
    c0 = tree_cpu_s()
    tdf = detect_floor_deliverables(before, after, out / "floor_deliverables", out / "run")
    cdf = tree_cpu_s() - c0
    print(f"floor with the deliverables (+ after DOM on the grid, mask, classes; the four COGs): {tdf:.1f} s "
          f"({cdf:.1f} CPU-s); ratio detect / this floor: {total / tdf:.2f}x ({cpu / cdf:.2f}x in CPU-s)")
    # The inspector's threshold slider: a value of D, and the automatic threshold again.
    for thr in (1.25 * res.threshold, "auto"):
        t0 = time.perf_counter()
        again = rethreshold(out / "run", thr, progress=Progress(min_interval_s=0.0), compute=compute)
        print(f"re-threshold at {thr if isinstance(thr, str) else f'{thr:.1f} DN'}: "
              f"{time.perf_counter() - t0:.1f} s, {len(again.regions)} regions")


if __name__ == "__main__":
    main()
