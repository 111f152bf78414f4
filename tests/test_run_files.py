"""The validating readers of a run folder's files (``core.runfiles`` and the readers built on it):
each malformed file is refused with an error naming the file and the field, the files a run
writes are accepted, and the GUI opened on a malformed run folder shows the error and stays
usable (never waits on a failed load)."""

from __future__ import annotations

import copy
import json
import os
import shutil
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from waterway_gui.core import runfiles
from waterway_gui.core.deliver.review import load_reviews
from waterway_gui.core.errors import InputError, WaterwayWarning
from waterway_gui.core.project import load_project
from waterway_gui.core.runfolder import RunFolder

FUZZ = settings(max_examples=120, deadline=None, derandomize=True,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory) -> Path:
    """A complete run folder of a 2 x 2 frame simulated pair (no refinement, to be quick)."""
    from waterway_gui.cli import main
    from waterway_gui.core.sim.simulate import SimConfig, simulate

    base = tmp_path_factory.mktemp("run_files")
    simulate(base / "sim", SimConfig(n_strips=2, frames_per_strip=2, scale=0.08))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", WaterwayWarning)
        code = main(["run", str(base / "sim" / "before"), str(base / "sim" / "after"), "--out", str(base / "run"),
                     "--refine", "none", "-q"])
    assert code == 0
    return base / "run"


def _json_edit(name: str, edit: Callable[[dict], object]) -> Callable[[Path], None]:
    """``name`` rewritten with ``edit`` applied to its document (in place, or what it returns)."""
    def apply(run: Path) -> None:
        doc = json.loads((run / name).read_text())
        out = edit(doc)
        (run / name).write_text(json.dumps(doc if out is None else out))
    return apply


def _pop(*keys) -> Callable[[dict], None]:
    def edit(doc: dict) -> None:
        node = doc
        for k in keys[:-1]:
            node = node[k]
        del node[keys[-1]]
    return edit


def _text(name: str, text: str | bytes) -> Callable[[Path], None]:
    def apply(run: Path) -> None:
        (run / name).write_bytes(text if isinstance(text, bytes) else text.encode())
    return apply


def _csv_edit(name: str, edit: Callable[[list[list[str]]], None]) -> Callable[[Path], None]:
    def apply(run: Path) -> None:
        rows = [line.split(",") for line in (run / name).read_text().splitlines()]
        edit(rows)
        (run / name).write_text("\n".join(",".join(r) for r in rows) + "\n")
    return apply


def _drop_column(col: str) -> Callable[[list[list[str]]], None]:
    def edit(rows: list[list[str]]) -> None:
        k = rows[0].index(col)
        for r in rows:
            del r[k]
    return edit


def _set_cell(col: str, value: str, line: int = 1) -> Callable[[list[list[str]]], None]:
    def edit(rows: list[list[str]]) -> None:
        rows[line][rows[0].index(col)] = value
    return edit


def _review(reviews) -> Callable[[Path], None]:
    return _text("review.json", json.dumps(reviews))


def _a_review(run: Path, **fields) -> dict:
    """A review of the run's first region, with ``fields`` changed."""
    from waterway_gui.core.deliver.review import region_geometries

    geom = next(iter(region_geometries(run).values()))
    return {"geometry": geom, "change_class": "erosion", "severity": 2, "comment": "", "reviewer": "x",
            "time": "", "source": "detected", **fields}


def _review_with(**fields) -> Callable[[Path], None]:
    def apply(run: Path) -> None:
        (run / "review.json").write_text(json.dumps({"format": 1, "reviews": [_a_review(run, **fields)]}))
    return apply


def _and(*edits: Callable[[Path], None]) -> Callable[[Path], None]:
    def apply(run: Path) -> None:
        for e in edits:
            e(run)
    return apply


def _set(*keys: str, value) -> Callable[[dict], None]:
    def edit(doc: dict) -> None:
        node = doc
        for k in keys[:-1]:
            node = node[k]
        node[keys[-1]] = value
    return edit


