"""The refine action for one epoch (core/refine/epoch.py) on a block whose ties are synthesised
from its true geometry (no images: seconds, so that ``bench/mutation.py`` can run it for every
mutant): the solver is given the fitted ties only, never a held-out one; the check figure is
measured on the held-out points and a fresh pass at the refined poses, over the pairs that
should overlap; the figures run.json stores are those of the parts they come from.
"""

from __future__ import annotations

import csv
from dataclasses import replace
from datetime import datetime, timedelta
from pathlib import Path

import numpy as np
import pytest

from waterway_gui.core.georef import check as gc
from waterway_gui.core.georef.footprint import default_gsd, footprint
from waterway_gui.core.georef.matching import (
    FrameFeatures,
    MatchOptions,
    TiePair,
    candidate_pairs,
    load_ties,
)
from waterway_gui.core.georef.seams import seam_error
from waterway_gui.core.georef.verdict import map_verdict
from waterway_gui.core.progress import Progress
from waterway_gui.core.refine import epoch
from waterway_gui.core.refine.ekf import EkfSettings
from waterway_gui.core.refine.robust import Repair, RobustSettings
from waterway_gui.core.sim.simulate import SimConfig, plan_flight
from waterway_gui.core.survey.camera import m3e_wide
from waterway_gui.core.survey.geodesy import WorkingCRS
from waterway_gui.core.survey.pos import read_pos_csv
from waterway_gui.core.survey.pose import GroundPlane, Pose
from waterway_gui.core.survey.reader import Exposure, Survey

GROUND_Z = 2.0
E0, N0 = 500_000.0, 3_300_000.0
WATER = (0, 1)             # the pair whose tie pass finds too few matches (water)
EIGHT = (1, 2)             # the pair whose tie pass finds just enough (MatchOptions().min_matches)
# Under bench/mutation.py (mutmut's copy runs from mutants/) the fixture is made for each test:
# mutmut runs for a mutant only the tests that called the mutated function.
SCOPE = "function" if Path(__file__).resolve().parents[1].name == "mutants" else "module"


def _survey(seed: int = 0):
    """A serpentine flight recorded with POS errors, and its true poses."""
    rng = np.random.default_rng(seed)
    cfg = SimConfig(n_strips=3, frames_per_strip=4, scale=0.1)
    cam = m3e_wide(cfg.scale)
    plan, _, _ = plan_flight(cfg, cam)
    crs = WorkingCRS(32649)
    t0 = datetime(2026, 5, 4, 10, 0, 0)
    exposures = []
    for k, (px, py, heading, strip) in enumerate(plan):
        lat, lon = crs.to_geographic(E0 + px + rng.normal(0, 1.0), N0 + py + rng.normal(0, 1.0))
        exposures.append(Exposure(f"DJI_{k:04d}.JPG", Path(f"DJI_{k:04d}.JPG"), cam.width, cam.height,
                                  float(lat), float(lon), 100.0 + rng.normal(0, 0.5), heading + rng.normal(0, 1.0),
                                  -90.0 + rng.normal(0, 0.5), rng.normal(0, 0.5), t0 + timedelta(seconds=9.5 * k),
                                  strip=int(strip)))
    s = Survey(Path("flight"), exposures, cam, crs, GROUND_Z)
    recorded = s.poses()
    true = [Pose(p.C - rng.normal(0, 1.0, 3) * [1, 1, 0.3], p.R @ _small_rotation(rng, 0.01)) for p in recorded]
    return s, true


def _small_rotation(rng, angle: float) -> np.ndarray:
    a = rng.normal(0, angle, 3)
    k = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + k + k @ k / 2


