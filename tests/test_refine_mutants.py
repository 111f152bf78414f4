"""Properties of the refinement's figures that the mutation bench found unguarded (issue 42).

Each test states what a figure of ``core/refine`` must be (the solution, its sigmas, the error
model's components and redundancies, the per-exposure residuals), on a block whose ties are
synthesised from its true geometry (no images: the whole file runs in seconds, so that
``bench/mutation.py`` can run it for every mutant of ``model.py``, ``errormodel.py`` and
``ekf.py``).
"""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from scipy.stats import chi2

from waterway_gui.core.errors import InputError
from waterway_gui.core.georef.matching import MatchOptions, TiePair, candidate_pairs
from waterway_gui.core.georef.seams import seam_error
from waterway_gui.core.progress import Progress
from waterway_gui.core.refine import errormodel as em
from waterway_gui.core.refine.ba import bundle_adjust
from waterway_gui.core.refine.ekf import EkfSettings, _nis, _pair_obs, _relative_move, ekf_refine
from waterway_gui.core.refine.model import (
    PosBase,
    TieGeometry,
    consistent_ties,
    ground_jacobian,
    ground_xy,
    sloped,
    split_prior,
    tie_residual,
)
from waterway_gui.core.sim.simulate import PosErrorModel, SimConfig, _pos_errors, plan_flight
from waterway_gui.core.survey.camera import m3e_wide
from waterway_gui.core.survey.pose import GroundPlane, Pose, dji_from_rotation, rotation_from_dji

GROUND_Z = 2.0


def _block(n_strips: int = 3, per_strip: int = 4, seed: int = 0, noise_px: float = 0.3):
    """A serpentine flight whose ties are ground points projected into every overlapping pair
    by the true poses (``noise_px`` of matching noise), recorded with the simulator's POS errors
    (as ``bench/refine_scaling.py``): POS base, ties, camera, ground, exposure times, true poses."""
    rng = np.random.default_rng(seed)
    cfg = SimConfig(n_strips=n_strips, frames_per_strip=per_strip, scale=0.1)
    cam = m3e_wide(cfg.scale)
    plan, _, _ = plan_flight(cfg, cam)
    n = len(plan)
    ground = GroundPlane(GROUND_Z)
    true = [Pose.from_dji(px + rng.normal(0, 1), py + rng.normal(0, 1), 100 + rng.normal(0, 0.5),
                          heading + rng.normal(0, 2), -90 + rng.normal(0, 0.6), rng.normal(0, 0.6))
            for px, py, heading, _ in plan]
    err = _pos_errors(rng, n, PosErrorModel())
    enu = np.array([p.C for p in true]) + err["pos"]
    ypr = np.array([dji_from_rotation(p.R) for p in true]) + err["att"]
    base = PosBase(enu, ypr, np.zeros(n), np.tile([1.5, 1.5, 1.0, 1.0, 1.0, 1.0], (n, 1)))
    ties = []
    for i, j, kind, area in candidate_pairs(true, cam, ground, [p[3] for p in plan], MatchOptions(margin_m=0)):
        minx, miny, maxx, maxy = area.bounds
        pts = np.column_stack([rng.uniform(minx, maxx, 120), rng.uniform(miny, maxy, 120),
                               np.full(120, GROUND_Z)])
        ui, vi, fi = true[i].project(cam, pts)
        uj, vj, fj = true[j].project(cam, pts)
        ok = fi & fj & (ui > 0) & (uj > 0) & (ui < cam.width - 1) & (uj < cam.width - 1) & \
            (vi > 0) & (vj > 0) & (vi < cam.height - 1) & (vj < cam.height - 1)
        if ok.sum() >= 8:
            e = rng.normal(0, noise_px, (ok.sum(), 4))
            ties.append(TiePair(i, j, kind, np.column_stack([ui[ok], vi[ok]]) + e[:, :2],
                                np.column_stack([uj[ok], vj[ok]]) + e[:, 2:]))
    times = np.arange(n) * 9.5
    return SimpleNamespace(base=base, ties=ties, tg=TieGeometry(ties, cam), cam=cam, ground=ground,
                           times=times, true=true, gsd=(100 - GROUND_Z) / cam.fx, n=n)


# Under mutmut (its copy of the project runs from mutants/) the fixtures are made for each test:
# mutmut runs for a mutant only the tests that called the mutated function, and a module-wide
# fixture's calls count for the first test that used it only.
SCOPE = "function" if Path(__file__).resolve().parents[1].name == "mutants" else "module"


@pytest.fixture(scope=SCOPE)
def block():
    return _block()


@pytest.fixture(scope=SCOPE)
def fixed_model(block):
    """EKF-RTS, the plain EKF kept in the state to the end, and the adjustment, all under the
    assumed error model (no rounds)."""
    s = EkfSettings(adapt=False)
    b = block
    stats: dict = {}
    rts = ekf_refine(b.base, b.tg, b.ground, b.gsd, b.times, s, stats=stats)
    kept = ekf_refine(b.base, b.tg, b.ground, b.gsd, b.times, EkfSettings(adapt=False, lag=b.n),
                      smooth=False)
    prior = em.starting_prior(b.base, (s.bias_pos, s.bias_att), (s.noise_pos, s.noise_att),
                              s.tie_sigma_px, b.gsd, s.ground_sigma, tilt=s.ground_tilt)
    ba = bundle_adjust(b.base, b.tg, b.ground, prior.tie_sigma, prior=prior, max_nfev=20)
    return rts, kept, ba, prior, stats


def _seams(block, X) -> float:
    return seam_error(block.ties, block.base.poses(X), block.cam, block.ground, block.gsd).p95_px


# --- ekf.py: the solution and its sigmas -----------------------------------------------------

def test_rts_solution_is_the_adjustments(block, fixed_model):
    """Under one error model the iterated EKF-RTS is the batch optimum: the adjustment's
    corrections (the frames relative to each other within 0.2 px: the adjustment stops after
    20 evaluations) and its sigmas (within 10 %)."""
    (X, std, _), _, (Xb, std_b, _, xb), prior, stats = fixed_model
    b = block
    probe = {k: r[:4] for t, ri, rj in zip(b.tg.pairs, b.tg.rays_i, b.tg.rays_j) for k, r in ((t.i, ri), (t.j, rj))}
    on_b = sloped(b.ground, xb[6 * b.n + 6:], prior.slope_origin)     # each on the slope it solved
    assert _relative_move(b.base, Xb, X, probe, on_b, stats["ground"]) / b.gsd < 0.2
    np.testing.assert_allclose(np.array(stats["ground"].slope) * 1000, xb[6 * b.n + 6:], atol=0.5)
    np.testing.assert_allclose(std, std_b, rtol=0.1)


def test_filter_kept_to_the_end_is_the_smoother(fixed_model):
    """An exposure that never leaves the state holds the smoothed moments at the end: the plain
    EKF with a lag past the last exposure equals EKF-RTS (mean and sigma)."""
    (X, std, _), (Xk, std_k, _), _, _, _ = fixed_model
    np.testing.assert_allclose(Xk, X, atol=1e-6)
    np.testing.assert_allclose(std_k, std, rtol=1e-6)


def test_refinement_removes_the_seams(block, fixed_model):
    (X, _, _), _, _, _, stats = fixed_model
    raw = _seams(block, np.zeros((block.n, 6)))
    assert raw > 10 and _seams(block, X) < min(1.5, 0.1 * raw)     # 0.3 px of matching noise


def test_sigmas_are_below_the_prior_and_above_zero(block, fixed_model):
    """The ties only add information: no smoothed sigma exceeds its prior's (bias and noise
    together), and none is zero (the block's datum is free up to its prior)."""
    (_, std, _), _, _, prior, _ = fixed_model
    total = np.sqrt(prior.sig_b[None] ** 2 + prior.sig_n ** 2)
    assert (std > 0).all() and (std <= total * (1 + 1e-9)).all()
    # the tilts are fixed by the ties far better than by the POS
    assert np.median(std[:, 4]) < 0.5 * np.median(total[:, 4])


def test_sweeps_run_until_the_frames_stop_moving(fixed_model):
    *_, stats = fixed_model
    s = EkfSettings()
    moves = stats["moved_px"]
    assert stats["sweeps"] == len(moves) >= s.min_sweeps
    assert moves[-1] < s.converged_px or len(moves) == s.sweeps
    assert all(m >= s.converged_px for m in moves[s.min_sweeps - 1:-1])
    assert moves[0] > 5.0                   # the first sweep moves the frames by the seams (px)


