"""The POS and tie error model of one flight, estimated from the survey's own ties.

The assumed sigmas (``EkfSettings``, the exposures' POS accuracies) are starting values only: a
real consumer flight's image content is rotated 3-14° between neighbours while its recorded yaws
agree to 3°, and its ground lies metres above the take-off point its heights refer to
(``../shared/FINDINGS.md``). A solver that gates and weights by the starting model throws the
evidence away.

* :func:`adapt` — the rounds: solve with the current model, estimate its components at the
  solution, solve again from there until no sigma changes by more than ``adapt_tol``; a round
  that pulls the cameras onto the ground is refused and the previous model kept. The first
  round starts from the assumed model widened to at least :data:`DIFFUSE_NOISE` (a diffuse
  start, ``EkfSettings.adapt_start``): started tight, the rounds kept a fixed point of their own
  (the frames whose yaw was 10-15° off, misfit under a 0.35° prior, gated out of the estimate
  that would have widened it: the yaw scatter "estimated" at 4.4° for 6.7° drawn, the check
  seams 1.09-1.49x those of a loose start on the same render).
* :func:`variance_components` — Förstner's variance component estimation at a solution (the
  adjustment's, or the smoothed EKF trajectory, which is the same linearised batch solution):
  ``λ_g = v_g' P_g v_g / r_g`` with the group redundancies ``r_g = n_g - tr(N_g N⁻¹)`` from the
  normal matrix; the global test ``Σ v'Pv ~ χ²(r)`` is reported. Ties enter with their soft-L1
  weights (robust to a minority of bad ties).

A warm solution relinearises at the last one without the first sweep's chi-square gate (the
ties weighted by the soft-L1 loss of their residuals), so ties a too-tight starting model gated
out come back once the model has grown. Covariance matching of the raw innovations (Mehra) was
tried as the start and rejected: one residual draw per pair, with position, tilt and yaw nearly
collinear within a pair's overlap, gave factors 100x off on a survey whose errors are known.
Widening the first sweep's model instead, with the components re-estimated at every sweep,
oscillated and let the block collapse onto its ground plane.

The flight-wide biases keep their assumed sigmas (their redundancies are reported): a flight
draws one bias, and a variance from one draw is no estimate (left free, the vertical one ran to
100 m and the block collapsed onto its ground plane). Their values are estimated — the vertical
one is the ground's height against the take-off point. The horizontal per-exposure noise is
estimated too, from its residuals less the block's rotation and scale (:func:`gauge_free`):
kept at its assumed sigma it made the result the start's (10x too tight: χ²/r 22 and the check
seams 1.2-1.5x), and estimated from the raw residuals it ran away with the block's free rotation
and scale and let the block collapse onto its ground (0.56 m "estimated" at 20 m). Gauge-free, on
consumer renders of the real imagery 0.48-0.57 m of GNSS noise is estimated at 0.53-0.73 m. A
noise group whose redundancy is below :data:`MIN_REDUNDANCY` keeps its sigma.

The ground's slope (``Prior.slope_origin``, ``EkfSettings.ground_tilt``): relative altitude is
level over the take-off point, the ground under a flight is not. On a ground plane both solvers
estimate its slope with the poses, two parameters (m/km east and north, prior
:data:`SLOPE_SIGMA`) about the block's centre, so that the heights above the ground change
across the block as the frames' scale says. A common camera tilt is not the same: a gimbal's tilt
bias is in the body frame and turns with the heading on a serpentine flight, a slope does not.
On a consumer render over a ground rising 3 % (9 m across 300 m at 100 m height) the level plane
left BA's tilt and yaw sigmas at their 30° ceiling and EKF-RTS's block shrunk to 0.78 of its
height, the footprints 14 px (BA) and 80 px (EKF-RTS) RMS from where the true poses put them;
with the slope estimated (2.96 % for 3.0 %) 2.7 and 2.6 px; at 1 %, 12.5 px on the level plane
and 1.0 px with the slope (1.01 % found). The slope and its sigma are reported
(:func:`tilt_report`); the plane it gives is the ground the check and the DOMs are made on.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from scipy.stats import chi2

from ..georef.verdict import MIN_HEIGHT_RATIO
from ..survey.ground import Ground, GroundPlane
from .model import (
    PosBase,
    TieGeometry,
    consistent_ties,
    ground_jacobian,
    ground_xy,
    slope_jacobian,
    sloped,
)

NOISE_GROUPS = {"h": [0, 1], "v": [2], "yaw": [3], "tilt": [4, 5]}
ESTIMATED = ("h", "v", "yaw", "tilt")   # the noise groups whose sigmas are estimated
BIAS_GROUPS = {"v": [2], "yaw": [3], "tilt": [4, 5]}   # redundancy reported, sigma kept
TIE_FLOOR_PX = 0.1         # the tie sigma is not estimated below this (px): a tighter one
# let the ties pull a block onto its ground plane (Mavic Mini frames: 0.003 px, cameras at 0 m)
MIN_REDUNDANCY = 0.5       # a group with less redundancy keeps its sigma
SLOPE_SIGMA = 100.0        # m/km (10 %): the prior of the ground's slope
MIN_SPAN_RATIO = 0.2       # a block narrower than this share of its length (one strip) stays level
MIN_RISE_M = 0.5           # a slope lifting the ground by less across the block is not applied
SLOPE_SEEN = 3.0           # a slope this many sigmas from level is reported as seen
FACTOR_RANGE = (1e-2, 1e2)   # variance factors per step are clipped to this range
MAX_TIES = 60              # ties per pair used by the estimators (spread evenly)
SIGMA_FLOOR = np.array([0.005, 0.005, 0.005, 0.002, 0.002, 0.002])   # m, m, m, deg, deg, deg
SIGMA_CEIL = np.array([20.0, 20.0, 10.0, 30.0, 30.0, 30.0])   # beyond: no POS, not an error model
DIFFUSE_NOISE = {"h": 3.5, "v": 3.5, "yaw": 3.5, "tilt": 3.5}   # m, m, deg, deg: the first round's
DIFFUSE_TIE_PX = 5.0       # noise and tie sigmas at least (10x the defaults: a consumer flight's
# yaw scatter, 5-15°, inside its soft-L1 core)


@dataclass
class PairLinear:
    """One pair linearised at a point: residual (2n,) and ground Jacobians (2n, 6) of both."""

    i: int
    j: int
    r: np.ndarray
    Hi: np.ndarray
    Hj: np.ndarray
    Hg: np.ndarray | None = None   # (2n, 2) on the ground's slope (m/km E, N) when estimated


def linearise_pairs(base: PosBase, ties: TieGeometry, ground: Ground, X: np.ndarray, tie_sigma: float,
                    max_ties: int = MAX_TIES, slope: np.ndarray | None = None,
                    origin: tuple[float, float] | None = None) -> list[PairLinear]:
    """Every pair's consistent ties (see :func:`model.consistent_ties`) linearised at ``X`` (and
    at the ground's ``slope`` about ``origin``, m/km, with its Jacobian, when it is estimated)."""
    eps = np.full(6, 0.01)
    on = sloped(ground, slope, origin)
    out = []
    for t, ri, rj in zip(ties.pairs, ties.rays_i, ties.rays_j):
        gi = ground_xy(base.pose(t.i, X[t.i]), ri, on)
        gj = ground_xy(base.pose(t.j, X[t.j]), rj, on)
        idx, _ = consistent_ties(gi, gj, tie_sigma)
        if len(idx) < 4:
            continue
        if len(idx) > max_ties:
            idx = idx[np.linspace(0, len(idx) - 1, max_ties).round().astype(int)]
        Hg = None
        if slope is not None:
            Hg = slope_jacobian(base, t.i, t.j, X[t.i], X[t.j], ri[idx], rj[idx], ground, slope, origin)
        out.append(PairLinear(t.i, t.j, (gi[idx] - gj[idx]).ravel(),
                              ground_jacobian(base, t.i, X[t.i], ri[idx], on, eps),
                              ground_jacobian(base, t.j, X[t.j], rj[idx], on, eps), Hg))
    return out


