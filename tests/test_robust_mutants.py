"""The gross-error check (core/refine/robust.py) on a flight whose frame features are ground
points seen by the true poses (no images: seconds, so that ``bench/mutation.py`` can run it for
every mutant): no repair of a flight without faults; a frame or a strip turned by 90/180° is
turned back (to its true yaw) and nothing else; a position jump or a duplicate is interpolated
from its strip and de-weighted; an altitude drift is corrected; a frame that cannot be placed
is left out; what the images cannot decide is reported as suspect, not repaired.
"""

from __future__ import annotations

from dataclasses import replace
from datetime import datetime, timedelta
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from waterway_gui.core.errors import InputError
from waterway_gui.core.georef.footprint import footprint
from waterway_gui.core.progress import Progress
from waterway_gui.core.refine import robust
from waterway_gui.core.refine.robust import RobustSettings, check_and_repair
from waterway_gui.core.sim.simulate import SimConfig, plan_flight
from waterway_gui.core.survey.camera import m3e_wide
from waterway_gui.core.survey.geodesy import WorkingCRS
from waterway_gui.core.survey.pose import GroundPlane, Pose
from waterway_gui.core.survey.reader import Exposure, Survey

GROUND_Z = 2.0
E0, N0 = 500_000.0, 3_300_000.0
CRS = WorkingCRS(32649)


def _flight(seed: int = 0, n_strips: int = 3, per_strip: int = 6, yaw_scatter: float = 2.0, climb: float = 0.0):
    """True exposures of a serpentine flight (``yaw_scatter``: degrees of yaw scatter, a consumer
    flight's 5-15; ``climb``: metres the flight climbs from the first frame to the last)."""
    rng = np.random.default_rng(seed)
    cfg = SimConfig(n_strips=n_strips, frames_per_strip=per_strip, scale=0.1)
    cam = m3e_wide(cfg.scale)
    plan, _, _ = plan_flight(cfg, cam)
    t0 = datetime(2026, 5, 4, 10, 0, 0)
    xs = []
    for k, (px, py, heading, strip) in enumerate(plan):
        lat, lon = CRS.to_geographic(E0 + px + rng.normal(0, 0.5), N0 + py + rng.normal(0, 0.5))
        xs.append(Exposure(f"DJI_{k:04d}.JPG", Path(f"DJI_{k:04d}.JPG"), cam.width, cam.height, float(lat),
                           float(lon), 100.0 + rng.normal(0, 0.2) + climb * k / (len(plan) - 1),
                           heading + rng.normal(0, yaw_scatter),
                           -90.0 + rng.normal(0, 0.3), rng.normal(0, 0.3), t0 + timedelta(seconds=4.0 * k),
                           rel_alt=98.0 + climb * k / (len(plan) - 1), strip=int(strip)))
    return Survey(Path("flight"), xs, cam, CRS, GROUND_Z)


class Scene:
    """Ground points with a descriptor each (two independent sets: the first and the second
    detector), and every frame's features: the points its true pose sees, where it sees them."""

    def __init__(self, truth: Survey, seed: int = 0, per_frame: int = 260, repeat: bool = False,
                 binary: bool = False):
        rng = np.random.default_rng(seed)
        self.truth, self.cam, self.ground = truth, truth.camera, GroundPlane(GROUND_Z)
        poses = truth.poses()
        fps = [footprint(p, self.cam, self.ground) for p in poses]
        minx, miny = np.min([f.bounds[:2] for f in fps], axis=0)
        maxx, maxy = np.max([f.bounds[2:] for f in fps], axis=0)
        n = int(per_frame * (maxx - minx) * (maxy - miny) / np.median([f.area for f in fps]))
        self.sets = []
        for _ in range(2):
            pts = np.column_stack([rng.uniform(minx, maxx, n), rng.uniform(miny, maxy, n), np.full(n, GROUND_Z)])
            desc = rng.integers(0, 256, (n, 32), np.uint8) if binary else rng.normal(0, 1, (n, 64)).astype(np.float32)
            if repeat:                        # a texture that repeats every 8 points: no unique match
                desc = desc[np.arange(n) % 8]
            self.sets.append((pts, desc))
        self.features = [[self._frame(p, pts, desc, rng) for p in poses] for pts, desc in self.sets]

    def _frame(self, pose: Pose, pts, desc, rng):
        u, v, ok = pose.project(self.cam, pts)
        ok &= (u > 0) & (v > 0) & (u < self.cam.width - 1) & (v < self.cam.height - 1)
        uv = np.column_stack([u[ok], v[ok]]) + rng.normal(0, 0.3, (ok.sum(), 2))
        if desc.dtype == np.uint8:            # binary: the top bit of 20 of 32 bytes flipped (20 bits of 256)
            seen = desc[ok].copy()
            flip = np.argsort(rng.random(seen.shape), axis=1)[:, :20]
            np.put_along_axis(seen, flip, np.take_along_axis(seen, flip, axis=1) ^ np.uint8(0x80), axis=1)
            return SimpleNamespace(uv=uv, desc=seen)
        return SimpleNamespace(uv=uv, desc=desc[ok] + rng.normal(0, 0.05, (ok.sum(), desc.shape[1])).astype(np.float32))

    def check(self, recorded: Survey, st: RobustSettings | None = None, monkeypatch=None, progress=None):
        """``check_and_repair`` of the recorded survey with these features for its frames."""
        calls = {"first": [], "second": []}

        def first(load_image, k, opts):
            calls["first"].append((load_image(k), opts))
            return self.features[0][k]

        def second(image, settings):
            calls["second"].append(image)
            return self.features[1][image]

        with pytest.MonkeyPatch.context() as mp:
            mp.setattr(robust, "frame_features", first)
            mp.setattr(robust, "_second_features", second)
            res = check_and_repair(recorded, lambda k: k, self.ground, st, progress)
        return (*res, calls)


