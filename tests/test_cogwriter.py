"""The direct COG writer, checked by readers that share none of its code: GDAL through rasterio
(pixels, mask, overviews, CRS, tags), rio-cogeo's validator, and GDAL's own COG validator under
Debian's GDAL when it is installed (the QGIS test's interpreter)."""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

import numpy as np
import pytest
import rasterio
import rasterio.shutil
from rasterio.transform import from_origin
from rio_cogeo.cogeo import cog_validate

from waterway_gui.core.change import rasters
from waterway_gui.core.errors import Cancelled, MosaicError
from waterway_gui.core.ortho import cog
from waterway_gui.core.ortho.cogwriter import DirectCog, write_cog

SYSTEM_PY = os.environ.get("WATERWAY_QGIS_PYTHON", "/usr/bin/python3")


def _image(h: int, w: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Texture with noise (compressible but not trivially) and a ragged coverage."""
    rng = np.random.default_rng(seed)
    yy, xx = np.mgrid[0:h, 0:w]
    rgb = np.stack([(xx // 7) % 256, (yy // 5) % 256, ((xx + yy) // 3) % 256], -1).astype(np.uint8)
    rgb = (rgb + rng.integers(0, 9, rgb.shape)).astype(np.uint8)
    valid = (np.hypot(yy - h / 2, xx - w / 2) < 0.45 * min(h, w) + 20 * np.sin(xx / 37.0)) | (xx < 3)
    rgb[~valid] = 0
    return rgb, valid


def _reference_halve(rgb: np.ndarray, valid: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Each 2 x 2 cell's rounded mean over its valid pixels, in integers (the definition)."""
    h, w, c = rgb.shape
    h2, w2 = -(-h // 2), -(-w // 2)
    r = np.zeros((2 * h2, 2 * w2, c), np.int64)
    v = np.zeros((2 * h2, 2 * w2), np.int64)
    r[:h, :w], v[:h, :w] = rgb, valid
    s = sum(r[dy::2, dx::2] * v[dy::2, dx::2, None] for dy in (0, 1) for dx in (0, 1))
    n = sum(v[dy::2, dx::2] for dy in (0, 1) for dx in (0, 1))[..., None]
    out = np.where(n > 0, (s + n // 2) // np.maximum(n, 1), 0)
    return out.astype(np.uint8), n[..., 0] > 0


def _gdal_validates(path: Path) -> tuple[bool, str]:
    """GDAL's own COG validator (osgeo_utils, every block's leader and trailer checked), run by
    Debian's interpreter; (False, why) when that GDAL is not installed."""
    code = ("import sys\nfrom osgeo_utils.samples import validate_cloud_optimized_geotiff as v\n"
            "e, w, _ = v.validate(sys.argv[1], full_check=True)\nprint('ERRORS', e, 'WARNINGS', w)\n"
            "sys.exit(1 if e or w else 0)\n")
    if not Path(SYSTEM_PY).exists():
        return False, "no system Python"
    probe = subprocess.run([SYSTEM_PY, "-c", "import osgeo_utils.samples.validate_cloud_optimized_geotiff"],
                           capture_output=True)
    if probe.returncode:
        return False, "no osgeo_utils"
    p = subprocess.run([SYSTEM_PY, "-c", code, str(path)], capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stdout + p.stderr
    return True, p.stdout


@pytest.mark.parametrize("bigtiff", [False, True])
def test_direct_cog_reads_back_exactly_and_validates(tmp_path, bigtiff):
    h, w = 1300, 1537   # edge tiles on both sides, odd width
    rgb, valid = _image(h, w)
    spec = cog.dom_spec(acquisition="2026-05-01T10:00:00/2026-05-01T10:20:00")
    path = write_cog(tmp_path / "dom.tif", rgb, valid, "EPSG:32650", from_origin(500000, 3400000, 0.05, 0.05),
                     spec, bigtiff=bigtiff)
    with open(path, "rb") as f:
        assert f.read(4) == (b"II+\x00" if bigtiff else b"II*\x00")
    ok, errors, warnings = cog_validate(str(path), quiet=True)
    assert ok and not errors and not warnings, (errors, warnings)
    gdal_ran, why = _gdal_validates(path)
    with rasterio.open(path) as ds:
        assert ds.tags(ns="IMAGE_STRUCTURE")["LAYOUT"] == "COG"
        assert ds.tags(ns="IMAGE_STRUCTURE")["COMPRESSION"] == "DEFLATE"
        assert ds.crs.to_epsg() == 32650 and ds.transform == from_origin(500000, 3400000, 0.05, 0.05)
        assert ds.descriptions == ("red", "green", "blue")
        assert ds.tags()["ACQUISITION_TIME"] == "2026-05-01T10:00:00/2026-05-01T10:20:00"
        assert ds.tags()["TIFFTAG_SOFTWARE"].startswith("waterway-inspector ")
        assert ds.mask_flag_enums[0] == [rasterio.enums.MaskFlags.per_dataset]
        assert np.array_equal(np.moveaxis(ds.read(), 0, 2), rgb)
        assert np.array_equal(ds.read_masks(1) > 0, valid)
        assert ds.overviews(1) == [2, 4]
        level, level_valid = rgb, valid
        for k, f in enumerate(ds.overviews(1)):
            level, level_valid = _reference_halve(level, level_valid)
            with rasterio.open(path, overview_level=k) as ov:
                assert (ov.height, ov.width) == (-(-h // f), -(-w // f))
                assert np.array_equal(np.moveaxis(ov.read(), 0, 2), level), f
                assert np.array_equal(ov.read_masks(1) > 0, level_valid), f
    print("GDAL validator:", why)


def test_geographic_crs_comes_through_as_gdal_writes_it(tmp_path):
    rgb, valid = _image(600, 700, 1)
    transform = from_origin(117.0, 30.0, 4e-7, 4e-7)
    path = write_cog(tmp_path / "geo.tif", rgb, valid, "EPSG:4490", transform, cog.dom_spec())
    with rasterio.open(path) as ds:
        assert ds.crs.to_epsg() == 4490
        assert ds.transform.almost_equals(transform)
        assert np.array_equal(np.moveaxis(ds.read(), 0, 2), rgb)


def test_blocks_in_any_order_give_the_same_file_content(tmp_path):
    h, w = 1100, 1600
    rgb, valid = _image(h, w, 2)
    spec = cog.dom_spec()
    blocks = [(c, r) for r in range(0, h, 512) for c in range(0, w, 512)]
    outs = []
    for name, order in (("rows", blocks), ("reversed", blocks[::-1])):
        with DirectCog(tmp_path / f"{name}.tif", w, h, 3, "EPSG:32650", from_origin(500000, 3400000, 1, 1), spec) as d:
            for c, r in order:
                d.write(rgb[r:r + 512, c:c + 512], valid[r:r + 512, c:c + 512], c, r)
            outs.append(d.finish())
        assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")], "scratch files left"
    with rasterio.open(outs[0]) as a, rasterio.open(outs[1]) as b:
        assert np.array_equal(a.read(), b.read()) and np.array_equal(a.read_masks(1), b.read_masks(1))
        assert np.array_equal(a.read(out_shape=(3, 275, 400)), b.read(out_shape=(3, 275, 400)))


def test_misplaced_missing_or_cancelled_blocks_leave_no_file(tmp_path):
    rgb, valid = _image(1024, 1024, 3)
    spec = cog.dom_spec()
    target = tmp_path / "x.tif"
    with DirectCog(target, 1024, 1024, 3, "EPSG:32650", from_origin(500000, 3400000, 1, 1), spec) as d:
        with pytest.raises(MosaicError, match="not on the COG's tiles"):
            d.write(rgb[:512, :512], valid[:512, :512], 100, 0)
        with pytest.raises(MosaicError, match="does not end on a tile"):
            d.write(rgb[:300, :512], valid[:300, :512], 0, 0)
        d.write(rgb[:512], valid[:512], 0, 0)
        with pytest.raises(MosaicError, match="1 of 2 rows"):
            d.finish()
    assert list(tmp_path.iterdir()) == []

    def cancel() -> None:
        raise Cancelled()

    with DirectCog(target, 1024, 1024, 3, "EPSG:32650", from_origin(500000, 3400000, 1, 1), spec) as d:
        d.write(rgb, valid, 0, 0)
        with pytest.raises(Cancelled):
            d.finish(cancel)
    assert list(tmp_path.iterdir()) == []


def test_direct_cog_is_no_larger_than_a_tenth_over_gdals_own(tmp_path):
    """The same pixels through GDAL's COG driver (libdeflate at level 1): the direct file holds
    them identically, its overviews are the exact means (GDAL's may round differently), and
    ISA-L's level 1 costs at most a tenth in size."""
    h, w = 1536, 2048
    rgb, valid = _image(h, w, 4)
    spec = cog.dom_spec(overview_count=2)
    transform = from_origin(500000, 3400000, 0.05, 0.05)
    direct = write_cog(tmp_path / "direct.tif", rgb, valid, "EPSG:32650", transform, spec)
    src = tmp_path / "plain.tif"
    prof = dict(driver="GTiff", width=w, height=h, count=3, dtype="uint8", crs="EPSG:32650", transform=transform,
                tiled=True, photometric="RGB")
    with rasterio.Env(GDAL_TIFF_INTERNAL_MASK=True), rasterio.open(src, "w", **prof) as ds:
        ds.write(np.moveaxis(rgb, 2, 0))
        ds.write_mask(valid.astype(np.uint8) * 255)
    gdal = cog.convert(src, tmp_path / "gdal.tif", spec)
    with rasterio.open(direct) as a, rasterio.open(gdal) as b:
        assert np.array_equal(a.read(), b.read()) and np.array_equal(a.read_masks(1), b.read_masks(1))
        sa, sb = a.read(out_shape=(3, h // 2, w // 2)).astype(int), b.read(out_shape=(3, h // 2, w // 2)).astype(int)
        both = (a.read_masks(1, out_shape=(h // 2, w // 2)) > 0) & (b.read_masks(1, out_shape=(h // 2, w // 2)) > 0)
        assert np.abs(sa - sb)[:, both].mean() < 1.0
    assert direct.stat().st_size < 1.1 * gdal.stat().st_size


def _reference_halve_nodata(d: np.ndarray, nodata: float) -> np.ndarray:
    """Each 2 x 2 cell's mean over its values other than ``nodata``, in float64."""
    h, w = d.shape
    h2, w2 = -(-h // 2), -(-w // 2)
    p = np.full((2 * h2, 2 * w2), nodata, np.float64)
    p[:h, :w] = d
    v = p != nodata
    s = sum(np.where(v, p, 0)[dy::2, dx::2] for dy in (0, 1) for dx in (0, 1))
    n = sum(v[dy::2, dx::2].astype(int) for dy in (0, 1) for dx in (0, 1))
    return np.where(n > 0, s / np.maximum(n, 1), nodata)


def _d_raster(h: int, w: int, seed: int) -> np.ndarray:
    """A D-like float32 raster: gamma-distributed magnitudes on a 1/128 grid, nodata (-1) over
    its first 300 rows and on 5 % of the cells at random."""
    rng = np.random.default_rng(seed)
    d = np.round(rng.gamma(2.0, 6.0, (h, w)) * 128) / 128
    d[:300] = -1.0
    d[rng.random((h, w)) < 0.05] = -1.0
    return d.astype(np.float32)


def test_d_overviews_made_from_its_windows_are_what_the_cog_holds(tmp_path):
    """D's average overviews made from its windows (as detect makes them) and handed to GDAL's
    COG copy: every level is the mean of the valid cells of the level below, nodata where none
    is, within LERC's error bound."""
    from waterway_gui.core.ortho.cogwriter import NodataOverviews, halve_nodata
    from waterway_gui.core.runfolder import RunFolder

    h, w, win = 2100, 2500, 1024
    d = _d_raster(h, w, 5)
    assert np.allclose(halve_nodata(d[:301, :777], -1.0), _reference_halve_nodata(d[:301, :777], -1.0), atol=1e-4)
    transform = from_origin(500000, 3400000, 0.05, 0.05)
    src = tmp_path / "d.tif"
    with rasterio.open(src, "w", driver="GTiff", width=w, height=h, count=1, dtype="float32", nodata=-1.0,
                       crs="EPSG:32650", transform=transform, tiled=True) as ds:
        ds.write(d, 1)
    spec = rasters.magnitude_spec(RunFolder(tmp_path), "DN", tags={})
    factors = cog.overview_factors(w, h, spec.overview_count)
    with NodataOverviews(tmp_path / "d_cog.tif", w, h, "EPSG:32650", transform, -1.0, factors) as ov:
        for r in range(0, h, win):
            for c in range(0, w, win):
                ov.add(d[r:r + win, c:c + win], c, r)
        files = ov.finish()
        out = cog.convert(src, tmp_path / "d_cog.tif", spec, overview_files=files)
    assert not [p for p in tmp_path.iterdir() if ".ovr" in p.name], "overview files left"
    ok, errors, warnings = cog_validate(str(out), quiet=True)
    assert ok and not errors, errors
    level = d.astype(np.float64)
    with rasterio.open(out) as ds:
        assert ds.overviews(1) == factors and ds.nodata == -1.0
        assert np.abs(ds.read(1) - d).max() <= rasters.MAGNITUDE_MAX_ERROR
    for k, f in enumerate(factors):
        level = _reference_halve_nodata(level.astype(np.float32), -1.0)
        with rasterio.open(out, overview_level=k) as o:
            got = o.read(1)
        assert got.shape == level.shape
        assert np.array_equal(got == -1.0, level == -1.0), f
        assert np.abs(got - level)[level != -1.0].max() <= rasters.MAGNITUDE_MAX_ERROR + 1e-4, f


def test_d_overviews_halved_in_column_chunks_equal_the_whole_rows(tmp_path, monkeypatch):
    """D's overview levels halved a row of tiles in column chunks (what bounds the memory of a
    wide D, issue 38) are the same pixels as halved whole rows, an odd last column included."""
    from waterway_gui.core.ortho.cogwriter import NodataOverviews, pyramid

    h, w, win = 2100, 5123, 1024
    d = _d_raster(h, w, 7)
    transform = from_origin(500000, 3400000, 0.05, 0.05)
    factors = [2, 4, 8, 16]
    levels = {}
    for cols in (10 ** 9, 512, 1024):
        monkeypatch.setattr(pyramid, "FINISH_COLS", cols)
        with NodataOverviews(tmp_path / f"d{cols}.tif", w, h, "EPSG:32650", transform, -1.0, factors) as ov:
            for r in range(0, h, win):
                for c in range(0, w, win):
                    ov.add(d[r:r + win, c:c + win], c, r)
            levels[cols] = []
            for path in ov.finish():
                with rasterio.open(path) as ds:
                    levels[cols].append(ds.read(1))
    for cols in (512, 1024):
        assert len(levels[cols]) == len(factors)
        for whole, chunked in zip(levels[10 ** 9], levels[cols]):
            assert whole.shape == chunked.shape and np.array_equal(whole, chunked), cols


def test_a_cog_past_the_classic_limit_becomes_a_bigtiff_unless_forced_classic(tmp_path, monkeypatch):
    """The BigTIFF choice from the sizes alone (a classic header packed with offsets past
    4 GiB would overflow): the limit lowered below this file's size stands in for 4 GiB."""
    from waterway_gui.core.ortho.cogwriter import layout

    rgb, valid = _image(1024, 1024, 6)
    monkeypatch.setattr(layout, "_CLASSIC_LIMIT", 10_000)
    auto = write_cog(tmp_path / "auto.tif", rgb, valid, "EPSG:32650", from_origin(500000, 3400000, 1, 1),
                     cog.dom_spec())
    with open(auto, "rb") as f:
        assert f.read(4) == b"II+\x00"
    with rasterio.open(auto) as ds:
        assert np.array_equal(np.moveaxis(ds.read(), 0, 2), rgb)
    with pytest.raises(MosaicError, match="too large for a classic TIFF"):
        write_cog(tmp_path / "classic.tif", rgb, valid, "EPSG:32650", from_origin(500000, 3400000, 1, 1),
                  cog.dom_spec(), bigtiff=False)
    assert not (tmp_path / "classic.tif").exists()
    # Offsets past 4 GiB pack in a BigTIFF header.
    with DirectCog(tmp_path / "big.tif", 1024, 1024, 3, "EPSG:32650", from_origin(500000, 3400000, 1, 1),
                   cog.dom_spec()) as d:
        head = d.layout.ifds(True, 5 * 2 ** 30, [0] * len(d.levels))
        assert head[:4] == b"II+\x00"


def test_blocks_off_the_grid_or_repeated_are_refused(tmp_path):
    rgb, valid = _image(1024, 1024, 7)
    with DirectCog(tmp_path / "x.tif", 1000, 1000, 3, "EPSG:32650", from_origin(500000, 3400000, 1, 1),
                   cog.dom_spec()) as d:
        with pytest.raises(MosaicError, match="not on the COG's tiles"):
            d.write(rgb, valid, 0, 0)   # 1024 px past a 1000 px raster
        d.write(rgb[:512, :512], valid[:512, :512], 0, 0)
        with pytest.raises(MosaicError, match="repeats tiles"):
            d.write(rgb[:512, :512], valid[:512, :512], 0, 0)
        with pytest.raises(MosaicError, match="bytes"):
            d.write(rgb[:512, :512].astype(np.float32), valid[:512, :512], 512, 0)


def test_vrt_overviews_go_to_every_band_and_not_to_a_mask(tmp_path):
    from waterway_gui.core.ortho.cog import _name_overviews

    src = tmp_path / "m.tif"
    prof = dict(driver="GTiff", width=64, height=64, count=3, dtype="uint8", crs="EPSG:32650",
                transform=from_origin(500000, 3400000, 1, 1))
    with rasterio.Env(GDAL_TIFF_INTERNAL_MASK=True), rasterio.open(src, "w", **prof) as ds:
        ds.write(np.ones((3, 64, 64), np.uint8))
        ds.write_mask(np.full((64, 64), 255, np.uint8))
    ovr = tmp_path / "o.tif"
    with rasterio.open(ovr, "w", **{**prof, "width": 32, "height": 32,
                                    "transform": from_origin(500000, 3400000, 2, 2)}) as ds:
        ds.write(np.full((3, 32, 32), 7, np.uint8))
    vrt = tmp_path / "m.vrt"
    rasterio.shutil.copy(str(src), str(vrt), driver="VRT")
    _name_overviews(vrt, [str(ovr)])
    with rasterio.open(vrt) as ds:
        assert ds.overviews(1) == ds.overviews(3) == [2]
        assert (ds.read(2, out_shape=(32, 32)) == 7).all()


def test_raw_scratch_keeps_pixels_crs_and_statistics_through_a_cog_copy(tmp_path, monkeypatch):
    """Detect's raw scratch (D and the state bits): windows written in any order read back
    exactly through GDAL, the CGCS2000 CRS keeps its EPSG code (no ENVI or ESRI round trip),
    the statistics the step sets are the ones numpy computes and survive GDAL's COG copy made
    in a child process, and nothing is left once it is removed."""
    from waterway_gui.core.ortho import overviews

    monkeypatch.setattr(overviews, "IN_PROCESS_MAX_PX", 1)     # the copy in a child, as at full size
    h, w = 700, 1100
    d = np.round(np.random.default_rng(4).gamma(2.0, 6.0, (h, w)).astype(np.float32) * 128) / 128
    d[:40, :300] = -1.0
    transform = from_origin(38_500_000.0, 3_300_000.0, 0.05, 0.05)
    target = tmp_path / "change_magnitude.tif"
    with cog.RawScratch(target, w, h, "float32", "EPSG:4547", transform, -1.0) as raw:
        for r0, c0 in [(512, 1024), (512, 512), (0, 0), (0, 1024), (512, 0), (0, 512)]:
            raw.write(d[r0:r0 + 512, c0:c0 + 512], c0, r0)
        with pytest.raises(ValueError):
            raw.write(d[:10, :10], w - 5, 0)
        raw.close()
        v = d[d >= 0].astype(np.float64)
        raw.set_statistics(v.size, v.sum(), v @ v, v.min(), v.max())
        with rasterio.open(raw.path) as ds:
            assert ds.crs.to_epsg() == 4547 and ds.transform == transform and ds.nodata == -1.0
            assert np.array_equal(ds.read(1), d)
        # As detect makes it: descriptions, units and tags set on a VRT of the raw scratch's VRT.
        spec = cog.CogSpec("average", "lerc", max_error=rasters.MAGNITUDE_MAX_ERROR, predictor=False,
                           descriptions=("change magnitude D",), units=("DN",), tags={"method": "difference"})
        cog.convert(raw.path, target, spec)
        # The copy leaves nothing of its own (VRT, overview files) beside the scratch.
        assert sorted(p.name for p in tmp_path.iterdir()) == sorted(
            [target.name, raw.path.name, raw.path.with_suffix("").name])
    assert [p.name for p in tmp_path.iterdir()] == [target.name]
    with rasterio.open(target) as ds:
        assert ds.crs.to_epsg() == 4547 and ds.tags(ns="IMAGE_STRUCTURE")["LAYOUT"] == "COG"
        assert np.array_equal(ds.read(1), d)
        assert ds.descriptions == ("change magnitude D",) and ds.units == ("DN",) and ds.tags()["method"] == "difference"
        tags = ds.tags(1)
    assert float(tags["STATISTICS_MEAN"]) == pytest.approx(v.mean(), rel=1e-12)
    assert float(tags["STATISTICS_STDDEV"]) == pytest.approx(v.std(), rel=1e-9)
    assert float(tags["STATISTICS_MINIMUM"]) == v.min() and float(tags["STATISTICS_MAXIMUM"]) == v.max()
    assert float(tags["STATISTICS_VALID_PERCENT"]) == pytest.approx(100 * v.size / d.size)


@pytest.mark.parametrize("spec_of", ["mask", "classes"])
def test_a_class_raster_written_directly_is_gdals_cog_of_the_same_pixels(tmp_path, spec_of):
    """The change mask and colour classes, given as row blocks of any height (TileRows) to the
    direct writer: the same pixels, overviews (nearest, as GDAL picks them), colour table,
    nodata and tags as GDAL's COG driver makes of the same pixels, no mask, and valid for
    rio-cogeo and GDAL's own validator."""
    from waterway_gui.core.ortho.cogwriter import TileRows

    h, w = 1400, 1290
    rng = np.random.default_rng(7)
    yy, xx = np.mgrid[0:h, 0:w]
    classes = ((np.hypot(yy - 700, xx - 600) // 90) % 6).astype(np.uint8)
    classes[rng.random((h, w)) < 0.01] = 3
    tags = {"TIFFTAG_SOFTWARE": "waterway-inspector test", "BEFORE_ACQUISITION_TIME": "2026-05-01T10:00:00"}
    if spec_of == "mask":
        data = np.where(classes > 3, rasters.MASK_NODATA, classes % 2).astype(np.uint8)
        spec, nodata = rasters.mask_spec(tags), rasters.MASK_NODATA
    else:
        data = classes
        table = {k: (0, 0, 0, 0) for k in range(256)} | {k: (40 * k, 255 - 40 * k, 60, 255) for k in range(1, 6)}
        spec, nodata = rasters.classes_spec(tags, table), 0
    transform = from_origin(38_500_000.0, 3_300_000.0, 0.05, 0.05)
    direct = tmp_path / "direct.tif"
    with DirectCog(direct, w, h, 1, "EPSG:4547", transform, spec, nodata=nodata) as d:
        rows = TileRows(d)
        for r in range(0, h, 137):
            rows.add(data[r:r + 137])
        rows.finish()
    src = tmp_path / "src.tif"
    with rasterio.open(src, "w", driver="GTiff", width=w, height=h, count=1, dtype="uint8", nodata=nodata,
                       crs="EPSG:4547", transform=transform) as ds:
        ds.write(data, 1)
    gdal = tmp_path / "gdal.tif"
    cog.convert_here(src, gdal, spec)
    ok, errors, warnings = cog_validate(str(direct), quiet=True)
    assert ok and not errors and not warnings, (errors, warnings)
    gdal_ran, why = _gdal_validates(direct)
    assert cog.is_finished(direct, spec)
    with rasterio.open(direct) as a, rasterio.open(gdal) as b:
        assert a.tags(ns="IMAGE_STRUCTURE")["LAYOUT"] == "COG" and a.compression == b.compression
        assert a.nodata == b.nodata == nodata and a.crs == b.crs and a.transform == b.transform
        assert a.mask_flag_enums == b.mask_flag_enums      # nodata, no internal mask
        assert a.colormap(1) == b.colormap(1) and a.descriptions == b.descriptions
        assert a.tags() | {"TIFFTAG_DATETIME": ""} == b.tags() | {"TIFFTAG_DATETIME": ""}
        assert np.array_equal(a.read(1), data) and a.overviews(1) == b.overviews(1) == [2, 4]
        for k, f in enumerate((2, 4)):
            with rasterio.open(direct, overview_level=k) as oa, rasterio.open(gdal, overview_level=k) as ob:
                # Every level is every f-th pixel. GDAL rounds a level's size down and samples it
                # on the stretched grid that gives (1290 px / 322: 4.006 px a pixel at factor
                # 4); the direct writer rounds up, as in its DOMs. At factor 2 the grids agree.
                assert (oa.height, oa.width) == (-(-h // f), -(-w // f)) and (ob.height, ob.width) == (h // f, w // f)
                assert np.array_equal(oa.read(1), data[::f, ::f]), k
                if f == 2:
                    assert np.array_equal(oa.read(1)[:ob.height, :ob.width], ob.read(1))
                assert oa.colormap(1) == a.colormap(1) and oa.nodata == nodata
    # ISA-L against GDAL's libdeflate at the same level 1 (a mask of 128 Mpx: 7.3 against 4.0 MB).
    assert direct.stat().st_size <= 2.0 * gdal.stat().st_size
    assert sorted(p.name for p in tmp_path.iterdir()) == ["direct.tif", "gdal.tif", "src.tif"]
    print("GDAL validator:", why)


def test_raw_scratch_rows_from_a_worker_are_checked(tmp_path):
    """A worker's whole rows land where they belong; rows of another width, dtype or beyond the
    raster are refused, not written at a wrong offset."""
    with cog.RawScratch(tmp_path / "state", 300, 40, "uint8", "EPSG:32650", from_origin(0, 40, 1, 1)) as raw:
        raw.close()
        rows = np.arange(300 * 10, dtype=np.uint8).reshape(10, 300)
        cog.RawScratch.write_rows(raw.path, rows, 30, 300, "uint8")
        for bad, off in ((rows[:, :299], 0), (rows.astype(np.uint16), 0), (rows, 31)):
            with pytest.raises(ValueError):
                cog.RawScratch.write_rows(raw.path, bad, off, 300, "uint8")
        with rasterio.open(raw.path) as ds:
            got = ds.read(1)
    assert np.array_equal(got[30:], rows) and not got[:30].any()
