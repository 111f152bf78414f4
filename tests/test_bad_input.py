"""Bad-input corpus through the CLI: every failure is one ``error:`` line on stderr naming what is
wrong, exit 2 for bad input and 3 for the environment, no traceback, and no pre-existing file
changed. Built from copies of one tiny simulated survey and one run folder made from it."""

from __future__ import annotations

import csv
import errno
import hashlib
import io
import json
import os
import re
import shutil
import stat
import sys
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import pytest
import rasterio
from PIL import Image

from waterway_gui.cli import main
from waterway_gui.core.errors import SurveyError, WaterwayWarning
from waterway_gui.core.ortho.cog import RawScratch
from waterway_gui.core.sim.simulate import SimConfig, simulate


@dataclass
class Ctx:
    """What a case builds its input from: its own folder, the tiny survey and run folder."""

    tmp: Path
    tiny: Path
    run: Path
    pos: list[dict[str, str]]

    @property
    def before(self) -> str:
        return str(self.tiny / "before")

    def frames(self) -> list[Path]:
        return sorted((self.tiny / "before").glob("*.JPG"))

    def folder(self, name: str, files: dict[str, bytes] | None = None, copy: int = 0) -> Path:
        """A folder with ``copy`` frames of the tiny survey plus the given files."""
        d = self.tmp / name
        d.mkdir(parents=True, exist_ok=True)
        for p in self.frames()[:copy]:
            shutil.copy(p, d)
        for fname, data in (files or {}).items():
            (d / fname).write_bytes(data)
        return d

    def file(self, name: str, data: bytes | str) -> str:
        p = self.tmp / name
        p.parent.mkdir(parents=True, exist_ok=True)
        if isinstance(data, str):
            p.write_text(data, encoding="utf-8")
        else:
            p.write_bytes(data)
        return str(p)

    def pos_csv(self, edit: Callable[[list[dict[str, str]]], None] | None = None, name: str = "pos.csv") -> str:
        """The tiny survey's POS table, edited in place by ``edit``, as a CSV file."""
        rows = [dict(r) for r in self.pos]
        if edit:
            edit(rows)
        buf = io.StringIO()
        w = csv.DictWriter(buf, fieldnames=list(rows[0]), lineterminator="\n")
        w.writeheader()
        w.writerows(rows)
        return self.file(name, buf.getvalue())

    def run_copy(self, name: str = "run") -> Path:
        dst = self.tmp / name
        shutil.copytree(self.run, dst)
        return dst

    def readonly(self, name: str = "ro") -> Path:
        """A folder the process cannot write to (or skip when there is none to be had)."""
        if os.geteuid() != 0:
            d = self.tmp / name
            d.mkdir()
            d.chmod(stat.S_IRUSR | stat.S_IXUSR)
            return d
        if not os.access("/proc/sys", os.W_OK):
            return Path("/proc/sys")
        pytest.skip("running as root without a read-only folder")

    def out(self, name: str, data: bytes = b"previous output, must survive\n") -> str:
        """A pre-existing output file that a failed command must leave unchanged."""
        return self.file(name, data)


def _truncated(p: Path, frac: float = 0.6) -> bytes:
    data = p.read_bytes()
    return data[:int(len(data) * frac)]


def _plain_jpeg(size=(64, 48)) -> bytes:
    buf = io.BytesIO()
    Image.new("RGB", size, (90, 120, 60)).save(buf, "JPEG")
    return buf.getvalue()


def _bomb_jpeg() -> bytes:
    """A small JPEG whose frame header claims 60000 x 60000 pixels."""
    data = bytearray(_plain_jpeg())
    i = data.find(b"\xff\xc0")
    data[i + 5:i + 9] = (60000).to_bytes(2, "big") * 2
    return bytes(data)


