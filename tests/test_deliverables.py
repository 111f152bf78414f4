"""Deliverables a GIS user opens as they are: every raster a valid Cloud-Optimized GeoTIFF (checked
by rio-cogeo, an independent validator), the DOM lossless, the mask's colour and attribute
tables, world-readable files, RFC 7946 footprints, the inspector's review in every export."""

from __future__ import annotations

import contextlib
import csv
import ctypes
import ctypes.util
import glob
import io
import json
import os
import shutil
import stat
from pathlib import Path

import numpy as np
import pytest
import rasterio
import rasterio.shutil
from rio_cogeo.cogeo import cog_validate
from shapely.geometry import Polygon, shape

from waterway_gui.cli import main
from waterway_gui.core.actions import rethreshold
from waterway_gui.core.change import rasters
from waterway_gui.core.change.methods import D_QUANTUM
from waterway_gui.core.deliver.review import (
    REVIEW_FIELDS,
    ReviewSet,
    region_geometries,
    save_review,
)
from waterway_gui.core.errors import Cancelled, InputError, MosaicError
from waterway_gui.core.ortho import cog
from waterway_gui.core.ortho.cogwriter import DirectCog
from waterway_gui.core.ortho.jobs import run_child_if_requested
from waterway_gui.core.ortho.mosaic import (
    MosaicOptions,
    footprints_in_crs,
    write_footprints,
)
from waterway_gui.core.ortho.overviews import CHILD_FLAG
from waterway_gui.core.progress import Progress
from waterway_gui.core.runfolder import RunFolder

EPSG_OUT = 4490


@pytest.fixture(scope="module")
def run_dir(sim_small, tmp_path_factory):
    """One ``run`` with a geographic output CRS (CGCS2000, EPSG:4490), under umask 022; the DOMs
    as the mosaicker composed them (every block it gave the COG writer) are kept as plain
    GeoTIFFs in ``../tiled``, what the command printed in ``../stdout.txt``."""
    out = tmp_path_factory.mktemp("deliverables") / "run"
    tiled = out.parent / "tiled"
    tiled.mkdir()
    real_write = DirectCog.write
    kept: dict[str, tuple] = {}

    def keep_blocks(self, rgb, valid, col_off, row_off):
        if self.path.name.endswith("_dom.tif"):
            if self.path.name not in kept:
                kept[self.path.name] = (np.zeros((self.height, self.width, self.count), np.uint8),
                                        np.zeros((self.height, self.width), bool))
            h, w = valid.shape
            kept[self.path.name][0][row_off:row_off + h, col_off:col_off + w] = rgb
            kept[self.path.name][1][row_off:row_off + h, col_off:col_off + w] = valid
        return real_write(self, rgb, valid, col_off, row_off)

    old = os.umask(0o022)
    DirectCog.write = keep_blocks
    printed = io.StringIO()
    try:
        with contextlib.redirect_stdout(printed):
            assert main(["run", str(sim_small / "before"), str(sim_small / "after"), "--out", str(out),
                         "--crs", f"EPSG:{EPSG_OUT}", "--threshold", "20", "-q"]) == 0
    finally:
        DirectCog.write = real_write
        os.umask(old)
    for name, (rgb, valid) in kept.items():
        with rasterio.open(out / name) as ref:
            prof = dict(driver="GTiff", width=ref.width, height=ref.height, count=3, dtype="uint8", crs=ref.crs,
                        transform=ref.transform, tiled=True, photometric="RGB")
        with rasterio.Env(GDAL_TIFF_INTERNAL_MASK=True), rasterio.open(tiled / name, "w", **prof) as ds:
            ds.write(np.moveaxis(rgb, 2, 0))
            ds.write_mask(valid.astype(np.uint8) * 255)
    (out.parent / "stdout.txt").write_text(printed.getvalue())
    return out


@pytest.fixture(scope="module")
def dom_pair(run_dir):
    """A DOM as the mosaicker composed it, and the COG it delivered."""
    return run_dir.parent / "tiled" / "before_dom.tif", run_dir / "before_dom.tif"


def _cog_problems(path: Path) -> list[str]:
    """What keeps ``path`` from being a COG a GIS user reads as such (empty: none)."""
    valid, errors, warnings = cog_validate(str(path), quiet=True)
    problems = list(errors) + list(warnings) + ([] if valid else ["not valid"])
    with rasterio.open(path) as ds:
        if max(ds.width, ds.height) > cog.BLOCK and not ds.overviews(1):
            problems.append("no overviews")
    return problems


def _assert_cog(path: Path) -> None:
    problems = _cog_problems(path)
    assert not problems, f"{path.name}: {problems}"


def test_every_raster_of_a_run_is_a_valid_cog(run_dir):
    rasters = sorted(run_dir.glob("*.tif"))
    names = {p.name for p in rasters}
    assert {"before_dom.tif", "after_dom.tif", f"before_dom_epsg{EPSG_OUT}.tif",
            f"change_mask_epsg{EPSG_OUT}.tif", "change_mask.tif"} <= names
    problems = {p.name: _cog_problems(p) for p in rasters}
    assert not any(problems.values()), (f"{ {k: v for k, v in problems.items() if v} } (the detect step must "
                                        "end with deliver.finalize_change_outputs(outdir))")


