"""POS refinement by an Extended Kalman Filter over the exposures in time order, with RTS smoothing.

Model (paper eqs. 7 and 8). The correction ``c_k`` of exposure k (dE, dN, dU [m], dyaw, dpitch,
droll [deg]) is a systematic POS error ``b_k`` (GNSS bias, attitude/boresight bias) plus the
per-exposure POS noise ``n_k``: ``c_k = b_k + n_k``, with ``b_k = φ b_{k-1} + w_b`` a first-order
Gauss–Markov process, ``φ = exp(-Δt/τ)``. A tie pair between exposure k and an earlier exposure
says that both frames put a feature on the same ground point. By default both biases are
constant over the flight (``tau_s`` infinite; ``bias_pos`` 1.5 m, ``bias_att`` 1.5°, each capped
by the exposure's own POS sigma) beside 0.35 m / 0.35° of per-exposure noise: a consumer drone's
GNSS and compass/gimbal errors are mostly common to a flight, so neighbouring exposures agree far
better than their absolute sigma says, and that is what holds the ends of a 10 %-overlap block
(footprint error after the block's similarity, independent priors -> this model: 0.25 -> 0.18 px
at 10 % overlap, 0.29 -> 0.17 px on imagery rendered from real photos, 0.72 -> 0.49 px over
terrain; at 5 % overlap 0.41 -> 0.49 px; ``bench/ekf_vs_ba.py --indep``).
The bundle adjustment solves the same model with six bias parameters. ``bias_pos = bias_att = 0``
gives every exposure its own independent prior (the model before; a Gauss–Markov GNSS bias with
a finite ``tau_s`` loses part of the constraint: 0.35 px instead of 0.20 px at 10 % overlap with
τ = 900 s).

State. Besides ``b_k`` the filter carries the correction of every exposure that still has a tie
pair to a later exposure (on a serpentine flight about one strip: the side overlap ties a frame
to the next strip), with all cross-covariances. A pair therefore updates both of its frames and
is used once, when its later frame arrives; the partner is part of the state, not of R. An
exposure leaves the state after its last pair (an exact marginalisation). The state is held in
covariance and in information form at once, so that no matrix of its size is ever factorised:
an exposure costs O(state² x partners), and a pass is linear in the number of frames.

Update. Matches that no pose change can explain (scatter about an affine fit between the two
ground projections) are rejected. In the first sweep each pair is gated by chi-square on its NIS
at the prior (a pair beyond the gate is kept with its noise inflated onto the gate, a Huber-like
update; a pair far beyond it is a wrong match set and left out). Per exposure the filter reports
the innovation, the NIS and its bound, and the ties used and rejected.

Smoothing and iteration. Every variable leaving the state leaves its conditional on the
variables still in it (mean offset, gain and conditional covariance: the RTS gain of the
augmented state); the Rauch–Tung–Striebel pass runs back through them and gives each exposure
its smoothed correction and covariance (the linearised batch solution, exactly). The first sweep
linearises the tie geometry around the filter's running estimate (iterated EKF update); each
later sweep relinearises around the previous sweep's smoothed trajectory and weights every tie
by the soft-L1 loss of its residual there, as the bundle adjustment does. Such an iterated
EKF/RTS sweep is one Gauss–Newton step on the whole block, so the sweeps converge on the batch
optimum instead of a fixed point of their own. Without the RTS pass (method "ekf") an exposure
stays in the state for a fixed lag after its last pair and keeps the estimate it has then.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.stats import chi2

from ..georef.matching import TiePair
from ..progress import Progress
from ..settings import check_choices, choice, is_finite, require
from ..survey.ground import Ground, GroundPlane
from .errormodel import Prior, Solution, adapt, starting_prior
from .model import (
    PosBase,
    TieGeometry,
    consistent_ties,
    ground_jacobian,
    ground_xy,
    slope_jacobian,
    sloped,
)

ADAPT_STARTS = ("diffuse", "assumed")   # EkfSettings.adapt_start
GROSS = 25.0  # a pair whose NIS exceeds this many times its gate is a wrong match set


@dataclass
class EkfSettings:
    """Noise model of the filter (1 sigma) and its iteration."""

    bias_pos: float = 1.5          # m, GNSS bias (0: none, POS errors independent per exposure)
    bias_att: float = 1.5          # deg, attitude/boresight bias (0: none)
    noise_pos: float = 0.35        # m, per-exposure GNSS noise beside a GNSS bias
    noise_att: float = 0.35        # deg, per-exposure attitude noise beside an attitude bias
    tau_s: float = float("inf")    # s, correlation time of the GNSS bias (inf: constant)
    tau_att_s: float = float("inf")  # s, correlation time of the attitude bias (inf: constant)
    tie_sigma_px: float = 0.5
    gate: float = 0.999            # chi-square gate probability
    sweeps: int = 12               # at most this many forward-backward passes; at least
    min_sweeps: int = 3            # min_sweeps, then until converged:
    converged_px: float = 0.05     # no footprint moved more than this (px) relative to the flight
    iterations: int = 2            # iterated-EKF linearisations per update in the first sweep
    max_ties_per_pair: int = 0     # ties per pair used (spread at random); 0: all of them
    robust_scale: float = 3.0      # soft-L1 scale of the tie weights, in tie sigmas (as the BA)
    lag: int | None = None         # without smoothing: exposures stay this many exposures in
    # the state after their last pair (fixed-lag smoothing) and report the estimate they have
    # then; None: twice the longest span of a tie pair (a strip and back on a serpentine flight)
    adapt: bool = True             # the sigmas above are starting values: the error model is
    # estimated from the survey's ties (errormodel: variance components at each smoothed
    # solution, solved again until they agree); False: the model as assumed
    adapt_tol: float = 1.1         # converged when no sigma changes by more than this ratio
    adapt_rounds: int = 8          # at most this many solutions while the model is estimated
    adapt_start: str = choice("diffuse", ADAPT_STARTS, "error model start")   # the first round's model: the sigmas above widened to a
    # diffuse start (errormodel.DIFFUSE_NOISE: no tie misfit and gated out by a start too
    # tight), or "assumed": the sigmas above as they are
    ground_sigma: float = 5.0      # m, the ground's height against the take-off point the
    # heights refer to (an unknown common height error, not the exposures' few-cm height noise)
    ground_tilt: bool = True       # on a ground plane, its slope is estimated with the poses
    # (two parameters about the block's centre); False: the plane level

    def __post_init__(self) -> None:
        for key in ("bias_pos", "bias_att"):
            require(is_finite(getattr(self, key)) and getattr(self, key) >= 0, key, "a number >= 0", getattr(self, key))
        for key in ("noise_pos", "noise_att", "tie_sigma_px", "robust_scale", "ground_sigma"):
            require(is_finite(getattr(self, key)) and getattr(self, key) > 0, key, "a number > 0", getattr(self, key))
        for key in ("tau_s", "tau_att_s"):
            require(getattr(self, key) > 0, key, "a time > 0 (s; inf: constant)", getattr(self, key))
        require(0 < self.gate < 1, "gate", "a probability strictly between 0 and 1", self.gate)
        for key in ("sweeps", "min_sweeps", "iterations", "adapt_rounds"):
            require(getattr(self, key) >= 1, key, "a whole number >= 1", getattr(self, key))
        require(self.converged_px >= 0, "converged_px", "a number >= 0", self.converged_px)
        require(self.max_ties_per_pair >= 0, "max_ties_per_pair", "a whole number >= 0 (0: all)", self.max_ties_per_pair)
        require(self.lag is None or self.lag >= 0, "lag", "a whole number >= 0 or unset", self.lag)
        require(self.adapt_tol >= 1, "adapt_tol", "a ratio >= 1", self.adapt_tol)
        check_choices(self)


@dataclass
class ExposureResidual:
    """Per-exposure figures of the filter (the update with the pairs to earlier exposures), for
    the residual table and the GUI."""

    innovation_px: float = float("nan")
    nis: float = float("nan")
    nis_bound: float = float("nan")
    ties_used: int = 0
    ties_rejected: int = 0


class _Window:
    """Gaussian over the variables in the filter state, held in two forms at once.

    Variables are 6-vectors named by integers (exposure k: ``k``; bias at exposure k: ``n + k``).
    The covariance form (``mu``, ``P``) gives the prior of an update, its innovations and the
    filtered estimates; the information form (``info``, ``eta``) gives, when a variable leaves,
    its conditional on the variables left (what the smoother needs). Every operation is exact in
    both and costs O(size² x rows touched); no matrix of the state's size is factorised.
    ``events`` records additions and eliminations in order, each elimination with the
    conditional (mean offset, gain, covariance) for the backward (RTS) pass.
    """

    def __init__(self) -> None:
        self.ids: list[int] = []
        self.mu, self.P = np.zeros(0), np.zeros((0, 0))
        self.info, self.eta = np.zeros((0, 0)), np.zeros(0)
        self.events: list[tuple] = []

    def rows(self, ids: Sequence[int]) -> np.ndarray:
        """Rows of the variables ``ids`` in ``mu``, ``P``, ``info`` and ``eta``."""
        pos = {v: p for p, v in enumerate(self.ids)}
        return np.concatenate([np.arange(6 * pos[v], 6 * pos[v] + 6) for v in ids])

    def add(self, v: int, links: dict[int, np.ndarray], Q: np.ndarray) -> None:
        """Add ``v = sum(F_u x_u) + w``, ``w ~ N(0, Q)``, over the variables ``u`` in ``links``
        (none: a prior ``N(0, Q)``)."""
        d = len(self.mu)
        r = self.rows(list(links)) if links else np.zeros(0, int)
        F = np.hstack(list(links.values())) if links else np.zeros((6, 0))
        cross = F @ self.P[r]                                   # Cov(v, state)
        P = np.zeros((d + 6, d + 6))
        P[:d, :d], P[d:, :d], P[:d, d:] = self.P, cross, cross.T
        P[d:, d:] = cross[:, r] @ F.T + Q
        self.P, self.mu = P, np.concatenate([self.mu, F @ self.mu[r]])
        W = np.linalg.inv(Q)
        J = np.zeros((6, d + 6))
        J[:, r], J[:, d:] = -F, np.eye(6)
        info = np.zeros((d + 6, d + 6))
        info[:d, :d] = self.info
        self.info, self.eta = info + J.T @ W @ J, np.concatenate([self.eta, np.zeros(6)])
        self.ids.append(v)
        self.events.append(("add", v))

    def update(self, ids: Sequence[int], A: np.ndarray, b: np.ndarray) -> None:
        """Measurement update with the information ``A`` and information vector ``b`` of an
        observation of the variables ``ids`` (Woodbury on the rows it touches)."""
        r = self.rows(ids)
        P_r = self.P[r]
        M = np.linalg.solve(np.eye(len(r)) + A @ P_r[:, r],
                            np.column_stack([A, b - A @ self.mu[r]]))
        self.mu = self.mu + P_r.T @ M[:, -1]
        self.P = self.P - P_r.T @ M[:, :-1] @ P_r
        self.P = 0.5 * (self.P + self.P.T)
        self.info[np.ix_(r, r)] += A
        self.eta[r] += b

    def copy_state(self) -> tuple[np.ndarray, ...]:
        """A copy of the state's moments (same variables), for :meth:`set_state`."""
        return self.mu.copy(), self.P.copy(), self.info.copy(), self.eta.copy()

    def set_state(self, state: tuple[np.ndarray, ...]) -> None:
        self.mu, self.P, self.info, self.eta = (a.copy() for a in state)

    def eliminate(self, v: int) -> None:
        """Marginalise ``v`` out, keeping its conditional on the rest for the smoother."""
        r = self.rows([v])
        rest = np.setdiff1d(np.arange(len(self.eta)), r)
        l_vr = self.info[np.ix_(r, rest)]
        p_cond = np.linalg.inv(self.info[np.ix_(r, r)])
        p_cond = 0.5 * (p_cond + p_cond.T)
        a = p_cond @ self.eta[r]
        self.info = self.info[np.ix_(rest, rest)] - l_vr.T @ p_cond @ l_vr
        self.eta = self.eta[rest] - l_vr.T @ a
        self.mu, self.P = self.mu[rest], self.P[np.ix_(rest, rest)]
        self.ids.remove(v)
        self.events.append(("elim", v, list(self.ids), a, -p_cond @ l_vr, p_cond))

    def smooth(self) -> dict[int, tuple[np.ndarray, np.ndarray]]:
        """Smoothed mean and covariance of every variable that left the state (RTS pass)."""
        ids, mu, P = list(self.ids), self.mu.copy(), self.P.copy()
        out: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        for ev in reversed(self.events):
            pos = {u: p for p, u in enumerate(ids)}
            if ev[0] == "add":
                keep = np.setdiff1d(np.arange(len(mu)),
                                    np.arange(6 * pos[ev[1]], 6 * pos[ev[1]] + 6))
                mu, P = mu[keep], P[np.ix_(keep, keep)]
                ids.remove(ev[1])
                continue
            _, v, rest, a, G, p_cond = ev
            r = np.concatenate([np.arange(6 * pos[u], 6 * pos[u] + 6) for u in rest]) if rest \
                else np.zeros(0, int)
            mv = a + G @ mu[r]
            p_v = G @ P[r]
            p_vv = p_cond + p_v[:, r] @ G.T
            P = np.block([[P, p_v.T], [p_v, 0.5 * (p_vv + p_vv.T)]])
            mu = np.concatenate([mu, mv])
            ids.append(v)
            out[v] = (mv, p_vv)
        return out