@dataclass
class Prior:
    """The error model the solvers use: flight-wide bias sigma (6,), per-exposure noise sigma
    (N, 6) and the tie sigma on the ground (m)."""

    sig_b: np.ndarray
    sig_n: np.ndarray
    tie_sigma: float
    tie_floor: float = 0.0     # m: no tie is more precise than a tenth of a pixel
    slope_origin: tuple[float, float] | None = None   # the ground's slope is estimated with
    # the poses, about this grid point (the block's centre): two parameters (m/km E, N) of the
    # ground plane (see :func:`model.sloped`); None: the ground as given
    sig_g: float = SLOPE_SIGMA   # m/km, the slope's prior sigma

    @property
    def has_slope(self) -> bool:
        return self.slope_origin is not None

    def scaled(self, noise: dict[str, float], tie: float) -> Prior:
        """This model with its per-exposure noise and tie variances multiplied by the factors
        given (per group; the biases keep their sigmas)."""
        sig_n = self.sig_n.copy()
        for g, f in noise.items():
            sig_n[:, NOISE_GROUPS[g]] *= np.sqrt(np.clip(f, *FACTOR_RANGE))
        return Prior(np.maximum(self.sig_b, SIGMA_FLOOR), np.clip(sig_n, SIGMA_FLOOR, SIGMA_CEIL),
                     max(self.tie_sigma * float(np.sqrt(np.clip(tie, *FACTOR_RANGE))), self.tie_floor, 1e-4),
                     self.tie_floor, self.slope_origin, self.sig_g)

    def diffuse(self, gsd: float) -> Prior:
        """This model widened to at least :data:`DIFFUSE_NOISE` and :data:`DIFFUSE_TIE_PX`: the
        first round's, so that no tie is misfit and gated out by a start that was too tight."""
        sig_n = self.sig_n.copy()
        for g, s in DIFFUSE_NOISE.items():
            sig_n[:, NOISE_GROUPS[g]] = np.maximum(sig_n[:, NOISE_GROUPS[g]], s)
        return Prior(self.sig_b.copy(), np.clip(sig_n, SIGMA_FLOOR, SIGMA_CEIL),
                     max(self.tie_sigma, DIFFUSE_TIE_PX * gsd), self.tie_floor, self.slope_origin, self.sig_g)

    def summary(self, gsd: float) -> dict:
        """Median sigmas per group, as run.json, the report and the GUI show them."""
        n = np.median(self.sig_n, axis=0)
        return {"noise_h_m": float(n[0]), "noise_v_m": float(n[2]), "noise_yaw_deg": float(n[3]),
                "noise_tilt_deg": float(n[4]), "bias_h_m": float(self.sig_b[0]),
                "bias_v_m": float(self.sig_b[2]), "bias_yaw_deg": float(self.sig_b[3]),
                "bias_tilt_deg": float(self.sig_b[4]), "tie_px": float(self.tie_sigma / gsd)}


