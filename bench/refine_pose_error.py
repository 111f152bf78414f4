"""Pose error against the simulator's truth before and after refinement (EKF-RTS, BA): what tie
points at 10 % overlap can fix and what they cannot.

Figures per method on a simulated epoch (default POS errors, 3 strips x 10 frames): horizontal
position error RMS; the same after removing the flight's mean offset; the same after removing a
best-fit 2D similarity (the block's shape error: a GCP-free block's offset, rotation and scale are
set by the POS alone, no tie sees them) with that similarity's rotation and scale; yaw error
median; seam p95.
Baseline: the raw POS ("none"), in the same process. Cases: 10 % overlap, 5 %, 20 %, and a
reach that is half water.
Usage: python bench/refine_pose_error.py [SEED] [--quick]   (--quick: the 10 % case only)
"""

from __future__ import annotations

import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from waterway_gui.core.georef.blocks import make_ground, survey_seams, survey_ties
from waterway_gui.core.georef.footprint import default_gsd
from waterway_gui.core.refine.run import fit_similarity, refine_survey
from waterway_gui.core.sim.simulate import SimConfig, simulate
from waterway_gui.core.survey.reader import read_survey

CASES = [("10 % overlap", {}), ("5 % overlap", {"overlap_forward": 0.05, "overlap_side": 0.05}),
         ("20 % overlap", {"overlap_forward": 0.2, "overlap_side": 0.2}),
         ("10 %, half the reach water", {"river_fraction": 0.5})]


def main(seed: int = 11, quick: bool = False) -> None:
    for name, kw in CASES[:1] if quick else CASES:
        print(f"## {name}")
        one(seed, kw)


def one(seed: int, kw: dict) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        simulate(tmp, SimConfig(n_strips=3, frames_per_strip=10, scale=0.15, seed=seed, **kw))
        s = read_survey(Path(tmp) / "before")
        truth = {t["recorded"]["image"]: t["true"] for t in
                 json.loads((Path(tmp) / "truth" / "before_poses.json").read_text())}
        g = make_ground(s)
        poses = s.poses()
        ties = survey_ties(s, poses, g)
        gsd = default_gsd(poses, s.camera, g)
        true_en = np.array([[truth[x.name]["e"], truth[x.name]["n"]] for x in s.exposures])
        true_yaw = np.array([truth[x.name]["yaw"] for x in s.exposures])
        raw_yaw = np.array([x.yaw for x in s.exposures])
        print(f"{s.crs.epsg}: {len(s.exposures)} frames, GSD {gsd:.3f} m, {sum(t.count for t in ties)} ties")
        print(f"{'method':<17} {'horiz RMS m':>11} {'offset removed':>14} {'shape RMS m':>11} {'rot deg':>8} "
              f"{'scale-1 %':>9} {'yaw med deg':>11} {'seam p95 px':>11} {'s':>6}")
        for m, datum in (("none", "gnss"), ("ekf-rts", "solver"), ("ba", "solver"), ("ekf-rts", "gnss"),
                         ("ba", "gnss")):
            t0 = time.perf_counter()
            ref = refine_survey(s, ties, g, gsd, m, datum=datum)
            m = m + (" (solver)" if datum == "solver" else "")
            dt = time.perf_counter() - t0
            en = np.array([p.C[:2] for p in ref.poses])
            d = en - true_en
            rel = d - d.mean(axis=0)
            rot, scale, theta = fit_similarity(en, true_en)
            a, b = en - en.mean(axis=0), true_en - true_en.mean(axis=0)
            shape = np.sqrt(((scale * a @ rot.T - b) ** 2).sum(1).mean())
            yaw = raw_yaw + ref.corrections[:, 3]
            dyaw = (yaw - true_yaw + 180) % 360 - 180
            seam = survey_seams(s, ref.poses, g, ties, gsd)
            print(f"{m:<17} {np.sqrt((d ** 2).sum(1).mean()):11.2f} {np.sqrt((rel ** 2).sum(1).mean()):14.2f} "
                  f"{shape:11.2f} {theta:8.3f} {100 * (scale - 1):9.3f} "
                  f"{np.median(np.abs(dyaw)):11.2f} {seam.p95_px:11.2f} {dt:6.1f}", flush=True)


if __name__ == "__main__":
    args = [a for a in sys.argv[1:] if not a.startswith("--")]
    main(int(args[0]) if args else 11, "--quick" in sys.argv)
