"""Inputs checked against each other before the work (issue 40, items 4 and 5): each class of the
probe as a test. Epochs that do not overlap, a GSD the frames cannot give, non-finite angles,
copies of one frame, JPEGs libjpeg reports as corrupt, float DOMs with NaN nodata, DOMs in a
foreign CRS (against GDAL's own warp), a report over a region list that is gone, negative-looking
option values, GDAL and OS errors that named no file, and the free space of an export. Every
refusal is one ``error:`` line naming the file, before any output is written."""

from __future__ import annotations

import csv
import errno
import hashlib
import io
import json
import math
import re
import shutil
import tempfile
import warnings
from pathlib import Path

import numpy as np
import pytest
import rasterio
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from rasterio.enums import ColorInterp, Resampling
from rasterio.warp import calculate_default_transform, reproject

from tests.test_bad_input import _call, _error_lines
from waterway_gui.cli import main
from waterway_gui.core.errors import (
    EnvironmentProblem,
    InputError,
    PosError,
    SurveyError,
    WaterwayWarning,
    named,
)
from waterway_gui.core.georef.crosscheck import corrupt_decode
from waterway_gui.core.sim.simulate import SimConfig, simulate
from waterway_gui.core.survey.metadata import ImageMeta, check_finite

FUZZ = settings(max_examples=100, deadline=None, derandomize=True,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])


@pytest.fixture(scope="session")
def tiny(tmp_path_factory) -> Path:
    """A 2 x 2 frame simulated survey pair (test_bad_input's)."""
    out = tmp_path_factory.mktemp("tiny")
    simulate(out, SimConfig(n_strips=2, frames_per_strip=2, scale=0.08))
    return out


@pytest.fixture(scope="session")
def tiny_run(tiny, tmp_path_factory) -> Path:
    """A complete run folder of the tiny pair, without refinement."""
    out = tmp_path_factory.mktemp("tiny_run") / "run"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", WaterwayWarning)
        assert main(["run", str(tiny / "before"), str(tiny / "after"), "--out", str(out), "--refine", "none",
                     "-q"]) == 0
    return out


@pytest.fixture(autouse=True)
def _log_dir(tmp_path, monkeypatch) -> None:
    """Bug logs go to the test's folder, not the user's cache."""
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))


def _frames(tiny: Path) -> list[Path]:
    return sorted((tiny / "before").glob("*.JPG"))


def _folder(tmp: Path, name: str, files: dict[str, bytes]) -> Path:
    d = tmp / name
    d.mkdir(parents=True)
    for fname, data in files.items():
        (d / fname).write_bytes(data)
    return d


def _refuse(argv: list[str], capsys, names: str, code: int = 2) -> str:
    """Run ``argv``: exit ``code``, one error line naming ``names``, no traceback; the line."""
    code_, out, err = _call(argv, capsys)
    errors, _ = _error_lines(err)
    assert "Traceback" not in out + err
    assert code_ == code, err
    assert len(errors) == 1 and errors[0].startswith("error: "), err
    assert names in errors[0], errors[0]
    return errors[0]


def _no_work(monkeypatch) -> None:
    """Any tie matching or DOM begun fails the test: a refusal comes before the work."""
    from waterway_gui.core.georef import blocks
    from waterway_gui.core.ortho import mosaic

    monkeypatch.setattr(blocks, "match_survey", lambda *a, **k: pytest.fail("ties were matched"))
    monkeypatch.setattr(mosaic, "build_mosaic", lambda *a, **k: pytest.fail("a DOM was begun"))


# --- epochs that do not overlap, found from the recorded footprints at intake ---

def _far_pos(tiny: Path, tmp: Path, north_deg: float = 0.05) -> Path:
    from waterway_gui.core.survey.reader import read_survey

    s = read_survey(tiny / "after")
    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow(["image", "lat", "lon", "alt", "yaw", "pitch", "roll"])
    for x in s.exposures:
        w.writerow([x.name, x.lat + north_deg, x.lon, x.alt, x.yaw, x.pitch, x.roll])
    p = tmp / "after_far.csv"
    p.write_text(buf.getvalue())
    return p