@dataclass
class _PairObs:
    """One tie pair linearised at a point: whitened Jacobian on (c_i, c_j) and observation."""

    ids: tuple[int, ...]  # (i, j), and the slope variable when estimated
    wH: np.ndarray        # (2n, 12), or (2n, 18) with the slope
    wz: np.ndarray        # (2n,) whitened observation of H x
    sigma: np.ndarray     # (2n,) noise sigma of each row (m)
    used: int
    rejected: int


def _pair_obs(base: PosBase, ground: Ground, t: TiePair, ri: np.ndarray, rj: np.ndarray, xi: np.ndarray,
              xj: np.ndarray, eps: np.ndarray, tie_sigma: float, s: EkfSettings, robust: bool,
              rng: np.random.Generator, slope: _Slope | None = None, g: np.ndarray | None = None
              ) -> _PairObs | None:
    """Linearise the ties of a pair at corrections ``xi``, ``xj`` (and the ground's slope ``g``
    of the variable ``slope``); ``robust``: weight each tie by the soft-L1 loss of its residual
    there (otherwise the pair's scatter joins its noise)."""
    on = sloped(ground, g, slope.origin) if slope is not None else ground
    gi = ground_xy(base.pose(t.i, xi), ri, on)
    gj = ground_xy(base.pose(t.j, xj), rj, on)
    idx, dev = consistent_ties(gi, gj, tie_sigma)
    if len(idx) < 4:
        return None
    n_ok = len(idx)
    if 0 < s.max_ties_per_pair < n_ok:
        idx = np.sort(rng.choice(idx, s.max_ties_per_pair, replace=False))
    # Subsampled ties stand for all n_ok ties of the pair: their matching noise is scaled down.
    var0 = tie_sigma ** 2 * len(idx) / n_ok
    r = (gi[idx] - gj[idx]).ravel()
    if robust:
        var = var0 * np.sqrt(1.0 + (r / (s.robust_scale * tie_sigma)) ** 2)
    else:
        # What no pose change explains (relief off the ground model, trees, buildings) shows as
        # scatter about the affine fit: it joins the noise, so such pairs are down-weighted.
        model = 1.4826 * float(np.median(dev[idx]) / np.sqrt(2))
        var = np.full(len(r), var0 + (model ** 2 if model > 3 * tie_sigma else 0.0))
    blocks = [ground_jacobian(base, t.i, xi, ri[idx], on, eps), -ground_jacobian(base, t.j, xj, rj[idx], on, eps)]
    at, ids = [xi, xj], (t.i, t.j)
    if slope is not None:
        Hg = slope_jacobian(base, t.i, t.j, xi, xj, ri[idx], rj[idx], ground, g, slope.origin)
        blocks.append(np.hstack([Hg, np.zeros((len(Hg), 4))]))
        at.append(np.concatenate([g, np.zeros(4)]))
        ids = (t.i, t.j, slope.id)
    H = np.hstack(blocks)
    w = 1.0 / np.sqrt(var)
    z = H @ np.concatenate(at) - r
    return _PairObs(ids, H * w[:, None], z * w, 1.0 / w, len(idx), len(gi) - n_ok)