def test_residual_table_counts_every_tie_of_each_exposure(block, fixed_model):
    """Each exposure's residual row accounts for every tie of its pairs to earlier frames
    (used + rejected); its NIS bound is the gate's quantile per degree of freedom."""
    (_, _, res), *_ = fixed_model
    s = EkfSettings()
    later = {k: [t for t in block.tg.pairs if max(t.i, t.j) == k] for k in range(block.n)}
    for k, r in enumerate(res):
        total = sum(t.count for t in later[k])
        assert r.ties_used + r.ties_rejected == total
        if not later[k]:
            assert np.isnan(r.nis) and r.ties_used == 0
            continue
        assert r.ties_used > 0.9 * total                 # noise-free geometry: almost all kept
        dof = 2 * r.ties_used
        assert r.nis_bound == pytest.approx(chi2.ppf(s.gate, dof) / dof)
        assert 0 < r.nis < r.nis_bound
        assert r.innovation_px > 0


def test_innovation_is_the_rms_ground_disagreement_in_pixels(block):
    """The first exposure with a pair: its innovation (px) is the rms of the pair's tie
    disagreement on the ground at the prior, before the update."""
    b = block
    _, _, res = ekf_refine(b.base, b.tg, b.ground, b.gsd, b.times, EkfSettings(adapt=False, sweeps=1,
                                                                               min_sweeps=1))
    k = min(max(t.i, t.j) for t in b.tg.pairs)
    (m,) = [m for m, t in enumerate(b.tg.pairs) if max(t.i, t.j) == k]
    t = b.tg.pairs[m]
    d = tie_residual(b.base, b.ground, b.tg.rays_i[m], b.tg.rays_j[m], t.i, t.j, np.zeros(6), np.zeros(6))
    rms = float(np.sqrt(np.mean(np.sum(d ** 2, 1))))
    assert res[k].innovation_px == pytest.approx(rms / b.gsd, rel=0.02)


def test_a_wrong_match_set_is_left_out(block):
    """A pair of frames that do not overlap, matched self-consistently (a repeated texture),
    contradicts the POS by tens of metres: the gate leaves it out and the solution stays."""
    b = block
    far = max(range(1, b.n), key=lambda k: np.hypot(*(b.base.enu[k, :2] - b.base.enu[0, :2])))
    t0 = b.ties[0]
    bad = TiePair(0, far, "side", t0.uv_i.copy(), t0.uv_i.copy() + 1.0)
    s = EkfSettings(adapt=False, sweeps=1, min_sweeps=1)
    X, _, res = ekf_refine(b.base, TieGeometry(b.ties + [bad], b.cam), b.ground, b.gsd, b.times, s)
    X0, _, res0 = ekf_refine(b.base, b.tg, b.ground, b.gsd, b.times, s)
    assert res[far].ties_rejected >= bad.count + res0[far].ties_rejected
    assert res[far].ties_used == res0[far].ties_used
    np.testing.assert_allclose(X, X0, atol=1e-9)


def test_subsampled_ties_use_at_most_the_count_per_pair(block):
    b = block
    s = EkfSettings(adapt=False, max_ties_per_pair=10)
    X, _, res = ekf_refine(b.base, b.tg, b.ground, b.gsd, b.times, s)
    _, _, full = ekf_refine(b.base, b.tg, b.ground, b.gsd, b.times, EkfSettings(adapt=False))
    for k, r in enumerate(res):
        pairs = [t for t in b.tg.pairs if max(t.i, t.j) == k]
        assert r.ties_used <= 10 * len(pairs)
        if full[k].ties_rejected == 0 and all(t.count >= 10 for t in pairs):
            assert r.ties_used == 10 * len(pairs)
    assert _seams(b, X) < 1.5


def test_the_error_model_rounds_report_what_the_filter_used(block):
    """With the rounds on, the stats carry the error model, and its estimated sigmas are those
    of the prior the last solution was solved with (not the assumed one)."""
    b = block
    stats: dict = {}
    ekf_refine(b.base, b.tg, b.ground, b.gsd, b.times, EkfSettings(), stats=stats)
    rep = stats["error_model"]
    assert rep["rounds"] >= 2 and rep["chi2"]["consistent"]
    assert rep["estimated"]["tie_px"] != rep["assumed"]["tie_px"]
    assert 0.2 < rep["estimated"]["tie_px"] < 0.5      # the ties' 0.3 px of noise, per coordinate
    assert rep["height_ratio"] == pytest.approx(1.0, abs=0.05)


def test_nis_is_the_innovations_mahalanobis_distance():
    rng = np.random.default_rng(1)
    P = np.cov(rng.normal(size=(12, 40)))
    wH, wy = rng.normal(size=(9, 12)), rng.normal(size=9)
    S = wH @ P @ wH.T + np.eye(9)
    assert _nis(P, wH, wy) == pytest.approx(float(wy @ np.linalg.solve(S, wy)), rel=1e-9)