class FakeMatcher:
    """``survey_ties`` from the true geometry: every pair predicted to overlap by the poses
    given (but those skipped) gets ground points seen by both true frames, some twice at the
    same spot (SIFT's keypoint per orientation); the water pair gets 3. Records each call."""

    def __init__(self, true, cam, ground):
        self.true, self.cam, self.ground = true, cam, ground
        self.calls: list[dict] = []

    def __call__(self, survey, poses, ground, options=None, progress=None, skip=None, features=None):
        self.calls.append({"survey": survey, "poses": poses, "skip": set(skip or ()), "features": features,
                           "options": options, "ground": ground, "progress": progress,
                           "known": set(features or ())})
        if progress is not None:
            progress.update(1.0, "matched")
        if features is not None:
            for k in range(len(poses)):
                features[(k, 0, 0)] = FrameFeatures(np.zeros((0, 2)), np.zeros((0, 128), np.float32))
        out = []
        strips = [x.strip for x in survey.exposures]
        for i, j, kind, _ in candidate_pairs(poses, self.cam, self.ground, strips, MatchOptions(margin_m=0)):
            if (i, j) in (skip or ()):
                continue
            t = self._pair(i, j, kind)
            if t is not None:
                out.append(t)
        return out

    def _pair(self, i, j, kind):
        rng = np.random.default_rng(100 * i + j)
        area = footprint(self.true[i], self.cam, self.ground).intersection(
            footprint(self.true[j], self.cam, self.ground))
        if area.area < 20.0:
            return None
        minx, miny, maxx, maxy = area.bounds
        pts = np.column_stack([rng.uniform(minx, maxx, 40), rng.uniform(miny, maxy, 40), np.full(40, GROUND_Z)])
        ui, vi, fi = self.true[i].project(self.cam, pts)
        uj, vj, fj = self.true[j].project(self.cam, pts)
        w, h = self.cam.width - 1, self.cam.height - 1
        ok = fi & fj & (ui > 0) & (uj > 0) & (ui < w) & (uj < w) & (vi > 0) & (vj > 0) & (vi < h) & (vj < h)
        uv_i = np.column_stack([ui[ok], vi[ok]]) + rng.normal(0, 0.2, (ok.sum(), 2))
        uv_j = np.column_stack([uj[ok], vj[ok]]) + rng.normal(0, 0.2, (ok.sum(), 2))
        twice = np.arange(0, len(uv_i), 5)
        uv_i, uv_j = np.vstack([uv_i, uv_i[twice]]), np.vstack([uv_j, uv_j[twice] + 0.05])
        if (i, j) == WATER:
            uv_i, uv_j = uv_i[:3], uv_j[:3]
        if (i, j) == EIGHT:
            uv_i, uv_j = uv_i[:8], uv_j[:8]
        return TiePair(i, j, kind, uv_i, uv_j, len(uv_i) + 7)


@pytest.fixture(scope=SCOPE)
def refined():
    """``refine_epoch`` with the images replaced (the gross-error check repairs frame 5's yaw
    and excludes frame 7; the matcher is :class:`FakeMatcher`), spies on what the solver and the
    check figure are given."""
    s, true = _survey()
    ground = GroundPlane(GROUND_Z)
    matcher = FakeMatcher(true, s.camera, ground)
    repaired = replace(s, exposures=[replace(x, yaw=x.yaw + 0.5) if k == 5 else x
                                     for k, x in enumerate(s.exposures)])
    repairs = [Repair(s.exposures[5].name, "yaw off", "yaw corrected")]
    seen: dict = {"repair": [], "solver": [], "check": [], "block": []}
    real_refine, real_check, real_block = epoch.refine_survey, epoch.check_refinement, epoch.check_block

    def repair(survey, loader, g, robust, progress=None, work_dir=None):
        seen["repair"].append((survey, loader, g, robust))
        progress.update(1.0, "checked")
        return repaired, repairs, [7]

    def solver(*args, **kwargs):
        seen["solver"].append((args, kwargs))
        return real_refine(*args, **kwargs)

    def check(*args, **kwargs):
        seen["check"].append((args, kwargs))
        return real_check(*args, **kwargs)

    def block(*args, **kwargs):
        seen["block"].append((args, kwargs))
        return real_block(*args, **kwargs)

    messages: list[tuple[str, str]] = []
    progress = Progress(lambda step, f, msg: messages.append((step, msg)), min_interval_s=0.0)
    settings = EkfSettings(adapt=False)
    checks = RobustSettings(jump_min_m=9.0)
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(epoch, "check_and_repair", repair)
        mp.setattr(epoch, "image_loader", lambda survey: ("loader", survey))
        mp.setattr(epoch, "survey_ties", matcher)
        mp.setattr(epoch, "refine_survey", solver)
        mp.setattr(epoch, "check_refinement", check)
        mp.setattr(epoch, "check_block", block)
        res = epoch.refine_epoch(s, ground, progress=progress, label="before", settings=settings, robust=checks)
    return res, s, repaired, true, ground, matcher, seen, messages, settings


