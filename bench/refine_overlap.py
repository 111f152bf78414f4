"""Seam error before and after refinement (EKF-RTS and BA) at 5, 10 and 20 % overlap and on a
reach that is half water, on simulated surveys with the default POS errors (3 strips x 8 frames,
792x593 px frames). Usage: python bench/refine_overlap.py"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

from waterway_gui.core.georef.blocks import image_loader, make_ground, survey_seams, survey_ties
from waterway_gui.core.georef.footprint import default_gsd
from waterway_gui.core.refine.robust import check_and_repair
from waterway_gui.core.refine.run import refine_survey
from waterway_gui.core.sim.simulate import SimConfig, simulate
from waterway_gui.core.survey.reader import read_survey


def one(cfg: SimConfig) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        simulate(tmp, cfg)
        s = read_survey(Path(tmp) / "before")
        g = make_ground(s)
        s, repairs, _ = check_and_repair(s, image_loader(s), g)
        poses = s.poses()
        ties = survey_ties(s, poses, g)
        gsd = default_gsd(poses, s.camera, g)
        raw = survey_seams(s, poses, g, ties, gsd)
        out = {"raw": raw, "repairs": len(repairs), "ties": sum(t.count for t in ties)}
        for m in ("ekf-rts", "ba"):
            t0 = time.perf_counter()
            ref = refine_survey(s, ties, g, gsd, m)
            out[m] = (survey_seams(s, ref.poses, g, ties, gsd), time.perf_counter() - t0)
        return out


def main() -> None:
    cases = [("5 % overlap", dict(overlap_forward=0.05, overlap_side=0.05)),
             ("10 % overlap", dict()),
             ("20 % overlap", dict(overlap_forward=0.2, overlap_side=0.2)),
             ("10 %, half the reach water", dict(river_fraction=0.5))]
    print(f"{'case':<28} {'ties':>6} {'pairs<8':>7} {'raw p95':>8} {'EKF-RTS p95':>11} {'BA p95':>7} {'EKF/BA':>7} {'EKF s':>6} {'BA s':>6}")
    for name, kw in cases:
        r = one(SimConfig(n_strips=3, frames_per_strip=8, scale=0.15, seed=11, **kw))
        e, te = r["ekf-rts"]
        b, tb = r["ba"]
        fmt = lambda v: "n/a" if v is None else f"{v:.2f}"  # noqa: E731
        ratio = e.p95_px / b.p95_px if e.p95_px and b.p95_px else float("nan")
        print(f"{name:<28} {r['ties']:6d} {r['raw'].pairs_too_few:7d} {fmt(r['raw'].p95_px):>8} {fmt(e.p95_px):>11} "
              f"{fmt(b.p95_px):>7} {ratio:7.2f} {te:6.1f} {tb:6.1f}", flush=True)


if __name__ == "__main__":
    main()
