"""A whole run at real frame size: a before/after pair of 20 MP frames (simulated at 0.8 MP and
upsampled keeping each file's EXIF/XMP, bench/bigframes.py) through ``run_pipeline``, reporting
seconds per step, frames per second, the peak RSS of the process and its workers, and the floor
ratio of each step measured in the same process on the same data:
- refine: decoding every frame once (the least any tie matcher reads);
- dom: decoding and warping every frame once (spread perfectly over two workers), writing each DOM once
  (ortho_floor);
- detect: reading both DOMs, computing D, writing D once (detect_floor); and that pass writing
  also the rasters the deliverables issue asks for, then their COGs (detect_floor's second floor).

Usage: python bench/whole_run.py [--mp 20] [--strips 3] [--frames 5] [--workers N]
       [--scheduler ADDRESS] [--cache DIR] [--dom-compression deflate|jpeg] [--gsd M]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import cv2

sys.path.insert(0, str(Path(__file__).parent))

from bigframes import big_survey  # noqa: E402
from floors import detect_floor, detect_floor_deliverables, ortho_floor  # noqa: E402
from rss import PeakRss  # noqa: E402
from scratch import scratch_dir  # noqa: E402

from waterway_gui.core.config import run_config  # noqa: E402
from waterway_gui.core.georef.blocks import make_ground  # noqa: E402
from waterway_gui.core.ortho.rectify import Grid  # noqa: E402
from waterway_gui.core.pipeline import run_pipeline  # noqa: E402
from waterway_gui.core.progress import Progress  # noqa: E402
from waterway_gui.core.runfolder import RunFolder  # noqa: E402
from waterway_gui.core.survey.reader import read_survey  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--mp", type=float, default=20.0)
    ap.add_argument("--strips", type=int, default=3)
    ap.add_argument("--frames", type=int, default=5)
    ap.add_argument("--workers", type=int, default=None)
    ap.add_argument("--scheduler", default=None)
    ap.add_argument("--cache", default="/tmp/waterway_bench_whole")
    ap.add_argument("--dom-compression", default="deflate", choices=("deflate", "jpeg"))
    ap.add_argument("--gsd", type=float, default=None, help="DOM GSD in metres (default: native)")
    a = ap.parse_args()
    root = Path(a.cache)
    t0 = time.perf_counter()
    folder = big_survey(root / f"survey_{a.mp:g}mp_{a.strips}x{a.frames}", a.mp, a.strips, a.frames)
    made = time.perf_counter() - t0
    n = {e: len(list((folder / e).glob("*.JPG"))) for e in ("before", "after")}
    s = read_survey(folder / "before")
    print(f"2 x {n['before']} frames of {s.camera.width}x{s.camera.height} ({s.camera.width * s.camera.height / 1e6:.1f} MP)"
          f" (survey made/reused in {made:.0f} s)")
    out = scratch_dir(root) / "run"
    cfg = run_config({"before": str(folder / "before"), "after": str(folder / "after"), "out": str(out),
                      "scheduler": a.scheduler, "workers": a.workers, "resume": False,
                      "dom_compression": a.dom_compression, "gsd": a.gsd})
    with PeakRss() as peak:
        t0 = time.perf_counter()
        doc = run_pipeline(cfg, Progress())
        total = time.perf_counter() - t0
    t = doc["timings_s"]
    frames = n["before"] + n["after"]
    steps = {"refine": sum(v for k, v in t.items() if k.startswith(("refine_", "ties_"))),
             "dom": t.get("dom_before", 0) + t.get("dom_after", 0), "detect": t.get("detect", 0),
             "report": t.get("report", 0)}
    # Floors, in this process, on the same frames and DOMs.
    t0 = time.perf_counter()
    for e in ("before", "after"):
        for p in sorted((folder / e).glob("*.JPG")):
            cv2.imread(str(p), cv2.IMREAD_COLOR)
    floors = {"refine": time.perf_counter() - t0}
    run = RunFolder(out)
    surveys = {}
    for e in ("before", "after"):
        se = read_survey(folder / e, pos_csv=run.pos_refined(e))
        poses = se.poses()
        surveys[e] = (se, poses, make_ground(se, None, None, poses))
    g = doc["grid"]
    grid = Grid(g["epsg"], g["xmin"], g["ymax"], g["gsd"], g["width"], g["height"])
    floors["dom"] = ortho_floor(surveys, grid, out.parent)["floor"]
    floors["detect"] = detect_floor(run.dom("before"), run.dom("after"), out.parent / "floor_d.tif")
    with_outputs = detect_floor_deliverables(run.dom("before"), run.dom("after"), out.parent / "floor_deliverables", out)
    print(f"DOMs stored as {a.dom_compression}: {run.dom('before').stat().st_size / 1e6:.0f} + "
          f"{run.dom('after').stat().st_size / 1e6:.0f} MB")
    print(f"whole run: {total:.0f} s ({total / 60:.1f} min), {frames / total:.2f} frames/s, DOM grid "
          f"{grid.width}x{grid.height} at {grid.gsd * 100:.1f} cm, peak RSS {peak.mb:.0f} MB "
          f"(process and workers; {peak.base_mb:.0f} MB before)")
    print(f"{'step':<8} {'seconds':>8} {'frames/s':>9} {'floor s':>8} {'x floor':>8}")
    for k, v in steps.items():
        fl = floors.get(k)
        print(f"{k:<8} {v:8.1f} {frames / v if v else float('nan'):9.2f} "
              f"{'' if fl is None else f'{fl:8.1f}'} {'' if fl is None else f'{v / fl:8.2f}'}")
    print(f"detect against the floor that also writes the deliverables (after DOM on the grid, mask, "
          f"classes; four COGs): {with_outputs:.1f} s, {steps['detect'] / with_outputs:.2f}x")
    per_frame = total / frames
    print(f"extrapolated to 2 x 300 frames at the same cost per frame: {per_frame * 600 / 60:.0f} min")


if __name__ == "__main__":
    main()
