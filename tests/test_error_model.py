"""The POS error model learnt from the survey (issue #37), on surveys rendered from REAL imagery
with the errors of a real consumer flight (per-exposure yaw scatter of 5° with a share of frames
10-15° off, the ground 4 m above take-off, flight-wide biases, a reversed strip), judged against
the errors the renderer drew (truth/), not against the model the solvers assume; and the map's
verdict on every run."""

from __future__ import annotations

import copy
import json
import os
import warnings
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from waterway_gui.core.georef.blocks import make_ground, survey_ties
from waterway_gui.core.georef.check import CheckReport, FrameCheck, check_block, split_ties
from waterway_gui.core.georef.footprint import default_gsd
from waterway_gui.core.georef.matching import MatchOptions
from waterway_gui.core.georef.verdict import FIT, NOT_USABLE, SEAMS, map_verdict
from waterway_gui.core.refine.ekf import EkfSettings
from waterway_gui.core.refine.epoch import refine_epoch
from waterway_gui.core.refine.robust import RobustSettings
from waterway_gui.core.refine.run import refine_survey
from waterway_gui.core.sim.simulate import Faults, PosErrorModel, SimConfig, simulate
from waterway_gui.core.survey.ground import GroundPlane
from waterway_gui.core.survey.reader import read_survey

DATA = Path(os.environ.get("WATERWAY_REAL_DATA", Path(__file__).resolve().parents[2] / "shared" / "data" / "real"))
needs_real = pytest.mark.skipif(not DATA.is_dir() and not os.environ.get("CI"),
                                reason=f"real data not found at {DATA}")


def _consumer(texture: str, seed: int) -> SimConfig:
    return SimConfig(n_strips=3, frames_per_strip=6, scale=0.15, seed=seed, texture=texture,
                     texture_dir=str(DATA), errors=PosErrorModel.consumer(),
                     faults=Faults(reversed_yaw_strip=1), after_epoch=False)


def _true_errors(src: Path, survey) -> np.ndarray:
    """The corrections the renderer's truth asks of the recorded POS (E, N, height above the
    assumed ground, yaw, pitch, roll), computed here from truth/, not by the solver's model."""
    truth = {t["recorded"]["image"]: t["true"] for t in json.loads((src / "truth" / "before_poses.json").read_text())}
    ground_true = json.loads((src / "truth" / "scene.json").read_text())["ground_z"]
    enu = survey.grid_positions()
    out = []
    for k, x in enumerate(survey.exposures):
        t = truth[x.name]
        e, n = survey.crs.to_grid(t["lat"], t["lon"])
        att = (np.array([t["yaw"], t["pitch"], t["roll"]]) - np.array([x.yaw, x.pitch, x.roll]) + 180) % 360 - 180
        out.append([e - enu[k, 0], n - enu[k, 1], (t["z"] - ground_true) - (enu[k, 2] - survey.ground_z), *att])
    return np.array(out)


@pytest.fixture(scope="module", params=[("mini", 1)], ids=["mini-1"])
def consumer(request, tmp_path_factory):
    """A rendered consumer-class survey, its truth, and both solvers with default settings
    and with the error model fixed at its starting values."""
    texture, seed = request.param
    src = tmp_path_factory.mktemp(f"consumer_{texture}{seed}")
    simulate(src, _consumer(texture, seed))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        s = read_survey(src / "before")
    g = make_ground(s)
    runs = {(m, mode): refine_epoch(s, g, m, settings=st)
            for m in ("ekf-rts", "ba") for mode, st in (("adaptive", EkfSettings()), ("fixed", EkfSettings(adapt=False)))}
    return src, s, g, runs