@dataclass
class Components:
    """One variance component estimate: factors per group, their redundancies, the χ² test."""

    noise: dict[str, float] = field(default_factory=dict)
    tie: float = 1.0
    redundancy: dict[str, float] = field(default_factory=dict)
    chi2: float = float("nan")          # Σ v'Pv
    dof: float = float("nan")           # total redundancy
    p_value: float = float("nan")
    slope_cov: np.ndarray | None = None   # (2, 2) posterior covariance of the ground's slope (m/km)²

    def largest_change(self) -> float:
        """The largest factor away from 1, as a ratio of sigmas (1.0: converged)."""
        f = [*self.noise.values(), self.tie]
        return float(max(np.sqrt(max(x, 1 / x)) for x in f)) if f else 1.0


def variance_components(pairs: list[PairLinear], X: np.ndarray, B: np.ndarray, prior: Prior,
                        robust_scale: float, centres: np.ndarray | None = None,
                        slope: np.ndarray | None = None) -> Components:
    """Förstner's variance components at the solution ``X`` (N, 6) with flight-wide bias ``B``
    ((N, 6) per exposure or (6,)), the pairs linearised there; the horizontal noise only with
    the recorded ``centres`` (N, 2) given, from its residuals less the block's rotation and
    scale (:func:`gauge_free`). With the ground's ``slope`` estimated (m/km; the pairs carry its
    Jacobian) its two parameters are in the normal matrix, their covariance in ``slope_cov``."""
    n = len(X)
    B = np.broadcast_to(B, X.shape)
    b_mean = B.mean(axis=0)
    ng = 2 if slope is not None else 0
    dim = 6 * n + 6 + ng
    N = np.zeros((dim, dim))
    st = prior.tie_sigma
    gi = np.arange(6 * n + 6, dim)
    omega_t, n_t = 0.0, 0
    for p in pairs:
        w = (1.0 + (p.r / (robust_scale * st)) ** 2) ** -0.25 / st     # sqrt of the IRLS weight
        blocks = [p.Hi, -p.Hj] + ([p.Hg] if ng else [])
        J = np.hstack(blocks) * w[:, None]
        cols = np.r_[6 * p.i:6 * p.i + 6, 6 * p.j:6 * p.j + 6, gi]
        N[np.ix_(cols, cols)] += J.T @ J
        omega_t += float(np.sum((p.r * w) ** 2))
        n_t += len(p.r)
    pn = 1.0 / prior.sig_n ** 2                       # (N, 6)
    bi = np.arange(6 * n, 6 * n + 6)
    for k in range(n):
        r = np.arange(6 * k, 6 * k + 6)
        N[r, r] += pn[k]
        N[bi, bi] += pn[k]
        N[r, bi] -= pn[k]
        N[bi, r] -= pn[k]
    pb = 1.0 / prior.sig_b ** 2
    N[bi, bi] += pb
    pg = 1.0 / prior.sig_g ** 2
    N[gi, gi] += pg
    try:
        Q = np.linalg.inv(N)
    except np.linalg.LinAlgError:
        return Components()
    dq = np.diagonal(Q)
    qc = dq[:6 * n].reshape(n, 6)
    qb = dq[bi]
    qcb = np.array([Q[6 * k + np.arange(6), bi] for k in range(n)])      # (N, 6)
    red_n = 1.0 - (qc + qb[None] - 2 * qcb) * pn                        # per exposure, component
    v = X - B
    om_n = v ** 2 * pn
    red_b = 1.0 - qb * pb
    om_b = b_mean ** 2 * pb
    out = Components(slope_cov=Q[np.ix_(gi, gi)].copy() if ng else None)
    for g, cols in NOISE_GROUPS.items():
        r_g = float(red_n[:, cols].sum())
        out.redundancy[f"noise_{g}"] = r_g
        omega = float(om_n[:, cols].sum())
        if g == "h":
            if centres is None:
                continue
            omega, r_g = float((gauge_free(v[:, :2], centres, pn[:, :2]) ** 2 * pn[:, :2]).sum()), r_g - 2
        if g in ESTIMATED and r_g >= MIN_REDUNDANCY:
            out.noise[g] = float(np.clip(omega / r_g, *FACTOR_RANGE))
    for g, cols in BIAS_GROUPS.items():
        r_g = float(red_b[cols].sum())
        out.redundancy[f"bias_{g}"] = r_g
    used_g = float((dq[gi] * pg).sum())
    if ng:
        out.redundancy["slope"] = ng - used_g
    r_t = n_t - (dim - float(((qc + qb[None] - 2 * qcb) * pn).sum()) - float((qb * pb).sum()) - used_g)
    out.redundancy["tie"] = r_t
    if r_t >= MIN_REDUNDANCY:
        out.tie = float(np.clip(omega_t / r_t, *FACTOR_RANGE))
    total = omega_t + float(om_n.sum()) + float(om_b.sum())
    if ng:
        total += float((np.asarray(slope) ** 2).sum() * pg)
    dof = float(sum(out.redundancy.values())) + float(red_b[[0, 1]].sum())
    out.chi2, out.dof = total, dof
    out.p_value = float(chi2.sf(total, dof)) if dof > 0 else float("nan")
    return out


