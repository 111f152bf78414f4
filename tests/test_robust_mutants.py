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


def _flight(seed: int = 0, n_strips: int = 3, per_strip: int = 6, yaw_scatter: float = 2.0, climb: float = 0.0,
            scatter_m: float = 0.5):
    """True exposures of a serpentine flight (``yaw_scatter``: degrees of yaw scatter, a consumer
    flight's 5-15; ``climb``: metres the flight climbs from the first frame to the last;
    ``scatter_m``: of the positions about their strip lines)."""
    rng = np.random.default_rng(seed)
    cfg = SimConfig(n_strips=n_strips, frames_per_strip=per_strip, scale=0.1)
    cam = m3e_wide(cfg.scale)
    plan, _, _ = plan_flight(cfg, cam)
    t0 = datetime(2026, 5, 4, 10, 0, 0)
    xs = []
    for k, (px, py, heading, strip) in enumerate(plan):
        lat, lon = CRS.to_geographic(E0 + px + rng.normal(0, scatter_m), N0 + py + rng.normal(0, scatter_m))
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
            assert isinstance(settings, RobustSettings) and (st is None or settings is st)   # the stage's own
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


# The whole of what a frame the images cannot decide is reported with.
SUSPECT_YAW = "image matches hint at a yaw error but are weak or ambiguous (repetitive or uniform texture)"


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
    assert s.exposures[frame].std_att == 2.0                          # 1.5° recorded: at least 2°
    assert all(s.exposures[k].yaw == truth.exposures[k].yaw for k in range(N) if k != frame)
    # Confirmed by each of its neighbours, the second detector run once on it and on them only.
    pos = truth.grid_positions()
    across = truth.camera.width * float(np.median(pos[:, 2] - GROUND_Z)) / truth.camera.fx
    near = [p for p in robust._pairs(truth, pos, across) if frame in p]
    assert fixed[0].action.endswith(f"(confirmed against {len(near)} neighbour(s))")
    assert sorted(calls["second"]) == sorted({k for p in near for k in p})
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


@pytest.mark.parametrize("deg", [180.0, 90.0, -90.0])
def test_a_reversed_strip_is_turned_back_and_no_frame_turned_wrong(truth, scene, deg):
    """A strip recorded 180° (or 90°) off: its frames are turned back to their true yaws, most
    of them (a strip's frame can be left, see test_error_model), and no other frame is turned."""
    strip = [k for k, x in enumerate(truth.exposures) if x.strip == 1]
    recorded = _with(truth, **{f"f{k}": {"yaw": truth.exposures[k].yaw + deg} for k in strip})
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
    assert [(r.problem, r.action) for r in repairs if r.image == truth.exposures[k].name][-1] == (
        "cannot be placed (no image match to a neighbour)", "left out of the mosaic")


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
    assert _repairs(repairs, "suspect")[0].action == "left as recorded (suspect)"
    assert _repairs(repairs, "suspect")[0].problem == SUSPECT_YAW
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
                                       ("dominance", float("inf")), ("dominance", 1.0), ("dominance", 0.5),
                                       ("dominance", float("nan")), ("max_scale_ratio", 1.0),
                                       ("min_spread", 1.5), ("min_spread", -0.1)])
def test_settings_out_of_their_domain_are_refused(key, value):
    """Refused with an error that names the setting, what it must be and the value given."""
    expect = {"max_dim": "a whole number >= 1", "min_inliers": "a whole number >= 1", "max_scale_ratio": "a ratio > 1", "dominance": "a factor > 1",
              "min_spread": "a share from 0 to 1"}.get(key, "a number > 0")
    with pytest.raises(InputError) as err:
        RobustSettings(**{key: value})
    assert err.value.key == key and expect in err.value.detail and repr(value) in err.value.detail
    assert err.value.detail.startswith(f"must be {expect}")


@pytest.mark.parametrize("key", ["angle_tol", "flip_min", "alt_min_m", "jump_min_m", "jump_std_m", "gate_frac",
                                 "yaw_search"])
def test_every_positive_setting_refuses_zero_and_takes_a_small_number(key):
    with pytest.raises(InputError) as err:
        RobustSettings(**{key: 0.0})
    assert err.value.key == key
    assert getattr(RobustSettings(**{key: 1e-3}), key) == 1e-3


def test_settings_at_the_edges_of_their_domain_are_accepted():
    RobustSettings(max_dim=1, min_inliers=1, min_spread=0.0)
    RobustSettings(min_spread=1.0, max_scale_ratio=1.01)
    assert RobustSettings(dominance=1.001).dominance == 1.001      # just beating every other hypothesis


# --- One hypothesis's inliers (_hypothesis_inliers) on matches made from a known similarity ---

def _similarity(deg: float, scale: float = 1.0, t=(0.0, 0.0)) -> np.ndarray:
    a = np.radians(deg)
    return np.array([[scale * np.cos(a), -scale * np.sin(a), t[0]], [scale * np.sin(a), scale * np.cos(a), t[1]]])


def _apply(M: np.ndarray, a: np.ndarray) -> np.ndarray:
    return a @ M[:, :2].T + M[:, 2]


def _matches_of(F: np.ndarray, n: int = 80, seed: int = 0, off: tuple[float, ...] = ()):
    """``n`` matches a -> b that ``F`` explains (0.1 px noise), then one match for each of
    ``off``, displaced from where ``F`` puts it by that many pixels (in a random direction)."""
    rng = np.random.default_rng(seed)
    a = np.column_stack([rng.uniform(-300, 300, n + len(off)), rng.uniform(-200, 200, n + len(off))])
    b = _apply(F, a) + rng.normal(0, 0.1, a.shape)
    ang = rng.uniform(0, 2 * np.pi, len(off))
    b[n:] += np.column_stack([np.cos(ang), np.sin(ang)]) * np.asarray(off, float)[:, None]
    return a.astype(np.float32), b.astype(np.float32)


NO_FIT = (0, 0.0, 0.0, 0.0)


def test_a_hypothesis_counts_the_matches_its_similarity_explains_and_measures_against_its_reference():
    """Frame b turned 10° further and 5 % larger than the reference hypothesis, looked for with
    the residual yaw tried (12°): every explained match counts, one 5 px off too (the RANSAC
    tolerance is 6 px), one 6.4 px off and the far ones do not; the angle and the scale are
    measured against the reference, the spread is the diagonal of the inliers in frame a."""
    st = RobustSettings()
    ref = _similarity(90.0, 1.0, (40.0, -25.0))
    F = _similarity(100.0, 1.05, (40.0, -25.0))
    a, b = _matches_of(F, off=(5.0, 6.4, 40.0, 60.0))
    far_a, far_b = _matches_of(F, n=10, seed=1)
    a, b = np.vstack([a, far_a]), np.vstack([b, far_b + 400.0])        # outside the gate
    M = _similarity(102.0, 1.0, (40.0, -25.0))
    n, dang, dlog, spread = robust._hypothesis_inliers(a, b, M, 120.0, st, ref)
    assert n == 81
    assert abs(dang - 10.0) < 0.1 and abs(dlog - np.log(1.05)) < 1e-3
    assert abs(spread - np.hypot(*np.ptp(a[:81], axis=0))) < 1e-3
    n0, dang0, _, _ = robust._hypothesis_inliers(a, b, M, 120.0, st)     # no reference: M itself
    assert n0 == 81 and abs(dang0 - -2.0) < 0.1


def test_a_hypothesis_with_too_few_matches_in_its_gate_or_none_to_fit_finds_nothing():
    st = RobustSettings(min_inliers=12)
    F = _similarity(3.0)
    for n in (12, 20):
        a, b = _matches_of(F, n=n)
        assert robust._hypothesis_inliers(a, b, F, 50.0, st)[0] == n
    a, b = _matches_of(F, n=11)
    assert robust._hypothesis_inliers(a, b, F, 50.0, st) == NO_FIT
    a, b = np.zeros((20, 2), np.float32), np.ones((20, 2), np.float32)   # one point seen twenty times
    assert robust._hypothesis_inliers(a, b, _similarity(0.0, 1.0, (1.0, 1.0)), 50.0, st) == NO_FIT


@pytest.mark.parametrize("deg,scale,found", [(19.0, 1.0, True), (21.0, 1.0, False), (-21.0, 1.0, False),
                                             (0.0, 1.45, True), (0.0, 1.55, False), (0.0, 1 / 1.55, False),
                                             (19.0, 1.45, True)])
def test_a_hypothesis_is_refused_beyond_its_angle_or_its_scale(deg, scale, found):
    """Matches turned by ``deg`` and scaled by ``scale`` from what the hypothesis predicts:
    within 20° and a ratio of 1.5 they are its inliers, beyond either it finds nothing."""
    st = RobustSettings(angle_tol=20.0, max_scale_ratio=1.5)
    ref = _similarity(180.0)
    a, b = _matches_of(_similarity(180.0 + deg, scale))
    fit = robust._hypothesis_inliers(a, b, ref, 1000.0, st)
    if found:
        assert fit[0] == 80 and abs(fit[1] - deg) < 0.1 and abs(fit[2] - np.log(scale)) < 1e-3
    else:
        assert fit == NO_FIT


