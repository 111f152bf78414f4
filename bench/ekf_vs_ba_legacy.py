"""The EKF-RTS refinement as it was before issue #16 (per-frame state, partners fixed with their
covariance in R, repeated sweeps), kept verbatim so that ``bench/ekf_vs_ba.py --old`` can show
its row beside the current filter. Not used by the application.

Original description:

POS refinement by an Extended Kalman Filter over the exposures in time order, with RTS smoothing.

State (12): the correction ``c_k`` of the current exposure (dE, dN, dU, dyaw, dpitch, droll) and
the systematic POS error ``b_k`` (GNSS bias, attitude/boresight bias), a first-order Gauss–Markov
process. Time prediction (paper eq. 7): ``b_k = φ b_{k-1} + w_b``, ``c_k = b_k + n_k`` where
``φ = exp(-Δt/τ)`` and ``n_k`` is the per-exposure POS noise (the POS observation: the recorded
POS equals the truth up to bias and noise). Update (eq. 8): each tie pair between exposure k and
an already refined exposure j says both frames put a feature on the same ground point; the
partner's uncertainty enters R. Innovations are gated by chi-square on the NIS. A
Rauch–Tung–Striebel pass then carries later information back to earlier exposures.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from filterpy.kalman import ExtendedKalmanFilter
from scipy.stats import chi2

from waterway_gui.core.progress import Progress
from waterway_gui.core.refine.model import PosBase, TieGeometry, ground_xy

GROSS = 25.0  # a pair whose NIS exceeds this many times its gate is a wrong match set


@dataclass
class EkfSettings:
    """Noise model of the filter (1 sigma)."""

    bias_pos: float = 1.5          # m, GNSS bias
    bias_att: float = 1.5          # deg, attitude/boresight bias
    noise_pos: float = 0.35        # m, per-exposure GNSS noise
    noise_att: float = 0.35        # deg, per-exposure attitude noise
    tau_s: float = 900.0           # s, correlation time of the bias
    tie_sigma_px: float = 0.5
    gate: float = 0.999            # chi-square gate probability
    sweeps: int = 16               # at most this many forward passes (later ones also use ties
    min_sweeps: int = 4            # to later frames); at least min_sweeps, then until converged:
    converged_px: float = 0.1      # no footprint moved more than this (px) relative to the flight
    iterations: int = 3            # iterated-EKF relinearisations per update
    max_ties_per_pair: int = 40    # ties per pair used by the filter (spread at random)


@dataclass
class ExposureResidual:
    """Per-exposure figures of the filter, for the residual table and the GUI."""

    innovation_px: float = float("nan")
    nis: float = float("nan")
    nis_bound: float = float("nan")
    ties_used: int = 0
    ties_rejected: int = 0


def _jacobian(base: PosBase, k: int, c: np.ndarray, rays: np.ndarray, ground, eps: np.ndarray) -> np.ndarray:
    """d(ground xy)/d(c) by central differences, shape (2n, 6)."""
    cols = []
    for m in range(6):
        d = np.zeros(6)
        d[m] = eps[m]
        gp = ground_xy(base.pose(k, c + d), rays, ground)
        gm = ground_xy(base.pose(k, c - d), rays, ground)
        cols.append(((gp - gm) / (2 * eps[m])).ravel())
    return np.stack(cols, axis=1)


def ekf_refine(base: PosBase, ties: TieGeometry, ground, gsd: float, times: np.ndarray,
               settings: EkfSettings | None = None, smooth: bool = True,
               progress: Progress | None = None, stats: dict | None = None
               ) -> tuple[np.ndarray, np.ndarray, list[ExposureResidual]]:
    """Corrections (N, 6), sigmas (N, 6) and per-exposure residuals; ``stats``, if given, gets
    the number of sweeps run and how far (px) the footprints moved in each."""
    s = settings or EkfSettings()
    progress = progress or Progress()
    n = len(base.enu)
    # Per-exposure POS accuracy (RTK flags, assumed attitudes) splits into a systematic part
    # (no larger than the exposure's own sigma) and a per-exposure noise part.
    std = base.std
    sig_b_k = np.minimum(np.array([s.bias_pos] * 3 + [s.bias_att] * 3), std)
    sig_n_k = np.maximum(np.minimum(np.array([s.noise_pos] * 3 + [s.noise_att] * 3), std),
                         np.sqrt(np.clip(std ** 2 - sig_b_k ** 2, 0, None)))
    sig_b = np.median(sig_b_k, axis=0)
    eps = np.array([0.01] * 3 + [0.01] * 3)
    tie_sigma = s.tie_sigma_px * gsd
    by_frame: dict[int, list[tuple[int, np.ndarray, np.ndarray]]] = {k: [] for k in range(n)}
    for t, ri, rj in zip(ties.pairs, ties.rays_i, ties.rays_j):
        by_frame[t.i].append((t.j, ri, rj))
        by_frame[t.j].append((t.i, rj, ri))
    X = np.zeros((n, 6))
    Pc = np.array([np.diag(sig_b ** 2 + sig_n_k[k] ** 2) for k in range(n)])
    done = np.zeros(n, bool)
    residuals = [ExposureResidual() for _ in range(n)]
    probe = {k: np.vstack([r[:4] for _, r, _ in by_frame[k]]) for k in range(n) if by_frame[k]}
    moves: list[float] = []
    for sweep in range(max(1, s.sweeps)):
        X_before = X.copy()
        ekf = ExtendedKalmanFilter(dim_x=12, dim_z=2)
        ekf.x = np.zeros(12)
        ekf.P = np.diag(np.concatenate([sig_b ** 2 + sig_n_k[0] ** 2, sig_b ** 2]))
        hist = []
        for k in range(n):
            progress.update((sweep + k / n) / max(1, s.sweeps), f"EKF sweep {sweep + 1}, exposure {k + 1}/{n}")
            dt = float(times[k] - times[k - 1]) if k else 0.0
            phi = np.exp(-max(dt, 0.0) / s.tau_s)
            F = np.zeros((12, 12))
            F[:6, 6:] = phi * np.eye(6)
            F[6:, 6:] = phi * np.eye(6)
            qb = np.diag(sig_b ** 2 * (1 - phi ** 2))
            Q = np.zeros((12, 12))
            Q[:6, :6] = qb + np.diag(sig_n_k[k] ** 2)
            Q[:6, 6:] = Q[6:, :6] = qb
            Q[6:, 6:] = qb
            if k == 0:
                F, Q = np.eye(12), np.zeros((12, 12))
            ekf.F, ekf.Q = F, Q
            ekf.predict()
            x_prior, P_prior = ekf.x.copy(), ekf.P.copy()
            partners = [(j, rk, rj) for j, rk, rj in by_frame[k] if done[j] or sweep > 0]
            residuals[k] = _update(ekf, base, k, partners, X, Pc, ground, tie_sigma, eps, s.gate, gsd, s)
            hist.append((x_prior, P_prior, ekf.x.copy(), ekf.P.copy(), F))
            X[k], Pc[k] = ekf.x[:6], ekf.P[:6, :6]
            done[k] = True
        if smooth:
            xs, Ps = _rts(hist)
            X, Pc = xs[:, :6].copy(), Ps[:, :6, :6].copy()
        moves.append(_relative_move(base, X_before, X, probe, ground) / gsd)
        if sweep + 1 >= s.min_sweeps and moves[-1] < s.converged_px:
            break
    if stats is not None:
        stats.update(sweeps=len(moves), moved_px=moves)
    std = np.sqrt(np.clip(np.diagonal(Pc, axis1=1, axis2=2), 0, None))
    progress.update(1.0, "EKF done")
    return X, std, residuals


def _relative_move(base: PosBase, X0: np.ndarray, X1: np.ndarray, probe: dict, ground) -> float:
    """Largest movement (m) of a frame's tie points on the ground between two estimates, after
    removing the movement common to the whole flight: the flight as a whole drifts slowly towards
    its POS-weighted position sweep after sweep, which no seam sees; what frames do to each other
    is what the sweeps are for."""
    if not probe:
        return 0.0
    moved = [ground_xy(base.pose(k, X1[k]), r, ground) - ground_xy(base.pose(k, X0[k]), r, ground)
             for k, r in probe.items()]
    common = np.median([m.mean(0) for m in moved], axis=0)
    return float(max(np.abs(m - common).max() for m in moved))


def _update(ekf, base, k, partners, X, Pc, ground, tie_sigma, eps, gate, gsd, settings) -> ExposureResidual:
    """Iterated EKF update of exposure k with its tie pairs, gated pair by pair."""
    res = ExposureResidual()
    if not partners:
        return res
    x_prior = ekf.x.copy()
    rng = np.random.default_rng(k)
    pairs = []
    for j, rk, rj in partners:
        gj = ground_xy(base.pose(j, X[j]), rj, ground)
        gk = ground_xy(base.pose(k, x_prior[:6]), rk, ground)
        r = gj - gk
        # Robust pre-gate: the POS error moves all ties of a pair together; outliers do not.
        med = np.median(r, axis=0)
        dev = np.hypot(*(r - med).T)
        ok = dev < max(4.0 * np.median(dev) * 1.4826, 3 * tie_sigma)
        res.ties_rejected += int((~ok).sum())
        idx = np.nonzero(ok)[0]
        if len(idx) < 4:
            res.ties_rejected += len(idx)
            continue
        n_ok = len(idx)
        if n_ok > settings.max_ties_per_pair:
            idx = np.sort(rng.choice(idx, settings.max_ties_per_pair, replace=False))
        Jj = _jacobian(base, j, X[j], rj[idx], ground, eps)
        # What no pose change can explain (relief off the ground model, trees, buildings) shows
        # as scatter about an affine fit between the two ground projections: it joins the tie
        # noise, so real scenes are down-weighted instead of rejected.
        A = np.column_stack([gk[idx], np.ones(len(idx))])
        fit_res = gj[idx] - A @ np.linalg.lstsq(A, gj[idx], rcond=None)[0]
        model = 1.4826 * float(np.median(np.abs(fit_res)))
        # The ties used stand for all n_ok ties of the pair: their independent matching noise is
        # scaled down so the pair carries the information of all of them (the systematic scatter
        # of the scene is not: it does not average out).
        var = tie_sigma ** 2 * len(idx) / n_ok + (model ** 2 if model > 3 * tie_sigma else 0.0)
        # The partner's uncertainty enters R (its estimate is not re-filtered here); later
        # sweeps use the partners' improved estimates.
        R = var * np.eye(2 * len(idx)) + Jj @ Pc[j] @ Jj.T
        pairs.append((rk[idx], gj[idx].ravel(), R))
    if not pairs:
        return res

    sizes = [2 * len(p[0]) for p in pairs]
    rays_all = np.vstack([p[0] for p in pairs])

    def linearise(x):
        # One evaluation of the frame's geometry for all its pairs at once.
        h = ground_xy(base.pose(k, x[:6]), rays_all, ground).ravel()
        H = np.zeros((len(h), 12))
        H[:, :6] = _jacobian(base, k, x[:6], rays_all, ground, eps)
        cuts = np.cumsum(sizes)[:-1]
        return np.split(h, cuts), np.split(H, cuts)

    # Chi-square gate per pair at the prior: a pair that contradicts the POS beyond any
    # plausible error (a wrong match set) is left out rather than bending the pose.
    hs, Hs = linearise(x_prior)
    keep = []
    for m, ((rk, z, R), h, H) in enumerate(zip(pairs, hs, Hs)):
        y = z - h
        S = H @ ekf.P @ H.T + R
        nis = float(y @ np.linalg.solve(S, y))
        bound = chi2.ppf(gate, len(y))
        if nis <= bound:
            keep.append(True)
        elif nis <= GROSS * bound:
            # Beyond the gate but not absurd: keep the pair with its noise inflated until it
            # sits on the gate (a robust, Huber-like update) instead of losing its information.
            pairs[m] = (rk, z, R * (nis / bound))
            keep.append(True)
        else:
            keep.append(False)
            res.ties_rejected += len(rk)
    if not any(keep):
        return res
    pairs = [p for p, kk in zip(pairs, keep) if kk]
    hs = [h for h, kk in zip(hs, keep) if kk]
    Hs = [H for H, kk in zip(Hs, keep) if kk]
    sizes = [2 * len(p[0]) for p in pairs]
    rays_all = np.vstack([p[0] for p in pairs])
    z = np.concatenate([p[1] for p in pairs])
    # R is block-diagonal (one block per pair): whiten block by block, so no large matrix is
    # ever inverted; the update then works in the 12-dimensional information form.
    chol = [np.linalg.cholesky(p[2]) for p in pairs]
    cuts = np.cumsum([2 * len(p[0]) for p in pairs])[:-1]

    def whiten(v):
        parts = np.split(v, cuts) if v.ndim == 1 else np.split(v, cuts, axis=0)
        return np.concatenate([np.linalg.solve(L, part) for L, part in zip(chol, parts)])

    h0, H0 = np.concatenate(hs), np.vstack(Hs)
    y0 = z - h0
    wy, wH = whiten(y0), whiten(H0)
    P_inv = np.linalg.inv(ekf.P)
    info = P_inv + wH.T @ wH
    # NIS by Woodbury: y' S^-1 y with S = H P H' + R.
    nis = float(wy @ wy - wy @ wH @ np.linalg.solve(info, wH.T @ wy))
    res.innovation_px = float(np.sqrt(np.mean(y0.reshape(-1, 2) ** 2) * 2) / gsd)
    res.nis, res.nis_bound = nis / len(y0), float(chi2.ppf(gate, len(y0))) / len(y0)
    res.ties_used = len(y0) // 2
    # Iterated EKF: relinearise the observation at the updated estimate (Gauss-Newton on the
    # posterior), which matters when the raw POS error makes h(x) visibly non-linear.
    x_i, h_i, H_i = x_prior, h0, H0
    for _ in range(max(0, settings.iterations - 1)):
        wH = whiten(H_i)
        wr = whiten(z - h_i - H_i @ (x_prior - x_i))
        x_i = x_prior + np.linalg.solve(P_inv + wH.T @ wH, wH.T @ wr)
        hs, Hs = linearise(x_i)
        h_i, H_i = np.concatenate(hs), np.vstack(Hs)
    # Compress the whitened, linearised observation to six equations (QR on the pose columns)
    # and hand it to filterpy's update: same posterior, small matrices.
    wH = whiten(H_i)[:, :6]
    wz = whiten(z - h_i + H_i @ x_i)
    q, r6 = np.linalg.qr(wH)
    Hc = np.zeros((6, 12))
    Hc[:, :6] = r6
    zc = q.T @ wz
    ekf.update(zc, lambda x: Hc, lambda x: Hc @ x, R=np.eye(6))
    return res


def _block_diag(blocks: list[np.ndarray]) -> np.ndarray:
    size = sum(b.shape[0] for b in blocks)
    out = np.zeros((size, size))
    o = 0
    for b in blocks:
        out[o:o + b.shape[0], o:o + b.shape[0]] = b
        o += b.shape[0]
    return out


def _rts(hist) -> tuple[np.ndarray, np.ndarray]:
    """Rauch–Tung–Striebel smoother over stored priors, posteriors and transition matrices."""
    n = len(hist)
    xs = np.array([h[2] for h in hist])
    Ps = np.array([h[3] for h in hist])
    for k in range(n - 2, -1, -1):
        x_prior_next, P_prior_next, _, _, F_next = hist[k + 1]
        C = Ps[k] @ F_next.T @ np.linalg.pinv(P_prior_next)
        xs[k] = xs[k] + C @ (xs[k + 1] - x_prior_next)
        Ps[k] = Ps[k] + C @ (Ps[k + 1] - P_prior_next) @ C.T
    return xs, Ps