def _nis(P: np.ndarray, wH: np.ndarray, wy: np.ndarray) -> float:
    """y' (H P H' + R)^-1 y from whitened H and y (Woodbury: only the state dimension)."""
    b = wH.T @ wy
    M = np.linalg.inv(P) + wH.T @ wH
    return float(wy @ wy - b @ np.linalg.solve(M, b))


def ekf_refine(base: PosBase, ties: TieGeometry, ground: Ground, gsd: float, times: np.ndarray,
               settings: EkfSettings | None = None, smooth: bool = True,
               progress: Progress | None = None, stats: dict | None = None
               ) -> tuple[np.ndarray, np.ndarray, list[ExposureResidual]]:
    """Corrections (N, 6), sigmas (N, 6) and per-exposure residuals; ``stats``, if given, gets
    the number of sweeps run and how far (px) the footprints moved in each. Without ``smooth``
    each exposure keeps the filter's estimate when it leaves the state, ``settings.lag``
    exposures after its last pair."""
    s = settings or EkfSettings()
    progress = progress or Progress()
    n = len(base.enu)
    # Per-exposure POS accuracy (RTK flags, assumed attitudes) splits into a systematic part
    # (no larger than the exposure's own sigma) and a per-exposure noise part: the starting
    # values of the error model the rounds estimate (errormodel.adapt).
    assumed = starting_prior(base, (s.bias_pos, s.bias_att), (s.noise_pos, s.noise_att),
                             s.tie_sigma_px, gsd, s.ground_sigma, tilt=s.ground_tilt and isinstance(ground, GroundPlane))
    at: dict[int, list[int]] = {k: [] for k in range(n)}   # pairs whose later frame is k
    last = np.arange(n)
    by_frame: dict[int, list[np.ndarray]] = {k: [] for k in range(n)}
    for m, (t, ri, rj) in enumerate(zip(ties.pairs, ties.rays_i, ties.rays_j)):
        k = max(t.i, t.j)
        at[k].append(m)
        last[t.i], last[t.j] = max(last[t.i], k), max(last[t.j], k)
        by_frame[t.i].append(ri[:4])
        by_frame[t.j].append(rj[:4])
    probe = {k: np.vstack(r) for k, r in by_frame.items() if r}

    def solve(prior: Prior, start: tuple | None, rnd: tuple[int, int]) -> Solution:
        # A warm round relinearises at the last solution: no gate, the ties weighted by their
        # residuals.
        X, Pc, residuals, bias, moves, g = _solve(base, ties, ground, gsd, times, s, prior,
                                                  at, last, probe, start, smooth, progress, rnd)
        return Solution(X, bias, (X, g), (Pc, residuals, moves), g)

    accepted, report = adapt(solve, base, ties, ground, assumed, gsd,
                             s.adapt_rounds if s.adapt and smooth else 1, s.adapt_tol, s.robust_scale,
                             diffuse=s.adapt_start == "diffuse")
    X, (Pc, residuals, _) = accepted[-1].X, accepted[-1].extra
    if stats is not None:
        moves = [m for sol in accepted for m in sol.extra[2]]
        stats.update(sweeps=len(moves), moved_px=moves, error_model=report,
                     ground=sloped(ground, accepted[-1].slope, assumed.slope_origin))
    std = np.sqrt(np.clip(np.diagonal(Pc, axis1=1, axis2=2), 0, None))
    progress.update(1.0, "EKF done")
    return X, std, residuals


