"""DOM geometry against the true orthophoto on surveys rendered from REAL imagery (DSIFN aerial
tiles, Mavic Mini frames: repeated roofs, uniform fields, woodland, water), fault-free and with
injected POS faults, per epoch: what the robust stage repairs (and falsely repairs) and what is
left of the DOM's geometry after each refinement.

Per survey and epoch (the after epoch is always fault-free; with the DSIFN tiles it shows the B
images, real changes and real radiometric differences): the robust stage's repairs against the
injected faults (hits/injected frames, false repairs); the DOM of the epoch from the TRUE poses
(the floor: rendering, resampling, mosaicking), from the raw POS, from the robust stage + ties +
EKF-RTS and + BA (the baseline), each measured by ``evaluate.dom_geometry_error`` against
truth/{epoch}_ortho.tif: shape p95 (residual after the best block similarity, the internal error)
/ local p95 (4-neighbour shift difference, what a seam shows) in DOM pixels, and the fraction of
textured blocks that matched the truth at all (a DOM scrambled by a false 90° turn matches few).
Usage: python bench/geometry_real.py [--quick] [--data DIR] [--json FILE] [SEED ...]
  (default seeds 1 2 3 4 x textures dsifn mini mixed fault-free, both epochs; then the fault
  cases, before epoch only, on the same seeds and textures; --quick: seed 1, the three textures
  and two fault cases)
"""

from __future__ import annotations

import argparse
import json
import os
import re
import sys
import tempfile
import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from shapely.ops import unary_union

from waterway_gui.core.georef.blocks import image_loader, make_ground, survey_ties
from waterway_gui.core.georef.footprint import default_gsd, footprint
from waterway_gui.core.ortho.mosaic import MosaicOptions, survey_mosaic
from waterway_gui.core.ortho.rectify import Grid
from waterway_gui.core.refine.robust import check_and_repair
from waterway_gui.core.refine.run import refine_survey
from waterway_gui.core.sim.evaluate import dom_geometry_error, survey_with_true_pos
from waterway_gui.core.sim.simulate import Faults, SimConfig, simulate
from waterway_gui.core.survey.reader import read_survey

DATA = Path(os.environ.get("WATERWAY_REAL_DATA", Path(__file__).resolve().parents[2] / "shared" / "data" / "real"))
TEXTURES = ("dsifn", "mini", "mixed")
FAULTS = {
    "reversed strip 1": Faults(reversed_yaw_strip=1),
    "alt drift 20 m": Faults(altitude_drift_m=20.0),
    "gps jump f7 30 m": Faults(gps_jump=(7, 30.0)),
    "turn +90 f6": Faults(yaw_turn_frames={6: 90.0}),
    "turn 180 f9": Faults(yaw_turn_frames={9: 180.0}),
}
METHODS = ("true", "raw", "ekf-rts", "ba")
EPOCHS = ("before", "after")
KINDS = {"yaw inconsistent": "yaw", "altitude drift": "alt", "position jump": "jump",
         "position duplicated": "jump"}


def sim_config(texture: str, seed: int, faults: Faults, data: Path) -> SimConfig:
    """The bench survey: 3 strips x 5 frames of 528x396 px, 10 % overlap, default POS errors."""
    return SimConfig(n_strips=3, frames_per_strip=5, scale=0.1, seed=seed, faults=faults,
                     texture=texture, texture_dir=str(data))


def injected(faults: Faults, truth: list[dict]) -> dict[str, dict[str, float | None]]:
    """Frames each repair kind should name, with the yaw correction due (degrees): yaw (reversed
    strip, turned frames), alt (any frame the drift moved), jump."""
    names = [t["recorded"]["image"] for t in truth]
    out: dict[str, dict[str, float | None]] = {}
    yaw: dict[str, float | None] = {n: 180.0 for n, t in zip(names, truth)
                                    if t["true"]["strip"] == faults.reversed_yaw_strip}
    yaw.update({names[k]: a for k, a in faults.yaw_turn_frames.items() if abs(_wrap(a)) >= 60})
    if yaw:
        out["yaw"] = yaw
    if abs(faults.altitude_drift_m) >= 5:
        out["alt"] = dict.fromkeys(names)
    if faults.gps_jump:
        out["jump"] = {names[faults.gps_jump[0]]: None}
    return out


def _wrap(a: float) -> float:
    return (a + 180.0) % 360.0 - 180.0


def _kind(problem: str) -> str:
    return next((v for key, v in KINDS.items() if key in problem), "other")