def _spots(ties) -> set[tuple]:
    return {(t.i, t.j, float(u), float(v)) for t in ties for u, v in np.round(t.uv_i, 1)}


def _rows(ties) -> list[tuple]:
    return sorted((t.i, t.j, *map(float, a), *map(float, b)) for t in ties for a, b in zip(t.uv_i, t.uv_j))


def test_the_solver_is_given_the_fitted_ties_and_never_a_held_out_one(refined):
    res, _, repaired, _, ground, matcher, seen, _, settings = refined
    assert len(seen["solver"]) == 1 and len(seen["check"]) == 1
    (args, kwargs), (cargs, _) = seen["solver"][0], seen["check"][0]
    solver_survey, solver_ties = args[0], args[1]
    held = cargs[5]
    assert res.ties and _rows(res.ties) == _rows(solver_ties + held)          # every tie on one side
    assert not _spots(solver_ties) & _spots(held)                              # a spot on one side only
    total = sum(t.count for t in res.ties)
    assert sum(t.count for t in held) == pytest.approx(gc.HOLDOUT_SHARE * total, rel=0.25)
    assert solver_survey is repaired and args[2] is ground
    assert args[3:6] == (res.gsd, "ekf-rts", settings) and kwargs["datum"] == "gnss"
    assert res.refinement is not None and res.refinement.method == "ekf-rts"


def test_everything_after_the_gross_error_check_is_of_the_repaired_survey(refined):
    res, s, repaired, _, ground, matcher, seen, _, _ = refined
    (survey, loader, g, robust), = seen["repair"]
    assert survey is s and loader == ("loader", s) and g is ground and robust == RobustSettings(jump_min_m=9.0)
    assert res.survey is repaired and res.repairs[0].image == s.exposures[5].name and res.excluded == [7]
    tie_pass = matcher.calls[0]
    assert tie_pass["survey"] is repaired and tie_pass["skip"] == set() and tie_pass["ground"] is ground
    assert [p.C.tolist() for p in tie_pass["poses"]] == [p.C.tolist() for p in repaired.poses()]
    assert np.allclose(tie_pass["poses"][5].R, repaired.poses()[5].R) and \
        not np.allclose(tie_pass["poses"][5].R, s.poses()[5].R)
    assert res.gsd == default_gsd(repaired.poses(), s.camera, ground)
    assert res.figures("before")["before_excluded"] == [s.exposures[7].name]


def test_the_seams_are_measured_on_the_fitted_ties_before_and_after(refined):
    """The raw and refined seam figures are those of the fitted ties (not the held-out ones)
    at the recorded and at the refined poses, each on its ground (the refined ones on the plane
    the refinement solved on, with the slope it found): refinement closes them."""
    res, _, repaired, _, _, _, seen, _, _ = refined
    fit = seen["solver"][0][0][1]
    assert isinstance(res.refinement.ground, GroundPlane) and res.refinement.ground.z == GROUND_Z
    for rep, poses, ground in ((res.raw, repaired.poses(), GroundPlane(GROUND_Z)),
                               (res.refined, res.refinement.poses, res.refinement.ground)):
        want = seam_error(fit, poses, repaired.camera, ground, res.gsd)
        assert (rep.median_px, rep.p95_px, rep.count, rep.pairs_measured) == \
            (want.median_px, want.p95_px, want.count, want.pairs_measured)
    assert res.refined.p95_px < 0.5 * res.raw.p95_px and res.refined.median_px < 1.0


