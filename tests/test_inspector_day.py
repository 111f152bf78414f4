"""The inspector's day in the desktop application (issue 41), driven as a user drives it: the New
inspection dialog's Browse…, paste and typing; split, merge, Next and Undo in the review; Auto
after a manual threshold; the status bar, the legend and the reviewed CSV."""

import json
import os
import shutil

import numpy as np
import pytest

os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")

from PySide6.QtCore import QPointF, Qt  # noqa: E402
from PySide6.QtGui import QGuiApplication  # noqa: E402
from PySide6.QtWidgets import QApplication, QFileDialog  # noqa: E402
from shapely.geometry import LineString, shape  # noqa: E402
from shapely.ops import split as shp_split  # noqa: E402

from tests.test_review import _free_square  # noqa: E402
from waterway_gui.core.deliver.review import SLIVER_M2, load_reviews, region_row  # noqa: E402
from waterway_gui.core.runfolder import RunFolder  # noqa: E402


@pytest.fixture(scope="module")
def run_dir(pair_run, tmp_path_factory):
    """A copy of the shared run of the small pair, for the tests to copy again and change."""
    out = tmp_path_factory.mktemp("day_run") / "run"
    shutil.copytree(pair_run, out)
    return out


@pytest.fixture
def work(run_dir, tmp_path):
    out = tmp_path / "run"
    shutil.copytree(run_dir, out)
    return out


def _open(qtbot, window, path):
    with qtbot.waitSignal(window.run_loaded, timeout=60000):
        assert window.files.open_path(path)


def _answer_folder_dialog(monkeypatch, path):
    """The next folder dialog is answered with ``path`` (as the inspector would pick it)."""
    monkeypatch.setattr(QFileDialog, "getExistingDirectory", staticmethod(lambda *a, **k: str(path)))


# -- 1. New inspection: every way a folder reaches the field reads it --------------------------

def test_new_inspection_reads_a_folder_picked_pasted_or_typed(qtbot, window, monkeypatch, tmp_path, sim_small):
    from waterway_gui.gui.new_inspection import NewInspectionDialog

    dlg = NewInspectionDialog(None, window.settings, window)
    qtbot.addWidget(dlg)
    dlg.show()
    qtbot.waitExposed(dlg)
    assert not dlg.run_button.isEnabled()
    # Browse… for the before flight: read at once, Run on, "Ready".
    _answer_folder_dialog(monkeypatch, sim_small / "before")
    qtbot.mouseClick(dlg.folders["before"].browse, Qt.LeftButton)
    assert dlg.folders["before"].edit.text() == str(sim_small / "before")
    qtbot.waitUntil(lambda: dlg.table.item(0, 0).text() != "", timeout=30000)
    qtbot.waitUntil(lambda: dlg.status.text().startswith("Ready"), timeout=5000)
    assert dlg.run_button.isEnabled() and dlg.can_run() == (True, "")
    # Browse… for an after folder that cannot be used: read, named, Run off.
    bad = tmp_path / "card"
    bad.mkdir()
    (bad / "DJI_0001.JPG").write_bytes(b"\xff\xd8\xff\xe0truncated")
    _answer_folder_dialog(monkeypatch, bad)
    qtbot.mouseClick(dlg.folders["after"].browse, Qt.LeftButton)
    qtbot.waitUntil(lambda: "cannot be used" in dlg.messages.toPlainText(), timeout=30000)
    assert not dlg.run_button.isEnabled() and "after" in dlg.status.text()
    # Pasted: read once the text stops changing; Run is off until then.
    QGuiApplication.clipboard().setText(str(sim_small / "after"))
    edit = dlg.folders["after"].edit
    edit.setFocus()
    edit.selectAll()
    qtbot.keyClick(edit, Qt.Key_V, Qt.ControlModifier)
    assert edit.text() == str(sim_small / "after")
    assert dlg.table.item(0, 1).text() == "" and dlg.status.text().startswith("Reading")
    qtbot.waitUntil(lambda: dlg.table.item(0, 1).text() != "", timeout=30000)
    qtbot.waitUntil(lambda: dlg.status.text().startswith("Ready: both"), timeout=5000)
    assert "cannot be used" not in dlg.messages.toPlainText() and dlg.run_button.isEnabled()
    dlg.reject()
    # Typed, then Tab to the next field (editingFinished): read at once, not after a typing pause.
    monkeypatch.setattr(NewInspectionDialog, "TYPING_PAUSE_MS", 60000)
    dlg = NewInspectionDialog(None, window.settings, window)
    qtbot.addWidget(dlg)
    dlg.show()
    qtbot.waitExposed(dlg)
    dlg.activateWindow()
    qtbot.waitUntil(lambda: QApplication.activeWindow() is dlg, timeout=5000)
    for epoch in ("before", "after"):
        edit = dlg.folders[epoch].edit
        edit.setFocus()
        qtbot.keyClicks(edit, str(sim_small / epoch))
        assert dlg.status.text().startswith("Reading")
        qtbot.keyClick(edit, Qt.Key_Tab)
        assert not edit.hasFocus()
    qtbot.waitUntil(lambda: dlg.table.item(0, 1).text() != "" and dlg.table.item(0, 0).text() != "", timeout=30000)
    assert dlg.table.item(0, 1).text() == dlg.table.item(0, 0).text()
    # Run: the dialog closes with the folders read as the project's flights.
    dlg.out.edit.setText(str(tmp_path / "out"))
    accepted = []
    dlg.accepted.connect(lambda: accepted.append(dlg.project()))
    qtbot.mouseClick(dlg.run_button, Qt.LeftButton)
    assert accepted and accepted[0].before == str(sim_small / "before") and accepted[0].after == str(sim_small / "after")


