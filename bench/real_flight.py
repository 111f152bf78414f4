"""POS refinement under the errors of a REAL consumer flight (issue #37), on surveys rendered from
real imagery (../shared/data/real): per-exposure yaw scatter of 5° with a share of frames 10-15°
off, the ground 4 m above take-off, flight-wide GNSS and compass biases, one strip whose recorded
yaw is 180° off (``PosErrorModel.consumer``). Nothing the solvers assume: the rendered scatter is
15x the default prior.

Per survey, both solvers with default settings and with the error model fixed at its starting
values (``--fixed``, the product before #37): the held-out check figure (median / p95 in camera
pixels), the estimated sigmas against the rendered ones, the ground offset found, and the
verdict. Ratios: EKF-RTS / BA check median, adaptive / fixed.
With ``--real``, the real Mavic Mini flight of ../shared/data/real instead (8 frames nobody here
made; no truth, so the held-out check points are the figure): both solvers with default settings
against the best of a sweep of hand-set priors (per-exposure attitude and height sigmas written
into the POS, the error model fixed at them), the issue's "adjustment with the best hand-set
priors". Ratios: default / best hand-set, EKF-RTS / BA.
Usage: python bench/real_flight.py [--seeds 1 2 3] [--textures mini dsifn] [--fixed] [--json FILE]
       python bench/real_flight.py --real [--json FILE]
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
import warnings
from dataclasses import replace
from pathlib import Path

import numpy as np

from waterway_gui.core.georef.blocks import make_ground
from waterway_gui.core.refine.ekf import EkfSettings
from waterway_gui.core.refine.epoch import refine_epoch
from waterway_gui.core.sim.simulate import Faults, PosErrorModel, SimConfig, simulate
from waterway_gui.core.survey.ground import Ground
from waterway_gui.core.survey.reader import Survey, read_survey

DATA = Path(os.environ.get("WATERWAY_REAL_DATA", Path(__file__).resolve().parents[2] / "shared" / "data" / "real"))


def consumer_config(texture: str, seed: int, strips: int = 3, frames: int = 6, scale: float = 0.3) -> SimConfig:
    """A rendered survey with the errors of a real consumer flight and a reversed strip."""
    return SimConfig(n_strips=strips, frames_per_strip=frames, scale=scale, seed=seed, texture=texture,
                     texture_dir=str(DATA), errors=PosErrorModel.consumer(),
                     faults=Faults(reversed_yaw_strip=1), after_epoch=False)


def run_case(src: Path, method: str, settings: EkfSettings) -> dict:
    """Refine the before epoch of ``src``; the figures the bench prints."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        s = read_survey(src / "before")
    return refine_case(s, make_ground(s), method, settings)


def refine_case(s: Survey, g: Ground, method: str, settings: EkfSettings) -> dict:
    """Refine one epoch; its check figure, error model, verdict, repairs and time."""
    t0 = time.perf_counter()
    res = refine_epoch(s, g, method, settings=settings)
    info = res.refinement.info
    return {"method": method, "check_median_px": res.check.median_px, "check_p95_px": res.check.p95_px,
            "check_count": res.check.count, "seconds": time.perf_counter() - t0,
            "model": info.get("error_model"), "verdict": res.verdict,
            "repairs": len(res.repairs), "gsd": res.gsd}


HAND_SET = [(att, v) for att in (1.0, 3.0, 8.0, 20.0) for v in (0.5, 2.0, 5.0)]