def test_relative_move_ignores_what_the_whole_flight_does(block):
    b = block
    probe = {k: b.tg.rays_i[m][:4] for m, t in enumerate(b.tg.pairs) for k in (t.i,)}
    X0 = np.zeros((b.n, 6))
    shift = X0.copy()
    shift[:, 0] = 3.0                                       # every frame 3 m east
    assert _relative_move(b.base, X0, shift, probe, b.ground) == pytest.approx(0.0, abs=1e-9)
    one = shift.copy()
    k = sorted(probe)[len(probe) // 2]
    one[k, 1] = 0.7                                         # and one of them 0.7 m north too
    assert _relative_move(b.base, X0, one, probe, b.ground) == pytest.approx(0.7, rel=1e-6)
    assert _relative_move(b.base, X0, one, {}, b.ground) == 0.0


# EkfSettings checks its values since the configuration work of the same days (core/settings.py).
validates = pytest.mark.skipif("__post_init__" not in vars(EkfSettings), reason="EkfSettings unchecked")


@validates
@pytest.mark.parametrize("key,value", [
    ("bias_pos", -0.1), ("bias_att", float("nan")), ("noise_pos", 0.0), ("noise_att", -1.0),
    ("tie_sigma_px", 0.0), ("robust_scale", 0.0), ("ground_sigma", float("inf")), ("tau_s", 0.0),
    ("tau_att_s", -5.0), ("gate", 0.0), ("gate", 1.0), ("sweeps", 0), ("min_sweeps", 0),
    ("iterations", 0), ("adapt_rounds", 0), ("converged_px", -0.01), ("max_ties_per_pair", -1),
    ("lag", -1), ("adapt_tol", 0.99)])
def test_settings_out_of_their_domain_are_refused(key, value):
    with pytest.raises(InputError) as e:
        EkfSettings(**{key: value})
    assert key in str(e.value) or getattr(e.value, "key", None) == key


@validates
def test_settings_at_the_edges_of_their_domain_are_accepted():
    EkfSettings(bias_pos=0.0, bias_att=0.0, converged_px=0.0, max_ties_per_pair=0, lag=0,
                adapt_tol=1.0, sweeps=1, min_sweeps=1, iterations=1, adapt_rounds=1, gate=0.5)


# --- model.py --------------------------------------------------------------------------------

def test_pose_applies_the_correction(block):
    b = block
    x = np.array([1.0, -2.0, 0.5, 3.0, -1.0, 2.0])
    p = b.base.pose(4, x)
    np.testing.assert_allclose(p.C, b.base.enu[4] + x[:3])
    y = b.base.ypr[4] + x[3:]
    np.testing.assert_allclose(p.R, rotation_from_dji(y[0], y[1], y[2], b.base.gamma[4]))
    assert len(b.base.poses(np.zeros((b.n, 6)))) == b.n


def test_pos_base_from_a_survey_takes_each_exposures_sigmas():
    # whole numbers as a POS table may give them: the base holds floats all the same
    xs = [SimpleNamespace(yaw=10 * k, pitch=-90, roll=1, lat=30.0 + k, lon=114.0 + 2 * k, std_h=1 + k,
                          std_v=3 + k, std_att=2) for k in range(3)]
    crs = SimpleNamespace(convergence_deg=lambda lat, lon: lat - 30.0 + (lon - 114.0) / 10)
    survey = SimpleNamespace(exposures=xs, crs=crs, grid_positions=lambda: np.arange(9.0).reshape(3, 3))
    base = PosBase.from_survey(survey)
    np.testing.assert_array_equal(base.enu, np.arange(9.0).reshape(3, 3))
    assert base.ypr.dtype == base.std.dtype == np.float64
    np.testing.assert_allclose(base.std[1], [2.0, 2.0, 4.0, 2.0, 2.0, 2.0])
    np.testing.assert_allclose(base.ypr[2], [20.0, -90.0, 1.0])
    np.testing.assert_allclose(base.gamma, [0.0, 1.2, 2.4])
    np.testing.assert_allclose(PosBase.from_survey(survey, std_att=0.3).std[:, 3:], 0.3)


def test_split_prior_adds_up_to_each_exposures_sigma():
    """The bias and noise of an exposure together are its POS sigma, never more (the solvers'
    prior is the POS's): the noise keeps its share, the bias takes the rest up to its own sigma,
    no more than any exposure leaves (an RTK frame leaves none); no bias leaves the sigmas as
    they are."""
    std = np.array([[1.5, 1.5, 3.0, 1.0, 1.0, 1.0]] * 4 + [[1.6, 1.6, 3.2, 1.1, 0.9, 1.2]])
    sig_b, sig_n = split_prior(std, (1.5, 0.8), (0.35, 0.2))
    np.testing.assert_allclose(np.sqrt(sig_b ** 2 + sig_n ** 2), std, rtol=1e-12)
    np.testing.assert_allclose(sig_b, [np.sqrt(1.5 ** 2 - 0.35 ** 2)] * 2 + [1.5, 0.8, 0.8, 0.8])
    np.testing.assert_allclose(sig_n[0], [0.35, 0.35, np.sqrt(3.0 ** 2 - 1.5 ** 2), 0.6, 0.6, 0.6])
    with_rtk = np.vstack([std, [[0.02, 0.02, 0.03, 1.0, 1.0, 1.0]]])
    sig_b, sig_n = split_prior(with_rtk, (1.5, 0.8), (0.35, 0.2))
    assert (np.sqrt(sig_b ** 2 + sig_n ** 2) <= with_rtk * (1 + 1e-12)).all()
    np.testing.assert_allclose(np.sqrt(sig_b ** 2 + sig_n ** 2), with_rtk, rtol=1e-8)
    np.testing.assert_allclose(sig_b[:3], 1e-4)                        # RTK: no room for a bias
    np.testing.assert_allclose(sig_b[3:], 0.8)
    sig_b0, sig_n0 = split_prior(std, (0.0, 0.0), (0.35, 0.2))
    np.testing.assert_allclose(sig_n0, std, rtol=1e-8)
    np.testing.assert_allclose(sig_b0, 1e-4)
    rng = np.random.default_rng(1)
    for _ in range(50):
        std = rng.uniform(0.01, 3.0, (int(rng.integers(1, 9)), 6))
        bias, noise = tuple(rng.uniform(0, 2, 2)), tuple(rng.uniform(0.01, 2, 2))
        sig_b, sig_n = split_prior(std, bias, noise)
        total = np.sqrt(sig_b ** 2 + sig_n ** 2)
        assert (total <= std * (1 + 1e-9)).all() and (total >= std * (1 - 1e-6)).all()
        assert (sig_b <= np.maximum(np.repeat(bias, 3), 1e-4) + 1e-15).all() and (sig_n > 0).all()


def test_tie_geometry_keeps_pairs_with_enough_ties(block):
    b = block
    short = TiePair(0, 1, "forward", b.ties[0].uv_i[:7], b.ties[0].uv_j[:7])
    tg = TieGeometry(b.ties[:2] + [short], b.cam)
    assert len(tg.pairs) == 2 and tg.count == b.ties[0].count + b.ties[1].count
    assert len(TieGeometry([short], b.cam, min_count=7).pairs) == 1
    eight = TiePair(0, 1, "forward", b.ties[0].uv_i[:8], b.ties[0].uv_j[:8])
    assert len(TieGeometry([eight], b.cam).pairs) == 1            # 8 ties are enough by default
    xn, yn = b.cam.undistort(b.ties[1].uv_j[:, 0], b.ties[1].uv_j[:, 1])
    np.testing.assert_allclose(tg.rays_j[1], np.column_stack([xn, yn, np.ones(len(xn))]))
    xn, yn = b.cam.undistort(b.ties[1].uv_i[:, 0], b.ties[1].uv_i[:, 1])
    np.testing.assert_allclose(tg.rays_i[1], np.column_stack([xn, yn, np.ones(len(xn))]))


def test_ties_meet_on_the_ground_at_the_true_poses():
    b = _block(noise_px=0.0)
    truth = np.zeros((b.n, 6))
    truth[:, :3] = np.array([p.C for p in b.true]) - b.base.enu
    truth[:, 3:] = np.array([dji_from_rotation(p.R) for p in b.true]) - b.base.ypr
    for m, t in enumerate(b.tg.pairs):
        d = tie_residual(b.base, b.ground, b.tg.rays_i[m], b.tg.rays_j[m], t.i, t.j, truth[t.i], truth[t.j])
        assert np.abs(d).max() < 1e-6
        raw = tie_residual(b.base, b.ground, b.tg.rays_i[m], b.tg.rays_j[m], t.i, t.j, np.zeros(6), np.zeros(6))
        assert np.abs(raw).max() > 0.1


def test_ground_jacobian_is_the_derivative(block):
    b = block
    rays = b.tg.rays_i[0][:5]
    c = np.array([0.3, -0.2, 0.1, 0.5, -0.4, 0.2])
    J = ground_jacobian(b.base, 2, c, rays, b.ground, np.full(6, 0.01))
    assert J.shape == (10, 6)
    for m in range(6):
        d = np.zeros(6)
        d[m] = 1e-5
        fd = (ground_xy(b.base.pose(2, c + d), rays, b.ground) - ground_xy(b.base.pose(2, c), rays, b.ground)) / 1e-5
        np.testing.assert_allclose(J[:, m], fd.ravel(), rtol=1e-3, atol=1e-3)


def test_consistent_ties_reject_what_no_pose_change_explains():
    rng = np.random.default_rng(5)
    gi = rng.uniform(0, 50, (100, 2))
    A = np.array([[0.99, 0.02], [-0.02, 1.01]])
    gj = gi @ A + [3.0, -1.0]
    sigma = 0.05
    idx, dev = consistent_ties(gi, gj, sigma)
    assert len(idx) == 100 and np.abs(dev).max() < 1e-9
    off = gj.copy()
    off[10] += [2 * sigma, 0]                 # within 3 sigma of the fit: kept
    off[20] += [0, 6 * sigma]                 # beyond: rejected
    off[30] += [5.0, 5.0]                     # a false match
    bad = gi.copy()
    bad[40] = np.nan
    idx, dev = consistent_ties(bad, off, sigma)
    assert 10 in idx and 20 not in idx and 30 not in idx and 40 not in idx and len(idx) == 97
    assert np.isinf(dev[40]) and dev[30] > 5
    assert dev[20] == pytest.approx(6 * sigma, rel=0.05)
    # the bound scales with the scatter: real scatter of 1 m keeps a 2 m tie
    noisy = gj + rng.normal(0, 1.0, gj.shape)
    noisy[0] = gj[0] + [2.0, 0.0]
    assert 0 in consistent_ties(gi, noisy, sigma)[0]
    few, dev4 = consistent_ties(gi[:3], gj[:3], sigma)
    assert len(few) == 0 and np.isinf(dev4).all()
    four = consistent_ties(gi[:4], gj[:4], sigma)[0]
    assert list(four) == [0, 1, 2, 3]


# --- errormodel.py ---------------------------------------------------------------------------

def _linear_problem(seed: int = 3, n: int = 4, sig_n=None, robust_scale: float = 3.0):
    """A small linear problem: pairs with random Jacobians, a prior, a solution."""
    rng = np.random.default_rng(seed)
    sig_n = np.tile([0.3, 0.3, 0.2, 0.4, 0.25, 0.25], (n, 1)) * rng.uniform(0.8, 1.2, (n, 6)) \
        if sig_n is None else sig_n
    prior = em.Prior(np.array([1.5, 1.5, 2.0, 1.0, 0.8, 0.8]), sig_n, 0.05, 0.01)
    pairs = [em.PairLinear(i, j, rng.normal(0, 0.08, 2 * m), rng.normal(size=(2 * m, 6)),
                           rng.normal(size=(2 * m, 6)))
             for (i, j, m) in [(0, 1, 6), (1, 2, 5), (2, 3, 7), (0, 3, 4), (0, 2, 3)][:n + 1]]
    X = rng.normal(0, 0.4, (n, 6))
    B = rng.normal(0, 0.5, 6)
    return pairs, X, B, prior


def _brute_components(pairs, X, B, prior, robust_scale):
    """Förstner's components from the definition: the design matrix of every observation (tie
    rows, each exposure's noise pseudo-observation, the bias pseudo-observation), the weights,
    r = diag(I - A Q A' P), omega = v' P v per group."""
    n = len(X)
    dim = 6 * n + 6
    rows, w2, v, group = [], [], [], []
    st = prior.tie_sigma
    for p in pairs:
        a = np.zeros((len(p.r), dim))
        a[:, 6 * p.i:6 * p.i + 6], a[:, 6 * p.j:6 * p.j + 6] = p.Hi, -p.Hj
        rows.append(a)
        w2.extend(1.0 / (st ** 2 * np.sqrt(1 + (p.r / (robust_scale * st)) ** 2)))
        v.extend(p.r)
        group.extend(["tie"] * len(p.r))
    names = {c: g for g, cols in em.NOISE_GROUPS.items() for c in cols}
    for k in range(n):
        for c in range(6):
            a = np.zeros((1, dim))
            a[0, 6 * k + c], a[0, 6 * n + c] = 1.0, -1.0
            rows.append(a)
            w2.append(1.0 / prior.sig_n[k, c] ** 2)
            v.append(X[k, c] - B[c])
            group.append(f"noise_{names[c]}")
    bias_names = {c: g for g, cols in em.BIAS_GROUPS.items() for c in cols}
    for c in range(6):
        a = np.zeros((1, dim))
        a[0, 6 * n + c] = 1.0
        rows.append(a)
        w2.append(1.0 / prior.sig_b[c] ** 2)
        v.append(B[c])
        group.append(f"bias_{bias_names.get(c, 'h')}")
    A, P, v, group = np.vstack(rows), np.diag(w2), np.array(v), np.array(group)
    Q = np.linalg.inv(A.T @ P @ A)
    red = 1.0 - np.diag(A @ Q @ A.T) * np.diag(P)
    omega = v ** 2 * np.diag(P)
    return ({g: float(red[group == g].sum()) for g in set(group)},
            {g: float(omega[group == g].sum()) for g in set(group)}, len(v) - dim)


@pytest.mark.parametrize("seed", [3, 4])
def test_variance_components_are_foerstners(seed):
    pairs, X, B, prior = _linear_problem(seed)
    got = em.variance_components(pairs, X, B, prior, robust_scale=3.0)
    red, omega, dof = _brute_components(pairs, X, B, prior, 3.0)
    for g in [*(f"noise_{g}" for g in em.NOISE_GROUPS), *(f"bias_{g}" for g in em.BIAS_GROUPS), "tie"]:
        assert got.redundancy[g] == pytest.approx(red[g], rel=1e-6, abs=1e-9), g
    assert set(got.redundancy) == {*(f"noise_{g}" for g in em.NOISE_GROUPS),
                                   *(f"bias_{g}" for g in em.BIAS_GROUPS), "tie"}
    for g in em.NOISE_GROUPS:
        if g in em.ESTIMATED and g != "h" and red[f"noise_{g}"] >= em.MIN_REDUNDANCY:
            want = np.clip(omega[f"noise_{g}"] / red[f"noise_{g}"], *em.FACTOR_RANGE)
            assert got.noise[g] == pytest.approx(want, rel=1e-6), g
        else:
            assert g not in got.noise           # the horizontal noise only with the centres given
    # with the centres, the horizontal noise from its residuals less the block's rotation and
    # scale, over its redundancy less those two
    centres = np.random.default_rng(seed).uniform(-200, 200, (len(X), 2))
    with_c = em.variance_components(pairs, X, B, prior, 3.0, centres)
    pn = 1.0 / prior.sig_n[:, :2] ** 2
    gf = em.gauge_free((X - B)[:, :2], centres, pn)
    want = np.clip(float((gf ** 2 * pn).sum()) / (red["noise_h"] - 2), *em.FACTOR_RANGE)
    assert with_c.noise["h"] == pytest.approx(want, rel=1e-6)
    assert {k: v for k, v in with_c.noise.items() if k != "h"} == pytest.approx(got.noise)
    assert got.tie == pytest.approx(np.clip(omega["tie"] / red["tie"], *em.FACTOR_RANGE), rel=1e-6)
    # the global test: every weighted square over the total redundancy (observations - unknowns)
    assert got.dof == pytest.approx(dof, rel=1e-9) and got.dof == pytest.approx(sum(red.values()))
    assert got.chi2 == pytest.approx(sum(omega.values()), rel=1e-9)
    assert got.p_value == pytest.approx(chi2.sf(got.chi2, got.dof), rel=1e-9)


def test_components_are_clipped_to_their_range_and_defined_without_ties():
    """A factor beyond FACTOR_RANGE is clipped to it; one tie row gives one redundancy and a
    p-value; no tie leaves no redundancy and no p-value (not an error)."""
    pairs, X, B, prior = _linear_problem(3)
    big = em.variance_components([em.PairLinear(p.i, p.j, 1e3 * p.r, p.Hi, p.Hj) for p in pairs],
                                 1e3 * X, B, prior, robust_scale=1e9)
    assert big.noise and big.tie == em.FACTOR_RANGE[1] and all(v == em.FACTOR_RANGE[1] for v in big.noise.values())
    small = em.variance_components([em.PairLinear(p.i, p.j, 1e-6 * p.r, p.Hi, p.Hj) for p in pairs],
                                   1e-6 * X, np.zeros(6), prior, robust_scale=3.0)
    assert small.noise and small.tie == em.FACTOR_RANGE[0] and all(v == em.FACTOR_RANGE[0] for v in small.noise.values())
    one = em.variance_components([em.PairLinear(0, 1, pairs[0].r[:1], pairs[0].Hi[:1], pairs[0].Hj[:1])],
                                 X[:2], B, em.Prior(prior.sig_b, prior.sig_n[:2], 0.05), 3.0)
    assert one.dof == pytest.approx(1.0) and one.p_value == pytest.approx(chi2.sf(one.chi2, one.dof))
    none = em.variance_components([], X, B, prior, 3.0)
    assert none.dof == pytest.approx(0.0, abs=1e-9) and np.isnan(none.p_value) and none.tie == 1.0


def test_a_bias_per_exposure_is_its_mean():
    pairs, X, B, prior = _linear_problem(5)
    per = np.tile(B, (len(X), 1))
    a = em.variance_components(pairs, X, per, prior, 3.0)
    b = em.variance_components(pairs, X, B, prior, 3.0)
    assert a.chi2 == pytest.approx(b.chi2) and a.noise == pytest.approx(b.noise)


def test_a_group_the_ties_barely_see_keeps_its_sigma():
    """A noise group fixed by its prior (redundancy < 0.5) is not estimated; the others are."""
    sig = np.tile([0.3, 0.3, 0.2, 1e-4, 0.25, 0.25], (4, 1))
    pairs, X, B, prior = _linear_problem(3, sig_n=sig)
    got = em.variance_components(pairs, X, B, prior, 3.0)
    assert got.redundancy["noise_yaw"] < em.MIN_REDUNDANCY and "yaw" not in got.noise
    assert "h" not in got.noise                         # no centres: no gauge-free residuals
    assert {"v", "tilt"} <= set(got.noise)
    centres = np.array([[0.0, 0.0], [30.0, 0.0], [0.0, 40.0], [30.0, 40.0]])
    assert "h" in em.variance_components(pairs, X, B, prior, 3.0, centres).noise


def test_the_block_turned_or_scaled_as_a_whole_is_no_horizontal_noise():
    """A small rotation and scale of the whole block, which ties do not see, leave the
    gauge-free residuals as they were; a pure one leaves none; what is left is orthogonal
    (weighted) to both."""
    rng = np.random.default_rng(7)
    centres = rng.uniform(-300, 300, (9, 2)) + [5e5, 3e6]
    w = rng.uniform(0.5, 2.0, (9, 2))
    v = rng.normal(0, 0.4, (9, 2))
    d = centres - centres.mean(axis=0)
    turn = np.column_stack([-d[:, 1], d[:, 0]])
    base = em.gauge_free(v, centres, w)
    np.testing.assert_allclose(em.gauge_free(v + 0.01 * d - 0.004 * turn, centres, w), base, atol=1e-9)
    np.testing.assert_allclose(em.gauge_free(0.02 * d + 0.003 * turn, centres, w), 0.0, atol=1e-9)
    for col in (d, turn):
        assert float((base * w * col).sum()) == pytest.approx(0.0, abs=1e-8)
    assert float((base ** 2 * w).sum()) < float((v ** 2 * w).sum())


def test_a_singular_system_gives_no_components():
    prior = em.Prior(np.full(6, np.inf), np.full((2, 6), np.inf), 0.05)
    got = em.variance_components([], np.zeros((2, 6)), np.zeros(6), prior, 3.0)
    assert not got.noise and got.tie == 1.0 and np.isnan(got.chi2) and np.isnan(got.dof)


def test_largest_change_is_a_ratio_of_sigmas():
    assert em.Components(noise={"v": 4.0}, tie=1.0).largest_change() == pytest.approx(2.0)
    assert em.Components(noise={"v": 1.0}, tie=0.25).largest_change() == pytest.approx(2.0)
    assert em.Components(noise={"v": 1.21, "yaw": 0.81}, tie=1.0).largest_change() == pytest.approx(1 / 0.9)
    assert em.Components().largest_change() == 1.0


def test_chi2_summary_states_the_test():
    c = em.Components(chi2=110.0, dof=100.0, p_value=0.23)
    s = em.chi2_summary(c)
    lo, hi = chi2.ppf([0.025, 0.975], 100) / 100
    assert s["ratio"] == pytest.approx(1.1) and s["bounds"] == pytest.approx([lo, hi])
    assert s["consistent"] is True and s["chi2"] == 110.0 and s["dof"] == 100.0 and s["p_value"] == 0.23
    assert em.chi2_summary(em.Components(chi2=200.0, dof=100.0))["consistent"] is False
    assert em.chi2_summary(em.Components(chi2=50.0, dof=100.0))["consistent"] is False
    edge = em.chi2_summary(em.Components(chi2=hi * 100, dof=100.0))
    assert edge["consistent"] is True
    lo1 = float(chi2.ppf(0.025, 1.0))
    assert em.chi2_summary(em.Components(chi2=lo1, dof=1.0))["consistent"] is True   # bounds included
    none = em.chi2_summary(em.Components())
    assert np.isnan(none["ratio"]) and none["consistent"] is False
    for dof in (0.0, -1.0):                       # no redundancy: no ratio, no bounds
        s = em.chi2_summary(em.Components(chi2=3.0, dof=dof))
        assert np.isnan(s["ratio"]) and np.isnan(s["bounds"]).all() and s["consistent"] is False
    half = em.chi2_summary(em.Components(chi2=0.25, dof=0.5))     # a fraction of a redundancy
    assert half["ratio"] == pytest.approx(0.5)
    assert half["bounds"] == pytest.approx(list(chi2.ppf([0.025, 0.975], 0.5) / 0.5))


def test_scaled_prior_multiplies_variances_within_limits():
    p = em.Prior(np.array([1.5, 1.5, 5.0, 1.0, 1.0, 1.0]), np.full((3, 6), 0.35), 0.02, 0.004)
    q = p.scaled({"v": 4.0, "yaw": 1e6, "tilt": 0.25}, 0.25)
    np.testing.assert_allclose(q.sig_n[:, 2], 0.7)                  # sigma x sqrt(4)
    np.testing.assert_allclose(q.sig_n[:, 3], 3.5)                  # factor clipped at 100
    np.testing.assert_allclose(q.sig_n[:, 4:], 0.175)
    np.testing.assert_allclose(q.sig_n[:, :2], 0.35)                # not estimated: kept
    np.testing.assert_allclose(q.sig_b, p.sig_b)
    assert q.tie_sigma == pytest.approx(0.01) and q.tie_floor == p.tie_floor
    assert p.scaled({}, 1e-6).tie_sigma == pytest.approx(0.004)       # the floor
    free = em.Prior(p.sig_b, p.sig_n, 0.02, 0.0)
    assert free.scaled({}, 1e6).tie_sigma == pytest.approx(0.2)       # factor clipped at 100
    assert free.scaled({}, 1e-6).tie_sigma == pytest.approx(0.002)    # and at 0.01
    assert p.scaled({}, 1e-6).tie_sigma > 0.02 * 0.1 - 1e-12          # factor clipped at 0.01
    tiny = em.Prior(np.full(6, 1e-9), np.full((1, 6), 1e-9), 1e-9)
    t = tiny.scaled({}, 1.0)
    np.testing.assert_allclose(t.sig_b, em.SIGMA_FLOOR)
    np.testing.assert_allclose(t.sig_n[0], em.SIGMA_FLOOR)
    assert t.tie_sigma == 1e-4
    huge = em.Prior(np.ones(6), np.full((1, 6), 1e3), 0.01).scaled({}, 1.0)
    np.testing.assert_allclose(huge.sig_n[0], em.SIGMA_CEIL)
    assert np.isclose(p.scaled({"v": 1e-9}, 1.0).sig_n[0, 2], 0.035)  # factor clipped at 0.01


def test_prior_summary_is_the_median_of_each_group():
    sig_n = np.array([[0.3, 0.3, 0.1, 0.2, 0.4, 0.4], [0.5, 0.5, 0.3, 0.6, 0.8, 0.8],
                      [0.9, 0.9, 0.2, 0.4, 0.6, 0.6]])
    s = em.Prior(np.array([1.5, 1.5, 5.0, 1.2, 0.7, 0.7]), sig_n, 0.026).summary(0.13)
    assert s == pytest.approx({"noise_h_m": 0.5, "noise_v_m": 0.2, "noise_yaw_deg": 0.4,
                               "noise_tilt_deg": 0.6, "bias_h_m": 1.5, "bias_v_m": 5.0,
                               "bias_yaw_deg": 1.2, "bias_tilt_deg": 0.7, "tie_px": 0.2})


def test_starting_prior_holds_the_ground_uncertainty(block):
    p = em.starting_prior(block.base, (1.5, 1.5), (0.35, 0.35), 0.5, 0.1, 5.0)
    assert p.sig_b[2] == 5.0           # the ground's height, beside the POS's (1 m here)
    assert p.sig_b[0] == pytest.approx(np.sqrt(1.5 ** 2 - 0.35 ** 2)) and p.sig_b[3] == pytest.approx(np.sqrt(1 - 0.35 ** 2))
    keep = [0, 1, 3, 4, 5]             # elsewhere the POS's own sigma, bias and noise together
    np.testing.assert_allclose(np.hypot(p.sig_b[keep], p.sig_n[:, keep]), block.base.std[:, keep], rtol=1e-12)
    assert p.tie_sigma == pytest.approx(0.05) and p.tie_floor == pytest.approx(em.TIE_FLOOR_PX * 0.1)
    low = em.starting_prior(block.base, (1.5, 1.5), (0.35, 0.35), 0.5, 0.1, 0.5)
    assert low.sig_b[2] == pytest.approx(np.sqrt(1 - 0.35 ** 2))    # the POS's when the ground's is less
    np.testing.assert_allclose(np.hypot(low.sig_b, low.sig_n), block.base.std, rtol=1e-12)


def test_height_ratio_is_the_share_of_the_recorded_height_left(block):
    b = block
    X = np.zeros((b.n, 6))
    assert em.height_ratio(b.base, X, b.ground) == pytest.approx(1.0)
    h = b.base.enu[:, 2] - GROUND_Z
    X[:, 2] = -0.5 * h
    assert em.height_ratio(b.base, X, b.ground) == pytest.approx(0.5)
    X[0, 2] = -h[0]                                      # the median, not the mean
    assert em.height_ratio(b.base, X, b.ground) == pytest.approx(0.5)
    assert em.height_ratio(b.base, X, SimpleNamespace()) == 1.0       # a DEM without one plane
    assert em.height_ratio(b.base, X, GroundPlane(1e4)) == 1.0       # all above the cameras
    part = GroundPlane(float(np.sort(b.base.enu[:, 2])[1]))           # one camera above it only
    Y = np.zeros((b.n, 6))
    top = int(np.argmax(b.base.enu[:, 2]))
    Y[top, 2] = -0.25 * (b.base.enu[top, 2] - part.z)
    assert em.height_ratio(b.base, Y, part) == pytest.approx(1.0)


def test_linearised_pairs_are_residual_and_jacobians(block):
    b = block
    X = np.zeros((b.n, 6))
    X[:, 0] = 0.2
    pairs = em.linearise_pairs(b.base, b.tg, b.ground, X, 0.05, max_ties=20)
    assert len(pairs) == len(b.tg.pairs)
    p, t = pairs[0], b.tg.pairs[0]
    assert (p.i, p.j) == (t.i, t.j) and len(p.r) == 2 * 20
    full = tie_residual(b.base, b.ground, b.tg.rays_i[0], b.tg.rays_j[0], t.i, t.j, X[t.i], X[t.j])
    idx = np.linspace(0, t.count - 1, 20).round().astype(int)      # spread over the pair
    np.testing.assert_allclose(p.r, full[idx].ravel(), atol=1e-9)
    Hi = ground_jacobian(b.base, t.i, X[t.i], b.tg.rays_i[0][idx], b.ground, np.full(6, 0.01))
    np.testing.assert_allclose(p.Hi, Hi)
    Hj = ground_jacobian(b.base, t.j, X[t.j], b.tg.rays_j[0][idx], b.ground, np.full(6, 0.01))
    np.testing.assert_allclose(p.Hj, Hj)
    all_ties = em.linearise_pairs(b.base, b.tg, b.ground, X, 0.05, max_ties=10 ** 6)
    assert len(all_ties[0].r) == 2 * t.count
    # a pair left with fewer than 4 consistent ties is not linearised
    short = TieGeometry([TiePair(t.i, t.j, t.kind, t.uv_i[:3], t.uv_j[:3])], b.cam, min_count=3)
    assert em.linearise_pairs(b.base, short, b.ground, X, 0.05) == []


def _fake_solver(heights):
    """A solver whose k-th solution moves the cameras to ``heights[k]`` of their height above
    the ground, recording the priors and warm starts it is given."""
    calls: list[tuple] = []

    def solve(prior, warm, rnd):
        calls.append((prior, warm, rnd))
        return em.Solution(X=np.full((1, 6), 0.0) + [[0, 0, (heights[len(calls) - 1] - 1) * 50.0, 0, 0, 0]],
                           bias=np.array([0, 0, -1.5 * len(calls), 0, 0, 0.0]), warm=f"warm{len(calls)}")
    return solve, calls


@pytest.fixture
def one_frame():
    base = PosBase(np.array([[0.0, 0.0, 60.0]]), np.array([[0.0, -90.0, 0.0]]), np.zeros(1),
                   np.array([[1.5, 1.5, 3.0, 1.0, 1.0, 1.0]]))
    prior = em.Prior(np.array([1.5, 1.5, 5.0, 1.0, 1.0, 1.0]), np.full((1, 6), 0.35), 0.05, 0.01)
    return base, prior, GroundPlane(10.0)


def _components(factors):
    """variance_components replaced: the k-th call returns a factor ``factors[k]`` for v and
    the tie, and a finite chi-square test."""
    seen = []

    def fake(pairs, X, B, prior, robust_scale, centres, slope=None):
        assert centres.shape == (len(X), 2)          # the recorded centres: the gauge-free h
        seen.append(prior)
        f = factors[len(seen) - 1]
        return em.Components(noise={"v": f}, tie=f, redundancy={"tie": 10.0}, chi2=9.0, dof=10.0, p_value=0.5)
    return fake, seen


def test_adapt_solves_again_under_the_estimated_model(monkeypatch, one_frame):
    base, assumed, ground = one_frame
    fake, seen = _components([4.0, 1.0])
    monkeypatch.setattr(em, "variance_components", fake)
    monkeypatch.setattr(em, "linearise_pairs", lambda *a, **k: [])
    solve, calls = _fake_solver([1.0, 1.0, 1.0, 1.0])
    accepted, rep = em.adapt(solve, base, None, ground, assumed, 0.1, 5, 1.1, 3.0, diffuse=False)
    assert len(accepted) == len(calls) == 2 and rep["rounds"] == 2
    assert calls[0][0] is assumed and calls[0][1] is None and calls[0][2] == (0, 5)
    assert calls[1][1] == "warm1" and calls[1][2] == (1, 5)           # warm start from the last
    np.testing.assert_allclose(calls[1][0].sig_n[:, 2], 0.7)        # the scaled model
    assert seen[1] is calls[1][0]                                    # components under it
    assert rep["estimated"]["noise_v_m"] == pytest.approx(0.7)
    assert rep["assumed"]["noise_v_m"] == pytest.approx(0.35)
    assert rep["ground_offset_m"] == pytest.approx(3.0)             # minus the vertical bias
    assert rep["chi2"]["ratio"] == pytest.approx(0.9) and rep["redundancy"] == {"tie": 10.0}
    assert "note" not in rep


def test_adapt_starts_diffuse_and_reports_the_assumed_model(monkeypatch, one_frame):
    """By default the first solution is made under the assumed model widened to the diffuse
    start (every noise sigma at least DIFFUSE_NOISE, the tie at least DIFFUSE_TIE_PX); the
    report's "assumed" is still the model given, and a single round keeps it as given."""
    base, assumed, ground = one_frame
    fake, _ = _components([1.0, 1.0])
    monkeypatch.setattr(em, "variance_components", fake)
    monkeypatch.setattr(em, "linearise_pairs", lambda *a, **k: [])
    solve, calls = _fake_solver([1.0, 1.0])
    _, rep = em.adapt(solve, base, None, ground, assumed, 0.1, 4, 1.1, 3.0)
    first = calls[0][0]
    want = [em.DIFFUSE_NOISE[g] for g in ("h", "h", "v", "yaw", "tilt", "tilt")]
    np.testing.assert_allclose(first.sig_n, [want])
    assert first.tie_sigma == pytest.approx(em.DIFFUSE_TIE_PX * 0.1)
    np.testing.assert_array_equal(first.sig_b, assumed.sig_b)
    assert rep["start"] == "diffuse" and rep["assumed"]["noise_v_m"] == pytest.approx(0.35)
    assert rep["estimated"]["noise_v_m"] == pytest.approx(3.5)
    loose = em.Prior(assumed.sig_b, np.full((1, 6), 8.0), 1.0, 0.01)
    em.adapt(solve, base, None, ground, loose, 0.1, 4, 1.1, 3.0)
    assert calls[-1][0].sig_n == pytest.approx(np.full((1, 6), 8.0)) and calls[-1][0].tie_sigma == 1.0
    _, one = em.adapt(_fake_solver([1.0])[0], base, None, ground, assumed, 0.1, 1, 1.1, 3.0)
    assert one["start"] == "assumed" and one["estimated"] == one["assumed"]


def test_adapt_stops_after_its_rounds(monkeypatch, one_frame):
    base, assumed, ground = one_frame
    fake, seen = _components([4.0] * 10)
    monkeypatch.setattr(em, "variance_components", fake)
    monkeypatch.setattr(em, "linearise_pairs", lambda *a, **k: [])
    solve, calls = _fake_solver([1.0] * 10)
    accepted, rep = em.adapt(solve, base, None, ground, assumed, 0.1, 3, 1.1, 3.0, diffuse=False)
    assert len(calls) == len(accepted) == 3 and rep["rounds"] == 3 and len(seen) == 2
    # the report's model is the one the last solution was solved under
    np.testing.assert_allclose(rep["estimated"]["noise_v_m"], 0.35 * 2 ** 2)
    single, rep1 = em.adapt(_fake_solver([1.0])[0], base, None, ground, assumed, 0.1, 1, 1.1, 3.0)
    assert len(single) == 1 and rep1["rounds"] == 1 and "chi2" not in rep1
    assert rep1["estimated"] == rep1["assumed"]


def test_adapt_refuses_a_model_that_pulls_the_block_onto_its_ground(monkeypatch, one_frame):
    base, assumed, ground = one_frame
    fake, _ = _components([4.0, 4.0, 4.0])
    monkeypatch.setattr(em, "variance_components", fake)
    monkeypatch.setattr(em, "linearise_pairs", lambda *a, **k: [])
    solve, calls = _fake_solver([1.0, 0.9, 0.1, 1.0])
    accepted, rep = em.adapt(solve, base, None, ground, assumed, 0.1, 6, 1.1, 3.0, diffuse=False)
    assert len(calls) == 3 and len(accepted) == 2
    assert rep["note"].startswith("stopped") and rep["rounds"] == 3
    np.testing.assert_allclose(rep["estimated"]["noise_v_m"], 0.7)  # the last model accepted
    assert rep["height_ratio"] == pytest.approx(0.9)
    # the first solution is never refused, however low
    first, rep0 = em.adapt(_fake_solver([0.1])[0], base, None, ground, assumed, 0.1, 1, 1.1, 3.0)
    assert len(first) == 1 and "note" not in rep0 and rep0["height_ratio"] == pytest.approx(0.1)


def test_model_report_leaves_out_an_undefined_test():
    p = em.Prior(np.ones(6), np.ones((1, 6)), 0.1)
    rep = em.model_report(p, p, 0.1, 2, em.Components(), 0.5)
    assert "chi2" not in rep and "redundancy" not in rep and "note" not in rep
    assert rep["ground_offset_m"] == -0.5 and rep["rounds"] == 2 and rep["height_ratio"] == 1.0


# --- ba.py and the progress both solvers report ------------------------------------------------

def _recording() -> tuple[Progress, list]:
    seen: list = []
    return Progress(lambda step, frac, msg: seen.append((frac, msg)), min_interval_s=0.0), seen


def test_adjustment_with_independent_priors(block):
    """Without a bias the adjustment gives each exposure its own POS prior: it removes the seams,
    no sigma exceeds the POS sigma, and the ties tighten the tilts; its figures are reported."""
    b = block
    progress, seen = _recording()
    X, std, info, x = bundle_adjust(b.base, b.tg, b.ground, 0.3 * b.gsd, progress, max_nfev=20)
    assert x.shape == (6 * b.n,) and np.array_equal(x.reshape(b.n, 6), X)
    assert _seams(b, X) < 1.5
    assert (std > 0).all() and (std <= b.base.std * (1 + 1e-9)).all()
    assert np.median(std[:, 4]) < 0.5
    assert info["nfev"] <= 20 and info["cost"] > 0 and info["status"] in (0, 1, 2, 3, 4)
    assert seen[-1] == (1.0, "bundle adjustment done")
    assert all(0.0 <= f <= 0.95 and m == "bundle adjustment" for f, m in seen[:-1])


def test_adjustment_with_a_flight_wide_bias_solves_it(block):
    """With the bias model the solution vector ends with the flight-wide bias (6 values), which
    carries the common part of the corrections."""
    b = block
    X, std, _, x = bundle_adjust(b.base, b.tg, b.ground, 0.3 * b.gsd, bias=(1.5, 1.0), max_nfev=20)
    assert x.shape == (6 * b.n + 6,)
    bias = x[6 * b.n:]
    assert np.abs(bias[:2] - np.median(X[:, :2], axis=0)).max() < 0.5
    assert _seams(b, X) < 1.5
    sig_b, sig_n = split_prior(b.base.std, (1.5, 1.0), (0.35, 0.35))
    assert (std <= np.sqrt(sig_b ** 2 + sig_n ** 2) * (1 + 1e-9)).all()


def test_a_small_flight_wide_bias_is_still_solved_for(block):
    """Any bias above zero (here 0.5 m and 0.3°, below the POS sigma) adds the flight-wide bias
    to the solution; its prior and the noise's add up to the POS sigma."""
    b = block
    X, std, _, x = bundle_adjust(b.base, b.tg, b.ground, 0.3 * b.gsd, bias=(0.5, 0.3), max_nfev=10)
    assert x.shape == (6 * b.n + 6,) and np.array_equal(x[:6 * b.n].reshape(b.n, 6), X)
    assert (std <= b.base.std * (1 + 1e-9)).all()


def test_adaptive_adjustment_reports_its_error_model(monkeypatch):
    """Each round of the error model starts the adjustment from the last round's solution
    (its whole vector, the bias included) and reports its progress; the last one is returned."""
    from waterway_gui.core.refine import ba
    from waterway_gui.core.refine.ba import adaptive_bundle_adjust

    b = _block(2, 3)
    calls, real = [], ba.bundle_adjust

    def spy(*args, **kwargs):
        out = real(*args, **kwargs)
        calls.append((args, kwargs, out))
        return out

    monkeypatch.setattr(ba, "bundle_adjust", spy)
    progress, seen = _recording()
    X, std, info = adaptive_bundle_adjust(b.base, b.tg, b.ground, b.gsd,
                                          EkfSettings(adapt_rounds=2, adapt_start="assumed"), progress)
    rep = info["error_model"]
    level = not rep["ground_tilt"]["applied"]       # a slope not applied: one more round, level
    assert len(calls) == 2 + level and calls[0][1]["x0"] is None
    assert calls[1][1]["x0"] is calls[0][2][3] and calls[1][1]["x0"].shape == (6 * b.n + 6 + 2,)  # the slope
    if level:
        np.testing.assert_array_equal(calls[2][1]["x0"], calls[1][2][3][:6 * b.n + 6])
    assert all(args[4] is progress for args, _, _ in calls)
    assert [m for _, m in seen].count("bundle adjustment done") == 2 + level
    assert np.array_equal(X, calls[-1][2][0]) and np.array_equal(std, calls[-1][2][1])
    assert rep["rounds"] == 2 and seam_error(b.ties, b.base.poses(X), b.cam, info["ground"], b.gsd).p95_px < 1.5
    assert rep["assumed"]["tie_px"] == pytest.approx(0.5) and 0.2 < rep["estimated"]["tie_px"] < 0.5
    single = adaptive_bundle_adjust(b.base, b.tg, b.ground, b.gsd, EkfSettings(adapt=False))[2]
    assert single["error_model"]["rounds"] == 1


def test_ekf_progress_runs_from_0_to_1(block):
    b = block
    progress, seen = _recording()
    ekf_refine(b.base, b.tg, b.ground, b.gsd, b.times, EkfSettings(adapt=False, sweeps=2, min_sweeps=2),
               progress=progress)
    fractions = [f for f, _ in seen]
    assert fractions == sorted(fractions) and fractions[0] == 0.0 and seen[-1] == (1.0, "EKF done")
    assert max(fractions[:-1]) < 1.0
    assert seen[0][1] == f"EKF sweep 1, exposure 1/{b.n}" and seen[-2][1] == f"EKF sweep 2, exposure {b.n}/{b.n}"


# --- ekf.py: what one pair contributes --------------------------------------------------------

def _obs(block, m: int, s: EkfSettings, robust: bool, rays_j=None):
    b, t = block, block.tg.pairs[m]
    rj = b.tg.rays_j[m] if rays_j is None else rays_j
    return _pair_obs(b.base, b.ground, t, b.tg.rays_i[m], rj, np.zeros(6), np.zeros(6), np.full(6, 0.01),
                     0.5 * b.gsd, s, robust, np.random.default_rng(0))


def test_a_pair_is_weighted_by_the_adjustments_loss(block):
    """Relinearised (robust), each tie's variance is the tie sigma's over the IRLS weight of
    scipy's soft-L1 loss at f_scale robust_scale x sigma, the adjustment's loss: ties far off
    count less, and the whitened rows are the Jacobian and residual over those sigmas."""
    from scipy.optimize._lsq.least_squares import soft_l1

    b, s = block, EkfSettings()
    o = _obs(b, 0, s, robust=True)
    t = b.tg.pairs[0]
    sigma = 0.5 * b.gsd
    r = tie_residual(b.base, b.ground, b.tg.rays_i[0], b.tg.rays_j[0], t.i, t.j, np.zeros(6), np.zeros(6)).ravel()
    c = s.robust_scale * sigma
    rho = np.empty((3, len(r)))
    soft_l1((r / c) ** 2, rho, cost_only=False)
    np.testing.assert_allclose(o.sigma ** 2, sigma ** 2 / rho[1], rtol=1e-9)
    assert o.ids == (t.i, t.j) and o.used == t.count and o.rejected == 0
    np.testing.assert_allclose(o.wz * o.sigma, -r, atol=1e-9)          # z = H x - r at x = 0


def test_a_pairs_scatter_joins_its_noise_in_the_first_sweep(block):
    """First sweep: a pair whose ties fit an affine map as well as the tie sigma keeps that sigma;
    one whose ties scatter (relief, trees) by far more gets about that scatter added."""
    b, s = block, EkfSettings()
    sigma = 0.5 * b.gsd
    clean = _obs(b, 0, s, robust=False)
    np.testing.assert_allclose(clean.sigma, sigma)
    rng = np.random.default_rng(2)
    h = b.base.enu[b.tg.pairs[0].j, 2] - GROUND_Z
    scatter = 10 * sigma                                    # per coordinate, on the ground
    rays = b.tg.rays_j[0].copy()
    rays[:, :2] += rng.normal(0, scatter / h, rays[:, :2].shape)
    noisy = _obs(b, 0, s, robust=False, rays_j=rays)
    added = np.sqrt(noisy.sigma ** 2 - sigma ** 2)
    assert np.allclose(added, added[0]) and 0.8 * scatter < added[0] < 1.5 * scatter


def test_a_pair_needs_four_consistent_ties_and_subsamples_without_repeats(block):
    b = block
    t = b.tg.pairs[0]
    four = TieGeometry([TiePair(t.i, t.j, t.kind, t.uv_i[:4], t.uv_j[:4])], b.cam, min_count=4)
    o = _pair_obs(b.base, b.ground, four.pairs[0], four.rays_i[0], four.rays_j[0], np.zeros(6), np.zeros(6),
                  np.full(6, 0.01), 0.5 * b.gsd, EkfSettings(), False, np.random.default_rng(0))
    assert o is not None and o.used == 4
    for k in (1, 10):
        sub = _obs(b, 0, EkfSettings(max_ties_per_pair=k), robust=True)
        assert sub.used == k and len(np.unique(sub.wH, axis=0)) == 2 * k      # k distinct ties
        # the subsample stands for all the pair's ties: its noise scaled down by k / n
        full = _obs(b, 0, EkfSettings(), robust=False)
        assert (_obs(b, 0, EkfSettings(max_ties_per_pair=k), robust=False).sigma[0] ==
                pytest.approx(full.sigma[0] * np.sqrt(k / t.count)))


def test_each_round_starts_from_the_last_solution(block, monkeypatch):
    """With the error model estimated, the first round starts from the POS with the gated sweep
    and every later round from the previous round's solution, smoothed."""
    from waterway_gui.core.refine import ekf

    b = block
    calls: list = []
    real = ekf._solve

    def spy(*args):
        out = real(*args)
        calls.append((args[10], args[11], out[0], out[4]))  # start, smooth, solution, moves
        return out

    monkeypatch.setattr(ekf, "_solve", spy)
    stats: dict = {}
    X, _, _ = ekf_refine(b.base, b.tg, b.ground, b.gsd, b.times, EkfSettings(adapt_rounds=3), stats=stats)
    level = not stats["error_model"]["ground_tilt"]["applied"]   # then one more round, level
    assert len(calls) == stats["error_model"]["rounds"] + level >= 2
    assert calls[0][0] is None and all(smooth is True for _, smooth, _, _ in calls)
    for (_, _, previous, _), (start, _, _, _) in zip(calls, calls[1:]):
        np.testing.assert_array_equal(start[0], previous)       # the corrections (and the slope)
    np.testing.assert_array_equal(X, calls[-1][2])
    # the first round moves the frames by pixels; a warm round starts where the last one ended
    assert calls[0][3][0] > 1.0 and all(moves[0] < 1.0 for _, _, _, moves in calls[1:])


def test_plain_ekf_keeps_an_exposure_twice_the_longest_pair_span(block):
    """Without smoothing, an exposure stays in the state for twice the longest span of a tie
    pair after its last pair (the default lag); a shorter lag gives other estimates; without a
    tie the filter keeps the POS."""
    b = block
    span = max(abs(t.i - t.j) for t in b.tg.pairs)
    s = dict(adapt=False, sweeps=2, min_sweeps=2)
    X, std, _ = ekf_refine(b.base, b.tg, b.ground, b.gsd, b.times, EkfSettings(**s), smooth=False)
    Xl, stdl, _ = ekf_refine(b.base, b.tg, b.ground, b.gsd, b.times, EkfSettings(lag=2 * span, **s), smooth=False)
    np.testing.assert_array_equal(X, Xl)
    np.testing.assert_array_equal(std, stdl)
    X0, _, _ = ekf_refine(b.base, b.tg, b.ground, b.gsd, b.times, EkfSettings(lag=0, **s), smooth=False)
    assert np.abs(X0 - X).max() > 1e-3
    none = TieGeometry([], b.cam)
    Xn, stdn, resn = ekf_refine(b.base, none, b.ground, b.gsd, b.times, EkfSettings(**s), smooth=False)
    assert not Xn.any() and all(r.ties_used == 0 for r in resn)


@pytest.mark.parametrize("tau", [float("inf"), 60.0, 5.0])
def test_without_ties_every_exposure_keeps_its_prior(block, tau):
    """No tie, no information: each smoothed sigma is its prior's, bias and noise together, for
    a constant bias and for a Gauss-Markov bias of any correlation time (a stationary process:
    the bias keeps its sigma from exposure to exposure), over irregular exposure times."""
    b = block
    times = np.cumsum(np.r_[0.0, np.random.default_rng(4).uniform(2, 20, b.n - 1)])
    s = EkfSettings(adapt=False, sweeps=1, min_sweeps=1, tau_s=tau, tau_att_s=tau / 2)
    X, std, _ = ekf_refine(b.base, TieGeometry([], b.cam), b.ground, b.gsd, times, s)
    prior = em.starting_prior(b.base, (s.bias_pos, s.bias_att), (s.noise_pos, s.noise_att), s.tie_sigma_px,
                              b.gsd, s.ground_sigma)
    assert not X.any()
    # (a constant bias still moves by 1e-3 of its sigma a step: the floor of the process noise)
    np.testing.assert_allclose(std, np.sqrt(prior.sig_b[None] ** 2 + prior.sig_n ** 2), rtol=1e-4)


def test_subsampled_refinement_is_reproducible(block):
    """The ties subsampled at random are drawn the same way every run: the same result twice."""
    b = block
    s = EkfSettings(adapt=False, max_ties_per_pair=10, sweeps=2, min_sweeps=2)
    X1, std1, _ = ekf_refine(b.base, b.tg, b.ground, b.gsd, b.times, s)
    X2, std2, _ = ekf_refine(b.base, b.tg, b.ground, b.gsd, b.times, s)
    np.testing.assert_array_equal(X1, X2)
    np.testing.assert_array_equal(std1, std2)


def test_first_sweep_gates_later_sweeps_weight_by_residual(block, monkeypatch):
    """The first sweep linearises each pair at the running estimate with its scatter as noise
    (the gated sweep); every later sweep relinearises at the last trajectory with soft-L1
    weights (robust)."""
    from waterway_gui.core.refine import ekf

    b = block
    flags: list[bool] = []
    real = ekf._pair_obs

    def spy(*args):
        flags.append(bool(args[10]))
        return real(*args)

    monkeypatch.setattr(ekf, "_pair_obs", spy)
    ekf_refine(b.base, b.tg, b.ground, b.gsd, b.times, EkfSettings(adapt=False, sweeps=2, min_sweeps=2))
    first = flags.index(True)
    assert first >= len(b.tg.pairs) and not any(flags[:first]) and all(flags[first:])
    assert len(flags) - first == len(b.tg.pairs)          # one linearisation a pair when warm


def test_every_rejected_tie_of_an_exposure_is_counted(block):
    """The residual row of an exposure adds up what each of its pairs rejected: outliers of a
    good pair, a pair left with fewer than 4 consistent ties, a wrong match set the gate left out."""
    b = block
    k = b.n - 1
    mine = [t for t in b.ties if max(t.i, t.j) == k]
    others = [t for t in b.ties if max(t.i, t.j) != k]
    t0 = mine[0]
    uv = t0.uv_j.copy()
    uv[:3] += 50.0                                          # three false matches
    outliers = TiePair(t0.i, t0.j, t0.kind, t0.uv_i, uv)
    few = TiePair(min(t0.i, t0.j), k, "side", t0.uv_i[:8], np.where(np.arange(8)[:, None] < 5, np.nan,
                                                                     t0.uv_j[:8]))
    far = int(np.argmax(np.hypot(*(b.base.enu[:k, :2] - b.base.enu[k, :2]).T)))
    wrong = TiePair(far, k, "side", t0.uv_i.copy(), t0.uv_i.copy() + 1.0)
    s = EkfSettings(adapt=False, sweeps=1, min_sweeps=1)
    _, _, base_res = ekf_refine(b.base, b.tg, b.ground, b.gsd, b.times, s)
    tg = TieGeometry(others + [outliers, few, wrong] + mine[1:], b.cam)
    _, _, res = ekf_refine(b.base, tg, b.ground, b.gsd, b.times, s)
    assert res[k].ties_rejected == base_res[k].ties_rejected + 3 + few.count + wrong.count
    assert res[k].ties_used == base_res[k].ties_used - 3


def test_sweeps_stop_once_converged_and_not_before_the_minimum(block):
    b = block
    stats: dict = {}
    ekf_refine(b.base, b.tg, b.ground, b.gsd, b.times, EkfSettings(adapt=False, min_sweeps=1), stats=stats)
    assert stats["sweeps"] >= 2 and stats["moved_px"][-1] < 0.05 <= stats["moved_px"][-2]
    loose: dict = {}
    ekf_refine(b.base, b.tg, b.ground, b.gsd, b.times, EkfSettings(adapt=False, converged_px=1.0), stats=loose)
    assert loose["sweeps"] == 3 and loose["moved_px"][1] < 1.0     # converged, but three at least
