"""The change magnitude D of a pixel, by one of two methods.

``difference`` is the paper's multi-band difference (Yu, Li, Duan, eqs. 9-11): ΔI_i = I2_i − I1_i
per band after a per-band gain/offset normalisation from pseudo-invariant pixels,
D = sqrt(Σ w_i ΔI_i²), in digital numbers (DN).

``irmad`` is the iteratively reweighted multivariate alteration detection of Nielsen (2007,
IEEE TIP 16(2)): canonical correlation analysis finds the linear combinations of the before
and after bands that agree best on unchanged ground, so any affine radiometric difference
between the epochs (season, sun, camera response, white balance) is taken up by the fit; the
differences of those combinations (the MAD variates) are uncorrelated with variances
2(1 − ρ_i), and Z = Σ (MAD_i / σ_i)² is chi-square distributed with one degree of freedom per
band on unchanged pixels (σ_i from the median absolute deviation, see ``robust_variance``). Each iteration weights a pixel by its no-change probability, so the
changes do not bias the fit. D is stored as 10·sqrt(Z) ("tenths of a standard deviation"), on the
same 0-255 scale as the paper's D, so one slider and one colour table serve both.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import ChangeDetectionError
from .options import IRMAD_SCALE

# D is stored on a grid of 1/128 of its unit (DN, or a tenth of a sigma): 50x finer than a DN
# of either DOM, so no threshold can tell the difference, and it makes D compressible (a float's
# low mantissa bits are noise otherwise: 2.4x smaller in LERC, which keeps these values exactly,
# and read 2-3x faster than DEFLATE). A power of two, so the grid is exact in float32.
D_QUANTUM = 1.0 / 128


def quantize(d: np.ndarray) -> np.ndarray:
    """``d`` (float32) rounded to the nearest multiple of :data:`D_QUANTUM`, in place."""
    np.multiply(d, np.float32(1 / D_QUANTUM), out=d)
    np.rint(d, out=d)
    return np.multiply(d, np.float32(D_QUANTUM), out=d)


def fuse_difference(before: np.ndarray, after: np.ndarray, weights) -> np.ndarray:
    """D = sqrt(Σ w_i (I2_i − I1_i)²) over bands (eq. 9-10); weights are normalised to sum 1."""
    w = np.asarray(weights, np.float64)
    if before.shape != after.shape or len(w) != before.shape[0] or np.any(w < 0) or w.sum() <= 0:
        raise ChangeDetectionError(f"bad weights {list(weights)} for {before.shape[0]} bands")
    w = w / w.sum()
    d2 = np.zeros(before.shape[1:], np.float32)
    for i in range(before.shape[0]):
        diff = after[i].astype(np.float32) - before[i].astype(np.float32)
        d2 += np.float32(w[i]) * diff * diff
    return np.sqrt(d2)


def fit_gains(before: np.ndarray, after: np.ndarray, iterations: int = 3) -> np.ndarray:
    """Per-band (gain, offset) mapping ``after`` onto ``before`` from pseudo-invariant pixels.

    ``before``/``after`` are (bands, N) samples of valid pixels. Start from the identity;
    pseudo-invariant pixels are those the current mapping leaves below the Otsu threshold of D
    (unchanged ground); refit a least-squares line per band on them and iterate. The fit is
    rejected (identity kept) if it would change the contrast implausibly.
    """
    from .thresholds import otsu_threshold

    bands = before.shape[0]
    b = before.astype(np.float64)
    a = after.astype(np.float64)
    gains = np.array([[1.0, 0.0]] * bands)
    if b.shape[1] < 100:
        return gains
    edges = np.linspace(0, 256, 1025)
    for _ in range(iterations):
        mapped = gains[:, :1] * a + gains[:, 1:]
        d = np.sqrt(((mapped - b) ** 2).mean(axis=0))
        t = otsu_threshold(np.histogram(d, bins=edges)[0], edges)
        pif = d < min(t, np.percentile(d, 75))
        if pif.sum() < 100:
            break
        new = []
        for k in range(bands):
            A = np.column_stack([a[k, pif], np.ones(pif.sum())])
            new.append(np.linalg.lstsq(A, b[k, pif], rcond=None)[0])
        gains = np.array(new)
    if np.any(gains[:, 0] < 0.5) or np.any(gains[:, 0] > 2.0):
        return np.array([[1.0, 0.0]] * bands)
    return gains


@dataclass
class IrMad:
    """A fitted IR-MAD transform: canonical vectors, means and MAD variances."""

    a: np.ndarray          # (bands, bands) before-epoch canonical vectors, one per column
    b: np.ndarray          # (bands, bands) after-epoch canonical vectors
    mean_before: np.ndarray
    mean_after: np.ndarray
    variance: np.ndarray   # (bands,) robust variance of each MAD variate (2(1 − ρ) for Gaussian noise)
    rho: np.ndarray        # canonical correlations, ascending
    iterations: int

    def z(self, before: np.ndarray, after: np.ndarray) -> np.ndarray:
        """Chi-square statistic Z = Σ (MAD_i/σ_i)² of (bands, ...) arrays."""
        shp = before.shape[1:]
        x = before.reshape(before.shape[0], -1).astype(np.float32) - self.mean_before[:, None].astype(np.float32)
        y = after.reshape(after.shape[0], -1).astype(np.float32) - self.mean_after[:, None].astype(np.float32)
        mad = self.a.T.astype(np.float32) @ x - self.b.T.astype(np.float32) @ y
        return ((mad * mad) / self.variance[:, None].astype(np.float32)).sum(axis=0).reshape(shp)

    def magnitude(self, before: np.ndarray, after: np.ndarray) -> np.ndarray:
        """D = 10·sqrt(Z), the stored change magnitude of the IR-MAD method."""
        return np.float32(IRMAD_SCALE) * np.sqrt(self.z(before, after))

    def summary(self) -> dict:
        return {"rho": [float(r) for r in self.rho], "mad_sigma": [float(s) for s in np.sqrt(self.variance)],
                "iterations": self.iterations}


def robust_variance(mad: np.ndarray) -> np.ndarray:
    """Variance of each MAD variate from its median absolute deviation (× 1.4826).

    The weighted covariance of IR-MAD shrinks the variances below those of the unchanged
    pixels (each pixel is weighted by how well it already fits), and a chi-square test built on
    them flags half of a pure-noise scene; the median absolute deviation is the variance of the
    unchanged majority, unbiased for Gaussian noise and unmoved by up to half the pixels changing.
    """
    med = np.median(mad, axis=1, keepdims=True)
    sigma = 1.4826 * np.median(np.abs(mad - med), axis=1)
    return np.clip(sigma * sigma, 1e-9, None)


def fit_irmad(before: np.ndarray, after: np.ndarray, max_iterations: int = 50, tol: float = 1e-5) -> IrMad:
    """Fit IR-MAD on (bands, N) samples of valid pixels of both epochs (Nielsen 2007)."""
    from scipy.linalg import eigh
    from scipy.stats import chi2

    x = np.asarray(before, np.float64)
    y = np.asarray(after, np.float64)
    n = x.shape[0]
    if x.shape != y.shape or x.shape[1] < 50 * n:
        raise ChangeDetectionError(f"too few valid pixels ({x.shape[1]}) to fit IR-MAD")
    w = np.ones(x.shape[1])
    rho_old = np.zeros(n)
    it = 0
    while it < max_iterations:
        it += 1
        ws = w.sum()
        mx, my = x @ w / ws, y @ w / ws
        xc, yc = x - mx[:, None], y - my[:, None]
        sxx = (xc * w) @ xc.T / ws
        syy = (yc * w) @ yc.T / ws
        sxy = (xc * w) @ yc.T / ws
        # A band constant in one epoch (a flat test patch) makes the covariance singular.
        ridge = 1e-6 * (np.trace(sxx) + np.trace(syy)) / (2 * n) + 1e-9
        sxx += ridge * np.eye(n)
        syy += ridge * np.eye(n)
        syy_inv = np.linalg.inv(syy)
        rho2, a = eigh(sxy @ syy_inv @ sxy.T, sxx)
        rho = np.sqrt(np.clip(rho2, 1e-12, 1.0 - 1e-9))
        b = syy_inv @ sxy.T @ a / rho
        mad = a.T @ xc - b.T @ yc
        var = robust_variance(mad)
        z = (mad * mad / var[:, None]).sum(axis=0)
        w = chi2.sf(z, n)
        if w.sum() < 10 * n:
            raise ChangeDetectionError("IR-MAD found no unchanged ground to fit (the epochs differ everywhere)")
        if np.max(np.abs(rho - rho_old)) < tol:
            break
        rho_old = rho
    return IrMad(a, b, mx, my, var, rho, it)


METHODS = {
    "irmad": "IR-MAD (Nielsen 2007): radiometry-invariant, chi-square change statistic",
    "difference": "multi-band difference (the paper's eqs. 9-11)",
}
