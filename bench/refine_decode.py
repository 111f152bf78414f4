"""The refine step of one epoch at real frame sizes: features from reduced JPEG decodes (libjpeg's
DCT scaling, ``ImageLoader.grey``) against the previous way, features from full decodes
downscaled, run alternately in one process on the same survey (by default one epoch of the
20 MP survey of bench/whole_run.py: 15 frames of 5167 x 3871, EXIF/XMP kept).

Prints per run: seconds, decodes (full / reduced) and their seconds, the refined seam p95, the
held-out check points' p95 and the position error of the refined poses against the simulator's
truth (the reduced decodes must not cost accuracy).
Usage: python bench/refine_decode.py [--mp 20] [--strips 3] [--frames 5] [--rounds 2] [--cache DIR]
"""

from __future__ import annotations

import argparse
import sys
import time
from contextlib import contextmanager
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))

from bigframes import big_survey  # noqa: E402

from waterway_gui.core.georef import blocks  # noqa: E402
from waterway_gui.core.refine.epoch import refine_epoch  # noqa: E402
from waterway_gui.core.sim.evaluate import survey_with_true_pos  # noqa: E402
from waterway_gui.core.survey.reader import read_survey  # noqa: E402


@contextmanager
def counted(full_features: bool):
    """Count (and time) every decode; ``full_features``: the loader has no reduced decode, so
    features come from full decodes, as before."""
    seen = {"full": 0, "reduced": 0, "s": 0.0}
    imread = blocks.cv2.imread
    grey = blocks.ImageLoader.grey

    def timed(path, flags):
        t0 = time.perf_counter()
        try:
            return imread(path, flags)
        finally:
            seen["s"] += time.perf_counter() - t0
            seen["full" if flags == blocks.cv2.IMREAD_COLOR else "reduced"] += 1

    blocks.cv2.imread = timed
    if full_features:
        del blocks.ImageLoader.grey
    try:
        yield seen
    finally:
        blocks.cv2.imread = imread
        blocks.ImageLoader.grey = grey


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--mp", type=float, default=20.0)
    ap.add_argument("--strips", type=int, default=3)
    ap.add_argument("--frames", type=int, default=5)
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--cache", default="/tmp/waterway_bench_whole")
    a = ap.parse_args()
    folder = big_survey(Path(a.cache) / f"survey_{a.mp:g}mp_{a.strips}x{a.frames}", a.mp, a.strips, a.frames)
    s = read_survey(folder / "before")
    truth = survey_with_true_pos(read_survey(folder / "before"), folder / "truth" / "before_poses.json").poses()
    ground = blocks.make_ground(s, None, None, s.poses())
    print(f"{len(s.exposures)} frames of {s.camera.width}x{s.camera.height} ({s.camera.width * s.camera.height / 1e6:.1f} MP)")
    print(f"{'features from':<14} {'s':>6} {'full':>5} {'reduced':>7} {'decode s':>8} {'seam p95':>8} "
          f"{'check p95':>9} {'pos err m':>9}")
    times: dict[str, list[float]] = {"full decode": [], "reduced": []}
    for _ in range(a.rounds):
        for name in times:
            with counted(name == "full decode") as seen:
                t0 = time.perf_counter()
                res = refine_epoch(s, ground)
                dt = time.perf_counter() - t0
            times[name].append(dt)
            err = np.array([np.linalg.norm(np.asarray(p.C) - np.asarray(t.C)) for p, t in zip(res.refinement.poses, truth)])
            print(f"{name:<14} {dt:6.1f} {seen['full']:5d} {seen['reduced']:7d} {seen['s']:8.1f} "
                  f"{res.refined.p95_px:8.2f} {res.check.p95_px:9.2f} {np.sqrt((err ** 2).mean()):9.3f}")
    best = {k: min(v) for k, v in times.items()}
    print(f"best of {a.rounds}: full decode {best['full decode']:.1f} s, reduced {best['reduced']:.1f} s, "
          f"ratio {best['reduced'] / best['full decode']:.2f}")


if __name__ == "__main__":
    main()