def _solve(base: PosBase, ties: TieGeometry, ground: Ground, gsd: float, times: np.ndarray, s: EkfSettings,
           prior: Prior, at: dict[int, list[int]], last: np.ndarray, probe: dict,
           start: tuple | None, smooth: bool, progress: Progress, rnd: tuple[int, int]
           ) -> tuple[np.ndarray, np.ndarray, list[ExposureResidual], np.ndarray, list[float], np.ndarray | None]:
    """Sweeps under one error model until the frames stop moving (relative to the flight);
    from ``start`` (a previous solution: corrections and the ground's slope) or, without it,
    from the POS with the gated sweep. Returns the ground's slope (m/km) as the last item when
    the model estimates it."""
    X, g = (np.zeros((len(base.enu), 6)), np.zeros(2) if prior.has_slope else None) if start is None else start
    moves: list[float] = []
    sweeps = max(1, s.sweeps)
    for sweep in range(sweeps):
        ref = (X.copy(), g) if sweep or start is not None else None
        X_new, P_new, residuals, bias, g_new = _sweep(base, ties, ground, gsd, times, s, prior, at, last,
                                                      ref, smooth, progress, ((rnd[0] * sweeps + sweep), rnd[1] * sweeps))
        moves.append(_relative_move(base, X, X_new, probe, sloped(ground, g, prior.slope_origin),
                                    sloped(ground, g_new, prior.slope_origin)) / gsd)
        X, Pc, g = X_new, P_new, g_new
        if sweep + 1 >= s.min_sweeps and moves[-1] < s.converged_px:
            break
    return X, Pc, residuals, bias, moves, g