# Under bench/mutation.py (mutmut's copy runs from mutants/) the fixtures are made for each test:
# mutmut runs for a mutant only the tests that called the mutated function.
SCOPE = "function" if Path(__file__).resolve().parents[1].name == "mutants" else "module"
N = 18


@pytest.fixture(scope=SCOPE)
def truth():
    return _flight()


@pytest.fixture(scope=SCOPE)
def scene(truth):
    return Scene(truth)


def _with(survey: Survey, **changes) -> Survey:
    """A copy with ``changes`` = {frame: {field: value}} applied to its exposures."""
    return replace(survey, exposures=[replace(x, **changes.get(f"f{k}", {})) for k, x in enumerate(survey.exposures)])


def _yaw_error(a: float, b: float) -> float:
    return abs((a - b + 180.0) % 360.0 - 180.0)


def _repairs(repairs, kind="repair"):
    return [r for r in repairs if r.kind == kind]


def test_a_flight_without_faults_gets_no_repair(truth, scene):
    messages = []
    progress = Progress(lambda step, f, msg: messages.append((f, msg)), min_interval_s=0.0)
    s, repairs, excluded, calls = scene.check(truth, progress=progress)
    assert repairs == [] and excluded == []
    assert s is not truth and [x.__dict__ for x in s.exposures] == [x.__dict__ for x in truth.exposures]
    assert all(a is not b for a, b in zip(s.exposures, truth.exposures))     # the input is left alone
    assert calls["second"] == []                                              # no turn to confirm
    frames = sorted(k for k, _ in calls["first"])
    assert frames == list(range(N)) and all(o.max_dim == 900 and o.n_features == 4000 for _, o in calls["first"])
    fractions = [f for f, _ in messages]
    assert fractions == sorted(fractions) and fractions[-1] == 1.0 and messages[-1][1] == "0 POS repairs"


@pytest.mark.parametrize("frame,deg", [(5, 180.0), (2, 90.0), (9, -90.0)])
def test_a_turned_frame_is_turned_back_and_nothing_else(truth, scene, frame, deg):
    recorded = _with(truth, **{f"f{frame}": {"yaw": truth.exposures[frame].yaw + deg}})
    s, repairs, excluded, calls = scene.check(recorded)
    fixed = _repairs(repairs)
    assert [r.image for r in fixed] == [truth.exposures[frame].name] and excluded == []
    assert f"{-deg:+.0f}°" in fixed[0].problem and "yaw corrected" in fixed[0].action
    assert _yaw_error(s.exposures[frame].yaw, truth.exposures[frame].yaw) < 1e-6
    assert s.exposures[frame].std_att >= 2.0
    assert all(s.exposures[k].yaw == truth.exposures[k].yaw for k in range(N) if k != frame)
    assert set(calls["second"]) >= {frame}
    assert recorded.exposures[frame].yaw == truth.exposures[frame].yaw + deg       # the input is left alone


def test_binary_descriptors_are_matched_by_their_hamming_distance(truth):
    """Features with binary descriptors (ORB-like), each seen with 20 of its 256 bits flipped (in
    the bytes' top bits: far in L2, near in Hamming): the turned frame is still found and turned
    back."""
    recorded = _with(truth, f5={"yaw": truth.exposures[5].yaw + 180.0})
    s, repairs, _, _ = Scene(truth, seed=2, per_frame=700, binary=True).check(recorded)
    assert [r.image for r in _repairs(repairs)] == [truth.exposures[5].name]
    assert _yaw_error(s.exposures[5].yaw, truth.exposures[5].yaw) < 1e-6