def score_repairs(repairs: list[tuple[str, str]], want: dict[str, dict[str, float | None]]
                  ) -> tuple[int, int, int]:
    """(hits, expected, false): a hit names an injected frame with the right kind (and, for yaw,
    the right correction within 30°); an altitude drift counts once, on any frame."""
    hits, false = 0, 0
    alt_hit = False
    for image, problem in repairs:
        kind = _kind(problem)
        due = want.get(kind, {})
        if image not in due:
            false += 1
            continue
        m = re.search(r"by ([+-]?\d+)°", problem)
        if kind == "yaw" and m and due[image] is not None and abs(_wrap(float(m.group(1)) - due[image])) > 30:
            false += 1
        elif kind == "alt":
            alt_hit = True
        else:
            hits += 1
    expected = sum(len(v) for k, v in want.items() if k != "alt") + ("alt" in want)
    return hits + alt_hit, expected, false


@dataclass
class EpochResult:
    """One epoch of one survey: repairs against the injected faults, DOM geometry per method."""

    texture: str
    seed: int
    faults: str
    epoch: str
    repairs: list[tuple[str, str]] = field(default_factory=list)    # POS changed
    suspects: list[tuple[str, str]] = field(default_factory=list)   # reported, left as recorded
    frames: list[str] = field(default_factory=list)
    hits: int = 0
    expected: int = 0
    false: int = 0
    geometry: dict[str, dict] = field(default_factory=dict)
    seconds: float = 0.0

    def repair_text(self) -> str:
        """Count of repairs, then kind@frames (frame numbers from 0; a count beyond three frames;
        ``kind?`` a suspect, reported and left as recorded), hits."""
        kinds: dict[str, list[int]] = {}
        for mark, found in (("", self.repairs), ("?", self.suspects)):
            for image, problem in found:
                kinds.setdefault(_kind(problem) + mark, []).append(
                    self.frames.index(image) if image in self.frames else -1)
        names = " ".join(f"{k}@{','.join(map(str, v))}" if len(v) <= 3 else f"{k}x{len(v)}"
                         for k, v in sorted(kinds.items())) or "-"
        return f"{len(self.repairs):2d} {names:<14} {self.hits:2d}/{self.expected:<2d} {self.false:2d}"


def run_epoch(src: Path, epoch: str, faults: Faults, work: Path,
              label: tuple[str, int, str]) -> EpochResult:
    """Robust stage, ties, EKF-RTS and BA on one epoch of a simulated survey; DOMs of the true
    poses, the raw POS and both refinements on one grid, each against the true orthophoto."""
    t0 = time.perf_counter()
    truth_poses = src / "truth" / f"{epoch}_poses.json"
    truth = json.loads(truth_poses.read_text())
    ortho = src / "truth" / f"{epoch}_ortho.tif"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        s = read_survey(src / epoch)
        true_s = survey_with_true_pos(s, truth_poses)
    g = make_ground(s)
    # The floor needs the true ground too: the POS's relative altitude carries a baro error, so
    # the ground the survey derives is off by a metre (a frame scale error of 1 %).
    true_g = make_ground(s, json.loads((src / "truth" / "scene.json").read_text())["ground_z"])
    true_poses = true_s.poses()
    gsd = default_gsd(true_poses, s.camera, true_g)
    fps = unary_union([footprint(p, s.camera, true_g) for p in true_poses])
    grid = Grid.from_bounds(s.crs.epsg, fps.buffer(10.0).bounds, gsd)
    opts = MosaicOptions(gsd=gsd, overviews=())
    res = EpochResult(*label, epoch)
    poses = {"true": true_poses, "raw": s.poses()}
    rs, repairs, excluded = check_and_repair(s, image_loader(s), g)
    # Only what changed the POS is a repair: a suspect (left as recorded) repairs nothing.
    res.repairs = [(r.image, r.problem) for r in repairs if r.kind == "repair"]
    res.suspects = [(r.image, r.problem) for r in repairs if r.kind == "suspect"]
    res.frames = [t["recorded"]["image"] for t in truth]
    want = injected(faults if epoch == "before" else Faults(), truth)
    res.hits, res.expected, res.false = score_repairs(res.repairs, want)
    rposes = rs.poses()
    ties = survey_ties(rs, rposes, g)
    rgsd = default_gsd(rposes, rs.camera, g)
    for method in ("ekf-rts", "ba"):
        poses[method] = refine_survey(rs, ties, g, rgsd, method).poses
    include = [k for k in range(len(s.exposures)) if k not in excluded]
    for method in METHODS:
        out = work / f"{epoch}_{method}.tif"
        survey_mosaic(rs if method in ("ekf-rts", "ba") else s, poses[method], true_g if method == "true" else g,
                      out, opts, grid=grid,
                      include=include if method in ("ekf-rts", "ba") else None)
        res.geometry[method] = dom_geometry_error(out, ortho)
    res.seconds = time.perf_counter() - t0
    return res


