"""Peak disk use of the DOM step, of a detection and of a re-threshold of it, per pixel of their grid, against the
estimates that ``core.diskspace`` refuses a step by (it must not ask for more than a step
takes). The folder's size is sampled every 50 ms by a thread while the step runs, on the 5 MP
benchmark survey (bench/ortho_floor.py), at its GSD and at 0.8 of it (a grid above 170 Mpx, whose
DOM scratch is compressed).

Usage: python bench/disk_peak.py [--cache DIR]
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))

from bigframes import big_survey  # noqa: E402
from floors import build, common_grid, load  # noqa: E402
from rss import PeakSampler  # noqa: E402
from scratch import scratch_dir  # noqa: E402

from waterway_gui.core import diskspace  # noqa: E402
from waterway_gui.core.actions import detect, rethreshold  # noqa: E402
from waterway_gui.core.change import ChangeOptions  # noqa: E402
from waterway_gui.core.ortho.mosaic import dom_writing  # noqa: E402
from waterway_gui.core.ortho.rectify import Grid  # noqa: E402


def folder_size(folder: Path) -> int:
    """Bytes allocated to the files under ``folder``."""
    total = 0
    for root, _, files in os.walk(folder):
        for f in files:
            try:
                total += os.stat(os.path.join(root, f)).st_blocks * 512
            except OSError:
                pass
    return total


def folder_peak(folder: Path) -> PeakSampler:
    """The largest size ``folder`` reaches while the ``with`` block runs (``.peak``, bytes)."""
    return PeakSampler(lambda: folder_size(folder))


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--cache", default="/tmp/waterway_bench_5mp")
    root = Path(ap.parse_args().cache)
    surveys = load(big_survey(root / "survey_5mp_5x7", 5.0, 5, 7))
    g0 = common_grid(surveys)
    for scale in (1.0, 0.8):
        grid = g0 if scale == 1.0 else Grid.from_bounds(
            g0.epsg, (g0.xmin, g0.ymax - g0.height * g0.gsd, g0.xmin + g0.width * g0.gsd, g0.ymax), g0.gsd * scale)
        px = grid.width * grid.height
        est = diskspace.dom_peak_bytes(grid.width, grid.height, dom_writing(grid, "deflate")) / px
        out = scratch_dir(root)
        with folder_peak(out) as p:
            build(surveys, grid, out)
        print(f"DOM step, 2 x {px / 1e6:.0f} Mpx: peak {p.peak / 1e6:.0f} MB = {p.peak / px / 2:.2f} B/px a DOM of the pair "
              f"(estimate {est:.2f} a DOM, ratio {p.peak / px / 2 / est:.2f}); outputs {folder_size(out) / px / 2:.2f} B/px a DOM")
        if scale == 1.0:
            run = out / "run"
            est = diskspace.detect_peak_bytes(grid.width, grid.height) / px
            with folder_peak(run) as q:
                detect(out / "dom_before.tif", out / "dom_after.tif", run, ChangeOptions())
            print(f"detect, {px / 1e6:.0f} Mpx: peak {q.peak / 1e6:.0f} MB = {q.peak / px:.2f} B/px (estimate "
                  f"{est:.2f}, ratio {q.peak / px / est:.2f}); outputs {folder_size(run) / px:.2f} B/px")
            before = folder_size(run)
            est = diskspace.rethreshold_peak_bytes(grid.width, grid.height) / px
            with folder_peak(run) as q:
                rethreshold(run, "auto")
            added = q.peak - before
            print(f"re-threshold, {px / 1e6:.0f} Mpx: peak {added / 1e6:.0f} MB above the detection's outputs = "
                  f"{added / px:.2f} B/px (estimate {est:.2f}, ratio {added / px / est:.2f})")


if __name__ == "__main__":
    main()