@pytest.mark.parametrize("binary", [False, True])
def test_the_matches_are_every_unambiguous_pair_of_any_two_frames(binary):
    """Two frames seeing the same points (and others each): every shared point is matched (two
    of them already), in pixel coordinates of each frame; a frame with fewer than two features
    matches nothing, and no match is two empty (0, 2) float32 arrays."""
    rng = np.random.default_rng(1)
    desc = rng.integers(0, 256, (40, 32), np.uint8) if binary else rng.normal(0, 1, (40, 64)).astype(np.float32)
    uv = rng.uniform(0, 500, (40, 2))

    def frame(idx, shift):
        return SimpleNamespace(uv=uv[idx] + shift, desc=desc[idx])

    for shared, others in ((2, 0), (2, 5), (3, 5), (25, 5)):
        fa, fb = frame(np.r_[:shared, 30:30 + others], 0.0), frame(np.r_[35:35 + others, :shared][::-1], 7.0)
        a, b = robust._matches(fa, fb)
        assert a.dtype == b.dtype == np.float32 and a.shape == b.shape == (shared, 2)
        np.testing.assert_allclose(b - a, 7.0, atol=1e-3)
        assert sorted(map(tuple, np.round(a, 3))) == sorted(map(tuple, np.round(uv[:shared].astype(np.float32), 3)))
    for few_a, few_b in ((1, 10), (10, 1), (0, 10), (1, 1)):
        a, b = robust._matches(frame(np.r_[:few_a], 0.0), frame(np.r_[:few_b], 0.0))
        assert a.shape == b.shape == (0, 2) and a.dtype == b.dtype == np.float32


def test_the_second_detector_sees_the_frame_coarser():
    """The detector that confirms a turn: at most 3000 keypoints, found on the frame reduced to
    0.6 of the first detector's size (fewer than the first's), in the full frame's pixels."""
    import cv2

    from waterway_gui.core.georef.matching import MatchOptions, detect_features

    rng = np.random.default_rng(0)                # texture at several scales: keypoints to spare
    acc = sum(cv2.GaussianBlur(rng.normal(0, 1, (900, 1200)), (0, 0), s) * s for s in (1.8, 2.5, 3.5, 5, 7))
    image = cv2.normalize(acc, None, 0, 255, cv2.NORM_MINMAX).astype(np.uint8)
    st = RobustSettings(max_dim=900)
    second = robust._second_features(image, st)
    first = detect_features(image, MatchOptions(max_dim=900, n_features=4000))
    assert len(second.uv) == 3000 and second.desc.shape == (3000, 128)
    assert (second.uv >= -1).all() and (second.uv[:, 0] <= 1200).all() and (second.uv[:, 1] <= 900).all()
    assert len(second.uv) < len(first.uv)
    small = detect_features(cv2.resize(image, (540, 405), interpolation=cv2.INTER_AREA),
                            MatchOptions(max_dim=540, n_features=3000))
    np.testing.assert_allclose(np.sort(second.uv[:, 0])[:50], np.sort(small.uv[:, 0] * 1200 / 540)[:50], atol=2.0)


def test_a_reversed_strip_is_turned_back_and_no_frame_turned_wrong(truth, scene):
    """A strip recorded 180° off: its frames are turned back to their true yaws, most of them
    (a strip's frame can be left, see test_error_model), and no other frame is turned."""
    strip = [k for k, x in enumerate(truth.exposures) if x.strip == 1]
    recorded = _with(truth, **{f"f{k}": {"yaw": truth.exposures[k].yaw + 180.0} for k in strip})
    s, repairs, excluded, _ = scene.check(recorded)
    turned = {r.image for r in _repairs(repairs)}
    assert turned <= {truth.exposures[k].name for k in strip} and len(turned) >= len(strip) - 1
    for x, t, r in zip(s.exposures, truth.exposures, recorded.exposures):
        assert _yaw_error(x.yaw, t.yaw if x.name in turned else r.yaw) < 1e-6