def _reader(name: str) -> Callable[[Path], object]:
    """The core reader of file ``name`` of a run folder."""
    def read(run: Path) -> object:
        folder = RunFolder(run)
        if name == "run.json":
            return folder.load_run()
        if name.startswith("step_"):
            return folder.load_step(name[5:-5])
        if name == "review.json":
            return load_reviews(folder.review_json)
        if name == "changes.csv":
            return folder.region_rows()
        if name == "changes.geojson":
            return runfiles.read_region_features(folder.changes_geojson)
        if name.endswith("_ekf.csv"):
            return runfiles.read_residual_rows(run / name)
        if name.endswith("_pos_refined.csv"):
            return runfiles.read_refined_pos(run / name)
        if name.endswith("_footprints.geojson"):
            return runfiles.read_footprint_collection(run / name)
        raise AssertionError(name)
    return read


@dataclass
class Bad:
    """One malformed run-folder file: which, how it is made, what the error must name."""

    id: str
    file: str
    make: Callable[[Path], None]
    names: str
    gui: bool = False    # one of the cases the GUI is opened on (one or more per file it reads)


BAD = [
    # run.json
    Bad("run-figures-string", "run.json", _json_edit("run.json", _set("figures", value="x")), "'figures'", gui=True),
    Bad("run-list", "run.json", _json_edit("run.json", lambda d: []), "JSON object"),
    Bad("run-truncated", "run.json", _text("run.json", '{"figures": {'), "not valid JSON", gui=True),
    Bad("run-not-utf8", "run.json", _text("run.json", b'{"title": "\xff"}'), "UTF-8"),
    Bad("run-parameters-list", "run.json", _json_edit("run.json", _set("parameters", value=[])), "'parameters'"),
    Bad("run-epsg-text", "run.json", _json_edit("run.json", _set("crs_epsg", value="utm")), "'crs_epsg'"),
    Bad("run-gsd-text", "run.json", _json_edit("run.json", _set("gsd", value="fine")), "'gsd'"),
    Bad("run-class-bounds-text", "run.json",
        _json_edit("run.json", _set("figures", "class_bounds", value="x")), "figures.class_bounds"),
    Bad("run-regions-text", "run.json", _json_edit("run.json", _set("figures", "regions", value="many")),
        "figures.regions"),
    Bad("run-repair-without-image", "run.json",
        _json_edit("run.json", _set("figures", "before_repairs", value=[{"problem": "p", "action": "a"}])),
        "before_repairs[1]", gui=True),
    Bad("run-seam-check-list", "run.json",
        _json_edit("run.json", _set("figures", "before_seam_check", value=[1])), "figures.before_seam_check"),
    Bad("run-seam-check-flagged-numbers", "run.json",
        _json_edit("run.json", _set("figures", "after_seam_check", "flagged", value=[1, 2])), "flagged", gui=True),
    Bad("run-weights-text", "run.json",
        _json_edit("run.json", _set("parameters", "change", "weights", value=[1, "a", 1])), "weights"),
    Bad("run-change-string", "run.json", _json_edit("run.json", _set("parameters", "change", value="x")),
        "parameters.change"),
    Bad("run-survey-relative-number", "run.json",
        _json_edit("run.json", _set("surveys_relative", "before", value=5)), "surveys_relative.before"),
    Bad("run-timing-text", "run.json", _json_edit("run.json", _set("timings_s", "detect", value="slow")),
        "timings_s.detect"),
    # step files (read by the pipeline's resume, not by the GUI)
    Bad("step-figures-list", "step_detect.json", _json_edit("step_detect.json", _set("figures", value=[])),
        "'figures'"),
    Bad("step-key-number", "step_dom.json", _json_edit("step_dom.json", _set("key", value=5)), "'key'",
        gui=False),
    Bad("step-truncated", "step_refine.json", _text("step_refine.json", "{"), "not valid JSON"),
    # review.json
    Bad("review-list", "review.json", _review([]), "JSON object", gui=True),
    Bad("review-reviews-object", "review.json", _review({"reviews": {"a": 1}}), "'reviews'"),
    Bad("review-item-number", "review.json", _review({"reviews": [1]}), "review 1"),
    Bad("review-geometry-string", "review.json", _review({"reviews": [{"geometry": "x"}]}), "'geometry'", gui=True),
    Bad("review-geometry-point", "review.json",
        _review({"reviews": [{"geometry": {"type": "Point", "coordinates": [1, 2]}}]}), "'geometry'"),
    Bad("review-severity-text", "review.json", _review_with(severity="high"), "severity"),
    Bad("review-comment-number", "review.json", _review_with(comment=5), "comment"),
    Bad("review-truncated", "review.json", _text("review.json", '{"reviews": [{"geometry": 5}'), "not valid JSON"),
    # changes.csv
    Bad("changes-csv-without-id", "changes.csv", _csv_edit("changes.csv", _drop_column("id")), "id", gui=True),
    Bad("changes-csv-area-text", "changes.csv", _csv_edit("changes.csv", _set_cell("area_m2", "abc")),
        "column area_m2", gui=True),
    Bad("changes-csv-id-fraction", "changes.csv", _csv_edit("changes.csv", _set_cell("id", "1.5")), "column id"),
    Bad("changes-csv-duplicate-id", "changes.csv", _csv_edit("changes.csv", _set_cell("id", "1", line=2)),
        "same id"),
    Bad("changes-csv-ragged", "changes.csv", _csv_edit("changes.csv", lambda rows: rows[1].pop()), "line 2"),
    Bad("changes-csv-empty", "changes.csv", _text("changes.csv", ""), "no header"),
    Bad("changes-csv-binary", "changes.csv", _text("changes.csv", bytes(range(256))), "changes.csv"),
    # changes.geojson (the GUI reads it to outline the regions; the report with a review)
    Bad("changes-geojson-corrupt-beside-a-review", "changes.geojson",
        _and(_review({"format": 1, "reviews": []}), _text("changes.geojson", '{"type": "Feat')),
        "not valid JSON", gui=True),
    Bad("changes-geojson-features-object", "changes.geojson",
        _json_edit("changes.geojson", _set("features", value={})), "'features'"),
    Bad("changes-geojson-no-id", "changes.geojson",
        _json_edit("changes.geojson", _pop("features", 0, "properties", "id")), "region id", gui=True),
    Bad("changes-geojson-geometry-line", "changes.geojson",
        _json_edit("changes.geojson", _set("features", 0, "geometry",
                                           value={"type": "LineString", "coordinates": [[0, 0], [1, 1]]})),
        "'geometry'"),
    # residual tables, refined POS, footprints
    Bad("residuals-other-columns", "before_ekf.csv", _text("before_ekf.csv", "frame,error\na,1\n"),
        "missing column(s) image, strip, innovation_px", gui=True),
    Bad("residuals-strip-text", "before_ekf.csv", _csv_edit("before_ekf.csv", _set_cell("strip", "A")),
        "column strip"),
    Bad("residuals-innovation-text", "after_ekf.csv",
        _csv_edit("after_ekf.csv", _set_cell("innovation_px", "big")), "column innovation_px"),
    Bad("pos-refined-without-lat", "before_pos_refined.csv",
        _csv_edit("before_pos_refined.csv", _drop_column("lat")), "lat"),
    Bad("pos-refined-latitude-95", "after_pos_refined.csv",
        _csv_edit("after_pos_refined.csv", _set_cell("lat", "95")), "out of range", gui=True),
    Bad("footprints-without-image", "before_footprints.geojson",
        _json_edit("before_footprints.geojson", _pop("features", 0, "properties", "image")),
        "image name", gui=True),
]