# -- 4. The intake lists the per-image repairs `info` lists -------------------------------------

def test_intake_shows_the_per_image_repairs_that_info_lists(qtbot, window, monkeypatch, tmp_path, capsys):
    from waterway_gui.cli import main
    from waterway_gui.core.sim.simulate import Faults, SimConfig, simulate

    simulate(tmp_path / "zg", SimConfig(n_strips=2, frames_per_strip=3, scale=0.08, seed=3, after_epoch=False,
                                        faults=Faults(zero_gimbal=True)))
    folder = tmp_path / "zg" / "before"
    assert main(["info", str(folder), "--json"]) == 0
    images = json.loads(capsys.readouterr().out)["images"]
    notes = {w for r in images for w in r["warnings"]}
    assert any("gimbal angles all 0.00" in w for w in notes)
    dlg = window.new_inspection()
    _answer_folder_dialog(monkeypatch, folder)
    qtbot.mouseClick(dlg.folders["before"].browse, Qt.LeftButton)
    qtbot.waitUntil(lambda: dlg.table.item(0, 0).text() != "", timeout=30000)
    shown = dlg.messages.toPlainText()
    assert "No warning." not in shown
    for w in notes:
        n = sum(w in r["warnings"] for r in images)
        assert f"{w}: {n} of {len(images)} images" in shown
    dlg.reject()


# -- 2. Split: visible parts or a message, never a broken part on disk -------------------------

def _click_world(qtbot, w, x, y, double=False):
    vp = w.map.mapFromScene(w.map.vb.mapViewToScene(QPointF(x, y)))
    (qtbot.mouseDClick if double else qtbot.mouseClick)(w.map.viewport(), Qt.LeftButton, pos=vp)


def _on_disk_parts(work):
    return [r for r in load_reviews(RunFolder(work).review_json).reviews if r.source == "split"]


def _sliver_cut(geometry):
    """A straight cut across ``geometry`` (a pixel outline) that leaves a sliver under 0.05 m²
    beside at least two real parts, as a cut through the outline's staircase does."""
    g = shape(geometry)
    c, rng = g.centroid, np.random.default_rng(1)
    for _ in range(2000):
        a, off = rng.uniform(0, np.pi), rng.normal(0, 2, 2)
        p0 = (c.x + off[0] - 60 * np.cos(a), c.y + off[1] - 60 * np.sin(a))
        p1 = (c.x + off[0] + 60 * np.cos(a), c.y + off[1] + 60 * np.sin(a))
        areas = sorted(p.area for p in shp_split(g, LineString([p0, p1])).geoms)
        if areas[0] < 0.05 and len(areas) >= 3 and areas[-2] > 5:
            return [p0, p1]
    raise AssertionError("no cut with a sliver found")


