"""Multi-band difference change detection: formula, threshold, synthetic pair, real DSIFN pairs."""

import numpy as np
import pytest
import rasterio
from rasterio.transform import from_origin

from waterway_gui.core.actions import detect
from waterway_gui.core.change import ChangeOptions, fuse_difference, otsu_threshold
from waterway_gui.core.errors import ChangeDetectionError
from waterway_gui.core.progress import Progress


def test_fuse_difference_is_weighted_root_sum_square():
    b = np.zeros((3, 2, 2), np.uint8)
    a = np.zeros((3, 2, 2), np.uint8)
    a[0, 0, 0], a[1, 0, 0], a[2, 0, 0] = 30, 40, 0
    d = fuse_difference(b, a, (1, 1, 1))
    assert d[0, 0] == pytest.approx(np.sqrt((900 + 1600) / 3))
    d = fuse_difference(b, a, (1, 0, 0))
    assert d[0, 0] == pytest.approx(30.0) and d[1, 1] == 0
    with pytest.raises(ChangeDetectionError):
        fuse_difference(b, a, (1, 1))


def test_otsu_separates_two_modes():
    rng = np.random.default_rng(0)
    v = np.concatenate([rng.normal(10, 2, 5000), rng.normal(60, 5, 500)])
    edges = np.linspace(0, 256, 1025)
    t = otsu_threshold(np.histogram(v, bins=edges)[0], edges)
    assert 20 < t < 50


def _write(path, arr, transform, crs="EPSG:32649"):
    with rasterio.open(path, "w", driver="GTiff", width=arr.shape[2], height=arr.shape[1], count=3,
                       dtype="uint8", crs=crs, transform=transform) as ds:
        ds.write(arr)


def test_synthetic_pair_finds_the_changed_square(tmp_path):
    rng = np.random.default_rng(1)
    base = np.clip(rng.normal(120, 25, (3, 400, 400)), 0, 255)
    import cv2

    base = np.stack([cv2.GaussianBlur(b, (0, 0), 2) for b in base]).astype(np.float64)
    after = base * np.array([0.9, 1.0, 1.1])[:, None, None] + 5
    after[:, 100:160, 200:280] = [[[230]], [[60]], [[40]]]
    tr = from_origin(500000, 3300000, 0.1, 0.1)
    _write(tmp_path / "b.tif", base.astype(np.uint8), tr)
    _write(tmp_path / "a.tif", np.clip(after, 0, 255).astype(np.uint8), tr)
    res = detect(tmp_path / "b.tif", tmp_path / "a.tif", tmp_path / "diff",
                         ChangeOptions(method="difference", auto_water=False, coregister=False))
    assert len(res.regions) == 1
    assert res.regions[0].area_m2 == pytest.approx(60 * 80 * 0.01, rel=0.1)
    # IR-MAD on this almost noise-free pair also flags the blurred rim of the square (about 2 px
    # at 0.1 m), which differs from the affine model far beyond the noise.
    res = detect(tmp_path / "b.tif", tmp_path / "a.tif", tmp_path / "out",
                 ChangeOptions(auto_water=False, coregister=False))
    assert len(res.regions) == 1
    assert res.regions[0].area_m2 == pytest.approx(60 * 80 * 0.01, rel=0.3)
    with rasterio.open(tmp_path / "out" / "change_mask.tif") as m:
        mask = m.read(1)
    assert mask[130, 240] == 1 and mask[300, 50] == 0
    assert (tmp_path / "out" / "changes.geojson").exists()


def test_after_dom_in_another_crs_is_reprojected_onto_the_before_grid(tmp_path):
    """Two valid DOMs in different CRSs (UTM 49N and geographic WGS 84): the after DOM is warped
    onto the before DOM's grid, and the changed square is found where it is, with its area."""
    import cv2
    from rasterio.warp import Resampling, calculate_default_transform, reproject

    rng = np.random.default_rng(2)
    base = np.stack([cv2.GaussianBlur(b, (0, 0), 3) for b in rng.normal(120, 40, (3, 400, 400))])
    base = np.clip(base, 0, 255).astype(np.uint8)
    after = base.copy()
    after[:, 100:160, 200:280] = [[[230]], [[60]], [[40]]]
    tr = from_origin(500000, 3300000, 0.1, 0.1)
    _write(tmp_path / "b.tif", base, tr)
    bounds = rasterio.transform.array_bounds(400, 400, tr)
    dst_tr, w, h = calculate_default_transform("EPSG:32649", "EPSG:4326", 400, 400, *bounds)
    geo = np.zeros((3, h, w), np.uint8)
    reproject(after, geo, src_transform=tr, src_crs="EPSG:32649", dst_transform=dst_tr, dst_crs="EPSG:4326",
              resampling=Resampling.bilinear)
    _write(tmp_path / "a.tif", geo, dst_tr, crs="EPSG:4326")
    res = detect(tmp_path / "b.tif", tmp_path / "a.tif", tmp_path / "o",
                         ChangeOptions(method="difference", auto_water=False, coregister=False,
                                       threshold=40.0))
    big = max(res.regions, key=lambda r: r.area_m2)
    assert big.area_m2 == pytest.approx(60 * 80 * 0.01, rel=0.15)
    assert big.centroid_e == pytest.approx(500000 + 24.0, abs=0.5)
    assert big.centroid_n == pytest.approx(3300000 - 13.0, abs=0.5)