@pytest.fixture
def bad_run(request, tiny_run, tmp_path) -> tuple[Bad, Path]:
    case: Bad = request.param
    run = tmp_path / "run"
    shutil.copytree(tiny_run, run)
    case.make(run)
    return case, run


@pytest.mark.parametrize("bad_run", BAD, ids=[b.id for b in BAD], indirect=True)
def test_the_reader_refuses_the_file_naming_it_and_the_field(bad_run):
    case, run = bad_run
    with pytest.raises(InputError) as err:
        _reader(case.file)(run)
    message = str(err.value)
    assert case.file in message and case.names in message, message
    assert err.value.path is not None and err.value.path.name == case.file


READ_BY_THE_CORE = ["run.json", "step_refine.json", "step_dom.json", "step_detect.json", "changes.csv",
                    "changes.geojson", "before_ekf.csv", "after_ekf.csv", "before_pos_refined.csv",
                    "after_pos_refined.csv", "before_footprints.geojson", "after_footprints.geojson"]


@pytest.mark.parametrize("name", READ_BY_THE_CORE)
def test_the_files_a_run_writes_are_accepted(tiny_run, name):
    assert _reader(name)(tiny_run)


def test_a_review_the_review_pane_writes_is_accepted(tiny_run, tmp_path):
    from waterway_gui.core.deliver.review import ReviewSet, region_geometries, save_review

    run = tmp_path / "run"
    shutil.copytree(tiny_run, run)
    geoms = list(region_geometries(run).values())
    reviews = ReviewSet()
    reviews.set(geoms[0], "erosion", 2, "bank slip", "inspector")
    reviews.merge(geoms[1:3], "inspector")
    save_review(run, reviews)
    assert len(load_reviews(run / "review.json").reviews) == 2
    assert len(RunFolder(run).region_rows()) == len(geoms)