def gauge_free(v: np.ndarray, centres: np.ndarray, w: np.ndarray) -> np.ndarray:
    """Horizontal residuals ``v`` (N, 2) less their weighted least-squares small rotation and
    scale about the block's centre (``centres`` (N, 2), weights ``w`` (N, 2)). Ties do not fix a
    control-free block's rotation and scale, the priors do; a block turned or shrunk as a whole
    (over a plane, shrunk and lowered alike: the same images) is no GNSS noise, and a sigma grown
    from it let the frames slide together (a synthetic 12-frame block's GNSS noise "estimated"
    at 1.9-8.1 m, its cameras pulled to 86-95 % of their height; 0.29 m with the gauge out)."""
    d = centres - centres.mean(axis=0)
    A = np.stack([np.column_stack([d[:, 0], -d[:, 1]]), np.column_stack([d[:, 1], d[:, 0]])], axis=1)  # (N, 2, 2)
    A, y, sw = A.reshape(-1, 2), v.reshape(-1), np.sqrt(w.reshape(-1))
    coef = np.linalg.lstsq(A * sw[:, None], y * sw, rcond=None)[0]
    return (y - A @ coef).reshape(v.shape)


def chi2_summary(c: Components) -> dict:
    """The global test of the normalised residuals, as reported."""
    ratio = c.chi2 / c.dof if c.dof and c.dof > 0 else float("nan")
    lo, hi = (chi2.ppf([0.025, 0.975], c.dof) / c.dof) if c.dof and c.dof > 0 else (np.nan, np.nan)
    return {"chi2": c.chi2, "dof": c.dof, "ratio": float(ratio), "p_value": c.p_value,
            "bounds": [float(lo), float(hi)], "consistent": bool(lo <= ratio <= hi)}


