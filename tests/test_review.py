"""Inspector review: classify three regions, save, reopen, rerun detection, report."""

import os

os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")

import shutil  # noqa: E402

import pytest  # noqa: E402
from pypdf import PdfReader  # noqa: E402
from PySide6.QtCore import QSettings  # noqa: E402

from waterway_gui.core.actions import rethreshold  # noqa: E402
from waterway_gui.core.deliver.report import build_report  # noqa: E402
from waterway_gui.core.deliver.review import attach, export_reviewed, load_reviews  # noqa: E402
from waterway_gui.gui.main_window import MainWindow  # noqa: E402


@pytest.fixture(scope="module")
def run_dir(sim_small, pair_run, tmp_path_factory):
    """The shared run of the small pair, detected again at threshold 20 (the refine and DOM
    steps are reused: their inputs are the same)."""
    import shutil

    from waterway_gui.cli import main

    out = tmp_path_factory.mktemp("review_run") / "run"
    shutil.copytree(pair_run, out)
    assert main(["run", str(sim_small / "before"), str(sim_small / "after"), "--out", str(out),
                 "--change-method", "difference", "--threshold", "20", "-q"]) == 0
    return out


def _window(qtbot, tmp_path):
    w = MainWindow(QSettings(str(tmp_path / "s.ini"), QSettings.IniFormat))
    qtbot.addWidget(w)
    w.show()
    return w


def test_review_three_regions_survives_reopen_and_rerun(qtbot, run_dir, tmp_path):
    work = tmp_path / "run"
    shutil.copytree(run_dir, work)
    w = _window(qtbot, tmp_path)
    with qtbot.waitSignal(w.run_loaded, timeout=60000):
        w.files.open_path(work)
    assert len(w.data.regions) >= 3, "the test survey must give at least three regions"
    decisions = [("erosion", 3, "dike head gone"), ("deposition", 2, "new sand"), ("false alarm", 0, "wet rock shine")]
    for cls, sev, comment in decisions:
        w.review.step(1)
        c = w.change
        c.review_class.setCurrentIndex(c.review_class.findData(cls))
        c.review_severity.setValue(sev)
        c.review_comment.setText(comment)
        c.review_apply.click()
    assert (work / "review.json").exists()
    ids = [int(r["id"]) for r in w.review.rows[:3]]
    # Undo the last decision (on disk too), redo it.
    def on_disk():
        return sorted(r.change_class for r in load_reviews(work / "review.json").reviews if r.reviewed)

    assert on_disk() == ["deposition", "erosion", "false alarm"] and w.act_undo.isEnabled()
    w.act_undo.trigger()
    assert on_disk() == ["deposition", "erosion"] and w.act_redo.isEnabled()
    w.act_redo.trigger()
    assert on_disk() == ["deposition", "erosion", "false alarm"] and not w.act_redo.isEnabled()
    # Reopen in a new window: the reviews are back.
    w2 = _window(qtbot, tmp_path)
    with qtbot.waitSignal(w2.run_loaded, timeout=60000):
        w2.files.open_path(work)
    assert {w2.review.attached[i].change_class for i in ids} == {"erosion", "deposition", "false alarm"}
    # Rerun detection with a slightly different threshold: regions get new ids and shapes.
    rethreshold(work, 21.5)
    attached = attach(work, load_reviews(work / "review.json"))
    assert sorted(r.change_class for r in attached.values() if r.reviewed)[:3] == \
        sorted(["deposition", "erosion", "false alarm"])
    gj, cp = export_reviewed(work, load_reviews(work / "review.json"), tmp_path)
    text = cp.read_text()
    assert "dike head gone" in text and "false alarm" in text
    # The report shows the classes and leaves the false alarm out.
    pdf = build_report(work, tmp_path / "r.pdf")
    report = "\n".join(p.extract_text() for p in PdfReader(str(pdf)).pages)
    assert "erosion" in report and "deposition" in report and "dike head gone" in report
    assert "wet rock shine" not in report and "1 false alarm(s) left out" in report