# --- One pair's evidence (pair_evidence) ---

@pytest.fixture(scope=SCOPE)
def straight():
    """A flight flown with its camera yaws as recorded (no scatter), and its features."""
    truth = _flight(yaw_scatter=0.0)
    return truth, Scene(truth)


def _pair(truth, scene, i, j, da=0.0, db=0.0, st=None):
    """The evidence of frames i, j recorded turned by ``da`` and ``db`` degrees."""
    rec = _with(truth, **{f"f{i}": {"yaw": truth.exposures[i].yaw + da}, f"f{j}": {"yaw": truth.exposures[j].yaw + db}})
    p = rec.poses()
    return robust.pair_evidence(scene.features[0][i], scene.features[0][j], p[i], p[j], truth.camera, scene.ground,
                                st or RobustSettings(), i, j)


@pytest.mark.parametrize("i,j", [(7, 8), (2, 9)])          # along a strip, across to the next
@pytest.mark.parametrize("da,db", [(0.0, 0.0), (12.0, 0.0), (-12.0, 0.0), (0.0, 12.0), (0.0, -12.0),
                                   (12.0, 12.0), (-12.0, -12.0)])
def test_a_pair_off_by_a_consumer_yaw_scatter_is_found_where_its_true_yaws_put_it(straight, i, j, da, db):
    """Either frame, or both alike, recorded 12° off (a consumer flight's scatter), looked for
    in a tight gate (3 % of the width): the residual yaw tried finds every match where the true
    yaws put them, the pair confirms the recorded yaws as they are (no turn) and measures the
    residual angle between the frames; the other hypotheses find nothing."""
    truth, scene = straight
    ev = _pair(truth, scene, i, j, da, db, RobustSettings(gate_frac=0.03))
    exact = _pair(truth, scene, i, j)
    assert (ev.i, ev.j) == (i, j) and ev.consistent and ev.inliers == exact.inliers >= 20
    assert abs(ev.dyaw - (db - da)) < 0.5
    assert ev.counts == {0.0: ev.inliers, 90.0: 0, 180.0: 0, -90.0: 0}


# --- The pieces of the check, each on its own ---

@pytest.mark.parametrize("deg,wrapped", [(0.0, 0.0), (179.0, 179.0), (180.0, -180.0), (190.0, -170.0),
                                         (-190.0, 170.0), (359.0, -1.0), (-180.0, -180.0), (720.0, 0.0)])
def test_angles_are_wrapped_to_a_half_open_turn(deg, wrapped):
    assert robust._wrap(deg) == pytest.approx(wrapped)


@pytest.mark.parametrize("deg", [90.0, -90.0, 180.0, 12.0])
def test_turning_a_pose_is_recording_its_yaw_turned(truth, deg):
    """A pose turned by ``deg`` about the vertical is the pose of its exposure with the yaw
    ``deg`` further, tilted frames alike."""
    x = replace(truth.exposures[4], pitch=-80.0, roll=3.0)
    s = replace(truth, exposures=[x, replace(x, yaw=x.yaw + deg)])
    before, after = s.poses()
    np.testing.assert_allclose(robust._turn(before.R, deg), after.R, atol=1e-9)


def test_the_sample_grid_spans_the_frame_and_its_rays_see_its_pixels(truth):
    cam = truth.camera
    uv, rays = robust._sample_grid(cam)
    assert uv.shape == (25, 2) and rays.shape == (25, 3)
    assert (uv > 0).all() and (uv[:, 0] < cam.width).all() and (uv[:, 1] < cam.height).all()
    assert np.ptp(uv[:, 0]) >= 0.75 * cam.width and np.ptp(uv[:, 1]) >= 0.75 * cam.height
    assert len(np.unique(uv[:, 0])) == len(np.unique(uv[:, 1])) == 5
    pose = Pose(np.zeros(3), np.eye(3))
    u, v, ok = pose.project(cam, rays * 10.0)
    assert ok.all()
    np.testing.assert_allclose(np.column_stack([u, v]), uv, atol=1e-6)


def test_the_predicted_similarity_takes_a_frames_ground_to_where_the_other_sees_it(truth):
    poses, cam, ground = truth.poses(), truth.camera, GroundPlane(GROUND_Z)
    M = robust._predicted_matrix(poses[7], poses[8], cam, ground)
    pts = np.column_stack([np.full(5, 0.0), np.zeros(5), np.full(5, GROUND_Z)])
    c = poses[7].C + poses[8].C
    pts[:, :2] = c[:2] / 2 + np.array([[0, 0], [10, 0], [0, 10], [-10, 5], [5, -10]])
    ua, va, _ = poses[7].project(cam, pts)
    ub, vb, _ = poses[8].project(cam, pts)
    np.testing.assert_allclose(_apply(M, np.column_stack([ua, va])), np.column_stack([ub, vb]), atol=1.0)
    up = Pose(poses[7].C, np.diag([1.0, -1.0, -1.0]) @ poses[7].R)       # the camera looking at the sky
    assert robust._predicted_matrix(up, poses[8], cam, ground) is None


@pytest.mark.parametrize("seen,predicted", [((0, 4, 20, 24), True), ((0, 4, 20), False), (range(25), True)],
                         ids=["four-corners", "three-corners", "all"])
def test_the_predicted_similarity_needs_four_of_the_sample_grids_ground_points(truth, seen, predicted):
    """A ground that gives a point for only the sample rays ``seen`` of 25 (a DEM with holes):
    four points (the grid's corners) are enough for the prediction, three are not."""
    plane = GroundPlane(GROUND_Z)

    class Holes:
        def intersect(self, pose, dirs):
            g = plane.intersect(pose, dirs)
            g[np.setdiff1d(np.arange(len(g)), list(seen))] = np.nan
            return g

    poses = truth.poses()
    M = robust._predicted_matrix(poses[7], poses[8], truth.camera, Holes())
    assert (M is not None) == predicted
    if predicted:                     # the same similarity, within the frame's perspective
        full = robust._predicted_matrix(poses[7], poses[8], truth.camera, plane)
        np.testing.assert_allclose(M[:, :2], full[:, :2], atol=0.01)
        np.testing.assert_allclose(M[:, 2], full[:, 2], atol=2.0)


def test_a_pair_whose_frame_sees_no_ground_decides_nothing(truth, scene):
    p = truth.poses()
    up = Pose(p[8].C, np.diag([1.0, -1.0, -1.0]) @ p[8].R)
    ev = robust.pair_evidence(scene.features[0][7], scene.features[0][8], up, p[8], truth.camera, scene.ground,
                              RobustSettings(), 7, 8)
    assert ev.q is None and ev.counts == {q: 0 for q in robust.HYPOTHESES} and ev.inliers == 0


@pytest.mark.parametrize("ratio,matched", [(0.70, True), (0.74, True), (0.76, False), (0.9, False)])
def test_a_match_must_be_clearly_nearer_than_the_next_candidate(ratio, matched):
    """Lowe's ratio test at 0.75: a descriptor whose nearest candidate is at ``ratio`` of the
    distance to the second nearest is matched below 0.75, not above."""
    e0 = np.eye(64, dtype=np.float32)[0]
    fa = SimpleNamespace(uv=np.array([[10.0, 20.0], [30.0, 40.0]]), desc=np.vstack([e0, -50 * e0]))
    fb = SimpleNamespace(uv=np.array([[1.0, 2.0], [3.0, 4.0]]), desc=np.vstack([(1 - ratio) * e0, 2 * e0]))
    a, b = robust._matches(fa, fb)
    assert ((10.0, 20.0) in map(tuple, a)) == matched


def _strips(spacing: float, per_strip: int = 4, n_strips: int = 3):
    """Frames of ``n_strips`` parallel strips ``spacing`` apart (10 m along a strip)."""
    xs, pos = [], []
    for s in range(n_strips):
        for k in range(per_strip):
            xs.append(SimpleNamespace(strip=s))
            pos.append((10.0 * k + 0.3 * s, spacing * s, 100.0))
    return SimpleNamespace(exposures=xs), np.array(pos)


def test_pairs_are_consecutive_frames_of_a_strip_and_nearest_frames_of_the_next_strip():
    s, pos = _strips(spacing=40.0)
    pairs = robust._pairs(s, pos, across=40.0 / 1.29)
    along = [(k, k + 1) for st in range(3) for k in range(4 * st, 4 * st + 3)]
    across = [(k, k + 4) for k in range(8)]
    assert pairs == along + across                           # never strip 0 with strip 2
    s, pos = _strips(spacing=40.0)
    assert robust._pairs(s, pos, across=40.0 / 1.31) == along  # strips farther than 1.3 footprints apart


def _moved(truth, moves: dict[int, tuple[float, float]]):
    """``truth`` with frame k recorded (dE, dN) metres off, for each k of ``moves``."""
    changes = {}
    for k, (de, dn) in moves.items():
        e, n = CRS.to_grid(truth.exposures[k].lat, truth.exposures[k].lon)
        lat, lon = CRS.to_geographic(e + de, n + dn)
        changes[f"f{k}"] = {"lat": float(lat), "lon": float(lon)}
    return _with(truth, **changes)