def test_epochs_that_do_not_overlap_are_refused_before_any_tie(tiny, tmp_path, capsys, monkeypatch):
    _no_work(monkeypatch)
    out = tmp_path / "run"
    line = _refuse(["run", str(tiny / "before"), str(tiny / "after"), "--after-pos", str(_far_pos(tiny, tmp_path)),
                    "--out", str(out), "--refine", "none", "-q"], capsys, str((tiny / "after").resolve()))
    assert "does not overlap" in line and "km apart" in line
    assert not list(out.glob("*dom*")) and not list(out.glob("*_pos_refined.csv"))


def test_the_overlap_is_measured_on_the_footprints(tiny):
    """A shift of half the coverage still overlaps; the check's figure is the gap between them."""
    from waterway_gui.core.georef.blocks import make_ground
    from waterway_gui.core.georef.crosscheck import check_overlap, coverage
    from waterway_gui.core.survey.reader import read_survey

    def epoch(name):
        s = read_survey(tiny / name)
        p = s.poses()
        return s, p, make_ground(s, None, None, p)

    before, after = epoch("before"), epoch("after")
    check_overlap(before, after)
    s, p, g = after
    width = coverage(*before).bounds
    shift = 0.5 * (width[3] - width[1])
    for pose in p:
        pose.C[1] += shift
    check_overlap(before, (s, p, g))
    for pose in p:
        pose.C[1] += 10 * shift
    with pytest.raises(SurveyError, match="does not overlap"):
        check_overlap(before, (s, p, g))


# --- a GSD outside what the frames can give ---

@pytest.mark.parametrize("gsd,why", [("1e6", "coarser"), ("0.001", "finer")])
def test_a_gsd_the_frames_cannot_give_is_refused(gsd, why, tiny, tmp_path, capsys, monkeypatch):
    _no_work(monkeypatch)
    line = _refuse(["ortho", str(tiny / "before"), "--out", str(tmp_path / "dom.tif"), "--gsd", gsd],
                   capsys, str(tiny / "before"))
    assert f"output GSD {float(gsd):g} m is {why} than the frames can give" in line
    assert list(tmp_path.iterdir()) == []
    out = tmp_path / "run"
    _refuse(["run", str(tiny / "before"), "--out", str(out), "--gsd", gsd, "--refine", "none", "-q"], capsys,
            "output GSD")
    assert not list(out.glob("*dom*"))


def test_the_gsd_range_holds_the_native_gsd_and_a_few_times_it(tiny):
    from waterway_gui.core.georef.blocks import make_ground
    from waterway_gui.core.georef.crosscheck import check_gsd, gsd_range
    from waterway_gui.core.georef.footprint import default_gsd
    from waterway_gui.core.survey.reader import read_survey

    s = read_survey(tiny / "before")
    p = s.poses()
    g = make_ground(s, None, None, p)
    native = default_gsd(p, s.camera, g)
    lo, hi = gsd_range(p, s.camera, g)
    assert lo < native / 3 and hi > 10 * native
    for gsd in (native / 3, native, 2 * native, 10 * native, None):
        check_gsd(gsd, s, p, g)


# --- non-finite angles in the XMP ---

def _with_tag(frame: Path, tag: str, value: str) -> bytes:
    return re.sub(rf'{tag}="[^"]*"'.encode(), f'{tag}="{value}"'.encode(), frame.read_bytes())


@pytest.mark.parametrize("value", ["inf", "-inf", "nan", "NaN", "1e999"])
@pytest.mark.parametrize("tag", ["GimbalYawDegree", "GimbalPitchDegree", "GpsLatitude", "AbsoluteAltitude",
                                 "CalibratedFocalLength"])
def test_a_non_finite_number_in_the_metadata_skips_the_frame_naming_the_tag(tag, value, tiny, tmp_path, capsys):
    frames = _frames(tiny)
    bad = frames[1]
    d = _folder(tmp_path, "s", {p.name: (_with_tag(p, tag, value) if p == bad else p.read_bytes()) for p in frames})
    code, out, err = _call(["info", str(d), "--json"], capsys)
    assert code == 0, err
    _, warns = _error_lines(err)
    assert len(warns) == 1 and bad.name in warns[0] and tag in warns[0] and "not a finite number" in warns[0]
    doc = json.loads(out)     # strict JSON: a NaN would be a bare NaN here
    assert bad.name in doc["skipped"] and bad.name not in [r["image"] for r in doc["images"]]
    assert all(math.isfinite(r[k]) for r in doc["images"] for k in ("lat", "lon", "alt", "yaw", "pitch", "roll"))