def _sweep(base: PosBase, ties: TieGeometry, ground: Ground, gsd: float, times: np.ndarray, s: EkfSettings,
           prior: Prior, at: dict[int, list[int]], last: np.ndarray, ref: tuple | None,
           smooth: bool, progress: Progress, sweep: tuple[int, int]
           ) -> tuple[np.ndarray, np.ndarray, list[ExposureResidual], np.ndarray, np.ndarray | None]:
    """One forward pass (and the RTS pass if ``smooth``), linearised at ``ref`` (the previous
    sweep's trajectory and ground slope) or, without it, at the filter's running estimate; also
    returns the flight-wide bias at each exposure (smoothed, or as filtered when it moved on)
    and the ground's slope (m/km E, N; None when the model has none). The slope is one state
    variable for the whole flight (its first two components; it never leaves the state), so
    every pair's update moves it with the poses."""
    n = len(base.enu)
    eps = np.full(6, 0.01)
    sig_b, sig_n_k, tie_sigma = prior.sig_b, prior.sig_n, prior.tie_sigma
    span = max((abs(t.i - t.j) for t in ties.pairs), default=0)
    lag = 0 if smooth else (2 * span if s.lag is None else s.lag)
    win = _Window()
    residuals = [ExposureResidual() for _ in range(n)]
    X, P, B = np.zeros((n, 6)), np.zeros((n, 6, 6)), np.zeros((n, 6))
    slope = _Slope(2 * n, prior.slope_origin, ref[1] if ref is not None else None) if prior.has_slope else None
    for k in range(n):
        progress.update((sweep[0] + k / n) / sweep[1],
                        f"EKF sweep {sweep[0] + 1}, exposure {k + 1}/{n}")
        # Time update: the bias moves on (Gauss–Markov), the new exposure is bias plus noise.
        if k == 0:
            if slope is not None:
                win.add(slope.id, {}, np.diag([prior.sig_g ** 2] * 2 + [1.0] * 4))
            win.add(n, {}, np.diag(sig_b ** 2))
        else:
            dt = max(float(times[k] - times[k - 1]), 0.0)
            phi = np.exp(-dt / np.repeat([s.tau_s, s.tau_att_s], 3))
            q = sig_b ** 2 * np.maximum(1.0 - phi ** 2, 1e-6)
            win.add(n + k, {n + k - 1: np.diag(phi)}, np.diag(q))
            B[k - 1] = win.mu[win.rows([n + k - 1])]
            win.eliminate(n + k - 1)
        win.add(k, {n + k: np.eye(6)}, np.diag(sig_n_k[k] ** 2))
        if at[k]:
            residuals[k] = _update(win, base, ties, ground, gsd, k, at[k], None if ref is None else ref[0],
                                   s, tie_sigma, eps, slope)
        done = [j for j in win.ids if j < n and min(last[j] + lag, n - 1) <= k]
        if not smooth:
            for j in done:
                r = win.rows([j])
                X[j], P[j] = win.mu[r], win.P[np.ix_(r, r)]
        for j in done:
            win.eliminate(j)
    B[n - 1] = win.mu[win.rows([2 * n - 1])]
    g = win.mu[win.rows([slope.id])][:2].copy() if slope is not None else None
    if smooth:
        for j, (m, c) in win.smooth().items():
            if j < n:
                X[j], P[j] = m, c
            else:
                B[j - n] = m
    return X, P, residuals, B, g