@pytest.fixture(scope=SCOPE)
def exact():
    """A flight whose positions lie on their strip lines (no scatter)."""
    return _flight(scatter_m=0.0)


@pytest.mark.parametrize("off,fixed", [(8.2, True), (7.8, False)])
def test_a_jump_just_above_its_threshold_is_repaired_just_below_left(exact, off, fixed):
    """A frame 8.2 m off its strip line (the threshold 8 m) is interpolated, named with its
    jump; one 7.8 m off is left to the refinement."""
    s = _moved(exact, {9: (off, 0.0)})
    out = robust._repair_jumps(s, RobustSettings(jump_min_m=8.0, jump_std_m=4.5))
    if fixed:
        assert [r.image for r in out] == [exact.exposures[9].name]
        assert out[0].problem == f"position jump of {off:.1f} m against its strip neighbours"
        assert out[0].action.endswith("de-weighted (σ 4.5 m)") and s.exposures[9].std_h == 4.5
        assert np.hypot(*(s.grid_positions()[9, :2] - exact.grid_positions()[9, :2])) < 0.01
    else:
        assert out == [] and s.exposures[9].lat == _moved(exact, {9: (off, 0.0)}).exposures[9].lat


def test_a_jump_is_measured_against_six_times_the_flights_own_scatter(truth):
    """The flight's positions scatter by 0.5 m about their strip lines: with the fixed
    threshold out of the way (1 m), a frame 12 m off is a jump, one 2.5 m off is scatter."""
    st = RobustSettings(jump_min_m=1.0)
    assert [r.image for r in robust._repair_jumps(_moved(truth, {9: (12.0, 0.0)}), st)] == [truth.exposures[9].name]
    assert robust._repair_jumps(_moved(truth, {9: (2.5, 0.0)}), st) == []
    assert robust._repair_jumps(replace(truth, exposures=[replace(x) for x in truth.exposures]), st) == []


def test_two_jumps_in_one_strip_are_both_repaired_and_their_neighbours_are_not():
    """Two frames of a 10-frame strip thrown 30 m and 20 m: the worst is taken first, so that
    neither makes its neighbours look wrong; each is put back within the σ it is given, and
    nothing else moves."""
    exact = _flight(n_strips=2, per_strip=10, scatter_m=0.0)
    s = _moved(exact, {3: (0.0, 30.0), 6: (0.0, -20.0)})
    st = RobustSettings()
    out = robust._repair_jumps(s, st)
    assert [r.image for r in out] == [exact.exposures[3].name, exact.exposures[6].name]
    jumps = [float(r.problem.split("position jump of ")[1].split(" m ")[0]) for r in out]
    assert abs(jumps[0] - 30.0) < 4.5 and abs(jumps[1] - 20.0) < 0.5
    err = np.hypot(*(s.grid_positions()[:, :2] - exact.grid_positions()[:, :2]).T)
    assert err[[3, 6]].max() < st.jump_std_m and err[6] < 0.01
    assert all(s.exposures[j].lat == exact.exposures[j].lat for j in range(20) if j not in (3, 6))


def test_a_jump_on_a_strips_second_frame_moves_no_other_frame(exact):
    """Issue 42: the first frame of a strip was extrapolated from the next three; a jump on the
    second made the first look 40 m off, and the first, right, frame was moved."""
    s = _moved(exact, {7: (0.0, 30.0)})
    out = robust._repair_jumps(s, RobustSettings())
    assert [r.image for r in out] == [exact.exposures[7].name]


def test_a_strips_end_is_judged_from_the_frames_beyond_a_repaired_neighbour():
    """Frame 7 thrown 15 m on a flight scattered by 0.5 m, the threshold at 1 m: once 7 is put
    back (and left out of the predictions), the first frame 6 is judged from the next frames of
    its strip that are not jumps (8-11), not from 8 and 9 alone, so its scatter is not a jump."""
    flown = _flight(seed=25)
    out = robust._repair_jumps(_moved(flown, {7: (0.0, 15.0)}), RobustSettings(jump_min_m=1.0))
    assert [r.image for r in out] == [flown.exposures[7].name]


# Strips of the 3 x 6 flight: 0-5, 6-11, 12-17.
@pytest.mark.parametrize("k", [6, 7, 8, 9, 10, 11, 0, 1, 16, 17],
                         ids=["first", "second", "third", "fourth", "penultimate", "last",
                              "flights-first", "flights-second", "flights-penultimate", "flights-last"])
@pytest.mark.parametrize("move", [(0.0, 30.0), (30.0, 0.0), (-12.0, 9.0)], ids=["north-30", "east-30", "15-m"])
def test_a_jump_on_any_frame_of_a_strip_repairs_that_frame_and_moves_no_other(exact, k, move):
    """A frame thrown off its strip line, at either end of its strip, next to an end or inside
    it: that frame is put back where it was and no other is moved (issue 42: a jump on a strip's
    second frame made the right first frame look 40 m off, and moved it)."""
    s = _moved(exact, {k: move})
    out = robust._repair_jumps(s, RobustSettings())
    assert [r.image for r in out] == [exact.exposures[k].name]
    assert out[0].problem == f"position jump of {np.hypot(*move):.1f} m against its strip neighbours"
    assert np.hypot(*(s.grid_positions()[k, :2] - exact.grid_positions()[k, :2])) < 0.01
    assert all(s.exposures[j].lat == exact.exposures[j].lat and s.exposures[j].lon == exact.exposures[j].lon
               for j in range(N) if j != k)


@pytest.mark.parametrize("k", [6, 7, 10, 11])
def test_a_jump_next_to_a_strips_end_under_the_flights_scatter_moves_no_other_frame(truth, k):
    """The same on the flight whose positions scatter by 0.5 m: the jumped frame is put back
    within the σ it is given, and nothing else moves."""
    s = _moved(truth, {k: (0.0, 30.0)})
    st = RobustSettings()
    assert [r.image for r in robust._repair_jumps(s, st)] == [truth.exposures[k].name]
    assert np.hypot(*(s.grid_positions()[k, :2] - truth.grid_positions()[k, :2])) < st.jump_std_m
    assert all(s.exposures[j].lat == truth.exposures[j].lat for j in range(N) if j != k)


@pytest.mark.parametrize("jumps", [(0, 5), (1, 8), (0, 9), (1, 4), (4, 5)],
                         ids=["first-and-middle", "second-and-penultimate", "both-ends", "second-and-middle",
                              "side-by-side-in-the-middle"])
def test_two_jumps_in_one_strip_anywhere_are_both_repaired_exactly(jumps):
    """Two frames of a 10-frame strip thrown 30 m and 20 m, at its ends, next to them or side
    by side inside it: both are put back where they were, nothing else moves."""
    exact = _flight(n_strips=2, per_strip=10, scatter_m=0.0)
    s = _moved(exact, {jumps[0]: (0.0, 30.0), jumps[1]: (20.0, 0.0)})
    out = robust._repair_jumps(s, RobustSettings())
    assert [r.image for r in out] == [exact.exposures[k].name for k in jumps]
    err = np.hypot(*(s.grid_positions()[:, :2] - exact.grid_positions()[:, :2]).T)
    assert err.max() < 0.01
    assert all(s.exposures[j].lat == exact.exposures[j].lat for j in range(20) if j not in jumps)


@pytest.mark.parametrize("frozen", [(5, 6), (2, 3), (13, 14)], ids=["inside", "near-the-start", "second-strip"])
def test_a_position_frozen_for_two_frames_puts_both_back_and_moves_no_other(frozen):
    """The receiver's position frozen for two frames (each recorded where the frame before the
    freeze was) on a flight scattered by 0.5 m: a line through the two frozen frames passes
    through three recorded positions exactly, closer than any line through the scattered right
    frames passes through three; judged by the median distance over the window it is not
    taken, so both are put back within the σ they are given and nothing else moves."""
    flown = _flight(n_strips=2, per_strip=10)
    src = flown.exposures[frozen[0] - 1]
    s = _with(flown, **{f"f{k}": {"lat": src.lat, "lon": src.lon} for k in frozen})
    st = RobustSettings()
    out = robust._repair_jumps(s, st)
    assert sorted(r.image for r in out) == [flown.exposures[k].name for k in frozen]
    err = np.hypot(*(s.grid_positions()[:, :2] - flown.grid_positions()[:, :2]).T)
    assert err[list(frozen)].max() < st.jump_std_m
    assert all(s.exposures[j].lat == flown.exposures[j].lat for j in range(20) if j not in frozen)