def starting_prior(base: PosBase, bias: tuple[float, float], noise: tuple[float, float],
                   tie_sigma_px: float, gsd: float, ground_sigma: float, tilt: bool = False) -> Prior:
    """The assumed model: the exposures' POS sigmas split into bias and noise
    (:func:`model.split_prior`); the common height error (the ground against the take-off point
    the heights refer to) at least ``ground_sigma`` metres; with ``tilt`` the ground's slope
    estimated about the block's centre where the block spans an area (:func:`spans_area`)."""
    from .model import split_prior

    sig_b, sig_n = split_prior(base.std, bias, noise)
    sig_b = sig_b.copy()
    sig_b[2] = max(sig_b[2], ground_sigma)
    origin = tuple(float(v) for v in base.enu[:, :2].mean(axis=0)) if tilt and spans_area(base.enu[:, :2]) else None
    return Prior(sig_b, sig_n, tie_sigma_px * gsd, TIE_FLOOR_PX * gsd, origin)


def spans_area(centres: np.ndarray) -> bool:
    """Whether a block spans an area, not a line: its narrower spread at least
    :data:`MIN_SPAN_RATIO` of its wider, 5 exposures at least. Along one strip the slope trades
    with the pitch of a camera looking off nadir, and across it no tie sees it: on the real
    Mavic Mini strip (16° off nadir) it took 3.9 % (BA) and 16 % (EKF-RTS), the check going
    2.0 -> 3.2 and 7.4 px; the plane stays level there."""
    if len(centres) < 5:
        return False
    spread = np.linalg.eigvalsh(np.cov((centres - centres.mean(axis=0)).T))
    return bool(np.sqrt(max(spread[0], 0.0)) >= MIN_SPAN_RATIO * np.sqrt(max(spread[1], 1e-12)))


@dataclass
class Solution:
    """One round's solution: corrections (N, 6), the flight-wide bias ((N, 6) per exposure or
    (6,)), the warm start of the next round and whatever else the solver returns."""

    X: np.ndarray
    bias: np.ndarray
    warm: Any
    extra: Any = None
    slope: np.ndarray | None = None   # the ground's slope solved with the poses (m/km E, N)


def adapt(solve: Callable[[Prior, Any, tuple[int, int]], Solution], base: PosBase, ties: TieGeometry,
          ground: Ground, assumed: Prior, gsd: float, rounds: int, tol: float, robust_scale: float,
          diffuse: bool = True) -> tuple[list[Solution], dict]:
    """Solve under ``assumed`` (widened by :meth:`Prior.diffuse` when ``diffuse`` and the model
    is estimated), then under the model the variance components at each solution give,
    warm-started, for at most ``rounds`` rounds or until no sigma changes by more than ``tol``;
    a round that pulls the cameras below :data:`MIN_HEIGHT_RATIO` of their height is refused and
    the previous model kept. ``solve(prior, warm, (round, rounds))``; returns the accepted
    solutions (the last is the result) and the error model's report."""
    start = assumed.diffuse(gsd) if diffuse and rounds > 1 else assumed
    prior, previous, comp, note = start, start, None, ""
    accepted: list[Solution] = []
    for rnd in range(rounds):
        sol = solve(prior, accepted[-1].warm if accepted else None, (rnd, rounds))
        if accepted and height_ratio(base, sol.X, sloped(ground, sol.slope, prior.slope_origin)) < MIN_HEIGHT_RATIO:
            prior, note = previous, "stopped: the next model pulled the block onto its ground"
            break
        accepted.append(sol)
        if rnd + 1 == rounds:
            break
        comp = variance_components(linearise_pairs(base, ties, ground, sol.X, prior.tie_sigma,
                                                   slope=sol.slope, origin=prior.slope_origin),
                                   sol.X, sol.bias, prior, robust_scale, base.enu[:, :2], sol.slope)
        if comp.largest_change() < tol:
            break
        previous, prior = prior, prior.scaled(comp.noise, comp.tie)
    best = accepted[-1]
    tilt = None
    if best.slope is not None:
        cov = comp.slope_cov if comp is not None and comp.slope_cov is not None else np.eye(2) * prior.sig_g ** 2
        tilt = tilt_report(best.slope, cov, prior.sig_g)
        tilt["rise_m"] = slope_rise(best.slope, base.enu[:, :2])
        # (a single round is the model as assumed, slope and all)
        tilt["applied"] = rounds == 1 or (tilt["seen"] and tilt["rise_m"] >= MIN_RISE_M)
        if not tilt["applied"]:
            # A slope the ties do not see, or one that lifts the ground across the block by less
            # than MIN_RISE_M, is no slope to map on: the last model solved again on the level
            # plane, warm (level renders' footprints were 0.22 -> 0.48 px RMS from the truth with
            # an unseen 0.02 % slope left in, 0.29 -> 0.61 px with a 0.05 % one "seen" at 3.3
            # sigmas: the slope's sigma is optimistic where it trades with the tilt bias).
            prior = replace(prior, slope_origin=None)
            best = solve(prior, _without_slope(best.warm, len(best.X)), (rnd, rounds))
            accepted.append(best)
    bias_z = float(np.median(np.atleast_2d(best.bias)[:, 2]))
    solved_on = sloped(ground, best.slope, prior.slope_origin)
    report = model_report(assumed, prior, gsd, rnd + 1, comp, bias_z, note, height_ratio(base, best.X, solved_on))
    report["start"] = "diffuse" if start is not assumed else "assumed"
    if tilt is not None:
        report["ground_tilt"] = tilt
    return accepted, report