@dataclass
class _Slope:
    """The ground's slope in the filter: its state variable (a 6-vector, the slope in m/km E
    and N in its first two components, the rest unused), the point it is about, and the slope
    a later sweep linearises at (the previous sweep's; None: the running estimate)."""

    id: int
    origin: tuple[float, float]
    ref: np.ndarray | None

    def at(self, mean_of) -> np.ndarray:
        return self.ref if self.ref is not None else mean_of(self.id)[:2]


def _update(win: _Window, base: PosBase, ties: TieGeometry, ground: Ground, gsd: float, k: int,
            pairs: list[int], ref: np.ndarray | None, s: EkfSettings, tie_sigma: float,
            eps: np.ndarray, slope: _Slope | None = None) -> ExposureResidual:
    """EKF update of the state with the pairs between exposure k and earlier exposures (and the
    ground's slope, when the model estimates it)."""
    res = ExposureResidual()
    rng = np.random.default_rng(k)
    mu = win.mu

    def at_point(v: int, mean: np.ndarray) -> np.ndarray:
        return ref[v] if ref is not None else mean[win.rows([v])]

    def linearise(mean: np.ndarray, which: list[int]) -> list[_PairObs | None]:
        g = slope.at(lambda v: mean[win.rows([v])]) if slope is not None else None
        return [_pair_obs(base, ground, ties.pairs[m], ties.rays_i[m], ties.rays_j[m],
                          at_point(ties.pairs[m].i, mean), at_point(ties.pairs[m].j, mean), eps,
                          tie_sigma, s, ref is not None, rng, slope, g) for m in which]

    # Chi-square gate per pair at the prior, in the first sweep: a pair that contradicts the POS
    # beyond any plausible error (a wrong match set) is left out rather than bending the poses.
    # Later sweeps, near the solution, weight each tie by its residual instead (as the BA).
    obs: list[_PairObs] = []
    inflate: dict[int, float] = {}
    for m, o in zip(pairs, linearise(mu, pairs)):
        if o is None:
            res.ties_rejected += ties.pairs[m].count
            continue
        res.ties_rejected += o.rejected
        r = win.rows(o.ids)
        wy = o.wz - o.wH @ mu[r]
        nis = _nis(win.P[np.ix_(r, r)], o.wH, wy)
        bound = chi2.ppf(s.gate, len(wy))
        if ref is None and nis > GROSS * bound:
            res.ties_rejected += o.used
            continue
        inflate[m] = max(1.0, nis / bound) if ref is None else 1.0
        obs.append(o)
    if not obs:
        return res
    kept = [m for m in pairs if m in inflate]
    _scale(obs, [inflate[m] for m in kept])
    # Joint innovation and NIS of the exposure over all its pairs (the state's cross-covariances
    # between the partners included).
    ids = _joint_ids(k, obs)
    wH = np.zeros((sum(len(o.wz) for o in obs), 6 * len(ids)))
    wys, ys, row = [], [], 0
    for o, c in zip(obs, _columns(ids, obs)):
        wH[row:row + len(o.wz), c] = o.wH
        wys.append(o.wz - o.wH @ mu[win.rows(o.ids)])
        ys.append(wys[-1] * o.sigma)
        row += len(o.wz)
    wy, y = np.concatenate(wys), np.concatenate(ys)
    res.ties_used = sum(o.used for o in obs)
    res.innovation_px = float(np.sqrt(np.mean(y ** 2) * 2) / gsd)
    r = win.rows(ids)
    res.nis = _nis(win.P[np.ix_(r, r)], wH, wy) / len(wy)
    res.nis_bound = float(chi2.ppf(s.gate, len(wy))) / len(wy)
    prior = win.copy_state()
    for it in range(max(1, s.iterations) if ref is None else 1):
        if it:
            # Iterated EKF: relinearise at the updated estimate and update again from the prior.
            mean = win.mu
            win.set_state(prior)
            new = [(m, o) for m, o in zip(kept, linearise(mean, kept)) if o is not None]
            obs = [o for _, o in new]
            _scale(obs, [inflate[m] for m, _ in new])
        upd = _joint_ids(k, obs)
        A, b = np.zeros((6 * len(upd),) * 2), np.zeros(6 * len(upd))
        for o, c in zip(obs, _columns(upd, obs)):
            A[np.ix_(c, c)] += o.wH.T @ o.wH
            b[c] += o.wH.T @ o.wz
        win.update(upd, A, b)
    return res


