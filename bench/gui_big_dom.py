"""Opening and zooming a large run in the map view: a synthetic run folder with two SIZE x SIZE
DOMs (default 20000) with internal overviews, as the pipeline writes them.

Figures: time to load the run for display (load_run, through the overviews) and to read the
visible window at screen resolution (the map's detail layer) at several zooms; peak RSS.
Baseline in the same process: the same whole-DOM display read with GDAL told to ignore the
overviews (OVERVIEW_LEVEL=NONE), i.e. what a viewer without overviews would pay.
Usage: python bench/gui_big_dom.py [SIZE]
"""

from __future__ import annotations

import json
import resource
import sys
import time
from pathlib import Path

import rasterio
from rasterio.enums import Resampling

sys.path.insert(0, str(Path(__file__).parent))

from detect_big import make_pair  # noqa: E402
from scratch import scratch_dir  # noqa: E402

from waterway_gui.core.ortho.overviews import build as build_overviews  # noqa: E402
from waterway_gui.gui.rundata import MAX_DISPLAY, load_run, read_view  # noqa: E402


def main(size: int = 20000) -> None:
    run = scratch_dir() / "run"
    run.mkdir()
    t0 = time.perf_counter()
    b, a = make_pair(run, size)
    b.rename(run / "before_dom.tif")
    a.rename(run / "after_dom.tif")
    levels = [2 ** k for k in range(1, 12) if size // 2 ** k >= 256]
    for name in ("before_dom.tif", "after_dom.tif"):
        build_overviews(run / name, levels)
    (run / "run.json").write_text(json.dumps({"crs_epsg": 32649, "gsd": 0.1, "parameters": {}, "figures": {}}))
    print(f"synthetic run {size}x{size} px x 2 DOMs written in {time.perf_counter() - t0:.0f} s "
          f"({sum((run / n).stat().st_size for n in ('before_dom.tif', 'after_dom.tif')) / 1e9:.2f} GB)")

    t0 = time.perf_counter()
    data = load_run(run)
    t_load = time.perf_counter() - t0
    print(f"load_run (both DOMs at {MAX_DISPLAY} px through overviews): {t_load:.2f} s, "
          f"display pixel {data.after.pixel:.2f} m")

    t0 = time.perf_counter()
    with rasterio.Env(GDAL_TIFF_INTERNAL_MASK=True), rasterio.open(run / "after_dom.tif",
                                                                   OVERVIEW_LEVEL="NONE") as ds:
        ds.read(out_shape=(3, MAX_DISPLAY, MAX_DISPLAY), resampling=Resampling.average)
    t_base = time.perf_counter() - t0
    print(f"baseline: one DOM at {MAX_DISPLAY} px without overviews: {t_base:.2f} s "
          f"(load_run of two DOMs is {t_base / t_load:.1f}x faster than one without overviews)")

    x0, y0, x1, y1 = data.after.bounds
    cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
    screen = 1200  # the detail read size of a ~1000 px map view
    print(f"{'visible width m':>16s}{'read px':>10s}{'pixel m':>9s}{'ms (2 DOMs)':>16s}")
    for width in (2000.0, 500.0, 120.0, 40.0):
        bounds = (cx - width / 2, cy - width / 2, cx + width / 2, cy + width / 2)
        t0 = time.perf_counter()
        views = [read_view(run / n, bounds, max_size=screen) for n in ("before_dom.tif", "after_dom.tif")]
        dt = time.perf_counter() - t0
        print(f"{width:16.0f}{views[1].data.shape[1]:10d}{views[1].pixel:9.3f}{1000 * dt:16.0f}")
    print(f"peak RSS {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f} MB "
          f"(one DOM raw would be {size * size * 3 / 1e9:.2f} GB)")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 20000)