def test_dom_is_lossless_keeps_its_mask_and_says_what_it_is(dom_pair):
    tiled, dom = dom_pair
    _assert_cog(dom)
    with rasterio.open(tiled) as a, rasterio.open(dom) as b:
        assert np.array_equal(a.read(), b.read())
        assert np.array_equal(a.read_masks(1), b.read_masks(1))
        assert b.mask_flag_enums[0] == [rasterio.enums.MaskFlags.per_dataset]
        assert (b.read_masks(1) == 0).any() and (b.read_masks(1) == 255).any()
        assert b.descriptions == ("red", "green", "blue")
        tags = b.tags()
        assert tags["TIFFTAG_SOFTWARE"].startswith("waterway-inspector ")
        assert tags["ACQUISITION_TIME"].startswith("20")  # the simulator's EXIF times


def test_jpeg_dom_is_a_smaller_cog_in_ycbcr(dom_pair, tmp_path):
    tiled, dom = dom_pair
    jpeg = cog.convert(tiled, tmp_path / "dom_jpeg.tif", cog.dom_spec("jpeg", 85))
    _assert_cog(jpeg)
    with rasterio.open(jpeg) as ds, rasterio.open(dom) as ref:
        assert ds.tags(ns="IMAGE_STRUCTURE")["COMPRESSION"] == "YCbCr JPEG"
        assert np.array_equal(ds.read_masks(1), ref.read_masks(1))
        valid = ref.read_masks(1) > 0
        assert np.abs(ds.read().astype(int) - ref.read().astype(int))[:, valid].mean() < 3.0
    assert jpeg.stat().st_size < dom.stat().st_size / 2
    with pytest.raises(MosaicError, match="compression"):
        cog.dom_spec("webp")
    with pytest.raises(InputError, match="compression: DOM compression 'webp'"):   # MosaicOptions' own check
        MosaicOptions(compression="webp")


def _gdal():
    """GDAL's C library as rasterio ships it (a reader independent of rasterio's API)."""
    shipped = glob.glob(str(Path(rasterio.__file__).parent.parent / "rasterio.libs" / "libgdal*"))
    lib = ctypes.CDLL(shipped[0] if shipped else ctypes.util.find_library("gdal"))
    lib.GDALAllRegister()
    lib.GDALOpen.restype = lib.GDALGetRasterBand.restype = lib.GDALGetDefaultRAT.restype = ctypes.c_void_p
    lib.GDALOpen.argtypes = [ctypes.c_char_p, ctypes.c_int]
    lib.GDALGetRasterBand.argtypes = [ctypes.c_void_p, ctypes.c_int]
    lib.GDALGetDefaultRAT.argtypes = lib.GDALRATGetRowCount.argtypes = [ctypes.c_void_p]
    lib.GDALRATGetValueAsString.argtypes = [ctypes.c_void_p, ctypes.c_int, ctypes.c_int]
    lib.GDALRATGetValueAsString.restype = ctypes.c_char_p
    lib.GDALClose.argtypes = [ctypes.c_void_p]
    return lib


def _rat_classes(path: Path) -> list[str]:
    lib = _gdal()
    ds = lib.GDALOpen(str(path).encode(), 0)
    try:
        rat = lib.GDALGetDefaultRAT(lib.GDALGetRasterBand(ds, 1))
        assert rat, "no raster attribute table"
        return [lib.GDALRATGetValueAsString(rat, r, 1).decode() for r in range(lib.GDALRATGetRowCount(rat))]
    finally:
        lib.GDALClose(ds)


def _scratch(path: Path, data: np.ndarray, valid: np.ndarray | None, **kw) -> Path:
    prof = dict(driver="GTiff", width=data.shape[2], height=data.shape[1], count=data.shape[0], dtype=data.dtype,
                crs="EPSG:32650", transform=rasterio.Affine(0.05, 0, 500000, 0, -0.05, 3400000), tiled=True,
                blockxsize=256, blockysize=256, **cog.SCRATCH, **kw)
    with rasterio.Env(GDAL_TIFF_INTERNAL_MASK=True), rasterio.open(path, "w", **prof) as ds:
        ds.write(data)
        if valid is not None:
            ds.write_mask(valid.astype(np.uint8) * 255)
    return path