@needs_real
def test_estimated_sigmas_recover_the_rendered_errors(consumer):
    """The per-exposure yaw scatter, the horizontal GNSS noise and the ground's height against
    the take-off point, as the ties estimate them, within 30 % of what the renderer drew (after
    the robust stage's repairs); the starting model said 0.35°, 0.35 m and 0 m. Measured on
    this render: yaw 7.00 / 6.50° (EKF-RTS / BA) for 6.66°, horizontal noise 0.60 / 0.57 m for
    0.48 m (over six renders 0.54-0.81 m for 0.48-0.57 m: the one pair that ties a frame lets
    it drift), ground 4.76 / 4.68 m for 4.51 m."""
    src, s, g, runs = consumer
    for method in ("ekf-rts", "ba"):
        res = runs[(method, "adaptive")]
        em = res.refinement.info["error_model"]
        true = _true_errors(src, res.survey)
        yaw_true = float(np.std(true[:, 3]))
        h_true = float(np.std(true[:, :2] - true[:, :2].mean(axis=0)))
        ground_true = -float(np.mean(true[:, 2]))
        assert em["assumed"]["noise_yaw_deg"] == pytest.approx(0.35)
        assert em["assumed"]["noise_h_m"] == pytest.approx(0.35)
        assert abs(em["estimated"]["noise_yaw_deg"] / yaw_true - 1) < 0.3, (method, em["estimated"], yaw_true)
        assert abs(em["estimated"]["noise_h_m"] / h_true - 1) < 0.3, (method, em["estimated"], h_true)
        assert abs(em["ground_offset_m"] / ground_true - 1) < 0.3, (method, em["ground_offset_m"], ground_true)
        assert em["chi2"]["ratio"] == pytest.approx(1.0, abs=0.3)


@needs_real
def test_learnt_model_keeps_the_check_seams_and_the_solvers_agree(consumer):
    """Held-out check points: the learnt model is no worse than the fixed one (within 10 %),
    EKF-RTS within 1.2x of the adjustment, and the map is fit for measurement."""
    _, _, _, runs = consumer
    med = {k: r.check.median_px for k, r in runs.items()}
    for method in ("ekf-rts", "ba"):
        assert med[(method, "adaptive")] <= 1.1 * med[(method, "fixed")], med
    assert med[("ekf-rts", "adaptive")] <= 1.2 * med[("ba", "adaptive")], med
    assert runs[("ekf-rts", "adaptive")].verdict["verdict"] == FIT


@needs_real
def test_a_wrong_starting_model_gives_the_same_result(consumer):
    """A start 10x too tight (0.035 m, 0.035°, 0.05 px) and one far too loose (the POS and the
    noise at 5 m and 20°, ties 5 px: beyond the diffuse start, so it runs from its own model)
    give the same check figure within 5 % and a yaw scatter within 30 % of the rendered one,
    for both solvers (the same ties, the same held-out check points). Measured on this render:
    check 0.340-0.345 px for all six (held-out points and the fresh pass), yaw 6.5-7.3° for 6.7° drawn. Kept at the assumed horizontal
    sigma and started from the assumed model, the tight start had given 1.21x (BA) and 1.49x
    (EKF-RTS, its yaw at the 30° ceiling); the tight start now solves its first round under
    the diffuse model (see the next test), which is what makes it agree."""
    src, _, g, runs = consumer
    for method in ("ekf-rts", "ba"):
        base = runs[(method, "adaptive")]
        fit, held = split_ties(base.ties)
        s = base.survey
        default = check_block(held, base.refinement.poses, s.camera, g, base.gsd, s.names)
        yaw_true = float(np.std(_true_errors(src, s)[:, 3]))
        loose = copy.deepcopy(s)
        for x in loose.exposures:
            x.std_h, x.std_v, x.std_att = 5.0, 5.0, 20.0
        starts = {"tight": (base.survey, EkfSettings(noise_pos=0.035, noise_att=0.035, tie_sigma_px=0.05)),
                  "loose": (loose, EkfSettings(noise_pos=5.0, noise_att=20.0, tie_sigma_px=5.0))}
        for name, (survey, st) in starts.items():
            ref = refine_survey(survey, fit, g, base.gsd, method, st)
            em = ref.info["error_model"]
            assert em["assumed"]["noise_yaw_deg"] == pytest.approx(0.035 if name == "tight" else 20.0)
            check = check_block(held, ref.poses, s.camera, g, base.gsd, s.names)
            assert check.median_px == pytest.approx(default.median_px, rel=0.05), (method, name, check.median_px)
            assert em["estimated"]["noise_yaw_deg"] == pytest.approx(yaw_true, rel=0.3), (method, name, em)


