"""Change methods against independent figures: IR-MAD's canonical correlations against an SVD of
the whitened cross-covariance, its chi-square statistic against the chi-square law on
unchanged pixels, invariance to a radiometric change between epochs, hysteresis regions ordered
by significance, and the real DSIFN pairs against the paper's plain method."""

from __future__ import annotations

import csv

import cv2
import numpy as np
import pytest
import rasterio
from rasterio.transform import from_origin
from scipy.stats import chi2

from waterway_gui.core.actions import detect, rethreshold
from waterway_gui.core.change import ChangeOptions, fit_irmad
from waterway_gui.core.change.thresholds import chi2_level
from waterway_gui.core.errors import ChangeDetectionError
from waterway_gui.core.runfolder import RunFolder
from waterway_gui.core.sim.evaluate import scores

PLAIN = dict(method="difference", threshold="otsu", normalize=False, smooth_sigma_px=0, morph_radius_px=0,
             close_radius_px=0, min_area_m2=0, merge_m=0, hysteresis=1.0, coregister=False, auto_water=False, edge_px=0)
FAST = dict(coregister=False, auto_water=False, edge_px=0)


def _write(path, arr, gsd=0.5):
    with rasterio.open(path, "w", driver="GTiff", width=arr.shape[2], height=arr.shape[1], count=arr.shape[0],
                       dtype="uint8", crs="EPSG:32649", transform=from_origin(500000, 3300000, gsd, gsd)) as ds:
        ds.write(arr)


def _texture(rng, h=256, w=256):
    """A textured RGB scene with correlated bands (like land cover), values well inside 0-255."""
    base = cv2.GaussianBlur(rng.normal(0, 1, (h, w)).astype(np.float32), (0, 0), 3)
    base = (base - base.mean()) / base.std()
    tint = cv2.GaussianBlur(rng.normal(0, 1, (h, w)).astype(np.float32), (0, 0), 8)
    tint = (tint - tint.mean()) / tint.std()
    return np.stack([110 + 30 * base + 10 * tint, 120 + 28 * base - 6 * tint, 100 + 25 * base + 4 * tint])


def test_canonical_correlations_match_an_svd_of_the_whitened_cross_covariance():
    rng = np.random.default_rng(0)
    x = rng.normal(size=(3, 20000))
    mix = np.array([[0.9, 0.1, 0.0], [0.2, 0.7, 0.1], [0.0, 0.3, 0.6]])
    y = mix @ x + 0.5 * rng.normal(size=(3, 20000))
    m = fit_irmad(x, y, max_iterations=1)
    xc, yc = x - x.mean(1, keepdims=True), y - y.mean(1, keepdims=True)
    sxx, syy, sxy = xc @ xc.T / x.shape[1], yc @ yc.T / x.shape[1], xc @ yc.T / x.shape[1]

    def inv_sqrt(s):
        w, v = np.linalg.eigh(s)
        return v @ np.diag(w ** -0.5) @ v.T

    sv = np.linalg.svd(inv_sqrt(sxx) @ sxy @ inv_sqrt(syy), compute_uv=False)
    np.testing.assert_allclose(np.sort(m.rho), np.sort(sv), atol=1e-6)
    # The MAD variates are uncorrelated, with variance 2(1 - rho).
    mad = m.a.T @ (x - m.mean_before[:, None]) - m.b.T @ (y - m.mean_after[:, None])
    cov = np.cov(mad)
    np.testing.assert_allclose(np.diag(cov), m.variance, rtol=0.02)
    assert np.max(np.abs(cov - np.diag(np.diag(cov)))) < 0.02 * m.variance.max()


def test_chi_square_statistic_follows_the_law_on_unchanged_pixels():
    """Gaussian noise around an affine radiometric change: Z is chi-square with 3 d.o.f., so the
    p = 0.99 level flags about 1 % of the pixels."""
    rng = np.random.default_rng(1)
    x = rng.normal(100, 20, size=(3, 50000))
    y = 0.8 * x[[1, 0, 2]] + 15 + rng.normal(0, 4, size=x.shape)
    m = fit_irmad(x, y)
    z = m.z(x, y)
    frac = float((z > chi2.ppf(0.99, 3)).mean())
    assert 0.006 < frac < 0.014
    assert abs(np.median(z) - chi2.median(3)) < 0.1
    assert np.isclose(chi2_level(0.99, 3), 10 * np.sqrt(chi2.ppf(0.99, 3)))


