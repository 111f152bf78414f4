"""The threshold of D, each method against its definition on histograms whose answer is known
(the figure the report and run.json give as "threshold 37.25 (otsu)"). Fast and in one process,
so that the mutation bench (bench/mutation.py) runs them for every mutant of thresholds.py."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.stats import chi2

from waterway_gui.core.change.thresholds import (
    chi2_level,
    is_manual,
    log_otsu_threshold,
    otsu_threshold,
    resolve,
    threshold_name,
)
from waterway_gui.core.errors import ChangeDetectionError

EDGES = np.linspace(0.0, 256.0, 257)          # D's histogram: one bin per DN
CENTRES = 0.5 * (EDGES[1:] + EDGES[:-1])


def _hist(*modes: tuple[float, float, float], seed: int = 0) -> np.ndarray:
    """Histogram of D with Gaussian modes (mean, sd, count)."""
    rng = np.random.default_rng(seed)
    d = np.concatenate([rng.normal(m, s, int(n)) for m, s, n in modes])
    return np.histogram(np.clip(d, 0, 255.99), bins=EDGES)[0]


def _otsu_by_definition(hist: np.ndarray, edges: np.ndarray) -> tuple[float, float]:
    """The cut (an edge) maximising w0 w1 (mu0 - mu1)^2, tried one by one; the range of
    equally good cuts (empty bins between the modes)."""
    c = 0.5 * (edges[1:] + edges[:-1])
    scores = []
    for k in range(1, len(hist)):
        a, b = hist[:k], hist[k:]
        if a.sum() == 0 or b.sum() == 0:
            scores.append(0.0)
            continue
        w0, w1 = a.sum() / hist.sum(), b.sum() / hist.sum()
        scores.append(w0 * w1 * ((a * c[:k]).sum() / a.sum() - (b * c[k:]).sum() / b.sum()) ** 2)
    scores = np.array(scores)
    best = np.nonzero(scores >= scores.max() * (1 - 1e-9))[0] + 1
    return float(edges[best.min()]), float(edges[best.max()])


@pytest.mark.parametrize("modes", [
    [(20, 5, 50_000), (120, 15, 5_000)],
    [(40, 10, 30_000), (90, 10, 30_000)],
    [(10, 3, 80_000), (60, 20, 2_000), (200, 10, 1_000)],
])
def test_otsu_is_the_cut_of_largest_between_class_variance(modes):
    hist = _hist(*modes)
    lo, hi = _otsu_by_definition(hist, EDGES)
    t = otsu_threshold(hist, EDGES)
    assert lo - 1e-9 <= t <= hi + 1e-9
    assert modes[0][0] < t < max(m[0] for m in modes)


def test_otsu_takes_the_middle_of_the_empty_bins_between_two_modes():
    hist = np.zeros(256, int)
    hist[10], hist[90] = 1000, 1000
    assert _otsu_by_definition(hist, EDGES) == (11.0, 90.0)
    assert otsu_threshold(hist, EDGES) == 50.0       # edges 11 .. 90: the middle one
    hist[90] = 3000                                  # an unequal pair: the same plateau
    assert otsu_threshold(hist, EDGES) == 50.0
    assert otsu_threshold(np.zeros(256, int), EDGES) == 128.0     # no data: all one plateau, its middle


def test_otsu_plateau_reaching_the_top_bin():
    hist = np.zeros(256, int)
    hist[10], hist[255] = 1000, 1000
    assert _otsu_by_definition(hist, EDGES) == (11.0, 255.0)
    assert otsu_threshold(hist, EDGES) == 133.0


def test_thresholds_of_ordinary_histograms_warn_of_nothing():
    """A division by an empty class is expected at the ends: no RuntimeWarning in the run's log."""
    import warnings

    hist = _hist((20, 5, 50_000), (120, 15, 5_000))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        otsu_threshold(hist, EDGES)
        log_otsu_threshold(hist, EDGES)


def test_otsu_of_a_single_mode_at_the_top_of_the_range():
    hist = np.zeros(256, int)
    hist[250:] = 10
    hist[0] = 1
    assert 0.0 < otsu_threshold(hist, EDGES) <= 251.0


def test_log_otsu_cuts_in_the_middle_in_log_d():
    """Two spikes at D = 3 and 150 with nothing between: the cut is the middle of the empty
    range in log(1 + D) (to the log histogram's bin of log1p(256) / 512)."""
    hist = np.zeros(256, int)
    hist[3], hist[150] = 100_000, 500
    t = log_otsu_threshold(hist, EDGES)
    lo, hi = np.log1p(CENTRES[3]), np.log1p(CENTRES[150])
    assert np.log1p(t) == pytest.approx((lo + hi) / 2, abs=2 * np.log1p(256.0) / 512)
    # D's whole range is in the log histogram: the lowest and the highest bins too
    for low, high in ((0, 40), (2, 255)):
        hist = np.zeros(256, int)
        hist[low], hist[high] = 10_000, 10_000
        t = np.log1p(log_otsu_threshold(hist, EDGES))
        assert t == pytest.approx((np.log1p(CENTRES[low]) + np.log1p(CENTRES[high])) / 2,
                                  abs=2 * np.log1p(256.0) / 512)
    # a long-tailed background: plain Otsu cuts into the tail, the log cut lies above it
    hist = _hist((4, 2, 200_000), (60, 30, 20_000), (180, 8, 600), seed=2)
    assert log_otsu_threshold(hist, EDGES) != otsu_threshold(hist, EDGES)


