"""Thresholds of D from its histogram over the analysed pixels: one function per method in a
table, so a method name is checked in one place (the CLI and the GUI list ``THRESHOLDS``)."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from ..errors import ChangeDetectionError
from .options import IRMAD_SCALE


def otsu_threshold(hist: np.ndarray, edges: np.ndarray) -> float:
    """Otsu's threshold from a histogram (maximum between-class variance)."""
    p = hist.astype(np.float64) / max(hist.sum(), 1)
    centres = 0.5 * (edges[1:] + edges[:-1])
    w0 = np.cumsum(p)
    m = np.cumsum(p * centres)
    mt = m[-1]
    with np.errstate(divide="ignore", invalid="ignore"):
        between = (mt * w0 - m) ** 2 / (w0 * (1 - w0))
    between[~np.isfinite(between)] = 0
    # Empty bins between the modes make a plateau of equal scores: take its middle.
    first = int(np.argmax(between))
    last = first
    while last + 1 < len(between) and between[last + 1] >= between[first] * (1 - 1e-9):
        last += 1
    return float(edges[(first + last) // 2 + 1])


def log_otsu_threshold(hist: np.ndarray, edges: np.ndarray) -> float:
    """Otsu's threshold of log(1 + D): better suited when changes are rare (long-tailed D)."""
    centres = 0.5 * (edges[1:] + edges[:-1])
    log_edges = np.linspace(0, np.log1p(edges[-1]), 513)
    h = np.histogram(np.log1p(centres), bins=log_edges, weights=hist)[0]
    return float(np.expm1(otsu_threshold(h, log_edges)))


def chi2_level(probability: float, bands: int) -> float:
    """The IR-MAD D above which a pixel is changed with ``probability`` (chi-square, one degree
    of freedom per band)."""
    from scipy.stats import chi2

    return float(IRMAD_SCALE * np.sqrt(chi2.ppf(probability, bands)))


def _ksigma(hist, edges, k, **_):
    c = 0.5 * (edges[1:] + edges[:-1])
    p = hist / hist.sum()
    mu = (p * c).sum()
    sd = np.sqrt((p * (c - mu) ** 2).sum())
    return float(mu + k * sd), f"mean+{k:g}sigma"


def _robust(hist, edges, k, **_):
    c = 0.5 * (edges[1:] + edges[:-1])
    cdf = np.cumsum(hist) / hist.sum()
    med = c[np.searchsorted(cdf, 0.5)]
    dev_hist = np.histogram(np.abs(c - med), bins=edges, weights=hist)[0]
    mad = c[np.searchsorted(np.cumsum(dev_hist) / dev_hist.sum(), 0.5)]
    return float(med + k * 1.4826 * mad), f"median+{k:g}·MAD"


def _chi2(hist, edges, probability, bands, method, **_):
    if method != "irmad":
        raise ChangeDetectionError("the chi-square threshold needs the IR-MAD method (--change-method irmad)")
    return chi2_level(probability, bands), f"chi-square p={probability:g}"


THRESHOLDS: dict[str, Callable[..., tuple[float, str]]] = {
    "otsu": lambda hist, edges, **_: (otsu_threshold(hist, edges), "otsu"),
    "otsu-log": lambda hist, edges, **_: (log_otsu_threshold(hist, edges), "otsu on log D"),
    "ksigma": _ksigma,
    "robust": _robust,
    "chi2": _chi2,
}
ALIASES = {"k-sigma": "ksigma", "sigma": "ksigma", "mad": "robust", "log-otsu": "otsu-log", "chi-square": "chi2"}
# "auto": the threshold each method is documented and measured with.
AUTO = {"irmad": "chi2", "difference": "otsu"}


def threshold_name(spec: str, method: str) -> str:
    """The canonical threshold method for a name (aliases, "auto"); an error if unknown."""
    name = ALIASES.get(spec.lower(), spec.lower())
    if name == "auto":
        return AUTO[method]
    if name not in THRESHOLDS:
        raise ChangeDetectionError(f"threshold must be a number, 'auto' or one of {', '.join(THRESHOLDS)}, "
                                   f"not {spec!r}")
    return name


def is_manual(spec: float | str) -> bool:
    """Whether a threshold spec is a number (a value of D) rather than a method's name."""
    if isinstance(spec, bool):
        return False
    try:
        float(spec)
    except (TypeError, ValueError):
        return False
    return True


def resolve(spec: float | str, method: str, hist: np.ndarray, edges: np.ndarray, k_sigma: float,
            probability: float, bands: int) -> tuple[float, str]:
    """The threshold value of D and how it was found."""
    if isinstance(spec, (int, float)) and not isinstance(spec, bool):
        return float(spec), "manual"
    try:
        return float(spec), "manual"
    except ValueError:
        pass
    name = threshold_name(str(spec), method)
    return THRESHOLDS[name](hist, edges, k=k_sigma, probability=probability, bands=bands, method=method)