SLOPE = (0.03, 0.0)      # the rendered ground rises 3 % to the east (9 m across the block)


@pytest.fixture(scope="module")
def sloped(tmp_path_factory):
    """The consumer render over a ground sloping 3 % (9 m across the block's 300 m, at 100 m
    height), refined by both solvers with the slope estimated (the default) and by EKF-RTS on
    the level plane; the true poses on the true ground for the independent figure."""
    src = tmp_path_factory.mktemp("sloped")
    simulate(src, replace(_consumer("mini", 1), ground_slope=SLOPE))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        s = read_survey(src / "before")
    g = make_ground(s)
    runs = {"ekf-rts": refine_epoch(s, g, "ekf-rts"), "ba": refine_epoch(s, g, "ba"),
            "level": refine_epoch(s, g, "ekf-rts", settings=EkfSettings(ground_tilt=False))}
    scene = json.loads((src / "truth" / "scene.json").read_text())
    true_ground = GroundPlane(scene["ground_z"], SLOPE, tuple(scene["epochs"]["before"]["ground_origin"]))
    truth = {t["recorded"]["image"]: t["true"] for t in json.loads((src / "truth" / "before_poses.json").read_text())}
    return runs, truth, true_ground


def _footprint_error_px(run, truth: dict, true_ground) -> np.ndarray:
    """Where each frame's 3 x 3 image grid lands on the solved ground, against where the true
    pose puts it on the true ground, after the block's best similarity (no ground control: its
    place, turn and scale are the GNSS's), in ground pixels: what the DOM shows, from truth/."""
    from waterway_gui.core.refine.run import fit_similarity
    from waterway_gui.core.survey.pose import Pose

    s, cam = run.survey, run.survey.camera
    u, v = np.meshgrid([0.1, 0.5, 0.9], [0.1, 0.5, 0.9])
    u, v = u.ravel() * cam.width, v.ravel() * cam.height
    got, want = [], []
    for x, p in zip(s.exposures, run.refinement.poses):
        t = truth[x.name]
        e, n = s.crs.to_grid(t["lat"], t["lon"])
        tp = Pose.from_dji(e, n, t["z"], t["yaw"], t["pitch"], t["roll"], float(s.crs.convergence_deg(t["lat"], t["lon"])))
        got.append(run.refinement.ground.intersect(p, p.rays(cam, u, v))[:, :2])
        want.append(true_ground.intersect(tp, tp.rays(cam, u, v))[:, :2])
    got, want = np.vstack(got), np.vstack(want)
    rot, scale, _ = fit_similarity(got, want)
    return np.hypot(*(scale * (got - got.mean(0)) @ rot.T - (want - want.mean(0))).T) / run.gsd