def slope_rise(slope: np.ndarray, centres: np.ndarray) -> float:
    """How far (m) the slope (m/km) lifts the ground across the block: over the cameras' extent
    along its direction."""
    grade = float(np.hypot(*slope)) / 1000.0
    if grade == 0:
        return 0.0
    along = centres @ (np.asarray(slope, float) / 1000.0 / grade)
    return grade * float(np.ptp(along))


def _without_slope(warm: Any, n: int) -> Any:
    """A warm start with the slope taken out: corrections and bias of a solution vector, or the
    (corrections, slope) pair of the filter with no slope."""
    if isinstance(warm, tuple):
        return warm[0], None
    if isinstance(warm, np.ndarray) and warm.ndim == 1:
        return warm[:6 * n + 6]
    return warm


def tilt_report(g: np.ndarray, cov: np.ndarray | None, sig_g: float) -> dict:
    """The ground's slope ``g`` (m/km E, N) as run.json, the report and the GUI show it: per
    cent, degrees, the uphill direction (clockwise from grid north), its sigma in per cent (from
    the slope's covariance at the last model, else its prior) and whether the ties see it
    (``seen``: at least :data:`SLOPE_SEEN` sigmas from level)."""
    slope = np.asarray(g, float) / 1000.0
    grade = float(np.hypot(*slope))
    c = (np.asarray(cov, float) if cov is not None else np.eye(2) * sig_g ** 2) / 1e6
    u = slope / grade if grade > 0 else np.array([1.0, 0.0])
    sigma = float(np.sqrt(max(u @ c @ u, 0.0)))
    return {"slope_e": float(slope[0]), "slope_n": float(slope[1]), "percent": 100.0 * grade,
            "degrees": float(np.degrees(np.arctan(grade))),
            "uphill_deg": float(np.degrees(np.arctan2(slope[0], slope[1])) % 360.0),
            "sigma_percent": 100.0 * sigma, "seen": bool(grade > SLOPE_SEEN * sigma)}


def model_report(assumed: Prior, estimated: Prior, gsd: float, rounds: int,
                 last: Components | None, bias_z: float, note: str = "",
                 heights: float = 1.0) -> dict:
    """What run.json, the report and the GUI show of the error model."""
    out = {"assumed": assumed.summary(gsd), "estimated": estimated.summary(gsd), "rounds": rounds,
           "ground_offset_m": float(-bias_z), "height_ratio": float(heights)}
    if note:
        out["note"] = note
    if last is not None and np.isfinite(last.dof):
        out["chi2"] = chi2_summary(last)
        out["redundancy"] = {k: float(v) for k, v in last.redundancy.items()}
    return out


def height_ratio(base: PosBase, X: np.ndarray, ground: Ground) -> float:
    """Median height above the ground plane after the corrections, as a share of the recorded
    one (1.0 over a DEM, where no single plane applies). A solution far below 1 has let the
    ties pull the block onto its ground (a degenerate fit with no seam left to see)."""
    z0 = getattr(ground, "z", None)
    if z0 is None:
        return 1.0
    under = ground.elevation(base.enu[:, 0], base.enu[:, 1]) if isinstance(ground, GroundPlane) else float(z0)
    h0 = base.enu[:, 2] - under
    ok = h0 > 0
    if not ok.any():
        return 1.0
    return float(np.median((h0[ok] + X[ok, 2]) / h0[ok]))
