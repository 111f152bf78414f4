"""The detect step against its floor, in one process: two DOMs (by default the 5 MP pair that
bench/ortho_floor.py builds) through ``actions.detect`` (co-registration, difference, threshold,
regions, every deliverable as a COG), against the least any implementation must do: read both
DOMs once, compute the paper's D = sqrt(sum w_i (I2_i - I1_i)^2) and write D once as a tiled
GeoTIFF stored as the step delivers it (on D's quantum, LERC; GDAL compressing on every core).

Usage: python bench/detect_floor.py [--before B.tif --after A.tif] [--workers N] [--scheduler ADDR]
       [--cache DIR]
Prints seconds per part of the step (from its progress messages), the floor ratio, the peak RSS
of this process and its children (sampled every 50 ms), and the time of a re-threshold (the
inspector's slider) at a value of D and at the automatic threshold.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
import rasterio

sys.path.insert(0, str(Path(__file__).parent))

from rss import PeakRss  # noqa: E402
from scratch import scratch_dir  # noqa: E402

from waterway_gui.core.actions import detect, rethreshold  # noqa: E402
from waterway_gui.core.change import ChangeOptions  # noqa: E402
from waterway_gui.core.change.methods import quantize  # noqa: E402
from waterway_gui.core.compute import Compute  # noqa: E402
from waterway_gui.core.ortho import cog  # noqa: E402
from waterway_gui.core.progress import Progress  # noqa: E402


def floor(before: Path, after: Path, out: Path) -> float:
    t0 = time.perf_counter()
    w = np.array(ChangeOptions().weights, np.float32)[:, None, None]
    with rasterio.Env(GDAL_NUM_THREADS="ALL_CPUS"), rasterio.open(before) as b, rasterio.open(after) as a:
        prof = dict(driver="GTiff", width=b.width, height=b.height, count=1, dtype="float32", crs=b.crs,
                    transform=b.transform, tiled=True, blockxsize=512, blockysize=512, compress="lerc",
                    max_z_error=cog.MAGNITUDE_MAX_ERROR, num_threads="ALL_CPUS", BIGTIFF="IF_SAFER")
        with rasterio.open(out, "w", **prof) as dst:
            for r in range(0, b.height, 1024):
                win = rasterio.windows.Window(0, r, b.width, min(1024, b.height - r))
                x = b.read(window=win).astype(np.float32)
                y = a.read(window=win).astype(np.float32)
                dst.write(quantize(np.sqrt((w * (y - x) ** 2).sum(axis=0))), 1, window=win)
    return time.perf_counter() - t0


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
        from ortho_floor import build_doms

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
        t0 = time.perf_counter()
        res = detect(before, after, out / "run", ChangeOptions(), Progress(cb, min_interval_s=0.0), compute=compute)
        total = time.perf_counter() - t0
    parts[last[1]] = parts.get(last[1], 0.0) + time.perf_counter() - last[0]
    print(f"detect ({compute.describe()}): {total:.1f} s, {len(res.regions)} regions; peak RSS "
          f"{peak.mb:.0f} MB (process and children; {peak.base_mb:.0f} MB before)")
    for k, v in sorted(parts.items(), key=lambda kv: -kv[1]):
        if v >= 0.5:
            print(f"  {v:6.1f} s  {k}")
    tf = floor(before, after, out / "floor_d.tif")
    print(f"floor (read both, D, write D): {tf:.1f} s; ratio detect / floor: {total / tf:.2f}x")
    # The inspector's threshold slider: a value of D, and the automatic threshold again.
    for thr in (1.25 * res.threshold, "auto"):
        t0 = time.perf_counter()
        again = rethreshold(out / "run", thr, progress=Progress(min_interval_s=0.0), compute=compute)
        print(f"re-threshold at {thr if isinstance(thr, str) else f'{thr:.1f} DN'}: "
              f"{time.perf_counter() - t0:.1f} s, {len(again.regions)} regions")


if __name__ == "__main__":
    main()