@pytest.mark.parametrize("k", [2, 5, 8])
def test_a_jump_on_a_strip_flown_along_a_bend_is_judged_from_its_nearest_neighbours(k):
    """Strips flown along a bend (a river's: each frame 0.5 (n - 4.5)² m off the straight
    line, 40 m at the ends), one frame thrown 15 m: judged from the nearest frames on either
    side, which lie close to a line there, the jumped frame is found and put back within its σ
    and nothing else moves (farther neighbours, or not the nearest, do not lie on a line with
    it: the jump is missed or the right frames are moved)."""
    exact = _flight(n_strips=2, per_strip=10, scatter_m=0.0)
    pos = exact.grid_positions()
    along = (pos[1, :2] - pos[0, :2]) / np.hypot(*(pos[1, :2] - pos[0, :2]))
    across = np.array([-along[1], along[0]])
    bend = {j: tuple(across * 0.5 * (j % 10 - 4.5) ** 2 * (1 if j < 10 else -1)) for j in range(20)}
    flown = _moved(exact, bend)
    s = _moved(exact, {**bend, k: tuple(np.add(bend[k], (12.0, 9.0)))})
    st = RobustSettings()
    out = robust._repair_jumps(s, st)
    assert [r.image for r in out] == [exact.exposures[k].name]
    assert np.hypot(*(s.grid_positions()[k, :2] - flown.grid_positions()[k, :2])) < st.jump_std_m
    assert all(s.exposures[j].lat == flown.exposures[j].lat for j in range(20) if j != k)


@pytest.mark.xfail(strict=True, reason="found by the mutation bench (24 Dec): neighbours at one time give a "
                   "singular line fit, whose minimum-norm solution puts the frame near the grid's origin")
def test_a_short_strip_whose_frames_share_a_time_stamp_has_no_jump():
    """Three frames, the first two stamped the same second (a camera's whole-second clock):
    no frame is a jump. Now the third is predicted from a line through two frames at one time
    (lstsq's minimum-norm answer: 3287 km off) and moved there."""
    flown = _flight(n_strips=1, per_strip=3, scatter_m=0.0)
    s = _with(flown, f1={"time": flown.exposures[0].time})
    assert robust._repair_jumps(s, RobustSettings()) == []


def test_strips_of_two_frames_have_no_neighbours_to_judge_a_frame_by():
    """Three strips of two frames, the second frame recorded where the first was (4 s later):
    no frame has two strip neighbours to be predicted from, so nothing is a jump and the
    duplicate is left as recorded (no line to put it on), and the check goes on."""
    flown = _flight(n_strips=3, per_strip=2)
    s = _with(flown, f1={"lat": flown.exposures[0].lat, "lon": flown.exposures[0].lon})
    assert robust._repair_jumps(s, RobustSettings()) == []
    assert (s.exposures[1].lat, s.exposures[1].lon) == (flown.exposures[0].lat, flown.exposures[0].lon)


@pytest.mark.xfail(strict=True, reason="found by the mutation bench (24 Dec): with two neighbours there is one "
                   "line, the frame itself no witness against it; the worst-first choice then takes a right frame")
@pytest.mark.parametrize("k", [10, 11, 12])
def test_a_jump_on_a_three_frame_strip_moves_no_right_frame(k):
    """A flight of a 10-frame strip and a 3-frame one, a frame of the short strip thrown 30 m:
    no right frame is moved (it is put back, or the strip left as recorded). Now a right frame
    of the strip is taken for the jump and moved 30-60 m, the jumped one left."""
    flown = _flight(n_strips=2, per_strip=10, scatter_m=0.0)
    flown = replace(flown, exposures=flown.exposures[:13])
    s = _moved(flown, {k: (0.0, 30.0)})
    robust._repair_jumps(s, RobustSettings())
    assert all(s.exposures[j].lat == flown.exposures[j].lat for j in range(13) if j != k)


@pytest.mark.parametrize("later_s,off_m,duplicate", [(4.0, 0.0, True), (1.5, 0.0, True), (1.0, 0.0, False),
                                                   (4.0, 0.5, False)])
def test_the_flights_second_frame_recorded_where_the_first_was_is_a_duplicate(exact, later_s, off_m, duplicate):
    """Frame 1 recorded at frame 0's position (no jump threshold in the way): a duplicate when
    taken more than a second later and within 5 cm of it, put back on its strip where its time
    says; one second later is a hover, half a metre away a move, both left."""
    t0 = exact.exposures[0].time
    e, n = CRS.to_grid(exact.exposures[0].lat, exact.exposures[0].lon)
    lat, lon = CRS.to_geographic(e + off_m, n)
    s = _with(exact, f1={"lat": float(lat), "lon": float(lon), "time": t0 + timedelta(seconds=later_s)})
    out = robust._repair_jumps(s, RobustSettings(jump_min_m=500.0))
    if duplicate:
        assert [(r.image, r.problem) for r in out] == [(exact.exposures[1].name,
                                                        "position duplicated from the previous frame")]
        pos = exact.grid_positions()[:, :2]          # where its time puts it on the strip
        put = pos[0] + (pos[1] - pos[0]) * later_s / 4.0
        assert np.hypot(*(s.grid_positions()[1, :2] - put)) < 0.01
    else:
        assert out == [] and s.exposures[1].lat == float(lat)


def test_a_frame_alone_on_its_strip_is_judged_by_nothing_and_the_others_as_before(exact):
    """The flight's last frame given a strip of its own (timed, as every frame): it has no
    strip neighbours, nothing is a jump; a jump on another strip is still found."""
    alone = _with(exact, f17={"strip": 9})
    assert robust._repair_jumps(alone, RobustSettings()) == []
    jumped = _with(_moved(exact, {8: (0.0, 25.0)}), f17={"strip": 9})
    assert [r.image for r in robust._repair_jumps(jumped, RobustSettings())] == [exact.exposures[8].name]


def test_a_strip_with_a_frame_without_time_is_judged_in_frame_order_the_others_in_time(exact):
    """Strip 1 timed throughout, with an 8 s hover before frame 9 (frames 9-11 one spacing
    further, as their times say); frame 14 of strip 2 has no time: strip 2 is judged in frame
    order (its seconds not mixed with frame numbers), strip 1 still in time. Nothing is a jump;
    a jump on frame 15 is found and put back."""
    pos = exact.grid_positions()
    step = pos[7, :2] - pos[6, :2]
    t0 = exact.exposures[0].time
    s = _moved(exact, {k: (float(step[0]), float(step[1])) for k in (9, 10, 11)})
    s = _with(s, **{f"f{k}": {"time": t0 + timedelta(seconds=4.0 * k + 4.0)} for k in (9, 10, 11)},
              f14={"time": None})
    assert robust._repair_jumps(s, RobustSettings()) == []
    jumped = _with(_moved(exact, {15: (0.0, 25.0)}), f14={"time": None})
    assert [r.image for r in robust._repair_jumps(jumped, RobustSettings())] == [exact.exposures[15].name]
    assert np.hypot(*(jumped.grid_positions()[15, :2] - pos[15, :2])) < 0.01
    assert robust._times([]).shape == (0,)


def test_a_frame_recorded_twice_is_a_duplicate_only_if_taken_later(truth):
    """The same position recorded for the next frame 4 s later is a duplicate; the same
    position half a second later is a hover, left alone."""
    s = _with(truth, f4={"lat": truth.exposures[3].lat, "lon": truth.exposures[3].lon})
    out = robust._repair_jumps(s, RobustSettings(jump_min_m=500.0))
    assert [(r.image, r.problem) for r in out] == [(truth.exposures[4].name, "position duplicated from the previous frame")]
    assert out[0].action == "position interpolated from the neighbours, de-weighted"
    hover = _with(truth, f4={"lat": truth.exposures[3].lat, "lon": truth.exposures[3].lon,
                             "time": truth.exposures[3].time + timedelta(seconds=0.5)})
    assert robust._repair_jumps(hover, RobustSettings(jump_min_m=500.0)) == []


def _ev(i, j, q=0.0, turn=0.0, dlog=0.0, inliers=20):
    return robust.PairEvidence(i, j, {h: inliers * (h == q) for h in robust.HYPOTHESES}, q, 0.0, dlog, inliers, turn)


def test_yaw_offsets_walk_the_decided_pairs():
    """A frame turned 90° in a chain, a reversed block (its pairs' overlap on the other side),
    an isolated frame (no offset), and the majority of pairs deciding the reference."""
    assert robust._yaw_offsets(5, [_ev(0, 1), _ev(1, 2, 90.0), _ev(2, 3, -90.0)]) == {0: 0.0, 1: 0.0, 2: 90.0, 3: 0.0}
    rev = robust._yaw_offsets(3, [_ev(0, 1, turn=180.0), _ev(1, 2, turn=180.0)])
    assert {k: abs(v) for k, v in rev.items()} == {0: 180.0, 1: 180.0, 2: 180.0}
    votes = robust._yaw_offsets(3, [_ev(0, 1, 180.0), _ev(0, 2, 180.0), _ev(1, 2)])
    assert {k: abs(v) for k, v in votes.items()} == {0: 0.0, 1: 180.0, 2: 180.0}     # two pairs of three
    tie = robust._yaw_offsets(3, [_ev(0, 1, 180.0), _ev(1, 2)])
    assert {k: abs(v) for k, v in tie.items()} == {0: 180.0, 1: 0.0, 2: 0.0}        # the frames' majority
    tie = robust._yaw_offsets(3, [_ev(0, 1), _ev(1, 2, 180.0, turn=180.0)])
    assert {k: abs(v) for k, v in tie.items()} == {0: 0.0, 1: 0.0, 2: 180.0}        # whichever vote sorts first
    two = robust._yaw_offsets(6, [_ev(0, 1, 90.0), _ev(3, 4), _ev(4, 5, 180.0), _ev(3, 5, 180.0)])
    assert {k: abs(v) for k, v in two.items()} == {0: 0.0, 1: 90.0, 3: 0.0, 4: 0.0, 5: 180.0}