def test_split_of_an_l_shaped_region_shows_its_parts_or_says_why_not(qtbot, window, work):
    w = window
    _open(qtbot, w, work)
    c = w.change
    # An L drawn by hand (six corners clicked), arms 3 m wide and 8 m long.
    cx, cy = _free_square(w, 6.0)
    w.map.zoom_to((cx - 7, cy - 7, cx + 7, cy + 7), pad=0.1)
    qtbot.wait(50)
    c.draw_button.click()
    for dx, dy in ((-4, -4), (4, -4), (4, -1), (-1, -1), (-1, 4), (-4, 4)):
        _click_world(qtbot, w, cx + dx, cy + dy)
    qtbot.keyClick(w.map, Qt.Key_Return)
    drawn = w.review.rows[w.review.index]
    assert drawn["source"] == "manual" and drawn["area_m2"] == pytest.approx(39.0, rel=0.05)
    assert c.count.text() == str(len(w.review.rows)) == str(c.table.rowCount())
    # A cut line across both arms: three parts, listed, the first one current and outlined.
    c.split_button.click()
    _click_world(qtbot, w, cx - 6, cy + 3)
    _click_world(qtbot, w, cx + 6, cy - 3)
    _click_world(qtbot, w, cx + 6, cy - 3, double=True)
    parts = [r for r in w.review.rows if r["source"] == "split"]
    assert len(parts) == 3 and sum(p["area_m2"] for p in parts) == pytest.approx(39.0, rel=0.05)
    assert w.review.rows[w.review.index]["source"] == "split"
    assert len(w.map.highlight.getData()[0]) > 3 and "Region" in c.review_label.text()
    assert c.count.text() == str(len(w.review.rows))
    assert len(_on_disk_parts(work)) == 3
    # A cut through a detected region's pixel outline that leaves a sliver: the sliver joins its
    # neighbour; every part saved is a real region with figures.
    big = next(r for r in w.review.rows if r["source"] == "detected")
    line = _sliver_cut(big["geometry"])
    errors = w.errors_shown
    w.review.zoom_region(int(big["id"]))
    c.split_button.click()
    w.map.sketch_finished.emit("line", line)
    assert w.errors_shown == errors
    on_disk = _on_disk_parts(work)
    assert len(on_disk) >= 5
    for r in on_disk:
        g = shape(r.geometry)
        assert g.is_valid and g.area >= SLIVER_M2
        region_row(r.geometry, 1, work)
    new = [shape(r.geometry) for r in on_disk[3:]]
    assert sum(g.area for g in new) == pytest.approx(shape(big["geometry"]).area, rel=1e-6)
    assert int(big["id"]) not in [int(r["id"]) for r in w.review.rows]
    # A cut line that misses the current region: refused with a message, nothing saved.
    before = RunFolder(work).review_json.read_text()
    x0, y0 = w.review.current_row()["bbox_xmin"], w.review.current_row()["bbox_ymin"]
    c.split_button.click()
    w.map.sketch_finished.emit("line", [(x0 - 30, y0 - 30), (x0 - 20, y0 - 40)])
    assert w.errors_shown == errors + 1 and "cross the region" in w._last_error.text()
    assert RunFolder(work).review_json.read_text() == before


# -- 3. Selection, Next, Undo, the region count ------------------------------------------------

def _row_of(table, rid):
    return next(i for i in range(table.rowCount()) if int(table.item(i, 0).text()) == rid)


def _click_row(qtbot, table, row, ctrl=False):
    table.scrollToItem(table.item(row, 0))
    rect = table.visualItemRect(table.item(row, 0))
    qtbot.mouseClick(table.viewport(), Qt.LeftButton, Qt.ControlModifier if ctrl else Qt.NoModifier, rect.center())