def _resized_frame(p: Path) -> bytes:
    """A frame of the tiny survey, half size, keeping its EXIF and XMP."""
    with Image.open(p) as im:
        buf = io.BytesIO()
        im.resize((im.width // 2, im.height // 2)).save(buf, "JPEG", exif=im.info.get("exif", b""),
                                                      xmp=im.info.get("xmp", b""))
    return buf.getvalue()


def _set(col: str, value: str, rows_: slice = slice(None)) -> Callable[[list[dict[str, str]]], None]:
    def edit(rows: list[dict[str, str]]) -> None:
        for r in rows[rows_]:
            r[col] = value
    return edit


def _run_json(ctx: Ctx, doc) -> str:
    run = ctx.run_copy()
    (run / "run.json").write_text(json.dumps(doc))
    return str(run)


def _review(ctx: Ctx, doc) -> str:
    run = ctx.run_copy()
    (run / "review.json").write_text(json.dumps(doc))
    return str(run)


def _changes_csv(ctx: Ctx, text: str) -> str:
    run = ctx.run_copy()
    (run / "changes.csv").write_text(text)
    return str(run)


def _dup(rows: list[dict[str, str]]) -> None:
    rows.append(dict(rows[1], lat=str(float(rows[1]["lat"]) + 1e-5)))


def _dup_path(rows: list[dict[str, str]]) -> None:
    rows.append(dict(rows[0], image="other/" + rows[0]["image"]))


def _other_names(rows: list[dict[str, str]]) -> None:
    for k, r in enumerate(rows):
        r["image"] = f"other_{k}.jpg"


def _rename(old: str, new: str) -> Callable[[list[dict[str, str]]], None]:
    def edit(rows: list[dict[str, str]]) -> None:
        for r in rows:
            r[new] = r.pop(old)
    return edit


@dataclass
class Case:
    """One bad input: how to build the command line, the exit code and what the line must name."""

    id: str
    kind: str
    argv: Callable[[Ctx], list[str]]
    names: str
    code: int = 2
    warns: int = 0


B = "before"
CASES = [
    # survey folders and images
    Case("survey-missing", "survey", lambda c: ["info", str(c.tmp / "nope")], "nope"),
    Case("survey-empty", "survey", lambda c: ["info", str(c.folder("empty"))], "empty"),
    Case("survey-is-a-file", "survey", lambda c: ["info", c.file("notes.txt", "x")], "notes.txt"),
    Case("survey-non-images", "survey",
         lambda c: ["info", str(c.folder("docs", {"a.txt": b"x", "b.csv": b"1,2", "c.png": b"\x89PNG"}))],
         "docs"),
    Case("survey-zero-byte-jpeg", "survey", lambda c: ["info", str(c.folder("z", {"zero.jpg": b""}))], "z",
         warns=1),
    Case("survey-text-as-jpeg", "survey", lambda c: ["info", str(c.folder("t", {"x.jpg": b"hello"}))], "t",
         warns=1),
    Case("survey-truncated-jpegs", "survey",
         lambda c: ["info", str(c.folder("tr", {p.name: _truncated(p) for p in c.frames()}))], "tr", warns=4),
    Case("survey-without-gps", "survey",
         lambda c: ["info", str(c.folder("ng", {"a.jpg": _plain_jpeg(), "b.jpg": _plain_jpeg()}))], "ng",
         warns=2),
    Case("survey-decompression-bomb", "survey",
         lambda c: ["info", str(c.folder("bomb", {"big.jpg": _bomb_jpeg()}))], "bomb", warns=1),
    # Several cameras are grouped (test_new_inspection); a --camera pattern matching two sizes is an error.
    Case("survey-mixed-sizes", "survey",
         lambda c: ["info", str(c.folder("mix", {"zz.JPG": _resized_frame(c.frames()[0])}, copy=2)),
                    "--camera", "*.JPG"], "mix"),
    # POS tables
    Case("pos-missing", "pos", lambda c: ["info", c.before, "--pos", str(c.tmp / "none.csv")], "none.csv"),
    Case("pos-is-a-folder", "pos", lambda c: ["info", c.before, "--pos", str(c.folder("dir.csv"))], "dir.csv"),
    Case("pos-empty", "pos", lambda c: ["info", c.before, "--pos", c.file("pos.csv", "")], "pos.csv"),
    Case("pos-binary", "pos", lambda c: ["info", c.before, "--pos", c.file("pos.csv", bytes(range(256)) * 8)],
         "pos.csv"),
    Case("pos-latin1", "pos", lambda c: ["info", c.before, "--pos", c.file("pos.csv", "image,lat,lon\né,1,2\n"
                                                                            .encode("latin-1"))], "pos.csv"),
    Case("pos-wrong-columns", "pos", lambda c: ["info", c.before, "--pos", c.pos_csv(_rename("lat", "breite"))],
         "lat"),
    Case("pos-header-only", "pos", lambda c: ["info", c.before, "--pos", c.file("pos.csv", "image,lat,lon\n")],
         "pos.csv"),
    Case("pos-nan-latitude", "pos", lambda c: ["info", c.before, "--pos", c.pos_csv(_set("lat", "nan"))],
         "lat"),
    Case("pos-nan-accuracy", "pos", lambda c: ["info", c.before, "--pos", c.pos_csv(_set("std_v", "nan"))],
         "std_v"),
    Case("pos-negative-accuracy", "pos", lambda c: ["info", c.before, "--pos", c.pos_csv(_set("std_h", "-0.5"))],
         "std_h"),
    Case("pos-zero-accuracy", "pos", lambda c: ["info", c.before, "--pos", c.pos_csv(_set("std_h", "0"))],
         "std_h"),
    Case("pos-infinite-altitude", "pos", lambda c: ["info", c.before, "--pos", c.pos_csv(_set("alt", "1e400"))],
         "alt"),
    Case("pos-latitude-out-of-range", "pos", lambda c: ["info", c.before, "--pos", c.pos_csv(_set("lat", "95"))],
         "lat"),
    Case("pos-dms-minutes-60", "pos",
         lambda c: ["info", c.before, "--pos", c.pos_csv(_set("lat", "29 deg 60' 0\" N"))], "lat"),
    Case("pos-dms-seconds-75", "pos",
         lambda c: ["info", c.before, "--pos", c.pos_csv(_set("lon", "113 deg 55' 75\" E"))], "lon"),
    Case("pos-duplicate-rows", "pos", lambda c: ["info", c.before, "--pos", c.pos_csv(_dup)], "lines 3 and 6"),
    Case("pos-duplicate-by-path", "pos", lambda c: ["info", c.before, "--pos", c.pos_csv(_dup_path)],
         "lines 2 and 6"),
    Case("pos-huge-field", "pos",
         lambda c: ["info", c.before, "--pos", c.file("pos.csv", "image,lat,lon\n" + "x" * 200_000 + ",1,2\n")],
         "pos.csv"),
    Case("pos-ragged-rows", "pos",
         lambda c: ["info", c.before, "--pos", c.file("pos.csv", "image,lat,lon,alt\na.jpg\nb.jpg,30\n")],
         "pos.csv"),
    Case("pos-no-matching-image", "pos", lambda c: ["info", c.before, "--pos", c.pos_csv(_other_names)],
         "pos.csv"),
    # numeric and text options
    Case("gsd-negative", "option", lambda c: ["ortho", c.before, "--out", c.out("dom.tif"), "--gsd", "-1"], "--gsd"),
    Case("gsd-nan", "option", lambda c: ["ortho", c.before, "--out", c.out("dom.tif"), "--gsd", "nan"], "--gsd"),
    Case("gsd-inf", "option", lambda c: ["ortho", c.before, "--out", c.out("dom.tif"), "--gsd", "inf"], "--gsd"),
    Case("gsd-zero", "option", lambda c: ["ortho", c.before, "--out", c.out("dom.tif"), "--gsd", "0"], "--gsd"),
    Case("dom-compression-unknown", "option",
         lambda c: ["ortho", c.before, "--out", c.out("dom.tif"), "--dom-compression", "webp"], "--dom-compression"),
    Case("gsd-negative-run", "option",
         lambda c: ["run", c.before, c.before, "--out", str(c.tmp / "r"), "--gsd", "-0.1"], "--gsd"),
    Case("ground-elevation-nan", "option",
         lambda c: ["ortho", c.before, "--out", c.out("dom.tif"), "--ground-elevation", "nan"], "--ground-elevation"),
    Case("threshold-nan", "option",
         lambda c: ["detect", str(c.run / "before_dom.tif"), str(c.run / "after_dom.tif"), "--out",
                    str(c.tmp / "d"), "--threshold", "nan"], "--threshold"),
    Case("threshold-inf", "option",
         lambda c: ["detect", str(c.run / "before_dom.tif"), str(c.run / "after_dom.tif"), "--out",
                    str(c.tmp / "d"), "--threshold", "inf"], "--threshold"),
    Case("threshold-negative", "option",
         lambda c: ["detect", str(c.run / "before_dom.tif"), str(c.run / "after_dom.tif"), "--out",
                    str(c.tmp / "d"), "--threshold", "-3"], "--threshold"),
    Case("threshold-unknown-method", "option",
         lambda c: ["detect", str(c.run / "before_dom.tif"), str(c.run / "after_dom.tif"), "--out",
                    str(c.tmp / "d"), "--threshold", "magic"], "--threshold"),
    Case("weights-nan", "option",
         lambda c: ["detect", str(c.run / "before_dom.tif"), str(c.run / "after_dom.tif"), "--out",
                    str(c.tmp / "d"), "--weights", "1,nan,1"], "--weights"),
    Case("weights-all-zero", "option",
         lambda c: ["detect", str(c.run / "before_dom.tif"), str(c.run / "after_dom.tif"), "--out",
                    str(c.tmp / "d"), "--weights", "0,0,0"], "--weights"),
    Case("min-area-negative", "option",
         lambda c: ["detect", str(c.run / "before_dom.tif"), str(c.run / "after_dom.tif"), "--out",
                    str(c.tmp / "d"), "--min-area", "-1"], "--min-area"),
    Case("crs-not-epsg", "option", lambda c: ["ortho", c.before, "--out", c.out("dom.tif"), "--crs", "UTM50"],
         "--crs"),
    Case("crs-unknown-code", "option",
         lambda c: ["ortho", c.before, "--out", c.out("dom.tif"), "--crs", "EPSG:99999"], "--crs"),
    Case("crs-feet", "option", lambda c: ["ortho", c.before, "--out", c.out("dom.tif"), "--crs", "EPSG:2229"],
         "--crs"),
    Case("simulate-overlap-1.5", "option", lambda c: ["simulate", str(c.tmp / "s"), "--overlap", "1.5"],
         "--overlap"),
    Case("simulate-scale-zero", "option", lambda c: ["simulate", str(c.tmp / "s"), "--scale", "0"], "--scale"),
    Case("simulate-no-strips", "option", lambda c: ["simulate", str(c.tmp / "s"), "--strips", "0"], "--strips"),
    Case("report-max-regions-negative", "option",
         lambda c: ["report", str(c.run), "--out", c.out("r.pdf"), "--max-regions", "-1"], "--max-regions"),
    Case("dem-missing", "option", lambda c: ["ortho", c.before, "--out", c.out("dom.tif"), "--dem",
                                             str(c.tmp / "dem.tif")], "dem.tif"),
    Case("dem-not-a-raster", "option",
         lambda c: ["ortho", c.before, "--out", c.out("dom.tif"), "--dem", c.file("dem.tif", "not a raster")],
         "dem.tif"),
    # output paths
    Case("out-is-a-folder", "output", lambda c: ["ortho", c.before, "--out", str(c.folder("dom.tif"))],
         "dom.tif"),
    Case("out-parent-missing", "output", lambda c: ["ortho", c.before, "--out", str(c.tmp / "no" / "dom.tif")],
         "no"),
    Case("out-read-only-folder", "output",
         lambda c: ["ortho", c.before, "--out", str(c.readonly() / "dom.tif")], "dom.tif", code=3),
    Case("refine-out-is-a-folder", "output", lambda c: ["refine", c.before, "--out", str(c.folder("pos.csv"))],
         "pos.csv"),
    Case("refine-residuals-is-a-folder", "output",
         lambda c: ["refine", c.before, "--out", c.out("pos.csv"), "--residuals", str(c.folder("res.csv"))],
         "res.csv"),
    Case("run-out-is-a-file", "output", lambda c: ["run", c.before, c.before, "--out", c.out("run")], "run"),
    Case("run-out-read-only", "output", lambda c: ["run", c.before, c.before, "--out", str(c.readonly() / "run")],
         "run", code=3),
    Case("detect-out-is-a-file", "output",
         lambda c: ["detect", str(c.run / "before_dom.tif"), str(c.run / "after_dom.tif"), "--out", c.out("d")],
         "d"),
    Case("report-out-is-a-folder", "output", lambda c: ["report", str(c.run), "--out", str(c.folder("r.pdf"))],
         "r.pdf"),
    Case("simulate-out-is-a-file", "output", lambda c: ["simulate", c.out("sim")], "sim"),
    # run folders whose files are the wrong shape
    Case("report-no-run-folder", "run-folder", lambda c: ["report", str(c.tmp / "norun")], "norun"),
    Case("report-run-json-truncated", "run-folder", lambda c: ["report", _run_json_text(c, '{"figures": {')],
         "run.json"),
    Case("report-run-json-list", "run-folder", lambda c: ["report", _run_json(c, [])], "run.json"),
    Case("report-run-json-figures-list", "run-folder",
         lambda c: ["report", _run_json(c, {"figures": [], "parameters": {}, "crs_epsg": 32649})], "figures"),
    Case("report-run-json-bad-epsg", "run-folder",
         lambda c: ["report", _run_json(c, {"figures": {}, "parameters": {}, "crs_epsg": "abc"})], "crs_epsg"),
    Case("report-review-list", "run-folder", lambda c: ["report", _review(c, [])], "review.json"),
    Case("report-review-items-not-objects", "run-folder", lambda c: ["report", _review(c, {"reviews": [1, 2]})],
         "review.json"),
    Case("report-review-geometry-string", "run-folder",
         lambda c: ["report", _review(c, {"reviews": [{"geometry": "x", "change_class": "erosion"}]})],
         "review.json"),
    Case("report-review-missing", "run-folder",
         lambda c: ["report", str(c.run), "--out", c.out("r.pdf"), "--review", str(c.tmp / "rev.json")],
         "rev.json"),
    Case("report-changes-csv-wrong-columns", "run-folder",
         lambda c: ["report", _changes_csv(c, "id,size\n1,2\n")], "changes.csv"),
    Case("report-changes-csv-not-numbers", "run-folder",
         lambda c: ["report", _changes_csv(c, _bad_area(c))], "changes.csv"),
    Case("report-dom-zero-bytes", "run-folder", lambda c: ["report", _zero(c, "change_color.tif")],
         "change_color.tif"),
    # change detection inputs
    Case("detect-before-missing", "detect",
         lambda c: ["detect", str(c.tmp / "b.tif"), str(c.run / "after_dom.tif"), "--out", str(c.tmp / "d")],
         "b.tif"),
    Case("detect-before-zero-bytes", "detect",
         lambda c: ["detect", c.file("b.tif", b""), str(c.run / "after_dom.tif"), "--out", str(c.tmp / "d")],
         "b.tif"),
    Case("detect-before-not-georeferenced", "detect",
         lambda c: ["detect", c.file("b.jpg", _plain_jpeg()), str(c.run / "after_dom.tif"), "--out",
                    str(c.tmp / "d")], "b.jpg"),
    Case("detect-aoi-missing", "detect",
         lambda c: ["detect", str(c.run / "before_dom.tif"), str(c.run / "after_dom.tif"), "--out",
                    str(c.tmp / "d"), "--aoi", str(c.tmp / "aoi.geojson")], "aoi.geojson"),
    # degenerate surveys
    Case("degenerate-frames-at-the-horizon", "degenerate",
         lambda c: ["ortho", c.before, "--pos", c.pos_csv(_set("pitch", "0")), "--out", c.out("dom.tif")],
         "optical axis"),
    Case("degenerate-camera-looks-up", "degenerate",
         lambda c: ["seams", c.before, "--pos", c.pos_csv(_set("pitch", "90"))], "optical axis"),
    Case("degenerate-refine-one-frame-at-the-horizon", "degenerate",
         lambda c: ["refine", c.before, "--pos", c.pos_csv(_set("pitch", "0", slice(2, 3))), "--out",
                    c.out("refined.csv")], "optical axis"),
    Case("degenerate-ground-above-cameras", "degenerate",
         lambda c: ["ortho", c.before, "--out", c.out("dom.tif"), "--ground-elevation", "5000"],
         "ground"),
]


def _run_json_text(ctx: Ctx, text: str) -> str:
    run = ctx.run_copy()
    (run / "run.json").write_text(text)
    return str(run)


def _zero(ctx: Ctx, name: str) -> str:
    run = ctx.run_copy()
    (run / name).write_bytes(b"")
    return str(run)


def _bad_area(ctx: Ctx) -> str:
    text = (ctx.run / "changes.csv").read_text().splitlines()
    head = text[0].split(",")
    row = ["abc" if h == "area_m2" else "1" for h in head]
    return "\n".join([text[0], ",".join(row)]) + "\n"


@pytest.fixture(scope="session")
def tiny(tmp_path_factory) -> Path:
    """A 2 x 2 frame simulated survey pair."""
    out = tmp_path_factory.mktemp("tiny")
    simulate(out, SimConfig(n_strips=2, frames_per_strip=2, scale=0.08))
    return out


@pytest.fixture(scope="session")
def tiny_run(tiny, tmp_path_factory) -> Path:
    """A complete run folder of the tiny pair (no refinement, to be quick)."""
    out = tmp_path_factory.mktemp("tiny_run") / "run"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", WaterwayWarning)
        assert main(["run", str(tiny / "before"), str(tiny / "after"), "--out", str(out), "--refine", "none"]) == 0
    return out


@pytest.fixture(scope="session")
def tiny_pos(tiny) -> list[dict[str, str]]:
    """The tiny before survey's POS as table rows."""
    from waterway_gui.core.survey.reader import read_survey

    s = read_survey(tiny / "before")
    return [{"image": x.name, "lat": f"{x.lat:.9f}", "lon": f"{x.lon:.9f}", "alt": f"{x.alt:.3f}",
             "yaw": f"{x.yaw:.3f}", "pitch": f"{x.pitch:.3f}", "roll": f"{x.roll:.3f}", "std_h": "1.5",
             "std_v": "1.0"} for x in s.exposures]


@pytest.fixture(autouse=True)
def _log_dir(tmp_path, monkeypatch) -> Path:
    """Bug logs go to the test's folder, not the user's cache."""
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    return tmp_path / "cache"


def _snapshot(root: Path) -> dict[Path, str]:
    files = {}
    for p in root.rglob("*"):
        if p.is_file() and "cache" not in p.relative_to(root).parts:
            files[p] = hashlib.sha256(p.read_bytes()).hexdigest()
    return files


PROGRESS_LINE = re.compile(r"^\d\d:\d\d:\d\d .*\d+% ")


def _error_lines(err: str) -> tuple[list[str], list[str]]:
    """Error and warning lines of stderr (progress lines of steps that ran before the failure
    are not failures)."""
    lines = [ln for ln in err.splitlines() if ln.strip() and not PROGRESS_LINE.match(ln)]
    return [ln for ln in lines if not ln.startswith("warning: ")], [ln for ln in lines if ln.startswith("warning: ")]


def _call(argv: list[str], capsys) -> tuple[int, str, str]:
    try:
        code = main(argv)
    except SystemExit as exc:
        code = exc.code if isinstance(exc.code, int) else 1
    cap = capsys.readouterr()
    return code, cap.out, cap.err


@pytest.mark.parametrize("case", CASES, ids=[c.id for c in CASES])
def test_bad_input(case: Case, tmp_path, tiny, tiny_run, tiny_pos, capsys):
    work = tmp_path / "case"
    work.mkdir()
    ctx = Ctx(work, tiny, tiny_run, tiny_pos)
    try:
        argv = case.argv(ctx)
        before = _snapshot(work)
        code, out, err = _call(argv, capsys)
        errors, warns = _error_lines(err)
        assert "Traceback" not in err + out
        assert code == case.code, err
        assert len(errors) == 1 and errors[0].startswith("error: "), err
        assert case.names in errors[0], errors[0]
        assert len(warns) == case.warns, err
        assert _snapshot(work) == before, "a file was written or changed"
    finally:
        for p in [work, *work.rglob("*")]:
            if p.is_dir() and not p.is_symlink():
                p.chmod(0o755)


def test_truncated_frame_is_skipped_with_a_warning_naming_it(tiny, tmp_path, capsys):
    folder = tmp_path / "s"
    shutil.copytree(tiny / "before", folder)
    bad = sorted(folder.glob("*.JPG"))[1]
    bad.write_bytes(_truncated(bad, 0.8))
    code, out, err = _call(["info", str(folder)], capsys)
    assert code == 0
    assert "3 images, 1 skipped" in out
    errors, warns = _error_lines(err)
    assert errors == [] and len(warns) == 1 and bad.name in warns[0] and "truncated" in warns[0]


def test_image_loader_rejects_a_frame_truncated_after_reading(tiny, tmp_path):
    from waterway_gui.core.georef.blocks import image_loader
    from waterway_gui.core.survey.reader import read_survey

    folder = tmp_path / "s"
    shutil.copytree(tiny / "before", folder)
    s = read_survey(folder)
    s.exposures[0].path.write_bytes(_truncated(s.exposures[0].path, 0.7))
    load = image_loader(s)
    assert load(1).shape == (s.camera.height, s.camera.width)
    with pytest.raises(SurveyError, match=s.exposures[0].name):
        load(0)


def test_resume_with_malformed_step_files_reruns_the_steps(tmp_path):
    from waterway_gui.core.pipeline import RunConfig, _done

    cfg = RunConfig(before="b", after="a", out=str(tmp_path))
    for text in ("[]", "42", '"x"', "{", "\x00\xff"):
        (tmp_path / "step_refine.json").write_text(text, encoding="latin-1")
        assert _done(tmp_path, cfg, "refine") is None


def test_a_recomputed_step_recomputes_the_steps_after_it(tmp_path, monkeypatch):
    from waterway_gui.core import pipeline

    calls: list[str] = []

    def fake(step: str):
        def run(cfg, progress) -> dict:
            calls.append(step)
            return pipeline._finish(Path(cfg.out), cfg, step, {"figures": {}, "timings_s": {}})
        return run

    monkeypatch.setattr(pipeline, "STEP_FUNCS", {s: fake(s) for s in ("refine", "dom", "detect")})
    cfg = pipeline.RunConfig(before="b", after="a", out=str(tmp_path))
    for change, expect in ((None, ["refine", "dom", "detect"]), (None, []),
                           ("refine", ["refine", "dom", "detect"]),  # detect's key ignores the method
                           ("dom", ["dom", "detect"])):
        if change == "refine":
            cfg.refine = "ba"
        elif change == "dom":
            (tmp_path / "step_dom.json").write_text("[]")
        calls.clear()
        pipeline.run_pipeline(cfg)
        assert calls == expect, change


def _fail_with(exc: BaseException):
    def cmd(args) -> int:
        raise exc
    return cmd


@pytest.mark.parametrize("exc,code,names", [
    (OSError(errno.ENOSPC, "No space left on device", "/data/out/dom.tif"), 3, "/data/out/dom.tif"),
    (PermissionError(errno.EACCES, "Permission denied", "/data/in/a.jpg"), 3, "/data/in/a.jpg"),
    (MemoryError(), 3, "memory"),
    (KeyboardInterrupt(), 130, "interrupted"),
], ids=["disk-full", "permission-denied", "out-of-memory", "keyboard-interrupt"])
def test_environment_failures(monkeypatch, capsys, exc, code, names):
    import waterway_gui.cli as cli

    monkeypatch.setattr(cli, "cmd_info", _fail_with(exc))
    got, out, err = _call(["info", "."], capsys)
    errors, _ = _error_lines(err)
    assert got == code and len(errors) == 1 and names in errors[0] and "Traceback" not in err


def test_closed_output_pipe_is_quiet(monkeypatch, capsys):
    import waterway_gui.cli as cli

    monkeypatch.setattr(cli, "cmd_info", _fail_with(BrokenPipeError(errno.EPIPE, "Broken pipe")))
    code, out, err = _call(["info", "."], capsys)
    assert code == 141 and err == ""


def test_bug_exits_1_with_the_traceback_in_a_log(monkeypatch, capsys, _log_dir):
    import waterway_gui.cli as cli

    monkeypatch.setattr(cli, "cmd_info", _fail_with(ZeroDivisionError("division by zero")))
    code, out, err = _call(["info", "."], capsys)
    errors, _ = _error_lines(err)
    assert code == 1 and len(errors) == 1 and "Traceback" not in err
    log = Path(errors[0].rsplit(" ", 1)[-1])
    assert log.parent.parent == _log_dir and "ZeroDivisionError" in log.read_text()
    assert "Traceback" in log.read_text()


def test_entry_point_subprocess_one_line(tmp_path):
    import subprocess
    import sys

    env = dict(os.environ, XDG_CACHE_HOME=str(tmp_path / "cache"))
    p = subprocess.run([sys.executable, "-m", "waterway_gui.cli", "ortho", str(tmp_path), "--out",
                        str(tmp_path / "x.tif"), "--gsd", "nan"], capture_output=True, text=True, env=env)
    assert p.returncode == 2 and p.stderr.count("\n") == 1 and "--gsd" in p.stderr, p.stderr


def test_a_killed_runs_leftovers_are_cleaned_and_a_live_run_is_not_disturbed(tmp_path, tiny, tiny_run, capsys):
    """SIGKILL leaves the run folder's lock and hidden temporary files: the next run removes them;
    while the process holding the lock is alive, a second run into the folder is refused."""
    import subprocess
    import sys

    out = tmp_path / "run"
    shutil.copytree(tiny_run, out)
    argv = ["run", str(tiny / "before"), str(tiny / "after"), "--out", str(out), "--refine", "none", "-q"]
    live = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        (out / ".run.lock").write_text(str(live.pid))
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert f"another run (process {live.pid})" in err and err.count("\n") == 1
    finally:
        live.kill()
        live.wait()
    leftovers = [out / ".change_magnitude.tif.abc123.partial", out / ".before_dom.tif.x9.partial.aux.xml",
                 # the direct COG writer's tile spill and overview planes, a scratch GeoTIFF, a sidecar
                 out / ".after_dom_coreg.tif.k2.tiles", out / ".before_dom.tif.q7.ovr1",
                 out / ".before_dom.tif.z3.ovrtiles", out / ".change_magnitude.tif.w1.ovr2.tif",
                 out / ".after_dom_coreg.tif.p0.tiles.tif", out / ".change_state.r5.raw.vrt.aux.xml"]
    for p in leftovers:
        p.write_bytes(b"half written")
    # Detect's raw scratch rasters (several GB at 20 MP) as a killed step leaves them: named by the class itself.
    with rasterio.open(tiny_run / "before_dom.tif") as ds:
        for beside in (out / "change_magnitude.tif", out / "change_state"):
            raw = RawScratch(beside, 8, 4, "float32", ds.crs, ds.transform, -1.0)
            raw.close()
            leftovers += [raw.path, raw.path.with_suffix("")]
    assert all(p.exists() for p in leftovers)
    outputs = sorted(p.name for p in out.iterdir() if not p.name.startswith("."))
    assert main(argv) == 0     # the lock's process is gone: a killed run
    assert not any(p.exists() for p in leftovers) and not (out / ".run.lock").exists()
    assert set(outputs) <= {p.name for p in out.iterdir()}


def test_a_second_job_of_this_process_is_refused_and_a_reused_id_is_not_a_live_run(tmp_path):
    """Two jobs of one process (the desktop application's run and its threshold slider) never
    write one run folder at once; a lock with this process's id that no job of it holds is what
    a killed run left (its id reused, as in a container): cleaned up like any stale lock."""
    from waterway_gui.core.errors import InputError
    from waterway_gui.core.runfolder import RunFolder

    run = RunFolder(tmp_path / "run")
    with run.lock():
        with pytest.raises(InputError, match="another job of this program"):
            with run.lock():
                pass
        assert run.lock_file.exists()
    assert not run.lock_file.exists()
    run.lock_file.write_text(str(os.getpid()))
    scratch = run.root / ".change_magnitude.tif.ab12.raw"
    scratch.write_bytes(b"half")
    with run.lock():
        assert not scratch.exists()


def test_outputs_take_their_mode_from_the_umask(tmp_path, tiny_run):
    from waterway_gui.core.atomic import current_umask, write_text_atomic

    usual = 0o666 & ~current_umask()
    for name in ("run.json", "before_dom.tif", "changes.csv", "before_pos_refined.csv", "report.pdf"):
        assert stat.S_IMODE((tiny_run / name).stat().st_mode) == usual, name
    old = os.umask(0o022)
    try:
        write_text_atomic(tmp_path / "a.txt", "x")
        assert stat.S_IMODE((tmp_path / "a.txt").stat().st_mode) == 0o644
        os.umask(0o027)
        write_text_atomic(tmp_path / "b.txt", "x")
        assert stat.S_IMODE((tmp_path / "b.txt").stat().st_mode) == 0o640
        (tmp_path / "a.txt").chmod(0o600)
        write_text_atomic(tmp_path / "a.txt", "y")
        assert stat.S_IMODE((tmp_path / "a.txt").stat().st_mode) == 0o600, "a replaced file keeps its mode"
        write_text_atomic(str(tmp_path / "a.txt"), "z")
        assert (tmp_path / "a.txt").read_text() == "z", "a target given as a str"
        assert stat.S_IMODE((tmp_path / "a.txt").stat().st_mode) == 0o600
    finally:
        os.umask(old)


@pytest.mark.parametrize("argv,names", [
    (["--size", "abc"], "--size"),
    (["--size", "10x10"], "--size"),
    (["{tmp}/missing.wwi"], "missing.wwi"),
    (["--screenshot", "{tmp}/no/shot.png"], "shot.png"),
], ids=["size-not-wxh", "size-too-small", "project-missing", "screenshot-folder-missing"])
def test_gui_bad_arguments_are_one_line_before_any_window(argv, names, tmp_path, capsys):
    from waterway_gui.gui.app import main as gui_main

    code = gui_main([a.format(tmp=tmp_path) for a in argv])
    errors, _ = _error_lines(capsys.readouterr().err)
    assert code == 2 and len(errors) == 1 and names in errors[0]


def test_valid_run_folder_with_an_inspector_review_still_reports(tiny_run, tmp_path, capsys):
    """The run-folder checks accept what the pipeline and the review pane write."""
    from shapely.geometry import shape

    from waterway_gui.core.deliver.review import ReviewSet, region_geometries

    run = tmp_path / "run"
    shutil.copytree(tiny_run, run)
    geoms = region_geometries(run)
    ids = sorted(geoms)
    reviews = ReviewSet()
    reviews.set(geoms[ids[0]], "erosion", 2, "bank slip", "inspector")
    reviews.merge([geoms[ids[1]], geoms[ids[2]]], "inspector")
    x0, y0, x1, y1 = shape(geoms[ids[0]]).bounds
    reviews.add_manual([(x0, y0), (x1, y0), (x1, y1)], "inspector")
    reviews.save(run / "review.json")
    code, out, err = _call(["report", str(run), "--max-regions", "1"], capsys)
    assert code == 0 and "report written" in out, err


@pytest.mark.parametrize("case", ["corrupt-project", "folder-without-run", "corrupt-review"])
def test_gui_batch_screenshot_never_hangs_on_a_bad_path(case, tiny_run, tmp_path):
    """`waterway-gui PATH --screenshot` ends, with the screenshot, on a path it cannot show;
    an error shown in the window makes the exit status 2 and names the path in the log."""
    import subprocess

    if case == "corrupt-project":
        target = tmp_path / "bad.wwi"
        target.write_text("{not json")
    elif case == "folder-without-run":
        target = tmp_path / "flights"
        target.mkdir()
    else:
        target = tmp_path / "run"
        shutil.copytree(tiny_run, target)
        (target / "review.json").write_text('{"reviews": [{"geometry": 5}')
    shot = tmp_path / "shot.png"
    env = dict(os.environ, QT_QPA_PLATFORM="offscreen")
    p = subprocess.run([sys.executable, "-m", "waterway_gui.gui.app", str(target), "--screenshot", str(shot)],
                       capture_output=True, text=True, timeout=120, env=env)
    assert shot.exists() and p.returncode == 2, (p.returncode, p.stderr)


def _run_outputs(folder: Path) -> dict[str, object]:
    """What a run delivers, compared by content (pixels, table text), not by file bytes."""
    out: dict[str, object] = {}
    for name in ("before_dom.tif", "after_dom.tif", "change_magnitude.tif"):
        with rasterio.open(folder / name) as ds:
            out[name] = hashlib.sha256(ds.read().tobytes()).hexdigest()
    out["changes.csv"] = (folder / "changes.csv").read_text()
    figures = json.loads((folder / "run.json").read_text())["figures"]
    out["figures"] = {k: figures.get(k) for k in ("threshold", "regions", "changed_area_m2")}
    return out


def test_a_run_killed_at_any_point_then_rerun_gives_the_same_result(tmp_path, tiny, tiny_run):
    """SIGKILL early and late in a run (1.5 s and 4 s after its start; the whole run takes
    10-13 s here), then the same command again: the rerun, reusing what the killed run finished,
    delivers what an uninterrupted run delivered and leaves no hidden temporary file."""
    import signal
    import subprocess
    import time

    def argv(out: Path) -> list[str]:
        return [sys.executable, "-m", "waterway_gui.cli", "run", str(tiny / "before"), str(tiny / "after"),
                "--out", str(out), "--refine", "none", "-q"]

    want = _run_outputs(tiny_run)
    for delay in (1.5, 4.0):
        out = tmp_path / f"killed_{delay}"
        p = subprocess.Popen(argv(out), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        time.sleep(delay)
        p.send_signal(signal.SIGKILL)
        p.wait()
        rerun = subprocess.run(argv(out), capture_output=True, text=True)
        assert rerun.returncode == 0, rerun.stderr
        assert _run_outputs(out) == want, delay
        assert not [f.name for f in out.iterdir() if f.name.startswith(".") and "partial" in f.name]


@pytest.mark.parametrize("command", ["ortho", "detect"])
def test_a_step_that_cannot_fit_on_the_disk_stops_before_writing(command, tmp_path, tiny, tiny_run, capsys,
                                                                  monkeypatch):
    """A DOM or a detection larger than the free space stops before it writes anything: one line
    naming the output folder and the space needed and free, exit 3 (the environment), the folder
    as it was; with the space there, the same command completes."""
    import shutil as sh
    from collections import namedtuple

    from waterway_gui.core import diskspace

    real = sh.disk_usage
    usage = namedtuple("usage", "total used free")
    monkeypatch.setattr(diskspace.shutil, "disk_usage", lambda p: usage(10**9, 10**9 - 200_000, 200_000))
    out = tmp_path / "out"
    out.mkdir()
    (out / "kept.txt").write_text("an earlier file")
    if command == "ortho":
        argv = ["ortho", str(tiny / "before"), "--out", str(out / "dom.tif")]
    else:
        argv = ["detect", str(tiny_run / "before_dom.tif"), str(tiny_run / "after_dom.tif"), "--out", str(out)]
    before = _snapshot(out)
    code, _, err = _call(argv, capsys)
    errors, _ = _error_lines(err)
    assert code == 3 and len(errors) == 1, err
    assert "not enough free disk space" in errors[0] and str(out) in errors[0] and "0.2 MB is free" in errors[0]
    assert _snapshot(out) == before and sorted(p.name for p in out.iterdir()) == ["kept.txt"]
    monkeypatch.setattr(diskspace.shutil, "disk_usage", real)
    code, _, err = _call(argv, capsys)
    assert code == 0, err


def test_a_pair_of_doms_that_cannot_fit_is_refused_before_the_first(tmp_path, tiny, capsys, monkeypatch):
    """The DOM step checks the space for both epochs' DOMs before it begins the first: free
    space for one DOM of the pair but not for two stops the run with no DOM begun."""
    from collections import namedtuple

    from waterway_gui.core import diskspace
    from waterway_gui.core.ortho import mosaic

    grids = []
    real = mosaic.require_dom_space

    def spy(folder, grid, count=1, name="", compression="deflate"):
        grids.append((grid.width * grid.height, count))
        return real(folder, grid, count, name, compression)

    monkeypatch.setattr("waterway_gui.core.pipeline.require_dom_space", spy)
    usage = namedtuple("usage", "total used free")
    free = {"bytes": 10**12}
    monkeypatch.setattr(diskspace.shutil, "disk_usage", lambda p: usage(10**13, 0, free["bytes"]))
    out = tmp_path / "run"
    argv = ["run", str(tiny / "before"), str(tiny / "after"), "--out", str(out), "--refine", "none", "-q"]
    # One DOM's peak and a half: enough for the first DOM, not for the pair.
    monkeypatch.setattr(mosaic, "build_mosaic", lambda *a, **k: pytest.fail("a DOM was begun"))
    probe = diskspace.dom_peak_bytes(1, 1, "direct")
    free["bytes"] = 1
    code, _, err = _call(argv, capsys)
    errors, _ = _error_lines(err)
    assert code == 3 and len(errors) == 1 and "2 DOMs" in errors[0] and str(out) in errors[0], err
    px, count = grids[-1]
    assert count == 2 and px > 0
    free["bytes"] = int(1.5 * px * probe)
    grids.clear()
    code, _, err = _call(argv, capsys)
    assert code == 3 and "2 DOMs" in err and grids == [(px, 2)]
    assert not list(out.glob("*dom*"))