@needs_real
def test_the_grounds_slope_is_estimated_with_the_poses(sloped):
    """Relative altitude is level over the take-off point, the ground under the flight is not.
    Both solvers find the rendered slope (3 % up towards 90°) within 10 % and 10°, and its map
    is where the truth puts it: the frames' footprints against the true poses on the true
    ground, RMS within 5 px and under a third of the level plane's. Measured on this render:
    2.96 % towards 93.5-93.7° for both solvers, footprints 2.6-2.7 px RMS against 80 px (EKF-RTS)
    and 14 px (BA) on the level plane, where EKF-RTS let the block shrink to 0.78 of its height
    and BA's tilt and yaw sigmas ran to their 30° ceiling. (With 1 % northward added, this seed
    leaves 3 of the reversed strip's frames unrepaired whichever the ground: the verdict says
    "not usable", and a footprint RMS is of those frames.)"""
    runs, truth, true_ground = sloped
    grade, uphill = np.hypot(*SLOPE) * 100, np.degrees(np.arctan2(*SLOPE)) % 360
    errors = {}
    for method in ("ekf-rts", "ba"):
        gt = runs[method].refinement.info["error_model"]["ground_tilt"]
        assert gt["percent"] == pytest.approx(grade, rel=0.1) and abs(gt["uphill_deg"] - uphill) < 10.0, (method, gt)
        assert 0 < gt["sigma_percent"] < 0.5 and gt["seen"] and gt["applied"]
        assert runs[method].refinement.ground.slope == pytest.approx((gt["slope_e"], gt["slope_n"]))
        errors[method] = float(np.sqrt(np.mean(_footprint_error_px(runs[method], truth, true_ground) ** 2)))
    level = float(np.sqrt(np.mean(_footprint_error_px(runs["level"], truth, true_ground) ** 2)))
    assert "ground_tilt" not in runs["level"].refinement.info["error_model"]
    assert all(rms < 5.0 and rms < level / 3 for rms in errors.values()), (errors, level)


@needs_real
def test_a_level_ground_is_found_level(consumer):
    """Over the level render the slope found is small (measured 0.16 %: 0.5 m across 300 m)."""
    _, _, _, runs = consumer
    for method in ("ekf-rts", "ba"):
        assert runs[(method, "adaptive")].refinement.info["error_model"]["ground_tilt"]["percent"] < 0.4


def test_a_sloping_plane_is_hit_where_it_lies():
    """GroundPlane with a slope: every ray's hit lies on the plane, a nadir ray hits it at the
    plane's elevation under the camera, and a level plane's hits are the level formula's."""
    from waterway_gui.core.survey.pose import Pose

    plane = GroundPlane(10.0, (0.03, -0.02), (500.0, 800.0))
    pose = Pose.from_dji(620.0, 760.0, 110.0, 30.0, -80.0, 2.0, 0.0)
    rng = np.random.default_rng(3)
    rays = np.column_stack([rng.uniform(-0.5, 0.5, (50, 2)), -np.ones(50)])
    hit = plane.intersect(pose, rays)
    np.testing.assert_allclose(hit[:, 2], plane.elevation(hit[:, 0], hit[:, 1]), atol=1e-9)
    direction = (hit - pose.C) / np.linalg.norm(hit - pose.C, axis=1)[:, None]
    np.testing.assert_allclose(direction, rays / np.linalg.norm(rays, axis=1)[:, None], atol=1e-9)
    down = plane.intersect(pose, np.array([[0.0, 0.0, -1.0]]))[0]
    assert down[:2] == pytest.approx(pose.C[:2]) and down[2] == pytest.approx(10.0 + 0.03 * 120 + 0.02 * 40)
    level = GroundPlane(10.0).intersect(pose, rays)
    t = (10.0 - pose.C[2]) / rays[:, 2]
    np.testing.assert_allclose(level, pose.C + rays * t[:, None], atol=1e-9)
    assert np.isnan(plane.intersect(pose, np.array([[0.0, 0.0, 1.0]]))).all()


def test_the_first_round_starts_diffuse_unless_told_otherwise(sim_small, monkeypatch):
    """The first solution is made under the assumed sigmas widened to the diffuse start (at
    least 3.5 m, 3.5° and 5 px), so that a start too tight gates no tie out; with
    ``adapt_start="assumed"`` under the sigmas as given; the report says which start ran."""
    import waterway_gui.core.refine.ba as ba

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        s = read_survey(sim_small / "before")
    g = make_ground(s)
    gsd = default_gsd(s.poses(), s.camera, g)
    fit, _ = split_ties(survey_ties(s, s.poses(), g, MatchOptions()))
    solve = ba.bundle_adjust
    first: dict = {}

    def spy(*args, **kw):
        first.setdefault("prior", kw["prior"])
        return solve(*args, **kw)

    monkeypatch.setattr(ba, "bundle_adjust", spy)
    for start in ("diffuse", "assumed"):
        first.clear()
        ref = refine_survey(s, fit, g, gsd, "ba", EkfSettings(adapt_start=start, adapt_rounds=2))
        prior = first["prior"]
        sig = np.median(prior.sig_n, axis=0)
        if start == "diffuse":
            assert sig[0] == pytest.approx(3.5) and sig[2] == pytest.approx(3.5)
            assert sig[3:] == pytest.approx([3.5] * 3)
            assert prior.tie_sigma == pytest.approx(5.0 * gsd)
        else:
            assert sig[3:] == pytest.approx([0.35] * 3, rel=0.02)
            assert prior.tie_sigma == pytest.approx(0.5 * gsd)
        assert ref.info["error_model"]["start"] == start