def test_the_check_figure_is_of_the_held_out_points_and_a_fresh_pass_at_the_refined_poses(refined):
    """The check is measured at the refined poses on the held-out points and on a fresh matching
    pass (reusing the tie pass's features) over exactly the pairs that gave no usable tie."""
    res, _, repaired, _, ground, matcher, seen, _, _ = refined
    (cargs, ckw), = seen["check"]
    assert cargs[0] is repaired and cargs[1] is res.refinement.poses and cargs[2] is res.refinement.ground
    assert cargs[3] == res.gsd and cargs[4] is res.ties
    assert len(matcher.calls) == 2
    tie_pass, fresh = matcher.calls
    assert fresh["poses"] is res.refinement.poses and fresh["survey"] is repaired and fresh["ground"] is res.refinement.ground
    assert fresh["progress"].step == "check points before" and tie_pass["progress"].step == "ties before"
    assert fresh["features"] is tie_pass["features"] and fresh["known"] == {(k, 0, 0) for k in range(12)}
    usable = {(t.i, t.j) for t in res.ties if t.count >= MatchOptions().min_matches}
    assert WATER not in usable and EIGHT in usable and fresh["skip"] == usable
    assert fresh["options"] == MatchOptions()
    (bargs, _), = seen["block"]
    check_ties = bargs[0]
    assert {(t.i, t.j) for t in check_ties} == {(t.i, t.j) for t in res.ties}
    assert _rows([t for t in check_ties if (t.i, t.j) != WATER]) == _rows([t for t in cargs[5] if (t.i, t.j) != WATER])
    assert bargs[1] is res.refinement.poses
    again = gc.check_block(check_ties, res.refinement.poses, repaired.camera, res.refinement.ground, res.gsd, repaired.names,
                           bargs[6])
    assert res.check.to_dict() == again.to_dict()
    assert res.check.count == sum(t.count for t in check_ties if t.count >= gc.MIN_CHECK_POINTS) > 0
    assert res.check.median_px < 1.0


def test_the_check_expects_every_pair_that_overlaps_by_three_per_cent_of_a_frame(refined):
    res, _, repaired, _, ground, _, seen, _, _ = refined
    (bargs, _), = seen["block"]
    expected = set(bargs[6])
    fps = [footprint(p, repaired.camera, res.refinement.ground) for p in res.refinement.poses]
    least = min(f.area for f in fps)
    shares = {(i, j): fps[i].intersection(fps[j]).area / least
              for i in range(len(fps)) for j in range(i + 1, len(fps))}
    assert expected == {p for p, a in shares.items() if a >= epoch.EXPECTED_OVERLAP}
    assert expected and {(t.i, t.j) for t in res.ties} - expected       # a corner's ties: not expected
    assert bargs[2] is repaired.camera and bargs[3] is res.refinement.ground and bargs[4] == res.gsd
    assert bargs[5] == repaired.names


def test_the_figures_are_those_of_their_parts(refined):
    res, s, repaired, _, _, _, _, _, _ = refined
    f = res.figures("after")
    assert all(k.startswith("after_") for k in f)
    assert f["after_repairs"] == [r.to_dict() for r in res.repairs] and f["after_repairs"][0]["image"] == "DJI_0005.JPG"
    assert f["after_excluded"] == ["DJI_0007.JPG"]
    assert f["after_seam_check"] == res.check.summary() and f["after_check"] == res.check.to_dict()
    assert f["after_verdict"] == map_verdict(res.check, res.refinement.info.get("error_model")) == res.verdict
    assert f["after_frames"] == 12 and f["after_skipped"] == repaired.skipped
    assert f["after_start"] == str(s.exposures[0].time) == "2026-05-04 10:00:00"
    assert f["after_crs_epsg"] == 32649
    for tag, rep in (("raw", res.raw), ("refined", res.refined)):
        assert f[f"after_seam_{tag}"] == {"median_px": rep.median_px, "p95_px": rep.p95_px, "count": rep.count,
                                          "pairs": rep.pairs_measured, "pairs_too_few": rep.pairs_too_few}
    assert f["after_seam_raw"]["p95_px"] > f["after_seam_refined"]["p95_px"]
    assert f["after_error_model"] == res.refinement.info["error_model"]
    model = res.refinement.info.pop("error_model")
    try:
        assert not any(k.endswith("error_model") for k in res.figures("after"))
    finally:
        res.refinement.info["error_model"] = model


def test_progress_names_each_step_of_the_epoch(refined):
    *_, messages, _ = refined
    assert {step for step, _ in messages} == {"check before", "ties before", "refine before", "check points before"}