def test_irmad_is_blind_to_a_radiometric_change_that_fools_the_plain_difference(tmp_path):
    """After epoch = a strong gain, offset and colour-balance change of the before epoch, plus a
    patch whose colour changed (red and blue swapped, same brightness): IR-MAD finds the patch;
    the paper's plain difference, seeing the radiometric change everywhere, does not."""
    rng = np.random.default_rng(2)
    before = 115 + 0.6 * (_texture(rng) - 115)   # no clipping after the gain below
    after = before.copy()
    after[:, 100:140, 60:110] = after[::-1, 100:140, 60:110] + np.array([40.0, 0, -40.0])[:, None, None]
    after = after * np.array([1.5, 1.3, 0.7])[:, None, None] + np.array([-30.0, 10.0, 40.0])[:, None, None]
    after += rng.normal(0, 2, after.shape)
    truth = np.zeros(before.shape[1:], bool)
    truth[100:140, 60:110] = True
    _write(tmp_path / "b.tif", np.clip(before, 0, 255).astype(np.uint8))
    _write(tmp_path / "a.tif", np.clip(after, 0, 255).astype(np.uint8))
    res = {}
    for name, kw in (("irmad", dict(FAST, method="irmad")), ("plain", PLAIN)):
        detect(tmp_path / "b.tif", tmp_path / "a.tif", tmp_path / name, ChangeOptions(**kw))
        with rasterio.open(RunFolder(tmp_path / name).change_mask) as m:
            res[name] = scores(m.read(1) == 1, truth)
    assert res["irmad"]["f1"] > 0.85, res
    assert res["plain"]["f1"] < 0.5, res


def _two_blobs(tmp_path):
    """One change with a strong core and a weak rim, and one weak-only change."""
    rng = np.random.default_rng(3)
    before = _texture(rng)
    after = before + rng.normal(0, 2, before.shape)
    yy, xx = np.mgrid[:256, :256]
    core = (yy - 70) ** 2 + (xx - 70) ** 2 < 12 ** 2
    rim = ((yy - 70) ** 2 + (xx - 70) ** 2 < 24 ** 2) & ~core
    weak = (yy - 190) ** 2 + (xx - 180) ** 2 < 14 ** 2
    after[:, core] += 80
    after[:, rim] += 22
    after[:, weak] += 22
    _write(tmp_path / "b.tif", np.clip(before, 0, 255).astype(np.uint8))
    _write(tmp_path / "a.tif", np.clip(after, 0, 255).astype(np.uint8))
    return core, rim, weak


def test_hysteresis_grows_a_seeded_change_and_drops_an_unseeded_one(tmp_path):
    core, rim, weak = _two_blobs(tmp_path)
    opts = ChangeOptions(method="difference", threshold=50.0, hysteresis=0.3, **FAST)
    res = detect(tmp_path / "b.tif", tmp_path / "a.tif", tmp_path / "o", opts)
    with rasterio.open(RunFolder(tmp_path / "o").change_mask) as m:
        mask = m.read(1) == 1
    assert mask[core].mean() > 0.95 and mask[rim].mean() > 0.8  # grown from the seed
    assert mask[weak].mean() < 0.05                               # never reaches the seed level
    assert len(res.regions) == 1
    # Without hysteresis at the seed level, only the core is found.
    detect(tmp_path / "b.tif", tmp_path / "a.tif", tmp_path / "p",
                   ChangeOptions(method="difference", threshold=50.0, hysteresis=1.0, **FAST))
    with rasterio.open(RunFolder(tmp_path / "p").change_mask) as m:
        assert (m.read(1) == 1)[rim].mean() < 0.2


def test_regions_are_ranked_by_significance_and_the_rethreshold_keeps_the_method(tmp_path):
    _two_blobs(tmp_path)
    out = tmp_path / "o"
    res = detect(tmp_path / "b.tif", tmp_path / "a.tif", out,
                         ChangeOptions(method="difference", threshold=15.0, hysteresis=1.0, **FAST))
    sig = [r.significance for r in res.regions]
    assert len(sig) == 2 and sig == sorted(sig, reverse=True)
    assert [r.id for r in res.regions] == [1, 2]
    rows = list(csv.DictReader(open(RunFolder(out).changes_csv)))
    assert [float(r["significance"]) for r in rows] == pytest.approx(sig, rel=1e-3)
    r0 = res.regions[0]
    assert r0.significance == pytest.approx(r0.area_m2 * r0.mean_d / 15.0, rel=1e-6)
    with rasterio.open(RunFolder(out).change_magnitude) as m:
        assert m.tags()["method"] == "difference" and m.tags()["unit"] == "DN"
    again = rethreshold(out, 40.0)
    assert again.method == "difference" and len(again.regions) == 1