def test_the_cli_report_and_the_gui_share_the_readers(tiny_run, tmp_path, capsys):
    """The report refuses the malformed file the GUI refuses, with the same words."""
    from waterway_gui.cli import main

    run = tmp_path / "run"
    shutil.copytree(tiny_run, run)
    _text("before_ekf.csv", "frame,error\na,1\n")(run)
    assert main(["report", str(run), "--out", str(tmp_path / "r.pdf")]) == 2
    err = capsys.readouterr().err
    assert "before_ekf.csv: missing column(s) image, strip, innovation_px" in err and "Traceback" not in err


# --- project files -----------------------------------------------------------------------------

BAD_PROJECTS = [("run_dir", 5), ("before", ["a"]), ("name", None), ("weights", "abc"), ("weights", [1, 1]),
                ("weights", [0, 0, 0]), ("view", []), ("view", {"threshold": "high"}), ("gsd", -1),
                ("gsd", "fine"), ("threshold", -3), ("normalize", "yes"), ("crs_epsg", "EPSG:4326"),
                ("min_area_m2", True), ("hysteresis", 5)]


@pytest.mark.parametrize("key, value", BAD_PROJECTS, ids=[f"{k}={v!r}" for k, v in BAD_PROJECTS])
def test_a_wrongly_typed_project_file_is_refused_naming_the_field(tmp_path, key, value):
    path = tmp_path / "edited.wwi"
    path.write_text(json.dumps({"format": 1, "before": "b", "run_dir": "run", key: value}))
    with pytest.raises(InputError) as err:
        load_project(path)
    assert "edited.wwi" in str(err.value) and f"'{key}" in str(err.value), str(err.value)


# --- Hypothesis over the readers ---------------------------------------------------------------

json_value = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=8),
    lambda children: st.lists(children, max_size=3) | st.dictionaries(st.text(max_size=6), children, max_size=3),
    max_leaves=8)
RUN_PATHS = [k.split(".") for k in [*runfiles._RUN_FIELDS, "figures", "parameters", "timings_s", "grid",
                                     "surveys_relative", "parameters.change"]]
RUN_PATHS += [["figures", *k.split(".")] for k in runfiles._FIGURE_FIELDS]
RUN_PATHS += [["parameters", "change", k] for k in runfiles._CHANGE_FIELDS]


def _put(doc: dict, keys: list[str], value) -> dict:
    node = doc
    for k in keys[:-1]:
        if not isinstance(node.get(k), dict):
            node[k] = {}
        node = node[k]
    node[keys[-1]] = value
    return doc