def _scale_evidence(truth: Survey, recorded: Survey, pairs, inliers: int = 20):
    """Decided pairs measuring the exact scale between the frames: log(h_i/h_j) of the true
    heights against the recorded ones (``c_i - c_j``, c = log(h_true/h_rec))."""
    h = np.array([x.alt for x in truth.exposures]) - truth.ground_z
    r = np.array([x.alt for x in recorded.exposures]) - recorded.ground_z
    c = np.log(h / r)
    return [_ev(i, j, dlog=float(c[i] - c[j]), inliers=inliers) for i, j in pairs]


def _drifted(truth: Survey, span: float, t: np.ndarray | None = None):
    """``truth`` recorded with heights drifting linearly in time (``t``: seconds of each frame,
    default equally spaced) by ``span`` metres over the flight."""
    drift = np.linspace(0.0, span, len(truth.exposures)) if t is None else span * (t - t[0]) / (t[-1] - t[0])
    return _with(truth, **{f"f{k}": {"alt": truth.exposures[k].alt + d, "rel_alt": truth.exposures[k].rel_alt + d}
                           for k, d in enumerate(drift)}), drift


def test_the_drift_is_recovered_exactly_from_exact_scales(truth):
    """Exact scale ratios between the frames of a flight whose heights drift linearly by 12 m:
    the drift (anchored on the first frame), its span and no scatter."""
    pairs = [(k, k + 1) for k in range(N - 1)] + [(2, 9), (5, 6)]
    recorded, drift = _drifted(truth, 12.0)
    delta, span, scatter = robust._drift(recorded, _scale_evidence(truth, recorded, pairs))
    np.testing.assert_allclose(delta, -drift, atol=1e-6)
    assert span == pytest.approx(-12.0, abs=1e-6) and scatter < 1e-5
    assert robust._drift(recorded, _scale_evidence(truth, recorded, pairs[:1])) is None
    # A minute's pause between the strips: the drift is linear in time, not in frame number.
    t0 = truth.exposures[0].time
    secs = np.array([4.0 * k + 60.0 * x.strip for k, x in enumerate(truth.exposures)])
    paused = _with(truth, **{f"f{k}": {"time": t0 + timedelta(seconds=float(v))} for k, v in enumerate(secs)})
    recorded, drift = _drifted(paused, 12.0, secs)
    delta, span, _ = robust._drift(recorded, _scale_evidence(paused, recorded, pairs))
    np.testing.assert_allclose(delta, -drift, atol=1e-6)
    # No times: the frames' order stands for them.
    untimed = _with(truth, **{f"f{k}": {"time": None} for k in range(N)})
    recorded, drift = _drifted(untimed, 12.0)
    delta, span, _ = robust._drift(recorded, _scale_evidence(untimed, recorded, pairs))
    np.testing.assert_allclose(delta, -drift, atol=1e-6)
    assert robust._drift(recorded, _scale_evidence(truth, recorded, pairs[:2])) is not None
    # Some frames without a time (the first, or one inside the flight): the frames' order
    # throughout, not frame numbers among the others' seconds.
    for k in (0, 9):
        partly = _with(paused, **{f"f{k}": {"time": None}})
        recorded, drift = _drifted(partly, 12.0)
        delta, span, _ = robust._drift(recorded, _scale_evidence(partly, recorded, pairs))
        np.testing.assert_allclose(delta, -drift, atol=1e-6)


@pytest.mark.parametrize("span,repaired", [(5.3, True), (4.7, False), (-5.3, True)])
def test_an_altitude_drift_just_above_its_threshold_is_repaired_just_below_left(truth, span, repaired):
    """The threshold 5 m over the flight: each frame drifted by 1 m or more is put back and
    named with its drift and the flight's; those under 1 m are left."""
    pairs = [(k, k + 1) for k in range(N - 1)] + [(k, N - 1 - k) for k in range(6)]
    recorded, drift = _drifted(truth, span)
    out = robust._repair_altitude(recorded, _scale_evidence(truth, recorded, pairs), RobustSettings(alt_min_m=5.0))
    if not repaired:
        assert out == [] and [x.alt for x in recorded.exposures] == [x.alt + d for x, d in zip(truth.exposures, drift)]
        return
    named = [x.name for x, d in zip(truth.exposures, drift) if abs(d) >= 1.0]
    assert [r.image for r in out] == named and len(named) < N - 1
    k = N - 1
    assert out[-1].problem == f"altitude drift: {-drift[k]:+.1f} m against the image scale ({abs(span):.1f} m over the flight)"
    assert out[-1].action == "altitude corrected by the drift fitted to the measured scale between frames"
    fixed = {x.name for x in recorded.exposures if x.name in named}
    for x, t in zip(recorded.exposures, truth.exposures):
        assert abs(x.alt - t.alt) < 1e-6 if x.name in fixed else abs(x.alt - t.alt) < 1.0
        assert x.alt - t.alt == pytest.approx(x.rel_alt - t.rel_alt, abs=1e-9)


def _stub_drift(monkeypatch, whole, halves):
    """_drift returning ``whole`` for all the pairs, then ``halves`` for the two halves."""
    answers = iter([whole, *halves])
    monkeypatch.setattr(robust, "_drift", lambda survey, decided: next(answers))


@pytest.mark.parametrize("scatter,repaired", [(4.1, True), (4.4, False)])
def test_a_drift_must_stand_four_standard_errors_above_the_scatter(truth, monkeypatch, scatter, repaired):
    """A drift of 8 m with the per-frame scale heights scattered by ``scatter`` m over 18
    frames: repaired while 8 m is over 4 scatter / sqrt(18 / 4) (scatter 4.24 m)."""
    delta = np.linspace(0.0, 8.0, N)
    _stub_drift(monkeypatch, (delta, 8.0, scatter), [(delta, 8.0, scatter)] * 2)
    out = robust._repair_altitude(replace(truth, exposures=[replace(x) for x in truth.exposures]), [], RobustSettings())
    assert bool(out) == repaired


@pytest.mark.parametrize("halves,agree", [((6.0, 6.0), True), ((4.2, 11.0), True), ((4.0, 12.0), True),
                                          ((3.8, 12.0), False),
                                          ((-1.0, 16.0), False), ((0.0, 16.0), False), (None, False)])
def test_a_drift_the_two_halves_of_the_pairs_do_not_agree_on_is_suspect(truth, monkeypatch, halves, agree):
    """The drift of 8 m must be found by each half of the pairs, same sign and at least half of
    it; otherwise it is reported on the last frame as a suspect, with its figure, and nothing
    is changed."""
    delta = np.linspace(0.0, 8.0, N)
    parts = [None, (delta, 8.0, 0.1)] if halves is None else [(delta, h, 0.1) for h in halves]
    _stub_drift(monkeypatch, (delta, 8.0, 0.1), parts)
    s = replace(truth, exposures=[replace(x) for x in truth.exposures])
    out = robust._repair_altitude(s, [], RobustSettings())
    if agree:
        assert out and all(r.kind == "repair" for r in out)
    else:
        assert [(r.image, r.kind, r.action) for r in out] == [(truth.exposures[-1].name, "suspect",
                                                               "left as recorded (suspect)")]
        assert "altitude drift of +8.0 m over the flight" in out[0].problem
        assert [x.alt for x in s.exposures] == [x.alt for x in truth.exposures]


def test_a_short_flight_asks_the_drift_to_stand_above_its_whole_scatter(monkeypatch):
    """Three frames: the scatter bound is 4 scatter (the sqrt(n / 4) never below 1)."""
    truth = _flight(n_strips=1, per_strip=3)
    delta = np.array([0.0, 3.0, 6.0])
    for scatter, repaired in ((1.4, True), (1.6, False)):
        _stub_drift(monkeypatch, (delta, 6.0, scatter), [(delta, 6.0, scatter)] * 2)
        s = replace(truth, exposures=[replace(x) for x in truth.exposures])
        assert bool(robust._repair_altitude(s, [], RobustSettings())) == repaired


def test_a_turned_frame_keeps_a_larger_attitude_sigma_and_a_laxer_flip_threshold_is_met_at_90(truth, scene):
    """The repaired frame's attitude σ is at least 2°, its recorded one when larger; a 90°
    turn is repaired when the smallest turn repaired is exactly 90°, and left beyond it."""
    recorded = _with(truth, f2={"yaw": truth.exposures[2].yaw + 90.0, "std_att": 2.5})
    s, repairs, _, _ = scene.check(recorded, RobustSettings(flip_min=90.0))
    assert [r.image for r in _repairs(repairs)] == [truth.exposures[2].name] and s.exposures[2].std_att == 2.5
    s, repairs, _, _ = scene.check(recorded, RobustSettings(flip_min=91.0))
    assert _repairs(repairs) == [] and s.exposures[2].yaw == recorded.exposures[2].yaw