def _mean2(a: np.ndarray) -> np.ndarray:
    return a.reshape(a.shape[0], a.shape[1] // 2, 2, a.shape[2] // 2, 2).astype(np.float64).mean(axis=(2, 4))


def test_overviews_built_in_the_scratch_are_the_averages_and_compressed(tmp_path):
    """A scratch raster's overviews built before the COG copy (the fast path): the same levels as
    the driver's own, each pixel the mean of its 2 x 2 source pixels (numpy), masked where its
    source is, compressed like the full resolution; a source that is not scratch is not touched."""
    rng = np.random.default_rng(3)
    h, w = 1536, 2048
    base = _smooth_image(rng, h, w)
    rgb = np.stack([base, 255 - base, base // 2]).astype(np.uint8)
    valid = np.ones((h, w), bool)
    valid[:, :300] = False                     # an even-aligned band outside the coverage
    d = np.rint(base.astype(np.float32) / 3 * 128) / 128
    d[:, :300] = -1.0
    spec_d = rasters.magnitude_spec(RunFolder(tmp_path), "DN", {})
    for data, mask, spec, kw, tol in ((rgb, valid, cog.dom_spec(), {"photometric": "RGB"}, 1.0),
                                      (d[None].astype(np.float32), None, spec_d, {"nodata": -1.0},
                                       rasters.MAGNITUDE_MAX_ERROR + 1e-6)):
        fast = _scratch(tmp_path / "fast.tif", data, mask, **kw)
        plain = _scratch(tmp_path / "plain.tif", data, mask, **kw)
        a = cog.convert(fast, tmp_path / "a.tif", spec, scratch=True)
        b = cog.convert(plain, tmp_path / "b.tif", spec)
        with rasterio.open(plain) as ds:
            assert not ds.overviews(1)          # not scratch: left as it was
        _assert_cog(a)
        with rasterio.open(a) as ra, rasterio.open(b) as rb:
            assert ra.overviews(1) == rb.overviews(1) == [2, 4]
            assert np.array_equal(ra.read(), rb.read())
            assert np.array_equal(ra.read_masks(1), rb.read_masks(1))
        with rasterio.open(a, overview_level=0) as ov:
            assert ov.compression == rasterio.enums.Compression(spec.compress.upper())
            got, m = ov.read().astype(np.float64), ov.read_masks(1)
        inside = np.ones((h // 2, w // 2), bool)
        inside[:, :150] = False
        assert (m[:, :150] == 0).all() and (m[inside] == 255).all()
        assert np.abs(got - _mean2(data))[:, inside].max() <= tol
        assert abs(a.stat().st_size / b.stat().st_size - 1) < 0.05


def _smooth_image(rng: np.random.Generator, h: int, w: int) -> np.ndarray:
    """A smooth 0-255 test image with some texture (no OpenCV)."""
    y, x = np.mgrid[0:h, 0:w]
    img = 127 + 80 * np.sin(x / 37.0) * np.cos(y / 53.0) + rng.normal(0, 12, (h, w))
    return np.clip(img, 0, 255).astype(np.uint8)


def test_change_rasters_carry_colours_classes_and_units(run_dir, tmp_path):
    work = tmp_path / "run"
    shutil.copytree(run_dir, work)
    rasters.finalize_change_rasters(RunFolder(work))  # as the detect step ends (idempotent)
    run = RunFolder(work)
    with rasterio.open(run.change_mask) as ds:
        cmap = ds.colormap(1)
        assert ds.nodata == 255 and cmap[1][:3] == (220, 30, 30) and cmap[0][:3] == (160, 160, 160)
        assert ds.overviews(1)
    assert _rat_classes(run.change_mask) == ["unchanged", "changed"]
    assert _rat_classes(run.in_crs(run.change_mask, EPSG_OUT)) == ["unchanged", "changed"]
    with rasterio.open(run.change_magnitude) as ds:
        unit = ds.tags().get("unit") or "DN"  # the detection method's unit of D, if it says
        assert ds.descriptions == ("change magnitude D",) and ds.units == (unit,) and ds.nodata == -1
        assert "STATISTICS_MAXIMUM" in ds.tags(1)
        # Stored on D's quantum, which LERC (max error half of it) keeps exactly.
        assert ds.compression == rasterio.enums.Compression.lerc
        d = ds.read(1)
        assert (d >= 0).any() and np.array_equal(d, np.rint(d / D_QUANTUM) * D_QUANTUM)
        assert ds.tags()["BEFORE_ACQUISITION_TIME"] < ds.tags()["AFTER_ACQUISITION_TIME"]
    with rasterio.open(run.change_color) as ds:
        # One band of class numbers with its colour table: the legend's colours, 0 transparent.
        assert ds.count == 1 and ds.colorinterp[0] == rasterio.enums.ColorInterp.palette
        table = ds.colormap(1)
        colours = json.loads(run.change_legend.read_text())["colours"]
        assert ds.nodata == 0 and [list(table[k][:3]) for k in range(1, len(colours) + 1)] == colours
        assert set(np.unique(ds.read(1))) <= set(range(len(colours) + 1))
    for p in (run.change_magnitude, run.change_mask, run.change_color):
        _assert_cog(p)


def test_deliverables_are_world_readable_under_umask_022(run_dir):
    private = [p.name for p in run_dir.iterdir() if p.is_file() and not stat.S_IMODE(p.stat().st_mode) & 0o004]
    assert not private, f"not readable by others: {private}"


def test_footprints_are_rfc7946_and_round_trip_within_a_centimetre(run_dir, tmp_path):
    run = RunFolder(run_dir)
    epsg = run.load_run()["crs_epsg"]
    doc = json.loads(run.footprints("before").read_text())
    assert "crs" not in doc and doc["features"]
    for f in doc["features"]:
        ring = np.array(f["geometry"]["coordinates"][0])
        assert (np.abs(ring[:, 0]) <= 180).all() and (np.abs(ring[:, 1]) <= 90).all()
        assert np.array_equal(ring, np.round(ring, 7))
    with rasterio.open(run.dom("before")) as ds:
        dom = Polygon.from_bounds(*ds.bounds)
    rings = footprints_in_crs(run.footprints("before"), epsg)
    assert all(dom.intersects(Polygon(r)) for r in rings.values())
    # Round trip of a known polygon in the working CRS.
    poly = Polygon([(493100.123, 3317400.456), (493180.789, 3317410.012), (493170.345, 3317480.678)])
    write_footprints(tmp_path / "fp.geojson", {"a.jpg": poly}, epsg)
    back = footprints_in_crs(tmp_path / "fp.geojson", epsg)["a.jpg"]
    assert np.abs(back - np.array(poly.exterior.coords)).max() < 0.01
    # A file of an older version (working CRS, named crs member) still reads as it is.
    old = {"type": "FeatureCollection", "crs": {"type": "name", "properties": {"name": f"EPSG:{epsg}"}},
           "features": [{"type": "Feature", "properties": {"image": "a.jpg"},
                         "geometry": {"type": "Polygon", "coordinates": [list(poly.exterior.coords)]}}]}
    (tmp_path / "old.geojson").write_text(json.dumps(old))
    assert np.allclose(footprints_in_crs(tmp_path / "old.geojson", epsg)["a.jpg"], poly.exterior.coords)


def _exports(work: Path) -> tuple[list[dict], list[dict]]:
    feats = [f["properties"] for f in json.loads((work / "changes.geojson").read_text())["features"]]
    with open(work / "changes.csv", newline="") as fh:
        return feats, list(csv.DictReader(fh))


def test_review_fields_in_both_exports_survive_a_rethreshold(run_dir, tmp_path):
    work = tmp_path / "run"
    shutil.copytree(run_dir, work)
    feats, rows = _exports(work)
    columns = list(rows[0])
    assert all(set(REVIEW_FIELDS) <= set(f) for f in feats), "detection writes the fields (null)"
    assert all(f["class"] is None and f["source"] == "detected" for f in feats)
    geoms = region_geometries(work)
    reviews = ReviewSet()
    reviews.set(geoms[1], "erosion", 3, "bank cut back", reviewer="lw")
    reviews.set(geoms[2], "deposition", 1, "new sand bar, 2 m", reviewer="lw")
    save_review(work, reviews)
    feats, rows = _exports(work)
    assert [c for c in rows[0] if c not in REVIEW_FIELDS] == [c for c in columns if c not in REVIEW_FIELDS]
    by_id = {int(r["id"]): r for r in rows}
    assert by_id[1]["class"] == "erosion" and by_id[1]["severity"] == "3" and by_id[1]["reviewer"] == "lw"
    assert by_id[2]["comment"] == "new sand bar, 2 m" and by_id[3]["class"] == "" and by_id[3]["source"] == "detected"
    assert {f["id"]: f["class"] for f in feats}[1] == "erosion"
    assert next(f for f in feats if f["id"] == 3)["severity"] is None
    threshold = RunFolder(work).figures()["threshold"]
    reported = []
    rethreshold(work, threshold + 1.5, progress=Progress(lambda step, f, m: reported.append((step, f)),
                                                         min_interval_s=0.0))
    # The slider's progress only moves forward; the geographic copies report as their own step.
    own = [f for step, f in reported if step != "export"]
    assert own == sorted(own) and own[-1] == 1.0
    assert [f for step, f in reported if step == "export"], "the EPSG:4490 copies were redone"
    feats, rows = _exports(work)
    assert sorted(f["class"] for f in feats if f["class"]) == ["deposition", "erosion"]
    assert sorted(r["class"] for r in rows if r["class"]) == ["deposition", "erosion"]
    assert any(f["reviewed_at"] for f in feats) and all("source" in f for f in feats)
    for p in RunFolder(work).rasters()[2:]:
        _assert_cog(p)  # a re-threshold delivers COGs too


def test_export_writes_the_reviewed_deliverables(run_dir, tmp_path):
    from waterway_gui.cli import main

    work = tmp_path / "run"
    shutil.copytree(run_dir, work)
    geoms = region_geometries(work)
    reviews = ReviewSet()
    reviews.set(geoms[1], "scour", 2, "toe of the revetment")
    save_review(work, reviews)
    (work / "report.pdf").write_bytes(b"%PDF-1.4 stand-in")
    # A raster a run of an older version wrote (tiled, overviews after the data) becomes a COG.
    with rasterio.open(work / "after_dom.tif") as src:
        profile = src.profile
        data = src.read()
    with rasterio.open(work / "after_dom.tif", "w", **profile) as dst:
        dst.write(data)
    dest = tmp_path / "out"
    assert main(["export", str(work), "--to", str(dest)]) == 0
    names = {p.name for p in dest.iterdir()}
    assert {"changes_reviewed.geojson", "changes_reviewed.csv", "report.pdf", "before_dom.tif", "after_dom.tif",
            "change_magnitude.tif", "change_mask.tif", "change_mask.tif.aux.xml", "change_color.tif",
            f"after_dom_epsg{EPSG_OUT}.tif"} <= names
    assert "toe of the revetment" in (dest / "changes_reviewed.csv").read_text()
    # The export's own QGIS project points at the export's files (relative paths), the reviewed regions.
    qgs = (dest / "inspection.qgs").read_text()
    assert "./changes_reviewed.geojson" in qgs and "./before_dom.tif" in qgs and str(work) not in qgs
    assert (dest / "changes_reviewed.qml").exists()
    # The GeoPackage read back with the standard library's sqlite3 (not the OGR that wrote it).
    import sqlite3

    from shapely import wkb as shapely_wkb

    con = sqlite3.connect(dest / "inspection.gpkg")
    contents = dict(con.execute("SELECT table_name, srs_id FROM gpkg_contents WHERE data_type = 'features'"))
    assert set(contents) == {"changes", "before_footprints", "after_footprints", "before_exposures",
                             "after_exposures", "before_flight_path", "after_flight_path"}
    assert set(contents.values()) == {4326}
    rows = list(csv.DictReader((dest / "changes_reviewed.csv").open()))
    cols = [c[1] for c in con.execute("PRAGMA table_info(changes)")]
    assert {"class", "severity", "comment", "reviewer", "source"} <= set(cols)
    got = con.execute("SELECT id, comment, geom FROM changes ORDER BY fid").fetchall()
    assert len(got) == len(rows) and "toe of the revetment" in [g[1] for g in got]

    def from_blob(blob: bytes):
        assert blob[:2] == b"GP"
        envelope = {0: 0, 1: 32, 2: 48, 3: 48, 4: 64}[(blob[3] >> 1) & 7]
        return shapely_wkb.loads(bytes(blob[8 + envelope:]))

    plain = json.loads((dest / "changes_reviewed.geojson").read_text())["features"]
    first = next(f for f in plain if int(f["properties"]["id"]) == int(got[0][0]))
    assert from_blob(got[0][2]).equals_exact(shape(first["geometry"]), 1e-9)
    n_frames = con.execute("SELECT COUNT(*) FROM before_exposures").fetchone()[0]
    assert n_frames == len(list(csv.DictReader((work / "before_pos_refined.csv").open())))
    con.close()
    for p in dest.glob("*.tif"):
        _assert_cog(p)
    with rasterio.open(dest / "after_dom.tif") as ds:
        assert np.array_equal(ds.read(), data)
    assert main(["export", str(work)]) == 0 and (work / "export" / "changes_reviewed.geojson").exists()
    assert [Path(p).name for p in glob.glob(str(dest / ".*"))] == []


@pytest.mark.parametrize("in_child", [True, False], ids=["child-killed", "in-process"])
def test_cancelled_conversion_leaves_the_target_untouched(run_dir, tmp_path, monkeypatch, in_child):
    from waterway_gui.core.ortho import overviews

    monkeypatch.setattr(overviews, "IN_PROCESS_MAX_PX", 0 if in_child else 10**9)
    src = tmp_path / "dom.tif"
    with rasterio.Env(GDAL_TIFF_INTERNAL_MASK=True):
        rasterio.shutil.copy(str(run_dir / "before_dom.tif"), str(src), driver="GTiff", tiled=True)
    before = src.read_bytes()

    def cancel():
        raise Cancelled()

    with pytest.raises(Cancelled):
        cog.convert(src, src, cog.dom_spec(), check=cancel)
    assert src.read_bytes() == before and sorted(p.name for p in tmp_path.iterdir()) == ["dom.tif"]


def test_frozen_child_flag_runs_the_cog_job(run_dir, tmp_path):
    dst = tmp_path / "mask_cog.tif"
    spec = cog.CogSpec("nearest", predictor=False)
    assert run_child_if_requested(["exe", CHILD_FLAG, "cog", str(run_dir / "change_mask.tif"), str(dst),
                                   spec.to_json()])
    _assert_cog(dst)
    assert not run_child_if_requested(["exe", "--help"])


def _block_shifts_cv2(ref_path: Path, mov_path: Path, block: int = 128) -> np.ndarray:
    """|shift| (px) of ``mov`` against ``ref`` per textured block fully covered by both, by
    OpenCV's phase correlation (independent of the project's own registration code); both
    rasters are read on ``ref``'s grid."""
    import cv2
    from rasterio.vrt import WarpedVRT

    with rasterio.open(ref_path) as r, rasterio.open(mov_path) as m, \
            WarpedVRT(m, crs=r.crs, transform=r.transform, width=r.width, height=r.height) as mv:
        a = r.read().mean(axis=0).astype(np.float64)
        b = mv.read().mean(axis=0).astype(np.float64)
        ok = (r.read_masks(1) > 0) & (mv.read_masks(1) > 0)
    win = cv2.createHanningWindow((block, block), cv2.CV_64F)
    out = []
    for y in range(0, a.shape[0] - block, block):
        for x in range(0, a.shape[1] - block, block):
            if not ok[y:y + block, x:x + block].all() or a[y:y + block, x:x + block].std() < 8:
                continue
            (dx, dy), resp = cv2.phaseCorrelate(a[y:y + block, x:x + block], b[y:y + block, x:x + block], win)
            if resp > 0.2:
                out.append(np.hypot(dx, dy))
    return np.array(out)


def test_after_dom_is_delivered_on_the_before_dom(run_dir):
    """Issue 18: the co-registered after DOM shares the before grid and lies on it within 0.5 px
    (the raw after DOM keeps the epochs' offset), is a COG, and is what the GUI and report show."""
    from waterway_gui.core.runfolder import RunFolder

    names = RunFolder(run_dir)
    with rasterio.open(names.dom("before")) as b, rasterio.open(names.after_dom_coreg) as a:
        assert (a.width, a.height, a.transform, a.crs) == (b.width, b.height, b.transform, b.crs)
    _assert_cog(names.after_dom_coreg)
    raw = _block_shifts_cv2(names.dom("before"), names.dom("after"))
    fixed = _block_shifts_cv2(names.dom("before"), names.after_dom_coreg)
    print(f"after DOM against before: raw median {np.median(raw):.2f} px over {len(raw)} blocks, "
          f"co-registered {np.median(fixed):.2f} px over {len(fixed)}")
    assert len(fixed) >= 10 and np.median(fixed) < 0.5
    assert np.median(raw) > 1.0
    assert names.display_dom("after") == names.after_dom_coreg


def test_run_with_cgcs2000_geographic_output(run_dir, tmp_path):
    """--crs EPSG:4490: computed in the GK zone, deliverables reprojected into EPSG:4490, the
    polygons where the projected ones are, the report stating the CRS; a re-threshold updates them."""
    from pypdf import PdfReader

    out = tmp_path / "run"
    shutil.copytree(run_dir, out)
    doc = json.loads((out / "run.json").read_text())
    assert doc["crs_epsg"] == 4547 and doc["output_crs_epsg"] == 4490
    for name in ("before_dom", "after_dom", "change_magnitude", "change_mask", "change_color"):
        with rasterio.open(out / f"{name}_epsg4490.tif") as g, rasterio.open(out / f"{name}.tif") as p:
            assert g.crs.to_epsg() == 4490 and p.crs.to_epsg() == 4547
            lon0, lat0 = g.xy(0, 0)
            assert 113 < lon0 < 115 and 29 < lat0 < 31
    with rasterio.open(out / "change_mask_epsg4490.tif") as g, rasterio.open(out / "change_mask.tif") as p:
        lat = np.radians((g.bounds.bottom + g.bounds.top) / 2)
        px = g.res[0] * 111_320 * np.cos(lat) * g.res[1] * 110_850
        changed_g = (g.read(1) == 1).sum() * px
        changed_p = (p.read(1) == 1).sum() * p.res[0] * p.res[1]
        assert changed_p > 0 and abs(changed_g - changed_p) < 0.1 * changed_p
    geo = json.loads((out / "changes_epsg4490.geojson").read_text())
    assert geo["crs"]["properties"]["name"].endswith("4490")
    assert len(geo["features"]) == doc["figures"]["regions"]
    plain = json.loads((out / "changes.geojson").read_text())
    a, b = shape(geo["features"][0]["geometry"]), shape(plain["features"][0]["geometry"])
    assert a.symmetric_difference(b).area < 0.01 * b.area, "CGCS2000 and WGS84 agree within centimetres"
    text = "\n".join(p.extract_text() for p in PdfReader(str(out / "report.pdf")).pages)
    assert "EPSG:4490" in text and "EPSG:4547" in text
    assert "EPSG:4490" in (run_dir.parent / "stdout.txt").read_text()
    before = (out / "changes_epsg4490.geojson").stat().st_mtime_ns
    res = rethreshold(out, doc["figures"]["threshold"] + 5)
    assert (out / "changes_epsg4490.geojson").stat().st_mtime_ns > before
    assert len(json.loads((out / "changes_epsg4490.geojson").read_text())["features"]) == len(res.regions)



def test_geographic_copies_up_to_date_are_not_written_again(run_dir, tmp_path):
    """A rerun that reuses every step reprojected every raster again: a copy written after its
    source is kept as it is, a copy older than its source (a DOM made again) is redone."""
    import os

    from waterway_gui.core.deliver.exports import export_output_crs

    out = tmp_path / "run"
    shutil.copytree(run_dir, out)
    copies = sorted(p for p in out.glob(f"*_epsg{EPSG_OUT}.*") if p.suffix in (".tif", ".geojson"))
    assert len(copies) >= 6
    stamps = {p: p.stat().st_mtime_ns for p in copies}
    again = export_output_crs(out, EPSG_OUT)
    assert sorted(again) == copies
    assert {p: p.stat().st_mtime_ns for p in copies} == stamps
    dom = out / "after_dom.tif"
    copy = out / f"after_dom_epsg{EPSG_OUT}.tif"
    newer = stamps[copy] + 10**9
    os.utime(dom, ns=(newer, newer))
    export_output_crs(out, EPSG_OUT)
    assert copy.stat().st_mtime_ns > newer
    assert all(p.stat().st_mtime_ns == t for p, t in stamps.items() if p != copy)
    with rasterio.open(copy) as g:
        assert g.crs.to_epsg() == EPSG_OUT

QGIS_SCRIPT = Path(__file__).with_name("qgis_render.py")


def _qgis_python() -> str:
    """The Python with QGIS's bindings (Debian's python3-qgis). CI installs it and sets
    WATERWAY_REQUIRE_QGIS=1, so there the test cannot be skipped; elsewhere it is skipped
    when QGIS is not installed."""
    import subprocess

    py = os.environ.get("WATERWAY_QGIS_PYTHON", "/usr/bin/python3")
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME", "VIRTUAL_ENV")}
    ok = Path(py).exists() and subprocess.run([py, "-c", "import qgis.core"], capture_output=True,
                                              env=env).returncode == 0
    if not ok:
        if os.environ.get("WATERWAY_REQUIRE_QGIS"):
            pytest.fail(f"QGIS's Python bindings are required here but {py} cannot import qgis.core")
        pytest.skip("QGIS (python3-qgis) is not installed")
    return py


def test_qgis_opens_the_project_and_renders_what_rasterio_reads(run_dir, tmp_path):
    """inspection.qgs opened in QGIS itself: every layer valid with its CRS, the project in the
    run's CRS and zoomed to the DOM; QGIS's rendering of the before DOM matches the DOM as rasterio
    reads it, and the changed regions are drawn where changes.csv puts them."""
    import subprocess

    from PIL import Image

    py = _qgis_python()
    proj = run_dir / "inspection.qgs"
    assert proj.exists() and (run_dir / "changes.qml").exists()
    with rasterio.open(run_dir / "before_dom.tif") as ds:
        w = 500
        h = round(w * ds.height / ds.width)
        dom = ds.read(out_shape=(3, h, w), resampling=rasterio.enums.Resampling.average).astype(float)
        valid = ds.read_masks(1, out_shape=(h, w)) > 0
        bounds, epsg = ds.bounds, ds.crs.to_epsg()
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME", "VIRTUAL_ENV")}
    env["QT_QPA_PLATFORM"] = "offscreen"
    p = subprocess.run([py, str(QGIS_SCRIPT), str(proj), str(tmp_path), str(w), str(h)], capture_output=True,
                       text=True, timeout=600, env=env)
    assert p.returncode == 0, p.stderr[-2000:]
    report = json.loads(p.stdout.strip().splitlines()[-1])
    assert report["read"] and report["crs"] == f"EPSG:{epsg}", report
    layers = {lay["name"]: lay for lay in report["layers"]}
    assert all(lay["valid"] for lay in report["layers"]), report["layers"]
    assert {"Before DOM", "After DOM (co-registered)", "Change classes", "Changed regions"} <= set(layers)
    assert layers["Changed regions"]["crs"] == "EPSG:4326" and layers["Before DOM"]["crs"] == f"EPSG:{epsg}"
    assert layers["Changed regions"]["visible"] and not layers["Change mask"]["visible"]
    ext = report["extent"]
    assert abs(ext[0] - bounds.left) < 1 and abs(ext[3] - bounds.top) < 1
    lid = layers["Before DOM"]["id"]
    shot = np.asarray(Image.open(tmp_path / f"{lid}.png").convert("RGB"), dtype=float)
    assert shot.shape[:2] == (h, w)
    inner = valid & np.roll(valid, 2, 0) & np.roll(valid, -2, 0) & np.roll(valid, 2, 1) & np.roll(valid, -2, 1)
    diff = np.abs(shot[inner] - np.moveaxis(dom, 0, 2)[inner]).mean()
    print(f"QGIS vs rasterio, before DOM: mean abs difference {diff:.1f} DN over {inner.sum()} px")
    assert diff < 12
    # The change classes as QGIS draws them: each class in its colour from the raster's table,
    # no change left clear (white background), on pixels whose neighbours have the same class.
    with rasterio.open(run_dir / "change_color.tif") as ds:
        classes = ds.read(1, out_shape=(h, w), resampling=rasterio.enums.Resampling.nearest)
        table = ds.colormap(1)
    same = np.ones_like(classes, bool)
    for axis in (0, 1):
        for step in (2, -2):
            same &= np.roll(classes, step, axis) == classes
    shot = np.asarray(Image.open(tmp_path / f"{layers['Change classes']['id']}.png").convert("RGB"), dtype=int)
    lut = np.array([table[v][:3] for v in range(256)], int)
    lut[0] = 255
    assert (same & (classes > 0)).sum() > 50
    assert np.abs(shot[same] - lut[classes[same]]).max() <= 3
    legend = json.loads((run_dir / "change_legend.json").read_text())
    assert f'label="{legend["bounds"][0]:.1f} - {legend["bounds"][1]:.1f} {legend["unit"]}"' in proj.read_text()
    allp = np.asarray(Image.open(tmp_path / "all.png").convert("RGB"), dtype=int)
    red = (allp[..., 0] > 150) & (allp[..., 1] < 90) & (allp[..., 2] < 90)
    with open(run_dir / "changes.csv", newline="") as fh:
        first = next(csv.DictReader(fh))
    col = int((float(first["centroid_e"]) - bounds.left) / (bounds.right - bounds.left) * w)
    row = int((bounds.top - float(first["centroid_n"])) / (bounds.top - bounds.bottom) * h)
    near = red[max(row - 15, 0):row + 15, max(col - 15, 0):col + 15]
    assert near.any(), "the most significant region is drawn where changes.csv puts it"
    assert red.mean() < 0.2, "regions are outlined and lightly filled, not painted over the map"


def _palette_entries(project: Path, layer: str) -> list[tuple[str, str, str]]:
    """(value, label, colour) of the paletted renderer of ``layer`` in a QGIS project file."""
    import xml.etree.ElementTree as ET

    root = ET.parse(project).getroot()
    for ml in root.iter("maplayer"):
        if ml.findtext("layername") == layer:
            rend = ml.find("pipe/rasterrenderer")
            if rend is None or rend.get("type") != "paletted":
                return []
            return [(e.get("value"), e.get("label"), e.get("color")) for e in rend.iter("paletteEntry")]
    raise AssertionError(f"no layer {layer!r} in {project}")


def test_project_labels_the_change_classes_with_their_bounds_and_follows_a_rethreshold(run_dir, tmp_path):
    """The project draws the change classes as paletted classes: each class in its colour of the
    raster's table, labelled with its bounds of D from the legend; after a re-threshold (new
    bounds) the project says the new ones, and an export's project says them too."""
    work = tmp_path / "run"
    shutil.copytree(run_dir, work)
    run = RunFolder(work)

    def expected() -> list[tuple[str, str, str]]:
        legend = json.loads(run.change_legend.read_text())
        b, unit = legend["bounds"], legend["unit"]
        return [("0", "no change", "#ffffff")] + [
            (str(k), f"{b[k - 1]:.1f} - {b[k]:.1f} {unit}", "#{:02x}{:02x}{:02x}".format(*c))
            for k, c in enumerate(legend["colours"], start=1)]

    assert _palette_entries(run.qgis_project, "Change classes") == expected()
    first = json.loads(run.change_legend.read_text())["bounds"]
    rethreshold(work, 1.3 * first[0] / 0.5 if first[0] else 25.0)
    assert json.loads(run.change_legend.read_text())["bounds"] != first
    assert _palette_entries(run.qgis_project, "Change classes") == expected()
    assert main(["export", str(work), "--to", str(tmp_path / "out"), "-q"]) == 0
    out = RunFolder(tmp_path / "out")
    assert out.change_legend.exists()
    assert _palette_entries(out.qgis_project, "Change classes") == expected()


def test_a_run_folder_with_rgba_change_classes_of_an_earlier_version(run_dir, tmp_path):
    """change_color.tif as an earlier version wrote it (RGBA): the report map overlays it as
    before and the project draws it as RGBA; a re-threshold rewrites it as classes and the
    project as paletted classes."""
    from waterway_gui.core.deliver.qgis_project import write_qgis_project
    from waterway_gui.core.deliver.report_maps import render_map

    work = tmp_path / "run"
    shutil.copytree(run_dir, work)
    run = RunFolder(work)
    new = render_map(work, "change", max_px=100_000).rgb   # full resolution: no overview resampling
    with rasterio.open(run.change_color) as ds:
        classes, table, prof = ds.read(1), ds.colormap(1), ds.profile
    rgba = np.zeros((4,) + classes.shape, np.uint8)
    for k in range(1, int(classes.max()) + 1):
        for b in range(3):
            rgba[b][classes == k] = table[k][b]
    rgba[3][classes > 0] = 255
    prof.update(count=4, nodata=None, photometric="RGB")
    run.change_color.unlink()
    with rasterio.open(run.change_color, "w", **prof) as dst:
        dst.write(rgba)
        dst.colorinterp = [rasterio.enums.ColorInterp.red, rasterio.enums.ColorInterp.green,
                           rasterio.enums.ColorInterp.blue, rasterio.enums.ColorInterp.alpha]
    old = render_map(work, "change", max_px=100_000).rgb
    assert new.shape == old.shape and np.abs(new.astype(int) - old.astype(int)).max() <= 1
    write_qgis_project(work)
    assert _palette_entries(run.qgis_project, "Change classes") == []
    assert 'type="multibandcolor"' in run.qgis_project.read_text()
    rethreshold(work, "auto")
    with rasterio.open(run.change_color) as ds:
        assert ds.count == 1 and ds.nodata == 0
    assert len(_palette_entries(run.qgis_project, "Change classes")) > 1