@pytest.mark.parametrize("probability,bands", [(0.99, 3), (0.999, 3), (0.95, 1), (0.999, 4)])
def test_chi2_level_leaves_one_minus_p_of_pure_noise_above_it(probability, bands):
    z = (np.random.default_rng(1).normal(size=(400_000, bands)) ** 2).sum(axis=1)
    level = chi2_level(probability, bands)
    assert level == pytest.approx(10.0 * np.sqrt(chi2.ppf(probability, bands)))
    assert np.mean(10.0 * np.sqrt(z) > level) == pytest.approx(1 - probability, rel=0.08, abs=2e-4)


def _stats(hist: np.ndarray) -> tuple[float, float, float, float]:
    d = np.repeat(CENTRES, hist)
    med = float(np.median(d))
    return float(d.mean()), float(d.std()), med, float(np.median(np.abs(d - med)))


@pytest.mark.parametrize("k", [2.5, 3.0])
def test_k_sigma_is_mean_plus_k_standard_deviations(k):
    hist = _hist((30, 8, 20_000), (100, 20, 2_000))
    mean, sd, _, _ = _stats(hist)
    t, how = resolve("ksigma", "difference", hist, EDGES, k, 0.999, 3)
    assert t == pytest.approx(mean + k * sd, rel=1e-9) and how == f"mean+{k:g}sigma"
    assert resolve("k-sigma", "difference", hist, EDGES, k, 0.999, 3)[0] == t


@pytest.mark.parametrize("k", [2.5, 4.0])
def test_robust_is_median_plus_k_scaled_mads(k):
    hist = _hist((30, 8, 20_000), (100, 20, 2_000))
    _, _, med, mad = _stats(hist)
    t, how = resolve("robust", "difference", hist, EDGES, k, 0.999, 3)
    assert t == pytest.approx(med + k * 1.4826 * mad, abs=1.0 + k * 1.4826 * 1.0)   # to a bin
    assert how == f"median+{k:g}·MAD"
    assert resolve("MAD", "difference", hist, EDGES, k, 0.999, 3) == (t, how)


def test_chi_square_threshold_is_for_irmad_only():
    hist = _hist((10, 3, 1000))
    t, how = resolve("chi2", "irmad", hist, EDGES, 2.5, 0.999, 3)
    assert t == chi2_level(0.999, 3) and how == "chi-square p=0.999"
    assert resolve("auto", "irmad", hist, EDGES, 2.5, 0.99, 4) == (chi2_level(0.99, 4), "chi-square p=0.99")
    with pytest.raises(ChangeDetectionError) as exc:
        resolve("chi-square", "difference", hist, EDGES, 2.5, 0.999, 3)
    assert str(exc.value) == "the chi-square threshold needs the IR-MAD method (--change-method irmad)"


def test_auto_and_the_names_of_the_methods():
    hist = _hist((20, 5, 50_000), (120, 15, 5_000))
    assert resolve("auto", "difference", hist, EDGES, 2.5, 0.999, 3) == (otsu_threshold(hist, EDGES), "otsu")
    assert resolve("OTSU", "difference", hist, EDGES, 2.5, 0.999, 3) == (otsu_threshold(hist, EDGES), "otsu")
    assert resolve("log-otsu", "difference", hist, EDGES, 2.5, 0.999, 3) == (
        log_otsu_threshold(hist, EDGES), "otsu on log D")
    assert [threshold_name(n, "difference") for n in ("Auto", "sigma", "mad", "otsu-log", "chi-square")] == [
        "otsu", "ksigma", "robust", "otsu-log", "chi2"]
    assert threshold_name("auto", "irmad") == "chi2"
    with pytest.raises(ChangeDetectionError) as exc:
        threshold_name("median", "difference")
    assert str(exc.value) == ("threshold must be a number, 'auto' or one of otsu, otsu-log, ksigma, robust, chi2, "
                              "not 'median'")


@pytest.mark.parametrize("spec,manual", [(25, True), (25.5, True), ("25.5", True), (" 7 ", True), ("1e1", True),
                                         (True, False), (False, False), ("otsu", False), (None, False), ("", False)])
def test_a_number_is_a_manual_threshold(spec, manual):
    assert is_manual(spec) is manual


@pytest.mark.parametrize("spec,value", [(25, 25.0), (12.5, 12.5), ("25.5", 25.5), (" 7 ", 7.0)])
def test_a_number_is_taken_as_it_is(spec, value):
    hist = _hist((20, 5, 1000))
    t, how = resolve(spec, "difference", hist, EDGES, 2.5, 0.999, 3)
    assert (t, how) == (value, "manual") and type(t) is float