def test_every_frame_with_an_infinite_yaw_is_a_refusal_naming_the_folder(tiny, tmp_path, capsys):
    d = _folder(tmp_path, "s", {p.name: _with_tag(p, "GimbalYawDegree", "inf") for p in _frames(tiny)})
    line = _refuse(["ortho", str(d), "--out", str(tmp_path / "dom.tif")], capsys, str(d))
    assert "no usable image" in line and "optical axis" not in line


def test_a_pose_that_is_not_finite_is_refused_by_name(tiny):
    from waterway_gui.core.georef.crosscheck import check_finite_poses
    from waterway_gui.core.survey.reader import read_survey

    s = read_survey(tiny / "before")
    p = s.poses()
    p[2].R[0, 0] = np.nan
    with pytest.raises(SurveyError, match=re.escape(s.exposures[2].name)):
        check_finite_poses(s, p)


_NUMBER = st.one_of(st.floats(allow_nan=True, allow_infinity=True).map(repr),
                    st.sampled_from(["inf", "-inf", "nan", "NaN", "Infinity", "1e400", "+7.86", "", "x", "--1"]))


@FUZZ
@given(st.dictionaries(st.sampled_from(["GimbalYawDegree", "GimbalPitchDegree", "GimbalRollDegree",
                                        "FlightYawDegree", "GpsLatitude", "GpsLongitude", "AbsoluteAltitude",
                                        "RelativeAltitude", "RtkStdLon", "GPSXYAccuracy"]), _NUMBER, min_size=1))
def test_metadata_numbers_give_a_finite_exposure_or_a_refusal(values):
    """Whatever numbers the XMP holds, the reader's frame is finite or refused with our errors."""
    from waterway_gui.core.survey.reader import exposure_from_meta

    xmp = {"GpsLatitude": "29.97", "GpsLongitude": "113.93", "AbsoluteAltitude": "121.0", **values}
    meta = ImageMeta(Path("f.jpg"), 400, 300, xmp=xmp)
    try:
        check_finite(meta)
        x = exposure_from_meta(meta)
    except (SurveyError, PosError) as exc:
        assert exc.path == Path("f.jpg")
        return
    assert all(math.isfinite(v) for v in (x.lat, x.lon, x.alt, x.yaw, x.pitch, x.roll, x.std_h, x.std_v))


# --- copies of one exposure ---

def test_copies_of_one_frame_are_refused_before_any_tie(tiny, tmp_path, capsys, monkeypatch):
    _no_work(monkeypatch)
    frame = _frames(tiny)[0]
    d = _folder(tmp_path, "dups", {f"DJI_000{k}.JPG": frame.read_bytes() for k in range(3)})
    for argv in (["refine", str(d), "--out", str(tmp_path / "pos.csv")], ["seams", str(d)],
                 ["ortho", str(d), "--out", str(tmp_path / "dom.tif")]):
        line = _refuse(argv, capsys, str(d))
        assert "DJI_0001.JPG is a copy of DJI_0000.JPG" in line
    plus = _folder(tmp_path, "plus", {**{p.name: p.read_bytes() for p in _frames(tiny)}, "copy.JPG": frame.read_bytes()})
    _refuse(["run", str(plus), "--out", str(tmp_path / "run"), "--refine", "none", "-q"], capsys,
            f"copy.JPG is a copy of {frame.name}")


def test_tie_patches_beyond_opencvs_row_limit(tiny):
    """Pairs with more tie patches than OpenCV's remap takes rows (near-identical frames: the
    OpenCV assertion in refine and seams) are sampled in chunks, each patch as alone."""
    import cv2

    from waterway_gui.core.georef import matching
    from waterway_gui.core.georef.blocks import make_ground
    from waterway_gui.core.survey.reader import read_survey

    s = read_survey(tiny / "before")
    pose = s.poses()[0]
    g = make_ground(s, None, None, [pose])
    img = cv2.imread(str(s.exposures[0].path), cv2.IMREAD_GRAYSCALE)
    rng = np.random.default_rng(0)
    centre = pose.C[:2]
    centres = centre + rng.uniform(-10, 10, (40, 2))
    step = 0.3
    few = matching._ground_patches(img, pose, s.camera, g, centres, step, 31)
    many = matching._ground_patches(img, pose, s.camera, g, np.repeat(centres, 30, axis=0), step, 31)
    assert many.shape == (1200, 31, 31) and 1200 * 31 > 32767
    np.testing.assert_array_equal(many[::30], few)