def run_survey(texture: str, seed: int, fault_name: str = "none", data: Path = DATA,
               epochs: tuple[str, ...] = EPOCHS,
               work: Path | None = None) -> tuple[list[EpochResult], float]:
    """Simulate one survey from real imagery and run :func:`run_epoch` on its epochs; returns the
    results and the whole survey's seconds."""
    t0 = time.perf_counter()
    faults = FAULTS.get(fault_name, Faults())
    with tempfile.TemporaryDirectory(dir=work) as tmp:
        src = Path(tmp) / "sim"
        simulate(src, sim_config(texture, seed, faults, data))
        results = [run_epoch(src, ep, faults, Path(tmp), (texture, seed, fault_name)) for ep in epochs]
    return results, time.perf_counter() - t0


def _cell(geo: dict) -> str:
    return f"{geo['shape']['p95']:5.2f}/{geo['local']['p95']:5.2f} {100 * geo['matched_fraction']:3.0f}"


HEADER = (f"{'texture':<7} {'seed':>4} {'faults':<16} {'epoch':<6} {'repairs kind@frame':<17} {'hit':>5} "
          f"{'fal':>3} " + " ".join(f"{m + ' sh/lo %':>16}" for m in METHODS)
          + f" {'ekf off':>7} {'s':>5}")


def row(r: EpochResult) -> str:
    """One table row: repairs, then shape p95 / local p95 px and matched % per method."""
    off = r.geometry["ekf-rts"]["raw"]["median"]
    return (f"{r.texture:<7} {r.seed:>4} {r.faults:<16} {r.epoch:<6} {r.repair_text()} "
            + " ".join(f"{_cell(r.geometry[m]):>16}" for m in METHODS) + f" {off:7.2f} {r.seconds:5.1f}")


def summary(results: list[EpochResult]) -> None:
    """Medians over the fault-free epochs and the ratios to the true-pose floor; repair counts."""
    clean = [r for r in results if r.faults == "none"]
    print(f"\n## {len(clean)} fault-free epochs: median of shape p95 / local p95 px, matched %, "
          "ratio of shape p95 to the true-pose floor")
    floor = np.median([r.geometry["true"]["shape"]["p95"] for r in clean])
    for m in METHODS:
        sh = np.median([r.geometry[m]["shape"]["p95"] for r in clean])
        lo = np.median([r.geometry[m]["local"]["p95"] for r in clean])
        mf = np.median([r.geometry[m]["matched_fraction"] for r in clean])
        worst = max(r.geometry[m]["shape"]["p95"] for r in clean)
        print(f"{m:<8} {sh:6.2f} / {lo:6.2f} px  {100 * mf:4.0f} %  x{sh / floor:6.1f}  worst {worst:6.2f} px")
    bad = [r for r in clean if r.repairs]
    print(f"false repairs: {sum(r.false for r in clean)} in {len(bad)} of {len(clean)} fault-free epochs")
    faulty = [r for r in results if r.faults != "none" and r.epoch == "before"]
    if faulty:
        print(f"faulty epochs: {sum(r.hits for r in faulty)} of {sum(r.expected for r in faulty)} injected "
              f"frames repaired, {sum(r.false for r in faulty)} false repairs, "
              f"{sum(len(r.suspects) for r in faulty)} suspects left as recorded")


def main(argv: list[str]) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("seeds", nargs="*", type=int, default=[1, 2, 3, 4])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--data", type=Path, default=DATA)
    ap.add_argument("--json", type=Path, default=None, help="write every epoch's figures here")
    args = ap.parse_args(argv)
    seeds = [1] if args.quick else args.seeds
    cases = [(t, s, "none") for s in seeds for t in TEXTURES]
    faults = list(FAULTS)[:2] if args.quick else list(FAULTS)
    cases += [(TEXTURES[k % len(TEXTURES)], seeds[k % len(seeds)], f) for k, f in enumerate(faults)]
    print(HEADER, flush=True)
    results, times = [], []
    for texture, seed, fault in cases:
        # Faults touch the before epoch only: a fault case's after epoch is its fault-free twin's.
        res, dt = run_survey(texture, seed, fault, args.data, ("before",) if fault != "none" else EPOCHS)
        times.append(dt)
        for r in res:
            print(row(r), flush=True)
        results += res
    summary(results)
    print(f"{len(cases)} surveys, {np.mean(times):.1f} s per survey (median {np.median(times):.1f} s)")
    if args.json:
        args.json.write_text(json.dumps([r.__dict__ for r in results], indent=1, default=str))


if __name__ == "__main__":
    main(sys.argv[1:])