def test_progress_counts_the_frames_then_the_pairs_and_ends_at_one_with_the_repairs(truth, scene):
    messages = []
    progress = Progress(lambda step, f, msg: messages.append((f, msg)), min_interval_s=0.0)
    recorded = _with(truth, f5={"yaw": truth.exposures[5].yaw + 180.0})
    _, repairs, _, _ = scene.check(recorded, progress=progress)
    pos = truth.grid_positions()
    across = truth.camera.width * float(np.median(pos[:, 2] - GROUND_Z)) / truth.camera.fx
    n_pairs = len(robust._pairs(truth, pos, across))
    frames = [m for _, m in messages if m.startswith("checking POS")]
    assert frames == [f"checking POS against images {k}/{N}" for k in range(1, N + 1)]
    assert [m for _, m in messages[N:-1]] == ["relative motion from the images"] * n_pairs
    fractions = [f for f, _ in messages]
    assert fractions == sorted(fractions) and 0.0 < fractions[0] and len(set(fractions)) == len(fractions)
    assert messages[-1] == (1.0, f"{len(repairs)} POS repairs") and len(repairs) == 1
    # The frames take the first 60 %, the pairs the next 30 %, in equal steps.
    assert fractions[:N] == pytest.approx([0.6 * k / N for k in range(1, N + 1)])
    assert fractions[N:-1] == pytest.approx([0.6 + 0.3 * k / n_pairs for k in range(1, n_pairs + 1)])


@pytest.mark.parametrize("std_att,repaired", [(3.0, True), (3.5, False)])
def test_the_altitude_is_repaired_while_the_attitude_is_known_to_3_degrees(truth, scene, std_att, repaired):
    n = len(truth.exposures)
    drift = np.linspace(0, 12.0, n)
    recorded = _with(truth, **{f"f{k}": {"alt": truth.exposures[k].alt + drift[k],
                                          "std_att": std_att if k == 4 else 1.5} for k in range(n)})
    _, repairs, _, _ = scene.check(recorded)
    assert bool(_repairs(repairs)) == repaired


def test_a_frame_without_gimbal_angles_is_reported(truth, scene):
    recorded = _with(truth, f6={"warnings": ["no gimbal angles: flight yaw used"]}, f7={"warnings": ["other"]})
    _, repairs, _, _ = scene.check(recorded)
    assert [(r.image, r.problem) for r in repairs] == [(truth.exposures[6].name, "gimbal angles recorded as all zeros")]


def test_a_frame_taken_after_a_pause_where_the_flight_was_then_is_no_jump(exact):
    """The drone hovers 8 s before frame 9 and flies on at its speed: frames 9-11 lie one
    spacing further along the strip, as their times say; the line through the neighbours is
    fitted in time, so nothing is a jump. Without times, the frames' order stands for them and a
    jump is still found."""
    pos = exact.grid_positions()
    step = pos[7, :2] - pos[6, :2]                    # one frame's travel (4 s) along strip 1
    t0 = exact.exposures[0].time
    later = {k: (float(step[0]), float(step[1])) for k in (9, 10, 11)}
    s = _moved(exact, later)
    s = _with(s, **{f"f{k}": {"time": t0 + timedelta(seconds=4.0 * k + 4.0)} for k in (9, 10, 11)})
    assert np.hypot(*step) > 2 * RobustSettings().jump_min_m
    assert robust._repair_jumps(s, RobustSettings()) == []
    untimed = _with(_moved(exact, {9: (25.0, 0.0)}), **{f"f{k}": {"time": None} for k in range(N)})
    assert [r.image for r in robust._repair_jumps(untimed, RobustSettings())] == [exact.exposures[9].name]


@pytest.mark.parametrize("best,count,suspect", [(180.0, 24, True), (180.0, 23, False), (90.0, 30, True),
                                                (0.0, 40, False)])
def test_an_undecided_pair_whose_best_hypothesis_is_a_turn_makes_its_frames_suspect(truth, best, count, suspect):
    """A pair that decides nothing but whose most supported hypothesis is a turn with at least
    twice the inliers a pair needs (12): its frames are suspects, reported once each, in frame
    order, unless another pair confirms their recorded yaws; nothing is turned."""
    counts = {h: 0 for h in robust.HYPOTHESES}
    counts[0.0], counts[best] = 10, count
    undecided = robust.PairEvidence(4, 5, counts, None)
    evidence = [_ev(2, 3), _ev(3, 4), undecided, robust.PairEvidence(5, 11, counts, None)]
    s = replace(truth, exposures=[replace(x) for x in truth.exposures])
    out = robust._repair_yaw(s, evidence, [], lambda k: pytest.fail("no turn to confirm"), GroundPlane(GROUND_Z),
                             RobustSettings(min_inliers=12))
    names = [truth.exposures[k].name for k in (5, 11)] if suspect else []
    assert [r.image for r in out] == names and all(r.kind == "suspect" for r in out)
    assert all(r.action == "left as recorded (suspect)" and r.problem == SUSPECT_YAW for r in out)
    assert [x.yaw for x in s.exposures] == [x.yaw for x in truth.exposures]


def test_a_turn_the_second_detector_does_not_confirm_is_not_made(truth, scene):
    """Frame 5's first features look as if it were turned 180° (its recorded yaw is right): the
    first detector proposes the turn, the second sees the frame as recorded against its
    neighbours, so the frame is reported as suspect and left as it was."""
    wrong = _with(truth, f5={"yaw": truth.exposures[5].yaw + 180.0}).poses()[5]
    fooled = Scene.__new__(Scene)
    fooled.__dict__.update(scene.__dict__)
    pts, desc = scene.sets[0]
    first = [scene._frame(wrong, pts, desc, np.random.default_rng(3)) if k == 5 else f
             for k, f in enumerate(scene.features[0])]
    fooled.features = [first, scene.features[1]]
    s, repairs, _, calls = fooled.check(truth)
    assert _repairs(repairs) == [] and s.exposures[5].yaw == truth.exposures[5].yaw
    assert [r.image for r in _repairs(repairs, "suspect")] == [truth.exposures[5].name]
    assert 5 in calls["second"]


def _only(f, uv_kept: np.ndarray):
    """Frame features ``f`` reduced to those at the pixels ``uv_kept``."""
    keep = np.isin(f.uv.astype(np.float32).view(np.complex64).ravel(), uv_kept.view(np.complex64).ravel())
    return SimpleNamespace(uv=f.uv[keep], desc=f.desc[keep])


@pytest.mark.parametrize("turn", [0.0, 180.0])
def test_a_pair_decides_with_exactly_the_inliers_it_needs(straight, turn):
    """Frames 7 and 8 sharing exactly 12 matches decide the recorded yaws with 12 inliers needed,
    not with 13; frame 8 recorded 180° off, its 24 matches decide the turn with 12 needed (a
    turn asks twice as many), not with 13."""
    truth, scene = straight
    fa, fb = scene.features[0][7], scene.features[0][8]
    a, _ = robust._matches(fa, fb)
    assert len(a) >= 24
    fa = _only(fa, a[:12] if turn == 0.0 else a[:24])
    p = _with(truth, f8={"yaw": truth.exposures[8].yaw + turn}).poses()
    for need, decided in ((12, True), (13, False)):
        ev = robust.pair_evidence(fa, fb, p[7], p[8], truth.camera, scene.ground, RobustSettings(min_inliers=need), 7, 8)
        assert (ev.q == turn if decided else ev.q is None), need
        assert ev.inliers == (12 if turn == 0.0 else 24) * decided


def test_a_turn_resting_on_clustered_matches_is_not_decided(straight):
    """Frame 8 recorded 180° off, frame 7's matches kept within 100 px of the overlap's width:
    the turn is decided while their spread is at least the share of the width asked for, and
    not just beyond it."""
    truth, scene = straight
    fa, fb = scene.features[0][7], scene.features[0][8]
    a, _ = robust._matches(fa, fb)
    a = a[(a[:, 0] > 200) & (a[:, 0] < 300)]
    assert len(a) >= 4
    fa = _only(fa, a)
    share = float(np.hypot(*np.ptp(a, axis=0))) / truth.camera.width
    p = _with(truth, f8={"yaw": truth.exposures[8].yaw + 180.0}).poses()
    for min_spread, decided in ((share - 0.01, True), (share + 0.01, False), (0.25, False)):
        st = RobustSettings(min_inliers=2, min_spread=min_spread)
        ev = robust.pair_evidence(fa, fb, p[7], p[8], truth.camera, scene.ground, st, 7, 8)
        assert (ev.q == 180.0) == decided and (ev.q is None) == (not decided), min_spread