def test_merge_next_and_undo_follow_what_is_shown(qtbot, window, work):
    w = window
    _open(qtbot, w, work)
    c = w.change
    n0 = len(w.review.rows)
    assert n0 >= 4 and c.count.text() == str(n0)
    # Next: the table highlights the current region, the form shows severity 1 of 1-3.
    c.next_button.click()
    c.next_button.click()
    assert c.selected_ids() == [int(w.review.rows[1]["id"])]
    assert c.review_severity.value() == 1 and c.review_severity.minimum() == 1
    c.prev_button.click()
    assert c.selected_ids() == [int(w.review.rows[0]["id"])]
    # Merge two regions chosen in the table (click, Ctrl+click).
    a, b = (int(w.review.rows[k]["id"]) for k in (2, 3))
    _click_row(qtbot, c.table, _row_of(c.table, a))
    _click_row(qtbot, c.table, _row_of(c.table, b), ctrl=True)
    assert sorted(c.selected_ids()) == sorted([a, b])
    c.merge_button.click()
    merged = w.review.rows[w.review.index]
    assert merged["source"] == "merged" and len(w.review.rows) == n0 - 1
    assert c.count.text() == str(n0 - 1)
    assert c.selected_ids() == [int(merged["id"])], "the old selection is gone"
    # Merge again without choosing: refused, nothing merged.
    errors = w.errors_shown
    saved = RunFolder(work).review_json.read_text()
    c.merge_button.click()
    assert w.errors_shown == errors + 1 and "Select the regions to merge" in w._last_error.text()
    assert RunFolder(work).review_json.read_text() == saved and len(w.review.rows) == n0 - 1
    # Undo the merge: the merged region is gone, so nothing is current, outlined or highlighted.
    w.act_undo.trigger()
    assert len(w.review.rows) == n0 and c.count.text() == str(n0)
    assert c.review_label.text() == "No region selected." and c.selected_ids() == []
    xs, _ = w.map.highlight.getData()
    assert xs is None or len(xs) == 0
    # Redo: the current region is kept when it is still in the list after an undo.
    w.act_redo.trigger()
    c.next_button.click()
    current = w.review.rows[w.review.index]
    w.act_undo.trigger()
    if current["source"] == "detected":
        assert w.review.rows[w.review.index]["geometry"] == current["geometry"]
        assert f"id {current['id']}" in c.review_label.text()


# -- 5. Auto after a manual threshold; the saved state on reopening; quitting asks ----------------

def _set_threshold(qtbot, w, value):
    spin = w.change.spin
    with qtbot.waitSignal(w.task_done, timeout=60000, check_params_cb=lambda n, ok: n == "threshold"):
        spin.setFocus()
        spin.selectAll()
        qtbot.keyClicks(spin, f"{value:.1f}")
        qtbot.keyClick(spin, Qt.Key_Return)


def test_auto_after_a_manual_threshold_and_the_state_saved(qtbot, window, work, tmp_path, monkeypatch):
    from PySide6.QtWidgets import QMessageBox

    from waterway_gui.gui.main_window import MainWindow

    w = window
    _open(qtbot, w, work)
    pane = w.change
    auto_value = RunFolder(work).figures()["threshold"]
    assert pane.auto.isChecked() and pane.value() == pytest.approx(auto_value, abs=0.05)
    _set_threshold(qtbot, w, auto_value + 20)
    assert not pane.auto.isChecked() and RunFolder(work).figures()["threshold_method"] == "manual"
    assert w.dirty
    with qtbot.waitSignal(w.task_done, timeout=60000, check_params_cb=lambda n, ok: n == "threshold"):
        qtbot.mouseClick(pane.auto, Qt.LeftButton)
    assert pane.auto.isChecked() and pane.value() == pytest.approx(auto_value, abs=0.05)
    assert RunFolder(work).figures()["threshold"] == pytest.approx(auto_value)
    # Quitting with the changed threshold asks; Save writes the project.
    asked = []
    monkeypatch.setattr(QApplication, "platformName", staticmethod(lambda: "xcb"))
    monkeypatch.setattr(QMessageBox, "question", staticmethod(lambda *a, **k: asked.append(a[2]) or QMessageBox.Save))
    w.project.path = str(tmp_path / "reach.wwi")
    _set_threshold(qtbot, w, 50.0)
    assert w.files.ask_to_save() and asked and "unsaved changes" in asked[0] and not w.dirty
    # Reopened: manual 50.0, Auto off; then Auto again, saved, reopened: Auto with its value.
    for expect_auto, expect in ((False, 50.0), (True, auto_value)):
        w2 = MainWindow(w.settings)
        qtbot.addWidget(w2)
        w2.show()
        _open(qtbot, w2, tmp_path / "reach.wwi")
        assert w2.change.auto.isChecked() == expect_auto
        assert w2.change.value() == pytest.approx(expect, abs=0.05)
        if not expect_auto:
            with qtbot.waitSignal(w2.task_done, timeout=60000, check_params_cb=lambda n, ok: n == "threshold"):
                qtbot.mouseClick(w2.change.auto, Qt.LeftButton)
            assert w2.dirty
            w2.files.save()
        w2.close()


