"""Batch bundle adjustment over ties and POS priors: the gold standard the EKF is compared with.

scipy's ``least_squares`` with a sparse Jacobian (each tie touches two exposures) and a robust
soft-L1 loss on the tie residuals. With a flight-wide POS bias (``bias``, as the EKF's bias
model) the adjustment also solves for one 6-vector ``b``: each exposure's correction has the
prior ``b + noise``, ``b`` its own prior.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import least_squares
from scipy.sparse import lil_matrix

from ..progress import Progress
from ..survey.ground import Ground, GroundPlane
from .errormodel import Prior, Solution, adapt, starting_prior
from .model import PosBase, TieGeometry, sloped, split_prior, tie_residual

SLOPE_SCALE = 10.0   # m/km: the ground slope's step scale in the solver; its prior sigma (100)
# instead left the adjustment creeping along the valley a slope shares with the tilt bias (a
# 12-frame block: 0.24 px from EKF-RTS after 90 evaluations, 0.09 px with this scale, as level)


def adaptive_bundle_adjust(base: PosBase, ties: TieGeometry, ground: Ground, gsd: float, settings,
                           progress: Progress | None = None) -> tuple[np.ndarray, np.ndarray, dict]:
    """The adjustment with the error model estimated from the survey (``settings``:
    ``EkfSettings``): solved, Förstner's variance components at the solution, solved again from
    there until no sigma changes by more than ``settings.adapt_tol`` (errormodel)."""
    s = settings
    assumed = starting_prior(base, (s.bias_pos, s.bias_att), (s.noise_pos, s.noise_att),
                             s.tie_sigma_px, gsd, s.ground_sigma, tilt=s.ground_tilt and isinstance(ground, GroundPlane))

    def solve(prior: Prior, x0: np.ndarray | None, _round: tuple[int, int]) -> Solution:
        X, std, info, x = bundle_adjust(base, ties, ground, prior.tie_sigma, progress, prior=prior, x0=x0)
        n = len(X)
        return Solution(X, x[6 * n:6 * n + 6], x, (std, info), x[6 * n + 6:].copy() if prior.has_slope else None)

    accepted, report = adapt(solve, base, ties, ground, assumed, gsd, s.adapt_rounds if s.adapt else 1,
                             s.adapt_tol, s.robust_scale, diffuse=s.adapt_start == "diffuse")
    best = accepted[-1]
    std, info = best.extra
    info["error_model"] = report
    info["ground"] = sloped(ground, best.slope, assumed.slope_origin)
    return best.X, std, info


def bundle_adjust(base: PosBase, ties: TieGeometry, ground: Ground, tie_sigma_m: float,
                  progress: Progress | None = None, max_nfev: int = 60,
                  bias: tuple[float, float] = (0.0, 0.0), noise: tuple[float, float] = (0.35, 0.35),
                  prior: Prior | None = None, x0: np.ndarray | None = None
                  ) -> tuple[np.ndarray, np.ndarray, dict, np.ndarray]:
    """Corrections (N, 6), their sigmas (N, 6), solver figures and the whole solution vector
    (corrections, then the bias and the ground's slope; a warm start for the next call);
    ``bias``/``noise`` split the POS prior as :func:`split_prior` does (no bias: independent per
    exposure), or ``prior`` gives the model (with a flight-wide bias, and the ground's slope,
    m/km E and N about ``prior.slope_origin``, when it is estimated)."""
    progress = progress or Progress()
    n = len(base.enu)
    with_bias = max(bias) > 0 or prior is not None
    if prior is not None:
        sig_b, sig_n = prior.sig_b, prior.sig_n
    else:
        sig_b, sig_n = split_prior(base.std, bias, noise) if with_bias else (np.zeros(6), base.std)
    nb = 6 if with_bias else 0
    ng = 2 if prior is not None and prior.has_slope else 0
    counts = [t.count for t in ties.pairs]
    n_tie = 2 * sum(counts)
    sparsity = lil_matrix((n_tie + 6 * n + nb + ng, 6 * n + nb + ng), dtype=int)
    row = 0
    for t, c in zip(ties.pairs, counts):
        for k in (t.i, t.j):
            sparsity[row:row + 2 * c, 6 * k:6 * k + 6] = 1
        if ng:
            sparsity[row:row + 2 * c, 6 * n + nb:] = 1
        row += 2 * c
    for k in range(6 * n):
        sparsity[n_tie + k, k] = 1
        if with_bias:
            sparsity[n_tie + k, 6 * n + k % 6] = 1
    for k in range(nb + ng):
        sparsity[n_tie + 6 * n + k, 6 * n + k] = 1
    evals = [0]

    def residuals(v: np.ndarray) -> np.ndarray:
        X = v[:6 * n].reshape(n, 6)
        evals[0] += 1
        if evals[0] % 20 == 0:
            progress.update(min(0.95, evals[0] / (max_nfev * 8.0)), "bundle adjustment")
        on = sloped(ground, v[6 * n + nb:], prior.slope_origin) if ng else ground
        parts = [tie_residual(base, on, ri, rj, t.i, t.j, X[t.i], X[t.j]).ravel() / tie_sigma_m
                 for t, ri, rj in zip(ties.pairs, ties.rays_i, ties.rays_j)]
        b = v[6 * n:6 * n + 6] if with_bias else np.zeros(6)
        parts.append(((X - b) / sig_n).ravel())
        if with_bias:
            parts.append(b / sig_b)
        if ng:
            parts.append(v[6 * n + nb:] / prior.sig_g)
        return np.concatenate(parts)

    x0 = np.zeros(6 * n + nb + ng) if x0 is None else x0
    scale = np.concatenate([sig_n.ravel() if prior is not None else base.std.ravel(), sig_b if with_bias else [],
                            [SLOPE_SCALE] * ng])
    res = least_squares(residuals, x0, jac_sparsity=sparsity, loss="soft_l1", f_scale=3.0,
                        x_scale=scale, max_nfev=max_nfev, method="trf", diff_step=1e-4)
    J = res.jac.toarray() if hasattr(res.jac, "toarray") else res.jac
    try:
        cov = np.linalg.inv(J.T @ J)
        std = np.sqrt(np.clip(np.diag(cov)[:6 * n], 0, None)).reshape(n, 6)
    except np.linalg.LinAlgError:
        std = np.tile(base.std[0], (n, 1))
    progress.update(1.0, "bundle adjustment done")
    return (res.x[:6 * n].reshape(n, 6), std, {"nfev": res.nfev, "cost": float(res.cost), "status": int(res.status)},
            res.x)