@pytest.mark.parametrize("drifted_half", [0, 1])
def test_a_drift_only_one_half_of_the_pairs_shows_is_suspect(truth, drifted_half):
    """Every pair of the strips measured twice, one measurement showing the 12 m drift and the
    other none, alternately: over all the pairs a 6 m drift, above the 5 m threshold, but the two
    disjoint halves disagree, so it is reported as suspect and no height changes."""
    pairs = [(k, k + 1) for k in range(N - 1)]
    recorded, _ = _drifted(truth, 12.0)
    shows = _scale_evidence(truth, recorded, pairs)
    none = [_ev(e.i, e.j, dlog=0.0) for e in shows]
    both = [e for two in zip(shows, none) for e in (two if drifted_half == 0 else two[::-1])]
    heights = [x.alt for x in recorded.exposures]
    out = robust._repair_altitude(recorded, both, RobustSettings(alt_min_m=5.0))
    assert [(r.image, r.kind) for r in out] == [(truth.exposures[-1].name, "suspect")]
    figure = float(out[0].problem.split("altitude drift of ")[1].split(" m ")[0])
    assert abs(figure - -6.0) < 0.5 and [x.alt for x in recorded.exposures] == heights


def test_a_small_drift_both_halves_find_is_repaired_under_a_small_threshold(truth, monkeypatch):
    """A 1 m drift with the threshold at 0.5 m, each half of the pairs finding 0.8 m of it."""
    delta = np.linspace(0.0, 1.0, N)
    _stub_drift(monkeypatch, (delta, 1.0, 0.01), [(delta, 0.8, 0.01)] * 2)
    s = replace(truth, exposures=[replace(x) for x in truth.exposures])
    out = robust._repair_altitude(s, [], RobustSettings(alt_min_m=0.5))
    assert [r.image for r in out] == [truth.exposures[-1].name] and out[0].kind == "repair"


def test_strips_that_do_not_overlap_are_not_paired():
    """The second strip flown 400 m further out (footprints about 140 m wide): only the frames
    along each strip are paired, as the pair phase's progress counts."""
    flown = _flight(n_strips=2)
    far = []
    for x in flown.exposures:
        e, n = CRS.to_grid(x.lat, x.lon)
        lat, lon = CRS.to_geographic(e + 400.0 * x.strip, n)
        far.append(replace(x, lat=float(lat), lon=float(lon)))
    truth = replace(flown, exposures=far)
    messages = []
    progress = Progress(lambda step, f, msg: messages.append(msg), min_interval_s=0.0)
    Scene(truth).check(truth, progress=progress)
    assert messages.count("relative motion from the images") == 2 * (6 - 1)
    pos = truth.grid_positions()
    gap = min(np.hypot(*(p - q)) for p, x in zip(pos[:, :2], far) for q, y in zip(pos[:, :2], far) if x.strip != y.strip)
    assert gap > 1.5 * truth.camera.width * (100.0 - GROUND_Z) / truth.camera.fx
    messages.clear()
    Scene(flown).check(flown, progress=progress)                      # as flown: each frame across too
    assert messages.count("relative motion from the images") == 2 * (6 - 1) + 6


def _pairs_checked(survey: Survey, progress=None, work_dir=None, features=None) -> list[tuple[int, int]]:
    """The pairs check_and_repair measures for ``survey`` (every frame without features, or
    ``features(k)``'s)."""
    empty = SimpleNamespace(uv=np.zeros((0, 2)), desc=np.zeros((0, 64), np.float32))
    seen = []
    real = robust.pair_evidence

    def spy(fa, fb, pa, pb, camera, ground, st, i=0, j=1):
        seen.append((i, j))
        return real(fa, fb, pa, pb, camera, ground, st, i, j)

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(robust, "frame_features", lambda load_image, k, opts: features(k) if features else empty)
        mp.setattr(robust, "pair_evidence", spy)
        check_and_repair(survey, lambda k: k, GroundPlane(survey.ground_z), progress=progress, work_dir=work_dir)
    return seen


def test_a_two_frame_flight_reports_its_pair_at_nine_tenths_and_keeps_the_features_in_the_work_folder(tmp_path):
    """Two frames, one pair: the frames at 30 % and 60 %, the pair at 90 %, the end at 100 %;
    the frames' features wait on disk in the folder given (the run folder, not the system's
    temporary folder), which is left empty."""
    flown = _flight(n_strips=1, per_strip=2)
    messages, kept = [], []
    progress = Progress(lambda step, f, msg: messages.append(f), min_interval_s=0.0)

    def features(k):
        kept.append([q.name for q in tmp_path.iterdir()])
        return SimpleNamespace(uv=np.zeros((0, 2)), desc=np.zeros((0, 64), np.float32))

    assert _pairs_checked(flown, progress, tmp_path, features) == [(0, 1)]
    assert messages == pytest.approx([0.3, 0.6, 0.9, 1.0])
    assert len(kept) == 2 and all(len(names) == 1 and names[0].startswith(".features-") for names in kept)
    assert list(tmp_path.iterdir()) == []


def test_the_footprint_width_that_pairs_strips_is_the_height_above_the_ground_not_the_altitude():
    """The two-strip flight over ground 300 m up (its altitudes 300 m higher, the same 98 m
    above the ground, footprints about 140 m wide): strips 400 m apart are not paired, only the
    frames along each strip; as flown, every frame is paired with the next strip too."""
    low = _flight(n_strips=2)
    flown = replace(low, exposures=[replace(x, alt=x.alt + 300.0) for x in low.exposures], ground_z=GROUND_Z + 300.0)
    along = [(k, k + 1) for k in range(11) if k != 5]
    far = []
    for x in flown.exposures:
        e, n = CRS.to_grid(x.lat, x.lon)
        lat, lon = CRS.to_geographic(e + 400.0 * x.strip, n)
        far.append(replace(x, lat=float(lat), lon=float(lon)))
    assert _pairs_checked(replace(flown, exposures=far)) == along
    pairs = _pairs_checked(flown)
    assert pairs[:len(along)] == along and sorted(i for i, _ in pairs[len(along):]) == list(range(6))
    assert all(flown.exposures[j].strip == 1 for _, j in pairs[len(along):])


@pytest.mark.parametrize("dominance,min_inliers", [(3.0, 8), (2.0, 12)])
def test_a_pair_whose_best_hypothesis_has_exactly_the_dominance_times_the_next_decides(straight, dominance,
                                                                                      min_inliers):
    """Frames 7 and 8 with their 24 matches as recorded, and 24 / ``dominance`` matches of other
    points that frame 8 would show turned 180°: the recorded yaws beat the turn by exactly the
    dominance asked for, which decides them; a dominance a hair larger decides nothing."""
    truth, scene = straight
    p = truth.poses()
    turned = _with(truth, f8={"yaw": truth.exposures[8].yaw + 180.0}).poses()[8]
    pts, desc = scene.sets[1]
    ghost_b = scene._frame(turned, pts, desc, np.random.default_rng(5))
    a, _ = robust._matches(scene.features[1][7], ghost_b)
    n2 = round(24 / dominance)
    ghost_a = _only(scene.features[1][7], a[:n2])
    fa, fb = scene.features[0][7], scene.features[0][8]
    fa = SimpleNamespace(uv=np.vstack([fa.uv, ghost_a.uv]), desc=np.vstack([fa.desc, ghost_a.desc]))
    fb = SimpleNamespace(uv=np.vstack([fb.uv, ghost_b.uv]), desc=np.vstack([fb.desc, ghost_b.desc]))
    for dom, decided in ((dominance, True), (np.nextafter(dominance, np.inf), False)):
        st = RobustSettings(dominance=dom, min_inliers=min_inliers)
        ev = robust.pair_evidence(fa, fb, p[7], p[8], truth.camera, scene.ground, st, 7, 8)
        assert ev.counts == {0.0: 24, 90.0: 0, 180.0: n2, -90.0: 0}
        assert (ev.consistent and ev.inliers == 24) if decided else (ev.q is None and ev.inliers == 0), dom


@pytest.mark.parametrize("opposes,confirms,turned", [((3,), (5,), False), ((5,), (3,), False), ((), (3, 5), True)],
                         ids=["earlier-opposes", "last-opposes", "both-confirm"])
def test_a_turn_any_neighbour_opposes_is_not_made_whichever_confirms(truth, monkeypatch, opposes, confirms, turned):
    """Frame 4 proposed turned 180° (by the first detector's pairs with 3 and 5); the second
    detector finds a neighbour's pair consistent as recorded (it opposes the turn) or only once
    frame 4 is turned (it confirms it). One neighbour opposing, the earlier or the last
    checked, leaves the frame as recorded and suspect; both confirming turn it."""
    s = replace(truth, exposures=[replace(x) for x in truth.exposures])
    recorded = s.poses()

    def second(fa, fb, pa, pb, camera, ground, st, i=0, j=1):
        after = not (np.allclose(pa.R, recorded[i].R) and np.allclose(pb.R, recorded[j].R))
        other = i if j == 4 else j
        agrees = other in opposes if not after else other in confirms
        return _ev(i, j) if agrees else robust.PairEvidence(i, j, {h: 0 for h in robust.HYPOTHESES}, None)

    evidence = [_ev(2, 3), _ev(3, 4, 180.0), _ev(4, 5, -180.0), _ev(5, 6)]
    monkeypatch.setattr(robust, "pair_evidence", second)
    monkeypatch.setattr(robust, "_second_features", lambda image, st: image)
    out = robust._repair_yaw(s, evidence, [(3, 4), (4, 5)], lambda k: k, GroundPlane(GROUND_Z), RobustSettings())
    name = truth.exposures[4].name
    if turned:
        assert [(r.image, r.kind) for r in out] == [(name, "repair")]
        assert out[0].action.endswith("(confirmed against 2 neighbour(s))")
        assert _yaw_error(s.exposures[4].yaw, truth.exposures[4].yaw + 180.0) < 1e-9
    else:
        assert [(r.image, r.kind, r.problem) for r in out] == [(name, "suspect", SUSPECT_YAW)]
        assert s.exposures[4].yaw == truth.exposures[4].yaw
    assert all(s.exposures[k].yaw == truth.exposures[k].yaw for k in range(N) if k != 4)