def test_a_position_jump_is_interpolated_from_its_strip_and_de_weighted(truth, scene):
    k = 9
    e, n = CRS.to_grid(truth.exposures[k].lat, truth.exposures[k].lon)
    lat, lon = CRS.to_geographic(e + 25.0, n - 12.0)
    recorded = _with(truth, f9={"lat": float(lat), "lon": float(lon)})
    st = RobustSettings(jump_std_m=4.0)
    s, repairs, excluded, _ = scene.check(recorded, st)
    fixed = _repairs(repairs)
    assert [r.image for r in fixed] == [truth.exposures[k].name] and excluded == []
    jump = float(fixed[0].problem.split("position jump of ")[1].split(" m ")[0])
    assert abs(jump - np.hypot(25.0, 12.0)) < 2.0 and "σ 4 m" in fixed[0].action
    assert np.hypot(*np.subtract(CRS.to_grid(s.exposures[k].lat, s.exposures[k].lon), (e, n))) < 3.0
    assert s.exposures[k].std_h == 4.0 and all(s.exposures[j].std_h == truth.exposures[j].std_h
                                                  for j in range(N) if j != k)


def test_a_position_duplicated_from_the_previous_frame_is_interpolated(truth, scene):
    k = 2
    recorded = _with(truth, f2={"lat": truth.exposures[1].lat, "lon": truth.exposures[1].lon})
    s, repairs, _, _ = scene.check(recorded, RobustSettings(jump_min_m=500.0))   # not taken for a jump
    fixed = _repairs(repairs)
    assert [(r.image, r.problem) for r in fixed] == [(truth.exposures[k].name,
                                                      "position duplicated from the previous frame")]
    e, n = CRS.to_grid(truth.exposures[k].lat, truth.exposures[k].lon)
    assert np.hypot(*np.subtract(CRS.to_grid(s.exposures[k].lat, s.exposures[k].lon), (e, n))) < 3.0
    assert s.exposures[k].std_h == RobustSettings().jump_std_m


def test_a_small_position_error_is_left_to_the_refinement(truth, scene):
    e, n = CRS.to_grid(truth.exposures[6].lat, truth.exposures[6].lon)
    lat, lon = CRS.to_geographic(e + 4.0, n)
    s, repairs, _, _ = scene.check(_with(truth, f6={"lat": float(lat), "lon": float(lon)}))
    assert _repairs(repairs) == [] and s.exposures[6].lat == float(lat)


def test_an_altitude_drift_is_corrected_by_the_image_scale(truth, scene):
    """The recorded heights drift by 12 m over the flight; the scale between frames puts them
    back (heights above the ground within 1 m), the relative altitude with them."""
    n = len(truth.exposures)
    drift = np.linspace(0, 12.0, n)
    recorded = _with(truth, **{f"f{k}": {"alt": truth.exposures[k].alt + drift[k],
                                          "rel_alt": truth.exposures[k].rel_alt + drift[k]} for k in range(n)})
    s, repairs, _, _ = scene.check(recorded)
    fixed = _repairs(repairs)
    assert fixed and all("altitude drift" in r.problem for r in fixed)
    assert {x.name for x, d in zip(truth.exposures, drift) if d >= 1.5} <= {r.image for r in fixed}
    alt = np.array([x.alt for x in s.exposures]) - np.array([x.alt for x in truth.exposures])
    assert np.abs(alt).max() < 0.15 * drift.max()
    moved = [(x.alt - r.alt, x.rel_alt - r.rel_alt) for x, r in zip(s.exposures, recorded.exposures)]
    np.testing.assert_allclose(*np.transpose(moved), atol=1e-9)      # the relative altitude alike
    assert s.exposures[0].alt == recorded.exposures[0].alt          # anchored on the first frame


def test_a_climbing_flight_recorded_right_gets_no_altitude_repair():
    """The flight climbs 15 m, its heights recorded as flown: the scale between frames is what
    the recorded heights predict, no drift is found."""
    truth = _flight(climb=15.0)
    s, repairs, _, _ = Scene(truth).check(truth)
    assert repairs == [] and [x.alt for x in s.exposures] == [x.alt for x in truth.exposures]


def test_a_turned_frame_under_a_consumer_flights_yaw_scatter():
    """Yaws scattered by 8° from frame to frame (recorded as flown): no frame is turned, and a
    frame recorded 180° off is turned back to its true yaw."""
    truth = _flight(seed=1, yaw_scatter=8.0)
    scene = Scene(truth, seed=1)
    _, repairs, _, _ = scene.check(truth)
    assert _repairs(repairs) == []
    recorded = _with(truth, f7={"yaw": truth.exposures[7].yaw + 180.0})
    s, repairs, _, _ = scene.check(recorded)
    assert [r.image for r in _repairs(repairs)] == [truth.exposures[7].name]
    assert _yaw_error(s.exposures[7].yaw, truth.exposures[7].yaw) < 1e-6