@needs_real
def test_frames_left_180_degrees_off_make_the_map_not_usable(tmp_path):
    """Frames left 180° off (here the robust stage told to repair no turn, as it cannot when
    the images decide nothing: the old stage left three frames of this render's reversed
    strip so) tie to no neighbour, the rest of the block measures 0.3 px at its check points,
    and the verdict must not say "fit": it says "not usable" and blames exactly those frames."""
    simulate(tmp_path, _consumer("mini", 2))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        s = read_survey(tmp_path / "before")
    res = refine_epoch(s, make_ground(s), robust=RobustSettings(flip_min=180.5))
    err = _true_errors(tmp_path, res.survey)[:, 3]
    wrong = {x.name for x, e in zip(res.survey.exposures, err) if abs(e) > 90}
    assert len(wrong) == 6
    assert res.verdict["verdict"] == NOT_USABLE
    assert wrong == set(res.verdict["frames"])


def test_raw_pos_is_not_usable_and_a_refined_map_is_fit(sim_small, capsys):
    """A raw-POS refinement of a simulated survey is "not usable" and says so on a warning line
    naming the figure and the frames; the refined one is "fit" without a warning."""
    from waterway_gui.cli import main

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        s = read_survey(sim_small / "before")
    g = make_ground(s)
    raw = refine_epoch(s, g, "none")
    assert raw.verdict["verdict"] == NOT_USABLE and raw.verdict["frames"]
    assert refine_epoch(s, g, "ekf-rts").verdict["verdict"] == FIT
    out = sim_small.parent / "verdict_raw.csv"
    assert main(["refine", str(sim_small / "before"), "--out", str(out), "--method", "none"]) == 0
    err = capsys.readouterr()
    lines = [ln for ln in (err.out + err.err).splitlines() if ln.startswith("warning:") and "not usable" in ln]
    assert lines and "check points median" in lines[0] and "frames to blame" in lines[0], err


def _check(median: float | None, p95: float | None, frames=()) -> CheckReport:
    return CheckReport(gsd=0.05, median_px=median, p95_px=p95, count=0 if median is None else 200,
                       frames=[FrameCheck(n, 2, 2, 0, m, "ok") for n, m in frames])


def test_verdict_thresholds_and_frames_to_blame():
    """Fit, visible seams, not usable by the stated thresholds; the worst frames first; a block
    pulled onto its ground is not usable whatever its seams; no check point is no verdict."""
    assert map_verdict(_check(0.4, 1.2))["verdict"] == FIT
    v = map_verdict(_check(2.0, 9.0, [("a", 1.0), ("b", 12.0), ("c", 5.0)]))
    assert v["verdict"] == SEAMS and v["frames"] == ["b", "c"]
    assert "0.10 m" in v["reason"]      # 2 px at 5 cm
    assert map_verdict(_check(20.0, 60.0))["verdict"] == NOT_USABLE
    assert map_verdict(_check(0.1, 0.2), {"height_ratio": 0.05})["verdict"] == NOT_USABLE
    assert map_verdict(_check(None, None))["verdict"] == "unverified"
    few = _check(0.4, 1.2, [(f"f{k}", 0.4) for k in range(20)])
    few.frames[3].status = "unverified"
    v = map_verdict(few)
    assert v["verdict"] == SEAMS and v["frames"] == ["f3"]