def test_write_epoch_writes_what_the_refinement_found(refined, tmp_path):
    res, *_ = refined
    pos, table, ties = tmp_path / "pos.csv", tmp_path / "residuals.csv", tmp_path / "ties.npz"
    epoch.write_epoch(res, pos)
    assert pos.exists() and not table.exists() and not ties.exists()
    epoch.write_epoch(res, pos, table, ties)
    records = read_pos_csv(pos)
    assert len(records) == 12
    with open(table, newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert [r[next(iter(r))] for r in rows] == res.survey.names
    frames = {f.image: f for f in res.check.frames}
    assert [(r["check_px"], r["check"]) for r in rows] == \
        [(f"{frames[n].median_px:.3f}", frames[n].status) for n in res.survey.names]
    back = load_ties(ties)
    assert _rows(back) == _rows(res.ties)


def test_another_method_datum_and_gsd_are_passed_on(monkeypatch):
    s, true = _survey(1)
    ground = GroundPlane(GROUND_Z)
    monkeypatch.setattr(epoch, "check_and_repair", lambda survey, *a, **k: (survey, [], []))
    monkeypatch.setattr(epoch, "image_loader", lambda survey: None)
    matcher = FakeMatcher(true, s.camera, ground)
    monkeypatch.setattr(epoch, "survey_ties", matcher)
    calls = []
    real = epoch.refine_survey
    monkeypatch.setattr(epoch, "refine_survey", lambda *a, **k: calls.append((a, k)) or real(*a, **k))
    match = MatchOptions(min_matches=10)
    messages = []
    progress = Progress(lambda step, f, msg: messages.append(step), min_interval_s=0.0)
    res = epoch.refine_epoch(s, ground, "none", "solver", gsd=0.05, match=match, progress=progress)
    (a, k), = calls
    assert a[3:5] == (0.05, "none") and k["datum"] == "solver" and res.gsd == 0.05
    assert set(messages) == {"ties", "check points"}          # no label: the steps' own names
    fit = a[1]
    for rep, poses in ((res.raw, s.poses()), (res.refined, res.refinement.poses)):   # at this GSD
        want = seam_error(fit, poses, s.camera, ground, 0.05)
        assert (rep.median_px, rep.p95_px) == (want.median_px, want.p95_px)
    assert [c["options"] for c in matcher.calls] == [match, match]
    assert matcher.calls[1]["skip"] == {(t.i, t.j) for t in res.ties if t.count >= 10}
    assert res.refinement.method == "none" and not res.refinement.corrections.any()
    assert res.check.median_px > 1.0            # the raw POS measured at its check points


@pytest.mark.parametrize("share,expected", [(0.029, False), (0.031, True), (0.2, True)])
def test_a_pair_is_expected_to_share_check_points_from_three_per_cent_of_a_frame(monkeypatch, share, expected):
    """Two nadir frames side by side, overlapping by ``share`` of a footprint (no search margin):
    the check expects check points of the pair from 3 %."""
    s, _ = _survey()
    ground = GroundPlane(GROUND_Z)
    p = s.poses()[0]
    fp = footprint(p, s.camera, ground)
    minx, _, maxx, _ = fp.bounds

    def moved(dx):
        return Pose(p.C + [dx, 0.0, 0.0], p.R)

    lo, hi = 0.0, maxx - minx                     # the shift that leaves ``share`` overlapping
    for _ in range(40):
        mid = (lo + hi) / 2
        lo, hi = (mid, hi) if footprint(moved(mid), s.camera, ground).intersection(fp).area > share * fp.area \
            else (lo, mid)
    other = moved(lo)
    assert footprint(other, s.camera, ground).intersection(fp).area / fp.area == pytest.approx(share, rel=1e-3)
    seen = []
    monkeypatch.setattr(epoch, "survey_ties", lambda *a, **k: [])
    monkeypatch.setattr(epoch, "check_block", lambda *a, **k: seen.append(a[6]))
    two = replace(s, exposures=s.exposures[:2])
    epoch.check_refinement(two, [p, other], ground, 0.05, [], [])
    assert seen == [[(0, 1)] if expected else []]