def test_a_drift_below_the_threshold_or_with_unknown_attitude_is_left(truth, scene):
    n = len(truth.exposures)
    drift = np.linspace(0, 12.0, n)
    recorded = _with(truth, **{f"f{k}": {"alt": truth.exposures[k].alt + drift[k]} for k in range(n)})
    _, repairs, _, _ = scene.check(recorded, RobustSettings(alt_min_m=20.0))
    assert _repairs(repairs) == []
    loose = _with(recorded, **{f"f{k}": {"std_att": 5.0} for k in range(n)})
    _, repairs, _, _ = scene.check(loose)
    assert _repairs(repairs) == []


def test_a_jumped_frame_the_images_cannot_place_is_left_out(truth, scene):
    k = 9
    e, n = CRS.to_grid(truth.exposures[k].lat, truth.exposures[k].lon)
    lat, lon = CRS.to_geographic(e + 40.0, n)
    blind = Scene.__new__(Scene)
    blind.__dict__.update(scene.__dict__)
    empty = SimpleNamespace(uv=np.zeros((0, 2)), desc=np.zeros((0, 64), np.float32))
    blind.features = [[empty if j == k else f for j, f in enumerate(fs)] for fs in scene.features]
    s, repairs, excluded, _ = blind.check(_with(truth, f9={"lat": float(lat), "lon": float(lon)}))
    assert excluded == [k]
    assert [r.action for r in repairs if r.image == truth.exposures[k].name][-1] == "left out of the mosaic"


def test_what_the_images_cannot_decide_is_suspect_not_repaired(truth, scene):
    """Frame 5 recorded 180° off, its image also showing half as much of what the recorded yaw
    would put there (a scene that looks alike turned): the matches fit both, the turn by less
    than the dominance asks. It is reported as suspect and left as recorded, never turned."""
    recorded = _with(truth, f5={"yaw": truth.exposures[5].yaw + 180.0})
    ghost = Scene.__new__(Scene)
    ghost.__dict__.update(scene.__dict__)
    rng = np.random.default_rng(8)
    wrong = recorded.poses()[5]
    ghost.features = []
    for (pts, desc), fs in zip(scene.sets, scene.features):
        other = np.arange(len(pts)) % 2 == 0
        extra = scene._frame(wrong, pts[other], desc[other], rng)
        mixed = SimpleNamespace(uv=np.vstack([fs[5].uv, extra.uv]), desc=np.vstack([fs[5].desc, extra.desc]))
        ghost.features.append([mixed if k == 5 else f for k, f in enumerate(fs)])
    s, repairs, _, _ = ghost.check(recorded)
    assert _repairs(repairs) == []
    assert [r.image for r in _repairs(repairs, "suspect")] == [truth.exposures[5].name]
    assert "left as recorded" in _repairs(repairs, "suspect")[0].action
    assert s.exposures[5].yaw == recorded.exposures[5].yaw
    _, repairs, _, _ = ghost.check(recorded, RobustSettings(dominance=1.2))     # decided by a laxer rule
    assert [r.image for r in _repairs(repairs)] == [truth.exposures[5].name]


def test_skipped_frames_and_the_zero_gimbal_quirk_are_reported(truth, scene):
    quirk = "gimbal angles all zero (firmware quirk): flight yaw used"
    recorded = replace(_with(truth, f3={"warnings": [quirk]}), skipped=["DJI_0099.JPG"])
    s, repairs, _, _ = scene.check(recorded)
    assert [(r.image, r.action, r.kind) for r in repairs] == [
        ("DJI_0099.JPG", "left out", "repair"),
        (truth.exposures[3].name, "flight yaw used, nadir camera assumed", "repair")]
    assert s.skipped == ["DJI_0099.JPG"] and repairs[0].to_dict()["problem"] == "no GPS position"


@pytest.mark.parametrize("key,value", [("max_dim", 0), ("min_inliers", 0), ("angle_tol", 0.0),
                                       ("flip_min", float("nan")), ("jump_std_m", -1.0), ("gate_frac", 0.0),
                                       ("dominance", float("inf")), ("max_scale_ratio", 1.0),
                                       ("min_spread", 1.5), ("min_spread", -0.1)])
def test_settings_out_of_their_domain_are_refused(key, value):
    with pytest.raises(InputError):
        RobustSettings(**{key: value})


def test_settings_at_the_edges_of_their_domain_are_accepted():
    RobustSettings(max_dim=1, min_inliers=1, min_spread=0.0)
    RobustSettings(min_spread=1.0, max_scale_ratio=1.01)