def _joint_ids(k: int, obs: list[_PairObs]) -> list[int]:
    """Exposure k and the other variables of the pairs ``obs`` (its partners, the slope)."""
    return [k] + sorted({v for o in obs for v in o.ids} - {k})


def _columns(ids: list[int], obs: list[_PairObs]) -> list[np.ndarray]:
    """Columns of each pair's variables (c_i, c_j, and the slope) among the variables ``ids``
    (6 each)."""
    col = {v: 6 * p for p, v in enumerate(ids)}
    return [np.concatenate([np.arange(col[v], col[v] + 6) for v in o.ids]) for o in obs]


def _scale(obs: list[_PairObs], factors: list[float]) -> None:
    """Inflate the noise of each pair's ties by its factor (the Huber-like gate)."""
    for o, f in zip(obs, factors):
        o.wH, o.wz, o.sigma = o.wH / np.sqrt(f), o.wz / np.sqrt(f), o.sigma * np.sqrt(f)


def _relative_move(base: PosBase, X0: np.ndarray, X1: np.ndarray, probe: dict, ground: Ground,
                   ground1: Ground | None = None) -> float:
    """Largest movement (m) of a frame's tie points on the ground between two estimates, after
    removing the movement common to the whole flight: the flight as a whole drifts slowly towards
    its POS-weighted position sweep after sweep, which no seam sees; what frames do to each other
    is what the sweeps are for."""
    if not probe:
        return 0.0
    ground1 = ground1 or ground
    moved = [ground_xy(base.pose(k, X1[k]), r, ground1) - ground_xy(base.pose(k, X0[k]), r, ground)
             for k, r in probe.items()]
    common = np.median([m.mean(0) for m in moved], axis=0)
    return float(max(np.abs(m - common).max() for m in moved))