def test_non_overlapping_and_crs_less_rasters(tmp_path):
    arr = np.full((3, 50, 50), 100, np.uint8)
    _write(tmp_path / "b.tif", arr, from_origin(500000, 3300000, 0.1, 0.1))
    _write(tmp_path / "a.tif", arr, from_origin(600000, 3300000, 0.1, 0.1))
    with pytest.raises(ChangeDetectionError, match="do not overlap"):
        detect(tmp_path / "b.tif", tmp_path / "a.tif", tmp_path / "o")
    with rasterio.open(tmp_path / "n.tif", "w", driver="GTiff", width=50, height=50, count=3, dtype="uint8") as ds:
        ds.write(arr)
    with pytest.raises(ChangeDetectionError, match="no CRS"):
        detect(tmp_path / "b.tif", tmp_path / "n.tif", tmp_path / "o")


def test_real_dsifn_pairs_plain_method(real_data):
    """Pooled pixel F1 of the paper's plain method (band differences, RSS, Otsu) on DSIFN."""
    from PIL import Image

    from waterway_gui.core.sim.evaluate import scores

    d = real_data / "change_pairs_dsifn"
    preds, truths = [], []
    edges = np.linspace(0, 256, 1025)
    for p in sorted((d / "A").glob("*.png")):
        a = np.moveaxis(np.asarray(Image.open(p).convert("RGB")), 2, 0)
        b = np.moveaxis(np.asarray(Image.open(d / "B" / p.name).convert("RGB")), 2, 0)
        lab = np.asarray(Image.open(d / "label" / p.name).convert("L")) > 127
        D = fuse_difference(a, b, (1, 1, 1))
        t = otsu_threshold(np.histogram(D, bins=edges)[0], edges)
        preds.append(D > t)
        truths.append(lab)
    s = scores(np.concatenate([x.ravel() for x in preds]), np.concatenate([x.ravel() for x in truths]))
    print(f"DSIFN plain pooled F1 {s['f1']:.3f}")
    assert 0.3 < s["f1"] < 0.55


def test_water_analysed_on_request_finds_a_sand_bar_on_calm_water(tmp_path):
    """``auto_water=False`` (``--no-auto-water``, the pane's "Ignore calm water" unticked)
    analyses surfaces smooth in both epochs: a sand bar laid on calm water is one region of its
    own area. (On the demo the default leaves its 26 000 px sand deposit out as water and the
    switch finds all of it, with false alarms on the water: bench figures in the README.)"""
    import cv2

    from waterway_gui.core.runfolder import RunFolder

    rng = np.random.default_rng(3)
    before = np.array([80.0, 110.0, 95.0])[:, None, None] + rng.normal(0, 0.8, (3, 400, 400))
    before[:, :, :100] = rng.normal(120, 50, (3, 400, 100))
    after = before.copy()
    bar = np.zeros((400, 400), np.uint8)
    cv2.ellipse(bar, (250, 200), (60, 40), 0, 0, 360, 1, -1)
    sand = np.array([190.0, 185.0, 170.0])[:, None, None] + rng.normal(0, 0.8, (3, 400, 400))
    after[:, bar > 0] = sand[:, bar > 0]
    t = from_origin(500000, 3300000, 0.1, 0.1)
    _write(tmp_path / "b.tif", np.clip(before, 0, 255).astype(np.uint8), t)
    _write(tmp_path / "a.tif", np.clip(after, 0, 255).astype(np.uint8), t)
    true_area = float(bar.sum()) * 0.01
    res = detect(tmp_path / "b.tif", tmp_path / "a.tif", tmp_path / "o", ChangeOptions(auto_water=False, coregister=False))
    bars = [r for r in res.regions if abs(r.centroid_e - 500025.0) < 1 and abs(r.centroid_n - 3299980.0) < 1]
    assert len(bars) == 1 and abs(bars[0].area_m2 - true_area) < 0.15 * true_area
    with rasterio.open(RunFolder(tmp_path / "o").change_mask) as m:
        assert (m.read(1)[bar > 0] == 1).mean() > 0.9


def test_progress_only_moves_forward_over_many_row_blocks(tmp_path, monkeypatch):
    """The GUI's bar through a detection and a re-threshold of a pair in 9 row blocks of the
    region passes: never back, ending full on what was found."""
    import cv2

    from waterway_gui.core.actions import rethreshold
    from waterway_gui.core.change import regions

    monkeypatch.setattr(regions, "STRIP_PIXELS", 1000)      # 128-row blocks
    rng = np.random.default_rng(4)
    base = np.stack([cv2.GaussianBlur(b, (0, 0), 2) for b in np.clip(rng.normal(120, 25, (3, 1100, 300)), 0, 255)])
    after = base.copy()
    after[:, 500:580, 100:180] = [[[230]], [[60]], [[40]]]
    tr = from_origin(500000, 3300000, 0.1, 0.1)
    _write(tmp_path / "b.tif", base.astype(np.uint8), tr)
    _write(tmp_path / "a.tif", after.astype(np.uint8), tr)
    assert len(regions.row_blocks(1100, 300)) == 9
    for run in ("detect", "rethreshold"):
        reported: list = []
        progress = Progress(lambda step, f, m, into=reported: into.append((f, m)), min_interval_s=0.0)
        if run == "detect":
            res = detect(tmp_path / "b.tif", tmp_path / "a.tif", tmp_path / "out",
                         ChangeOptions(method="difference", auto_water=False, coregister=False), progress)
        else:
            res = rethreshold(tmp_path / "out", res.threshold + 1.0, progress=progress)
        fractions = [f for f, _ in reported]
        assert fractions == sorted(fractions), (run, reported)
        assert len(res.regions) == 1 and reported[-1] == (1.0, "1 changed region"), run