def test_bad_change_options_are_clear_errors(tmp_path):
    """A value outside its domain is refused by ChangeOptions itself, naming the setting; a
    threshold the method cannot have is the detection's error."""
    from waterway_gui.core.settings import SettingError

    _two_blobs(tmp_path)
    for kw, text in ((dict(method="magic"), "method: change detection method 'magic' is not one of"),
                     (dict(hysteresis=0.0), "hysteresis: must be"), (dict(threshold="median"), "threshold: must be")):
        with pytest.raises(SettingError, match=text):
            ChangeOptions(**{**FAST, **kw})
    with pytest.raises(ChangeDetectionError, match="needs the IR-MAD method"):
        detect(tmp_path / "b.tif", tmp_path / "a.tif", tmp_path / "o",
               ChangeOptions(**{**FAST, "method": "difference", "threshold": "chi2"}))


def test_shadow_option_drops_a_cast_shadow(tmp_path):
    """A shadow moved by the sun (darker, same colour) is a change of brightness only."""
    rng = np.random.default_rng(4)
    before = _texture(rng)
    after = before + rng.normal(0, 2, before.shape)
    yy, xx = np.mgrid[:256, :256]
    shadow = (yy - 128) ** 2 / 40 ** 2 + (xx - 128) ** 2 / 20 ** 2 < 1
    after[:, shadow] *= 0.4
    _write(tmp_path / "b.tif", np.clip(before, 0, 255).astype(np.uint8))
    _write(tmp_path / "a.tif", np.clip(after, 0, 255).astype(np.uint8))
    found = {}
    for flag in (False, True):
        detect(tmp_path / "b.tif", tmp_path / "a.tif", tmp_path / str(flag),
                       ChangeOptions(method="difference", threshold=30.0, ignore_shadows=flag, **FAST))
        with rasterio.open(RunFolder(tmp_path / str(flag)).change_mask) as m:
            found[flag] = float((m.read(1) == 1)[shadow].mean())
    assert found[False] > 0.8 and found[True] < 0.1


def test_real_dsifn_pairs_default_method_beats_the_paper(real_data, tmp_path):
    """Real pairs: the default (normalised difference, hysteresis regions, opening 4 px and
    closing 8 px) scores F1 1.25x the paper's plain method here (bench/change_radiometry.py; 1.31x
    on a survey rendered from these tiles). Regions: the plain method lists 111x the true
    changes, the default 1.4x."""
    from PIL import Image

    d = real_data / "change_pairs_dsifn"
    pairs = sorted((d / "A").glob("*.png"))
    labels = [np.asarray(Image.open(d / "label" / p.name).convert("L")) > 127 for p in pairs]
    ntrue = sum(cv2.connectedComponents(lab.astype(np.uint8), connectivity=8)[0] - 1 for lab in labels)
    for p in pairs:
        _write(tmp_path / f"{p.stem}_a.tif", np.moveaxis(np.asarray(Image.open(p).convert("RGB")), 2, 0))
        _write(tmp_path / f"{p.stem}_b.tif", np.moveaxis(np.asarray(Image.open(d / "B" / p.name).convert("RGB")), 2, 0))
    f1, nreg = {}, {}
    for name, kw in (("default", FAST), ("plain", PLAIN)):
        preds, n = [], 0
        for p in pairs:
            res = detect(tmp_path / f"{p.stem}_a.tif", tmp_path / f"{p.stem}_b.tif", tmp_path / name,
                                 ChangeOptions(**kw))
            n += len(res.regions)
            with rasterio.open(RunFolder(tmp_path / name).change_mask) as m:
                preds.append(m.read(1) == 1)
        f1[name] = scores(np.concatenate([x.ravel() for x in preds]), np.concatenate([x.ravel() for x in labels]))["f1"]
        nreg[name] = n
    print(f"DSIFN F1 default {f1['default']:.3f} vs plain {f1['plain']:.3f}; regions {nreg} vs {ntrue} true")
    assert f1["default"] >= 1.2 * f1["plain"]
    assert ntrue / 2 <= nreg["default"] <= 2 * ntrue
    assert nreg["default"] <= nreg["plain"] / 20