@FUZZ
@given(st.lists(st.tuples(st.sampled_from(RUN_PATHS), json_value), min_size=1, max_size=3))
def test_run_json_reader_returns_a_usable_document_or_refuses_it(tiny_run, tmp_path_factory, edits):
    doc = json.loads((tiny_run / "run.json").read_text())
    for keys, value in edits:
        _put(doc, keys, value)
    path = tmp_path_factory.getbasetemp() / "fuzz_run.json"
    path.write_text(json.dumps(doc))
    try:
        out = runfiles.read_run_doc(path)
    except InputError as exc:
        assert "fuzz_run.json" in str(exc)
        return
    from waterway_gui.core.georef.check import check_line

    f = out["figures"]
    assert all(isinstance(out[k], dict) for k in ("parameters", "figures", "timings_s", "surveys_relative"))
    assert isinstance(out["parameters"]["change"], dict)
    for e in ("before", "after"):       # what the CLI, the report and the GUI do with the figures
        if f.get(f"{e}_seam_check"):
            check_line(e, f[f"{e}_seam_check"])
        for r in f.get(f"{e}_repairs") or []:
            assert all(isinstance(r[k], str) for k in ("image", "problem", "action"))
    float(f.get("threshold") or 30.0)
    int(f.get("regions") or 0)
    sorted(f.get("class_bounds") or [])
    int(out.get("crs_epsg") or 4326)


review_item = st.fixed_dictionaries({}, optional={
    "geometry": st.one_of(json_value, st.just({"type": "Polygon", "coordinates": [[[0, 0], [1, 0], [1, 1], [0, 0]]]})),
    "change_class": json_value, "severity": json_value, "comment": json_value, "source": json_value})
review_doc = st.one_of(json_value, st.fixed_dictionaries({"reviews": st.one_of(json_value, st.lists(review_item,
                                                                                                     max_size=3))}))


@FUZZ
@given(review_doc)
def test_review_reader_returns_reviews_or_refuses_the_file(tmp_path_factory, doc):
    path = tmp_path_factory.getbasetemp() / "fuzz_review.json"
    path.write_text(json.dumps(doc))
    try:
        reviews = load_reviews(path)
    except InputError as exc:
        assert "fuzz_review.json" in str(exc)
        return
    for r in reviews.reviews:
        reviews.shape_of(r)
        assert isinstance(r.change_class, str) and isinstance(r.severity, int)


_CELLS = ["1", "2", "1.5", "", "nan", "abc", "-1", "1e400", "é", '"a,b"']


@FUZZ
@given(st.lists(st.sampled_from([*runfiles.REGION_COLUMNS, "significance", "class", "x"]), max_size=16),
       st.lists(st.lists(st.sampled_from(_CELLS), max_size=16), max_size=4))
def test_region_table_reader_returns_rows_the_review_converts_or_refuses_them(tmp_path_factory, header, rows):
    from waterway_gui.core.deliver.review import load_region_rows

    run = tmp_path_factory.getbasetemp() / "fuzz_csv"
    run.mkdir(exist_ok=True)
    (run / "changes.csv").write_text("\n".join(",".join(r) for r in [header, *rows]) + "\n")
    try:
        converted = load_region_rows(run)
    except InputError as exc:
        assert "changes.csv" in str(exc)
        return
    assert all(isinstance(r["id"], int) and isinstance(r["area_m2"], float) for r in converted)


@FUZZ
@given(st.one_of(json_value, st.fixed_dictionaries({"features": st.lists(st.fixed_dictionaries({}, optional={
    "properties": st.one_of(json_value, st.fixed_dictionaries({"id": json_value, "image": json_value})),
    "geometry": json_value}), max_size=3)})))
def test_geojson_readers_return_features_or_refuse_the_file(tmp_path_factory, doc):
    path = tmp_path_factory.getbasetemp() / "fuzz.geojson"
    path.write_text(json.dumps(doc))
    for read in (runfiles.read_region_features, lambda p: runfiles.read_footprint_collection(p)["features"]):
        try:
            feats = read(path)
        except InputError as exc:
            assert "fuzz.geojson" in str(exc)
            continue
        assert isinstance(feats, list) and all(isinstance(f["properties"], dict) for f in feats)


# --- the GUI on each malformed run folder --------------------------------------------------------

os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")
GUI_BAD = [b for b in BAD if b.gui]