# --- a JPEG whose data ends before its header's frame does ---

def _claims(frame: Path, width: int, height: int) -> bytes:
    data = bytearray(frame.read_bytes())
    i = data.find(b"\xff\xc0")
    data[i + 5:i + 9] = height.to_bytes(2, "big") + width.to_bytes(2, "big")
    return bytes(data)


def _scan_cut(frame: Path) -> bytes:
    """The frame with its scan cut to a third and an end-of-image marker after it (the file's
    tail looks whole: only the decode shows the missing data)."""
    data = frame.read_bytes()
    sos = data.find(b"\xff\xda")
    return data[:sos + (len(data) - sos) // 3] + b"\xff\xd9"


@pytest.mark.parametrize("how", ["header-12000x9000", "scan-cut"])
def test_a_jpeg_libjpeg_reports_as_corrupt_is_refused_naming_it(how, tiny, tmp_path, capsys, monkeypatch):
    _no_work(monkeypatch)
    frames = _frames(tiny)
    if how == "scan-cut":
        files = {p.name: (_scan_cut(p) if p == frames[1] else p.read_bytes()) for p in frames}
        bad = frames[1].name
    else:
        files = {p.name: _claims(p, 12000, 9000) for p in frames}
        bad = frames[0].name
    d = _folder(tmp_path, "s", files)
    line = _refuse(["ortho", str(d), "--out", str(tmp_path / "dom.tif")], capsys, str(d / bad))
    assert "corrupt JPEG data (libjpeg: Corrupt JPEG data: premature end of data segment)" in line
    assert not (tmp_path / "dom.tif").exists()
    _refuse(["run", str(d), "--out", str(tmp_path / "run"), "--refine", "none", "-q"], capsys, str(d / bad))


def test_good_frames_decode_clean(tiny):
    assert [corrupt_decode(p) for p in _frames(tiny)] == [None] * len(_frames(tiny))


@FUZZ
@given(st.data())
def test_corrupt_decode_says_what_or_nothing(tiny, data):
    """Cut, patched or garbled JPEGs: a reason or None, never an exception."""
    frame = _frames(tiny)[0].read_bytes()
    cut = data.draw(st.integers(0, len(frame)))
    flips = data.draw(st.lists(st.tuples(st.integers(0, len(frame) - 1), st.integers(0, 255)), max_size=8))
    body = bytearray(frame[:cut])
    for i, v in flips:
        if i < len(body):
            body[i] = v
    scratch = Path(tempfile.mkdtemp()) / "f.jpg"
    scratch.write_bytes(bytes(body))
    try:
        why = corrupt_decode(scratch)
    finally:
        shutil.rmtree(scratch.parent)
    assert why is None or isinstance(why, str) and why


# --- DOMs the detection is given: float with NaN nodata, foreign CRSs, alpha bands ---

def _as_float_nan(src_path: Path, dst_path: Path, nodata: float = math.nan) -> None:
    with rasterio.open(src_path) as src:
        prof = src.profile
        a = src.read().astype("float32")
        a[:, src.read_masks(1) == 0] = nodata
    prof.update(driver="GTiff", dtype="float32", nodata=nodata)
    prof.pop("photometric", None)
    with rasterio.open(dst_path, "w", **prof) as dst:
        dst.write(a)


def _detect(capsys, before: Path, after: Path, out: Path) -> str:
    code, stdout, err = _call(["detect", str(before), str(after), "--out", str(out), "-q"], capsys)
    assert code == 0 and "Traceback" not in err, err
    return stdout


def _figures(stdout: str) -> tuple[int, float]:
    m = re.search(r"(\d+) regions, ([\d.]+) m2 changed", stdout)
    return int(m.group(1)), float(m.group(2))


def test_a_float_dom_with_nan_nodata_detects_as_with_a_finite_nodata(tiny_run, tmp_path, capsys):
    _as_float_nan(tiny_run / "before_dom.tif", tmp_path / "nan.tif")
    _as_float_nan(tiny_run / "before_dom.tif", tmp_path / "finite.tif", -9999.0)
    with_nan = _figures(_detect(capsys, tmp_path / "nan.tif", tiny_run / "after_dom.tif", tmp_path / "a"))
    finite = _figures(_detect(capsys, tmp_path / "finite.tif", tiny_run / "after_dom.tif", tmp_path / "b"))
    assert with_nan == finite and with_nan[0] > 0
    with rasterio.open(tmp_path / "a" / "change_magnitude.tif") as ds:
        assert np.isfinite(ds.read(1)).all()


def _gdal_warp(src_path: Path, dst_path: Path, epsg: int, alpha: bool = False) -> None:
    """The DOM warped to ``epsg`` as gdalwarp does it (bilinear, its mask warped alongside, as an
    alpha band when ``alpha``, else as nodata 0 and an internal mask)."""
    with rasterio.open(src_path) as src:
        tr, w, h = calculate_default_transform(src.crs, f"EPSG:{epsg}", src.width, src.height, *src.bounds)
        prof = {"driver": "GTiff", "crs": f"EPSG:{epsg}", "transform": tr, "width": w, "height": h,
                "count": src.count + alpha, "dtype": "uint8"}
        data = np.zeros((src.count, h, w), np.uint8)
        mask = np.zeros((h, w), np.uint8)
        for b in range(src.count):
            reproject(src.read(b + 1), data[b], src_transform=src.transform, src_crs=src.crs, dst_transform=tr,
                      dst_crs=f"EPSG:{epsg}", resampling=Resampling.bilinear)
        reproject(src.read_masks(1), mask, src_transform=src.transform, src_crs=src.crs, dst_transform=tr,
                  dst_crs=f"EPSG:{epsg}", resampling=Resampling.nearest)
    with rasterio.Env(GDAL_TIFF_INTERNAL_MASK=True), rasterio.open(dst_path, "w", **prof) as dst:
        dst.write(data, indexes=list(range(1, src.count + 1)))
        if alpha:
            dst.write(mask, src.count + 1)
            dst.colorinterp = [ColorInterp.red, ColorInterp.green, ColorInterp.blue, ColorInterp.alpha]
        else:
            dst.write_mask(mask)


@pytest.mark.parametrize("epsg,alpha", [(3857, False), (4326, False), (3857, True)])
def test_a_dom_in_a_foreign_crs_is_seen_on_the_before_grid_as_gdal_warps_it(epsg, alpha, tiny_run, tmp_path, capsys):
    """The after DOM in EPSG:3857 or 4326 (or with an alpha band) is reprojected onto the before
    DOM's grid: its pixels there are GDAL's own warp of it (rasterio.warp.reproject), and the
    detection finds what it finds on the DOM in the run's CRS."""
    from waterway_gui.core.change import masks as mk
    from waterway_gui.core.change.coreg import after_on_grid, read_warped

    foreign = tmp_path / f"after_{epsg}.tif"
    _gdal_warp(tiny_run / "after_dom.tif", foreign, epsg, alpha)
    with rasterio.open(tiny_run / "before_dom.tif") as bef, mk.open_dom(foreign) as aft:
        args = dict(crs=bef.crs, transform=bef.transform, width=bef.width, height=bef.height,
                    resampling=Resampling.bilinear, add_alpha=True)
        win = rasterio.windows.Window(0, 0, bef.width, bef.height)
        with after_on_grid(aft, args) as view:
            ours, valid = read_warped(view, win, None, 64)
        ref = np.zeros((3, bef.height, bef.width), np.float32)
        for b in range(3):
            reproject(rasterio.band(aft.dataset, b + 1), ref[b], dst_transform=bef.transform, dst_crs=bef.crs,
                      resampling=Resampling.bilinear, src_nodata=None, init_dest_nodata=False)
        ref_mask = np.zeros((bef.height, bef.width), np.uint8)
        reproject(aft.dataset.read_masks(1), ref_mask, src_transform=aft.transform, src_crs=aft.crs,
                  dst_transform=bef.transform, dst_crs=bef.crs, resampling=Resampling.nearest)
        inside = valid & (ref_mask > 0) & (bef.read_masks(1) > 0)
    assert inside.mean() > 0.5
    assert (valid != (ref_mask > 0)).mean() < 0.01          # the coverage: at its edge only
    diff = np.abs(ours[:, inside] - ref[:, inside])
    assert np.median(diff) <= 1.0 and (diff <= 2.0).mean() > 0.99
    native = _figures(_detect(capsys, tiny_run / "before_dom.tif", tiny_run / "after_dom.tif", tmp_path / "n"))
    warped = _figures(_detect(capsys, tiny_run / "before_dom.tif", foreign, tmp_path / "w"))
    assert native[1] > 0 and abs(warped[1] - native[1]) < 0.25 * native[1]


def test_a_before_dom_in_degrees_is_refused(tiny_run, tmp_path, capsys):
    _gdal_warp(tiny_run / "before_dom.tif", tmp_path / "b4326.tif", 4326)
    line = _refuse(["detect", str(tmp_path / "b4326.tif"), str(tiny_run / "after_dom.tif"), "--out",
                    str(tmp_path / "d")], capsys, "b4326.tif")
    assert "EPSG:4326, not a projected CRS in metres" in line
    assert not (tmp_path / "d").exists() or not list((tmp_path / "d").iterdir())


# --- run folders the report reads ---

def _hash(p: Path) -> str:
    return hashlib.sha256(p.read_bytes()).hexdigest()


def test_a_report_over_a_missing_region_list_keeps_the_good_report(tiny_run, tmp_path, capsys):
    run = tmp_path / "run"
    shutil.copytree(tiny_run, run)
    good = _hash(run / "report.pdf")
    (run / "changes.csv").unlink()
    line = _refuse(["report", str(run)], capsys, str(run / "changes.csv"))
    assert "missing" in line and "rerun the detection" in line
    assert _hash(run / "report.pdf") == good


def test_a_residual_table_of_other_columns_is_refused_by_name(tiny_run, tmp_path, capsys):
    run = tmp_path / "run"
    shutil.copytree(tiny_run, run)
    (run / "before_ekf.csv").write_text("frame,foo,bar\na,1,2\n")
    _refuse(["report", str(run), "--out", str(tmp_path / "r.pdf")], capsys, "before_ekf.csv")
    assert not (tmp_path / "r.pdf").exists()


# --- option values that look negative ---

@pytest.mark.parametrize("value", ["-1,1,1", "-1", "-0.5,1,1", "-.5,1,1"])
def test_negative_looking_weights_reach_their_check(value, tiny_run, tmp_path, capsys):
    line = _refuse(["detect", str(tiny_run / "before_dom.tif"), str(tiny_run / "after_dom.tif"), "--out",
                    str(tmp_path / "d"), "--weights", value], capsys, "--weights")
    assert "must be finite numbers >= 0" in line and "expected one argument" not in line


# --- GDAL and OS errors named by the file they concern ---

def test_a_gdal_read_failure_names_the_dom(tiny_run, tmp_path, capsys):
    data = (tiny_run / "after_dom.tif").read_bytes()
    cut = tmp_path / "after_cut.tif"
    cut.write_bytes(data[:len(data) * 2 // 3])
    line = _refuse(["detect", str(tiny_run / "before_dom.tif"), str(cut), "--out", str(tmp_path / "d")], capsys,
                   f"error: {cut}: ")
    assert "See previous exception" not in line


def test_a_full_disk_names_the_output(tiny, tmp_path, capsys, monkeypatch):
    from waterway_gui.core.survey import pos

    def full(*a, **k):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(pos, "write_text_atomic", full)
    out = tmp_path / "refined.csv"
    line = _refuse(["refine", str(tiny / "before"), "--out", str(out), "--method", "none"], capsys,
                   f"error: {out}: No space left on device", code=3)
    assert line


def test_named_picks_the_file_gdal_names_else_the_output(tmp_path):
    class FakeGdal(Exception):
        pass

    FakeGdal.__module__ = "rasterio.errors"
    exc = FakeGdal("Read failed. See previous exception for details.")
    exc.__cause__ = Exception("after.tif, band 1: IReadBlock failed")
    e = named(exc, tmp_path / "out", [tmp_path / "before", tmp_path / "after.tif"])
    assert isinstance(e, InputError) and e.path == tmp_path / "after.tif" and "IReadBlock" in e.reason
    e = named(OSError(errno.ENOSPC, "No space left on device"), tmp_path / "out", [tmp_path / "after.tif"])
    assert isinstance(e, EnvironmentProblem) and e.path == tmp_path / "out"


# --- free space: what replaced files free counts ---

def test_replacing_files_needs_only_what_they_add(tmp_path):
    from waterway_gui.core.diskspace import replacing_bytes

    olds = []
    for k, size in enumerate((100, 300, 50)):
        p = tmp_path / f"f{k}"
        p.write_bytes(b"x" * size)
        olds.append(p)
    # New files the same size as the old ones: the largest one at a time.
    assert replacing_bytes((s, s, p) for s, p in zip((100, 300, 50), olds)) == 300
    # Files new to the folder add up; a larger one after smaller replaced ones needs their gain.
    assert replacing_bytes([(100, 100, tmp_path / "n1"), (200, 200, tmp_path / "n2")]) == 300
    assert replacing_bytes([(10, 10, olds[0]), (400, 400, olds[1])]) == 400 - 90


def test_an_export_is_refused_when_it_cannot_fit_and_not_when_its_old_files_make_room(tiny_run, tmp_path, capsys,
                                                                                         monkeypatch):
    from collections import namedtuple

    from waterway_gui.core import diskspace

    run = tmp_path / "run"
    shutil.copytree(tiny_run, run)
    to = tmp_path / "export"
    assert _call(["export", str(run), "--to", str(to), "-q"], capsys)[0] == 0
    usage = namedtuple("usage", "total used free")
    largest = max(p.stat().st_size for p in to.iterdir())
    total = sum(p.stat().st_size for p in to.iterdir())
    free = {"bytes": largest + 10_000}
    monkeypatch.setattr(diskspace.shutil, "disk_usage", lambda p: usage(10**12, 0, free["bytes"]))
    # An export over the previous one: each file replaces its old copy, the largest is the peak.
    assert largest + 10_000 < total
    code, _, err = _call(["export", str(run), "--to", str(to), "-q"], capsys)
    assert code == 0, err
    line = _refuse(["export", str(run), "--to", str(tmp_path / "fresh"), "-q"], capsys, str(tmp_path / "fresh"),
                   code=3)
    assert "not enough free disk space for the export" in line


# --- the New inspection dialog says it before Run ---

def test_the_new_inspection_dialog_refuses_two_flights_that_do_not_overlap(qtbot, window, tiny, tmp_path):
    """Two flights read from their metadata whose footprints lie apart: the dialog names the
    problem and Run stays off; the pair at the same place may run."""
    from waterway_gui.core.georef.intake import pair_problem, summarize_survey

    far = _folder(tmp_path, "far", {p.name: re.sub(rb'GpsLatitude="([0-9.]+)"',
                                                   lambda m: b'GpsLatitude="%.10f"' % (float(m.group(1)) + 0.05),
                                                   p.read_bytes())
                                    for p in sorted((tiny / "after").glob("*.JPG"))})
    assert pair_problem(summarize_survey(tiny / "before"), summarize_survey(tiny / "after")) is None
    assert "km apart" in pair_problem(summarize_survey(tiny / "before"), summarize_survey(far))
    dlg = window.new_inspection()
    dlg.out.edit.setText(str(tmp_path / "run"))
    dlg.folders["before"].edit.setText(str(tiny / "before"))
    dlg.folders["after"].edit.setText(str(far))
    dlg.inspect("before")
    dlg.inspect("after")
    assert dlg.wait_ready()
    ok, why = dlg.can_run()
    assert not ok and "after" in why
    assert "does not overlap" in dlg.messages.toPlainText()
    dlg.folders["after"].edit.setText(str(tiny / "after"))
    dlg.inspect("after")
    assert dlg.wait_ready()
    assert dlg.can_run() == (True, "")
    dlg.reject()