# -- 7. Status bar, legend, reviewed CSV --------------------------------------------------------

def test_status_bar_legend_and_reviewed_csv(qtbot, window, work, tmp_path):
    import csv

    from waterway_gui.core.change.outputs import legend_classes
    from waterway_gui.core.deliver.report_maps import _legend
    from waterway_gui.core.deliver.review import export_reviewed

    w = window
    _open(qtbot, w, work)
    # The coordinate under the cursor is of the run shown; a run opened again starts blank.
    centre = w.map.viewport().rect().center()
    qtbot.mouseMove(w.map.viewport(), centre)
    qtbot.mouseMove(w.map.viewport(), centre + type(centre)(5, 5))
    qtbot.waitUntil(lambda: w.coord_label.text().startswith("E ") and "—" not in w.coord_label.text(), timeout=5000)
    _open(qtbot, w, work)
    assert w.coord_label.text() == "E — N —" and w.value_label.text() == ""
    # The GUI's legend is the report's: the run's change classes, the same labels.
    bounds = RunFolder(work).figures()["class_bounds"]
    report_labels = [row[1] for row in _legend(bounds)._cellvalues]
    gui = w.change.legend.text()
    for label, _colour in legend_classes(bounds):
        assert label in gui
        assert any(label in t for t in report_labels)
    assert f"{bounds[0]:.1f} – " in gui and f" – {bounds[-1]:.1f}" in gui
    # A region drawn by hand: its figures in the reviewed CSV are rounded.
    cx, cy = _free_square(w, 4.0)
    w.map.sketch_finished.emit("polygon", [(cx - 3.3, cy - 3.1), (cx + 3.7, cy - 3.2), (cx + 3.4, cy + 3.9)])
    assert w.change.count.text() == str(len(w.review.rows))
    _gj, cp = export_reviewed(work, load_reviews(RunFolder(work).review_json), tmp_path)
    rows = list(csv.DictReader(cp.open()))
    manual = next(r for r in rows if r["source"] == "manual")
    assert len(manual["area_m2"].partition(".")[2]) <= 1
    for k in ("centroid_e", "centroid_n"):
        assert len(manual[k].partition(".")[2]) <= 2
    assert all(r["severity"] == "" for r in rows if not r["class"])


# -- 6. The Chinese interface exports a Chinese report ------------------------------------------

def test_chinese_interface_exports_a_chinese_report(qtbot, qapp, work, tmp_path, monkeypatch):
    from pypdf import PdfReader
    from PySide6.QtCore import QSettings

    from waterway_gui.gui.i18n import install_translator
    from waterway_gui.gui.main_window import MainWindow

    tr = install_translator(qapp, "zh_CN")
    assert tr is not None
    try:
        w = MainWindow(QSettings(str(tmp_path / "s.ini"), QSettings.IniFormat))
        qtbot.addWidget(w)
        w.show()
        _open(qtbot, w, work)
        pdf = tmp_path / "报告.pdf"
        monkeypatch.setattr(QFileDialog, "getSaveFileName", staticmethod(lambda *a, **k: (str(pdf), "PDF (*.pdf)")))
        with qtbot.waitSignal(w.task_done, timeout=120000, check_params_cb=lambda n, ok: n == "report") as sig:
            w.act_report.trigger()
        assert sig.args[1] is True
        text = "\n".join(p.extract_text() for p in PdfReader(str(pdf)).pages)
        assert "个变化区域" in text and "局限性" in text
    finally:
        qapp.removeTranslator(tr)
    assert w.exports.report_language() == "en"