def _open_and_wait(qtbot, window, path: Path, timeout_ms: int = 20000) -> str:
    """Open ``path`` and wait for the load's end: "loaded", "failed", or "not started" (the open
    was refused at once); a hang fails the test after the timeout."""
    outcome: list[str] = []
    window.run_loaded.connect(lambda: outcome.append("loaded"))
    window.task_done.connect(lambda name, ok: None if ok else outcome.append("failed"))
    if not window.files.open_path(path):
        return "not started"
    qtbot.waitUntil(lambda: bool(outcome), timeout=timeout_ms)
    qtbot.waitUntil(lambda: not window.tasks.busy(), timeout=timeout_ms)
    return outcome[0]


def _usable(qtbot, window, good: Path) -> None:
    """The window still opens and shows a good run folder after the failure."""
    before = window.errors_shown
    assert _open_and_wait(qtbot, window, good) == "loaded", getattr(window, "_last_error", None) and \
        window._last_error.text()
    assert window.errors_shown == before and window.data is not None and window.data.run_dir == good


@pytest.mark.parametrize("bad_run", GUI_BAD, ids=[b.id for b in GUI_BAD], indirect=True)
def test_the_gui_on_a_malformed_run_folder_shows_the_error_and_stays_usable(qtbot, window, bad_run, tiny_run):
    case, run = bad_run
    outcome = _open_and_wait(qtbot, window, run)
    assert window.errors_shown >= 1, f"no error shown ({outcome})"
    shown = window._last_error.text()
    assert case.file in shown, shown
    assert "Error:" not in shown and "Traceback" not in shown
    if case.file == "review.json":
        # The run is shown without its reviews (the file is kept for the inspector).
        assert outcome == "loaded" and window.data is not None
    else:
        assert outcome == "failed"
    _usable(qtbot, window, tiny_run)


@pytest.mark.parametrize("key, value", [("run_dir", 5), ("view", []), ("weights", "abc"), ("before", {"a": 1})])
def test_the_gui_on_a_wrongly_typed_project_file_shows_the_error(qtbot, window, tiny_run, tmp_path, key, value):
    path = tmp_path / "bad.wwi"
    path.write_text(json.dumps({"format": 1, "name": "p", "run_dir": str(tiny_run), key: value}))
    assert _open_and_wait(qtbot, window, path) == "not started"
    assert window.errors_shown == 1 and "bad.wwi" in window._last_error.text()
    assert repr(key) in window._last_error.text()
    _usable(qtbot, window, tiny_run)


def test_a_display_step_that_fails_still_ends_the_task(qtbot, window, tiny_run, monkeypatch):
    """Whatever fails while a loaded run is being shown (a bug, a file changed meanwhile), the
    load ends with the error shown and a failed ``task_done``: nothing waits forever."""
    def broken(data):
        raise RuntimeError("display broke")

    monkeypatch.setattr(window, "_show_run", broken)
    assert _open_and_wait(qtbot, window, tiny_run) == "failed"
    assert "display broke" in window._last_error.text() and not window.tasks.busy()
    monkeypatch.undo()
    _usable(qtbot, window, tiny_run)


def test_batch_screenshot_ends_on_a_malformed_run_folder(tiny_run, tmp_path):
    """`waterway-gui RUN --screenshot` on a run.json whose figures are text ends with status 2
    (an error was shown), within the timeout: it used to wait forever."""
    import subprocess
    import sys

    run = tmp_path / "run"
    shutil.copytree(tiny_run, run)
    BAD[0].make(run)
    shot = tmp_path / "shot.png"
    env = dict(os.environ, QT_QPA_PLATFORM="offscreen")
    p = subprocess.run([sys.executable, "-m", "waterway_gui.gui.app", str(run), "--screenshot", str(shot)],
                       capture_output=True, text=True, timeout=90, env=env)
    assert p.returncode == 2 and shot.exists(), p.stderr
    assert "internal error" not in p.stdout + p.stderr


def test_copy_of_bad_cases_leaves_the_shared_run_untouched(tiny_run):
    """The cases edit copies: the module's run folder is still accepted as a whole."""
    from waterway_gui.cli_checks import check_run_folder

    check_run_folder(tiny_run)
    assert copy.deepcopy(RunFolder(tiny_run).figures())["regions"] >= 1