def real_flight(folder: Path, methods: list[str]) -> list[dict]:
    """The real flight with default settings, then with each hand-set prior (attitude deg,
    height m) and the error model fixed at it; the check figure of each."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        s = read_survey(folder)
    g = make_ground(s)
    rows = []
    for label, survey, st in [("default", s, EkfSettings())] + [
            (f"hand-set att {att:g}° v {v:g} m", replace(s, exposures=[replace(x, std_att=att, std_v=v) for x in s.exposures]),
             EkfSettings(adapt=False)) for att, v in HAND_SET]:
        for method in methods:
            r = refine_case(survey, g, method, st) | {"prior": label}
            rows.append(r)
            print(f"{label:26s} {method:7s} check median {r['check_median_px'] or float('nan'):6.2f} p95 "
                  f"{r['check_p95_px'] or float('nan'):6.2f} px ({r['check_count']} pts) {r['verdict']['verdict']} "
                  f"{r['seconds']:.1f} s", flush=True)
    best = min((r for r in rows if r["prior"] != "default" and r["method"] == "ba"),
               key=lambda r: r["check_median_px"] or np.inf)
    print(f"\nbest hand-set adjustment: {best['prior']} {best['check_median_px']:.2f} px")
    for r in rows:
        if r["prior"] == "default":
            print(f"  default {r['method']:7s} {r['check_median_px']:.2f} px = "
                  f"{r['check_median_px'] / best['check_median_px']:.2f}x the best hand-set adjustment")
    d = {r["method"]: r["check_median_px"] for r in rows if r["prior"] == "default"}
    if "ekf-rts" in d and "ba" in d:
        print(f"  default EKF-RTS / BA: {d['ekf-rts'] / d['ba']:.2f}")
    return rows


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3])
    ap.add_argument("--textures", nargs="+", default=["mini", "dsifn"])
    ap.add_argument("--methods", nargs="+", default=["ekf-rts", "ba"])
    ap.add_argument("--fixed", action="store_true", help="also run with the error model fixed")
    ap.add_argument("--real", action="store_true", help="the real Mavic Mini flight, default against hand-set priors")
    ap.add_argument("--json")
    a = ap.parse_args()
    if not DATA.is_dir():
        print(f"no real data at {DATA}", file=sys.stderr)
        return 2
    if a.real:
        rows = real_flight(DATA / "dji_mavic_mini_ilkeston", a.methods)
        if a.json:
            Path(a.json).write_text(json.dumps(rows, indent=1, default=str))
        return 0
    rows = []
    variants = [("adaptive", EkfSettings())]
    if a.fixed:
        variants.append(("fixed", EkfSettings(adapt=False)))
    with tempfile.TemporaryDirectory() as tmp:
        for texture in a.textures:
            for seed in a.seeds:
                src = Path(tmp) / f"{texture}{seed}"
                simulate(src, consumer_config(texture, seed))
                for label, st in variants:
                    for method in a.methods:
                        r = run_case(src, method, st) | {"texture": texture, "seed": seed, "model_mode": label}
                        rows.append(r)
                        m = r["model"] or {}
                        print(f"{texture:6s} seed {seed} {label:8s} {method:7s} check median "
                              f"{r['check_median_px'] or float('nan'):7.2f} p95 {r['check_p95_px'] or float('nan'):7.2f} px "
                              f"({r['check_count']} pts)  sigma yaw {m.get('noise_yaw_deg', float('nan')):5.2f}° "
                              f"tilt {m.get('noise_tilt_deg', float('nan')):5.2f}° h {m.get('noise_h_m', float('nan')):5.2f} m "
                              f"tie {m.get('tie_px', float('nan')):5.2f} px ground {m.get('ground_offset_m', float('nan')):+5.2f} m "
                              f"rounds {m.get('rounds', '-')}  {(r['verdict'] or {}).get('verdict', '-')}  "
                              f"repairs {r['repairs']} {r['seconds']:.1f} s", flush=True)
    med = {}
    for r in rows:
        med.setdefault((r["model_mode"], r["method"]), []).append(r["check_median_px"] or np.nan)
    print("\nmedian over surveys of the check median (px):")
    for k, v in med.items():
        print(f"  {k[0]:8s} {k[1]:7s} {np.nanmedian(v):7.2f}")
    if ("adaptive", "ba") in med and ("adaptive", "ekf-rts") in med:
        ratio = np.array(med[("adaptive", "ekf-rts")]) / np.array(med[("adaptive", "ba")])
        print(f"  EKF-RTS / BA per survey: {', '.join(f'{x:.2f}' for x in ratio)}")
    if a.json:
        Path(a.json).write_text(json.dumps(rows, indent=1, default=str))
    return 0


if __name__ == "__main__":
    sys.exit(main())