def _click_world(qtbot, w, x, y, double=False):
    """A real mouse click on the map at world coordinates (easting, northing)."""
    from PySide6.QtCore import QPointF, Qt

    vp = w.map.mapFromScene(w.map.vb.mapViewToScene(QPointF(x, y)))
    if double:
        qtbot.mouseDClick(w.map.viewport(), Qt.LeftButton, pos=vp)
    else:
        qtbot.mouseClick(w.map.viewport(), Qt.LeftButton, pos=vp)


def _free_square(w, half):
    """Centre of a square of side 2*half inside the after DOM that touches no detected region."""
    import numpy as np
    from shapely.geometry import box, shape

    regions = [shape(r["geometry"]) for r in w.review.rows]
    x0, y0, x1, y1 = w.data.after.bounds
    for fx in np.linspace(0.2, 0.8, 7):
        for fy in np.linspace(0.2, 0.8, 7):
            cx, cy = x0 + fx * (x1 - x0), y0 + fy * (y1 - y0)
            sq = box(cx - half, cy - half, cx + half, cy + half)
            if not any(sq.buffer(2).intersects(g) for g in regions):
                return cx, cy
    raise AssertionError("no free square on the test DOM")


def test_draw_merge_split_survive_reopen_rerun_export_and_report(qtbot, run_dir, tmp_path):
    from PySide6.QtCore import QItemSelectionModel, Qt

    work = tmp_path / "run"
    shutil.copytree(run_dir, work)
    w = _window(qtbot, tmp_path)
    w.resize(1366, 768)
    with qtbot.waitSignal(w.run_loaded, timeout=60000):
        w.files.open_path(work)
    detected = [r for r in w.review.rows if r["source"] == "detected"]
    assert len(detected) >= 4, "the test survey must give at least four regions"
    n0 = len(w.review.rows)

    # 1. Draw a region the detector missed: four corners clicked on the map, Enter to finish.
    cx, cy = _free_square(w, 4.0)
    w.map.zoom_to((cx - 6, cy - 6, cx + 6, cy + 6), pad=0.2)
    qtbot.wait(50)
    w.change.draw_button.click()
    for dx, dy in ((-4, -4), (4, -4), (4, 4), (-4, 4)):
        _click_world(qtbot, w, cx + dx, cy + dy)
    assert len(w.map.sketch_points) == 4
    qtbot.keyClick(w.map, Qt.Key_Return)
    assert len(w.review.rows) == n0 + 1
    cur = w.review.rows[w.review.index]
    assert cur["source"] == "manual"
    assert abs(cur["area_m2"] - 64.0) < 64.0 * 0.1, "the drawn square is 8 m x 8 m"
    c = w.change
    c.review_class.setCurrentIndex(c.review_class.findData("rockfall / collapse"))
    c.review_severity.setValue(2)
    c.review_comment.setText("missed by the detector")
    c.review_apply.click()

    # 2. Merge the second and third largest detected regions (Ctrl-selection in the table).
    a, b = detected[1], detected[2]
    c.table.clearSelection()
    for rid in (a["id"], b["id"]):
        row = next(i for i in range(c.table.rowCount()) if int(c.table.item(i, 0).text()) == rid)
        c.table.selectionModel().select(c.table.model().index(row, 0),
                                        QItemSelectionModel.Select | QItemSelectionModel.Rows)
    c.merge_button.click()
    merged = w.review.rows[w.review.index]
    assert merged["source"] == "merged"
    assert abs(merged["area_m2"] - (a["area_m2"] + b["area_m2"])) < 0.05 * (a["area_m2"] + b["area_m2"])
    assert {a["id"], b["id"]}.isdisjoint(int(r["id"]) for r in w.review.rows)
    assert len(w.review.rows) == n0

    # 3. Split the largest region along a vertical line through its centroid (double-click ends).
    big = detected[0]
    w.review.zoom_region(int(big["id"]))
    qtbot.wait(50)
    c.split_button.click()
    x = big["centroid_e"]
    _click_world(qtbot, w, x, big["bbox_ymax"] + 2)
    _click_world(qtbot, w, x, big["bbox_ymin"] - 2)
    _click_world(qtbot, w, x, big["bbox_ymin"] - 2, double=True)
    parts = [r for r in w.review.rows if r["source"] == "split"]
    assert len(parts) >= 2
    assert abs(sum(p["area_m2"] for p in parts) - big["area_m2"]) < 0.05 * big["area_m2"]
    assert int(big["id"]) not in [int(r["id"]) for r in w.review.rows]
    sources = sorted(r["source"] for r in w.review.rows if r["source"] != "detected")

    # 4. Reopen: the same edits come back from review.json.
    w2 = _window(qtbot, tmp_path)
    with qtbot.waitSignal(w2.run_loaded, timeout=60000):
        w2.files.open_path(work)
    assert sorted(r["source"] for r in w2.review.rows if r["source"] != "detected") == sources
    drawn = next(r for r in w2.review.rows if r["source"] == "manual")
    assert w2.review.attached[int(drawn["id"])].comment == "missed by the detector"

    # 5. Rerun detection with another threshold: the edits still replace what they cover.
    rethreshold(work, 21.5)
    from shapely.geometry import shape

    from waterway_gui.core.deliver.review import reviewed_regions

    rows, attached = reviewed_regions(work, load_reviews(work / "review.json"))
    assert sorted(r["source"] for r in rows if r["source"] != "detected") == sources
    edits = [shape(r["geometry"]) for r in rows if r["source"] != "detected"]
    for r in rows:
        if r["source"] == "detected":
            g = shape(r["geometry"])
            assert sum(g.intersection(e).area for e in edits) <= 0.5 * g.area

    # 6. Export and report carry the inspector's regions.
    gj, cp = export_reviewed(work, load_reviews(work / "review.json"), tmp_path)
    import json

    feats = json.loads(gj.read_text())["features"]
    manual = [f for f in feats if f["properties"]["source"] == "manual"]
    assert len(manual) == 1 and manual[0]["properties"]["class"] == "rockfall / collapse"
    lon, lat = manual[0]["geometry"]["coordinates"][0][0]
    assert 100 < lon < 125 and 20 < lat < 40, "exported in WGS84 lon/lat"
    assert "missed by the detector" in cp.read_text()
    pdf = build_report(work, tmp_path / "r2.pdf", max_regions=20)
    report = "\n".join(p.extract_text() for p in PdfReader(str(pdf)).pages)
    assert "drawn by the inspector" in report and "missed by the detector" in report
    assert "(merged)" in report and "(split)" in report


def test_unreadable_review_file_is_kept_and_the_run_still_opens(qtbot, run_dir, tmp_path):
    """A corrupt review.json: the run opens without its reviews, the error names the file, and
    the first save copies the unreadable file aside instead of replacing what it held."""
    work = tmp_path / "run"
    shutil.copytree(run_dir, work)
    broken = '{"reviews": [{"change_class": "erosion", '
    (work / "review.json").write_text(broken)
    w = _window(qtbot, tmp_path)
    with qtbot.waitSignal(w.run_loaded, timeout=60000):
        w.files.open_path(work)
    assert w.errors_shown == 1 and "review.json" in w.log.toPlainText()
    assert w.data.regions and w.review.rows
    w.review.step(1)
    c = w.change
    c.review_class.setCurrentIndex(c.review_class.findData("scour"))
    c.review_apply.click()
    kept = list(work.glob("review.unreadable-*.json"))
    assert len(kept) == 1 and kept[0].read_text() == broken
    assert [r.change_class for r in load_reviews(work / "review.json").reviews] == ["scour"]