# Mutants of robust.py these tests leave alive (bench/mutation.py, 24 Dec on e91f5dd: 1322 of 1367
# tried, 113 survived; re-tested one by one against the tests written after that run), and why:
# - Equivalent:
#   - `<` for `<=` (or back) on continuous figures: the gate, the angle and scale tolerances, the
#     spread, the ratio test, the drift's span against its thresholds, a jump's residual against
#     its threshold, the 5 cm of a duplicate, the consensus tolerance; a figure never sits on them.
#   - RANSAC's method dropped (RANSAC is the default), maxIters 4000 -> 4001 or the default 2000
#     (the adaptive stop ends far sooner at the inlier shares a hypothesis needs), `F is None and
#     inl is None` (OpenCV returns both or neither), an empty-inlier branch RANSAC never takes.
#   - _predicted_matrix: `ok = isfinite(u)` or `ok |= ...` (project gives NaN exactly where a
#     point is not in front), LMEDS for RANSAC or the default, float64 for float32 (the points
#     are exact projections of a plane: every method fits them alike).
#   - The values of a zero-count fit in pair_evidence (it never becomes the decided one), ties
#     between search points of one hypothesis (the same inliers measured against the same
#     reference), the (0, 0) tie-break spelled `!=`, (1, 0) or (0, 1) (a tie never decides:
#     the dominance is > 1), M0 recomputed for the (0, 0) search point (the same matrix).
#   - A 1° change in one point of the ±12° residual-yaw grid (inside the 20° angle tolerance).
#   - The sample grid passed as None (a cache: the same grid rebuilt), np.stack's axis +1 for -1
#     (1-D rays); pair_evidence's default i, j (every caller passes them), and no i, j in the
#     second detector's check (only whether it is consistent is read); `decided = None` for False.
#   - _wrap's `a - 180` for `a + 180` (the same modulo 360); reshape(-2, 2) (numpy takes any
#     negative size as the rest); _times' arange as int (assigned into a float array).
#   - _repair_yaw: the frames not proposed turned by 1° instead of 0 in the second detector's
#     check (inside every tolerance); `oppose -= ...` (non-zero exactly when `+=` is).
#   - _drift, _line_at: the anchor row's weight (10 -> 11: the differences leave the anchor
#     exact), lstsq's rcond (None is numpy 2's default), the scatter's 1e-6 added or taken away;
#     _yaw_offsets: the walk starting at 1° (the reference taken off removes it).
#   - _consensus_prediction: the line's initial value (never read: no line returns first), the
#     last of equal scores (the same line).
#   - _repair_jumps: a repaired frame not marked (it lies on its neighbours' line, so judging
#     it again or by it changes nothing) or its position set to NaN (read again only by the
#     duplicate test of the next frame, never at a predicted position); the duplicate loop from
#     frame 0 (compared with the last frame, never later).
#   - pair_evidence: `_hypothesis_inliers` called when M is None (M is None only when M0 is,
#     which is skipped before: a turn about the vertical does not take the ground out of view).
#   - _repair_altitude: `h / span` for `h * span` in the sign test; a half's zero span (below
#     half the whole span anyway).
#   - Progress: `max(len(needed), 2)` (a pair has two frames); the last update at 2.0 (clamped).
# - Not killed, not equivalent:
#   - _consensus_prediction when every pair of neighbours shares one time (the fallback's
#     arguments, `break` for `continue`): reached only by frames stamped alike, where the
#     fallback is itself wrong (the strict xfail above: a frame moved 3287 km).
#   - _repair_jumps' `len(nb) < 2` as `<= 2` or `< 3` (a frame with two neighbours not judged):
#     on a three-frame strip the judgement by two is itself wrong (the strict xfail above), the
#     mutant would leave the strip as recorded.
#   - The one-sided window at a strip's end held to 3 (`2 / JUMP_WINDOW`) or widened by the
#     other side's length: on the bend of the tests either window is near enough to a line.
#   - The duplicate's prediction from all the neighbours or at another tolerance (None, x2, /3):
#     differs only when a neighbour of the duplicate is off by between the tolerances.
# - Killed since by direct tests: the four listed here as not killed before the run (the
#   footprint width's `H + ground_z`: ground 300 m up; `n1 > dominance * n2` for `>=`: a pair at
#   exactly the dominance; `oppose =` for `+=`: an earlier neighbour opposing; the suspect
#   message asserted whole), and of that run's 113 survivors 27: the median's rank in the
#   consensus score (a position frozen for two frames), the neighbour windows (a strip flown
#   along a bend), four ground points for a prediction (a DEM with holes), the progress shares,
#   the work folder, an unset threshold and an early return (strips of two frames), the
#   duplicate's second, 5 cm and frame 1 (the flight's second frame), _times' origin (a frame
#   alone on its strip), the settings' message.


@pytest.mark.parametrize("blind,turned", [(5, False), (6, True)])
def test_a_turn_needs_a_neighbour_the_second_detector_confirms_it_with(truth, scene, blind, turned):
    """Frame 5 recorded 180° off (pairs with 4 and 6), the second detector finding nothing on
    frame ``blind``: blind on frame 5 itself, no neighbour confirms the turn, so it is not made
    and the frame is suspect; blind on 6 only, frame 4 confirms it, which is enough."""
    recorded = _with(truth, f5={"yaw": truth.exposures[5].yaw + 180.0})
    partial = Scene.__new__(Scene)
    partial.__dict__.update(scene.__dict__)
    empty = SimpleNamespace(uv=np.zeros((0, 2)), desc=np.zeros((0, 64), np.float32))
    partial.features = [scene.features[0], [empty if k == blind else f for k, f in enumerate(scene.features[1])]]
    s, repairs, _, _ = partial.check(recorded)
    if turned:
        assert [r.image for r in _repairs(repairs)] == [truth.exposures[5].name]
        assert _repairs(repairs)[0].action.endswith("(confirmed against 1 neighbour(s))")
        assert _yaw_error(s.exposures[5].yaw, truth.exposures[5].yaw) < 1e-6
    else:
        assert _repairs(repairs) == [] and s.exposures[5].yaw == recorded.exposures[5].yaw
        assert [r.image for r in _repairs(repairs, "suspect")] == [truth.exposures[5].name]


def test_a_frame_turned_back_and_a_turn_not_confirmed_are_reported_each_as_what_it_is(truth, scene):
    """Frame 2 recorded 90° off, and frame 9's first features looking turned (its record is
    right): 2 is turned back, 9 is reported as suspect and left."""
    recorded = _with(truth, f2={"yaw": truth.exposures[2].yaw + 90.0})
    wrong = _with(truth, f9={"yaw": truth.exposures[9].yaw + 180.0}).poses()[9]
    mixed = Scene.__new__(Scene)
    mixed.__dict__.update(scene.__dict__)
    pts, desc = scene.sets[0]
    mixed.features = [[scene._frame(wrong, pts, desc, np.random.default_rng(4)) if k == 9 else f
                       for k, f in enumerate(scene.features[0])], scene.features[1]]
    s, repairs, _, _ = mixed.check(recorded)
    assert [r.image for r in _repairs(repairs)] == [truth.exposures[2].name]
    assert [r.image for r in _repairs(repairs, "suspect")] == [truth.exposures[9].name]
    assert s.exposures[9].yaw == truth.exposures[9].yaw


@pytest.mark.parametrize("deg", [90.0, -90.0])
def test_a_flight_recorded_a_quarter_turn_off_throughout_is_turned_back_where_it_is_turned(truth, scene, deg):
    """Every frame recorded 90° off (a compass offset): the pairs' overlap, on the other side,
    tells. Every frame turned is turned to its true yaw, two thirds of them at least (frames
    at the strips' ends can be left, see the reversed strip)."""
    recorded = _with(truth, **{f"f{k}": {"yaw": truth.exposures[k].yaw + deg} for k in range(N)})
    s, repairs, _, _ = scene.check(recorded)
    turned = {r.image for r in _repairs(repairs)}
    assert len(turned) >= 2 * N // 3
    for x, t, r in zip(s.exposures, truth.exposures, recorded.exposures):
        assert _yaw_error(x.yaw, t.yaw if x.name in turned else r.yaw) < 1e-6
