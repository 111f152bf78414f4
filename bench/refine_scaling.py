"""Wall time of EKF-RTS and bundle adjustment against frame count (30 to 500+ frames).

Ties are synthesised from the true geometry of a simulated serpentine flight (ground points
projected into every overlapping pair, 0.3 px noise), so the figures measure the solvers, not
image matching. Seam error p95 (px) of each solution is printed beside its time.
Usage: python bench/refine_scaling.py [max_frames]
"""

from __future__ import annotations

import sys
import time

import numpy as np

from waterway_gui.core.georef.matching import TiePair, candidate_pairs
from waterway_gui.core.georef.seams import seam_error
from waterway_gui.core.refine.ba import bundle_adjust
from waterway_gui.core.refine.ekf import ekf_refine
from waterway_gui.core.refine.model import PosBase, TieGeometry
from waterway_gui.core.sim.simulate import PosErrorModel, SimConfig, _pos_errors, plan_flight
from waterway_gui.core.survey.camera import m3e_wide
from waterway_gui.core.survey.ground import GroundPlane
from waterway_gui.core.survey.pose import Pose


def synthetic(n_strips: int, per_strip: int, seed: int = 0):
    """A simulated serpentine flight with ties synthesised from its true geometry (ground points
    projected into every overlapping pair, 0.3 px noise): POS base, ties, camera, ground, recorded
    poses, exposure times and the true poses."""
    rng = np.random.default_rng(seed)
    cfg = SimConfig(n_strips=n_strips, frames_per_strip=per_strip, scale=0.1)
    cam = m3e_wide(cfg.scale)
    plan, _, _ = plan_flight(cfg, cam)
    n = len(plan)
    ground = GroundPlane(0.0)
    true = []
    for px, py, heading, _ in plan:
        true.append(Pose.from_dji(px + rng.normal(0, 1), py + rng.normal(0, 1), 100 + rng.normal(0, 0.5),
                                  heading + rng.normal(0, 2), -90 + rng.normal(0, 0.6), rng.normal(0, 0.6)))
    err = _pos_errors(rng, n, PosErrorModel())
    strips = [p[3] for p in plan]
    from waterway_gui.core.survey.pose import dji_from_rotation

    enu = np.array([p.C for p in true]) + err["pos"]
    ypr = np.array([dji_from_rotation(p.R) for p in true]) + err["att"]
    base = PosBase(enu, ypr, np.zeros(n), np.tile([1.5, 1.5, 1.0, 1.0, 1.0, 1.0], (n, 1)))
    recorded = base.poses(np.zeros((n, 6)))
    from waterway_gui.core.georef.matching import MatchOptions

    ties = []
    for i, j, kind, area in candidate_pairs(true, cam, ground, strips, MatchOptions(margin_m=0)):
        minx, miny, maxx, maxy = area.bounds
        pts = np.column_stack([rng.uniform(minx, maxx, 120), rng.uniform(miny, maxy, 120), np.zeros(120)])
        ui, vi, fi = true[i].project(cam, pts)
        uj, vj, fj = true[j].project(cam, pts)
        ok = fi & fj & (ui > 0) & (uj > 0) & (ui < cam.width - 1) & (uj < cam.width - 1) & \
            (vi > 0) & (vj > 0) & (vi < cam.height - 1) & (vj < cam.height - 1)
        if ok.sum() >= 8:
            noise = rng.normal(0, 0.3, (ok.sum(), 4))
            ties.append(TiePair(i, j, kind, np.column_stack([ui[ok], vi[ok]]) + noise[:, :2],
                                np.column_stack([uj[ok], vj[ok]]) + noise[:, 2:]))
    times = np.arange(n) * 9.5
    return base, ties, cam, ground, recorded, times, true


def main(max_frames: int = 520) -> None:
    print(f"{'frames':>6} {'ties':>7} {'raw p95':>8} {'EKF-RTS s':>10} {'EKF p95':>8} {'BA s':>8} {'BA p95':>8} {'BA/EKF time':>11} {'sweeps':>6}")
    for strips, per in ((3, 10), (4, 15), (6, 20), (8, 32), (10, 52)):
        if strips * per > max_frames:
            break
        base, ties, cam, ground, recorded, times, _ = synthetic(strips, per)
        tg = TieGeometry(ties, cam)
        gsd = 100 / cam.fx
        raw = seam_error(ties, recorded, cam, ground, gsd)
        t0 = time.perf_counter()
        stats: dict = {}
        X, _, _ = ekf_refine(base, tg, ground, gsd, times, stats=stats)
        t_ekf = time.perf_counter() - t0
        ekf = seam_error(ties, base.poses(X), cam, ground, gsd)
        t0 = time.perf_counter()
        Xb, _, _, _ = bundle_adjust(base, tg, ground, 0.5 * gsd)
        t_ba = time.perf_counter() - t0
        ba = seam_error(ties, base.poses(Xb), cam, ground, gsd)
        print(f"{strips * per:6d} {tg.count:7d} {raw.p95_px:8.2f} {t_ekf:10.2f} {ekf.p95_px:8.2f} {t_ba:8.2f} "
              f"{ba.p95_px:8.2f} {t_ba / t_ekf:11.2f} {stats['sweeps']:6d}", flush=True)


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 520)
