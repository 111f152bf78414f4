"""The map's quality in plain sight (issue 41), driven as a user drives it: the quality panel on a
good and a bad run (the verdict's colour in a grab of the panel, the frames to blame clicked), the
residual plots' axes and legend, a single flight's Change pane, the swipe's labelled sides and
its divider kept in view, the region table's filters and reporting minimum.

Screenshots are written to the test's folder; with WATERWAY_DOCS_SHOTS=1 also to docs/."""

import json
import os
import shutil
from pathlib import Path

import numpy as np
import pytest

os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")

from PySide6.QtCore import Qt  # noqa: E402
from PySide6.QtGui import QColor  # noqa: E402
from PySide6.QtWidgets import QFileDialog  # noqa: E402

from waterway_gui.core.deliver.report_survey import VERDICT_COLOURS  # noqa: E402

DOCS = Path(__file__).resolve().parents[1] / "docs"


@pytest.fixture(scope="module")
def bad_run(sim_small, tmp_path_factory):
    """A single flight mapped with its raw POS (``--refine none``): a map that is not usable."""
    from waterway_gui.cli import main

    out = tmp_path_factory.mktemp("raw_run") / "run"
    assert main(["run", str(sim_small / "before"), "--out", str(out), "--refine", "none", "-q"]) == 0
    return out


@pytest.fixture
def good_run(pair_run, tmp_path):
    out = tmp_path / "run"
    shutil.copytree(pair_run, out)
    return out


def _open(qtbot, window, path):
    with qtbot.waitSignal(window.run_loaded, timeout=60000):
        assert window.files.open_path(path)


def _shot(widget, name: str, tmp_path: Path) -> np.ndarray:
    """Grab ``widget``, save it (and to docs/ when asked), return its RGB pixels as saved."""
    from PIL import Image

    path = tmp_path / name
    assert widget.grab().save(str(path))
    if os.environ.get("WATERWAY_DOCS_SHOTS"):
        shutil.copy(path, DOCS / name)
    return np.asarray(Image.open(path).convert("RGB"))


def _share_of(pixels: np.ndarray, colour: str, tol: int = 12) -> float:
    c = QColor(colour)
    ref = np.array([c.red(), c.green(), c.blue()])
    return float((np.abs(pixels.astype(int) - ref).max(axis=-1) <= tol).mean())


def _raise(qtbot, window, key):
    window.docks[key].raise_()
    qtbot.waitUntil(lambda: window.docks[key].widget().isVisible(), timeout=5000)
    qtbot.wait(100)


def _click_item(qtbot, view, row):
    item = view.item(row)
    view.scrollToItem(item)
    qtbot.mouseClick(view.viewport(), Qt.LeftButton, pos=view.visualItemRect(item).center())


def test_quality_panel_on_a_good_run(qtbot, window, good_run, tmp_path):
    w = window
    _open(qtbot, w, good_run)
    f = json.loads((good_run / "run.json").read_text())["figures"]
    w.resize(1366, 1000)   # the whole panel in the screenshot
    _raise(qtbot, w, "quality")
    q = w.quality
    assert q.verdicts == {"before": "fit", "after": "fit"}
    assert q.banners["before"].text() == "Before: map fit for measurement"
    px = _shot(q, "quality-good.png", tmp_path)
    assert _share_of(px, VERDICT_COLOURS["fit"]) > 0.02, "the green verdict banner is in the panel"
    assert _share_of(px, VERDICT_COLOURS["not usable"]) == 0.0
    ep = q.epochs["before"]
    gsd = f["before_verdict"]["gsd_m"]
    check = f["before_seam_check"]
    assert f"{check['median_px']:.2f} px ({check['median_px'] * gsd:.2f} m)" in ep.seams.text()
    assert f"{f['before_seam_refined']['p95_px']:.2f} px" in ep.seams.text()
    em = f["before_error_model"]
    assert f"{em['estimated']['tie_px']:.2f} px" in ep.model.text() and f"{em['assumed']['tie_px']:.2f} px" in ep.model.text()
    assert "above its bound at" in ep.nis_summary.text() and "99.9 % chi-square bound" in ep.nis_help.text()
    assert "0 repair(s), 0 suspect(s)" in ep.repairs.text()
    assert not ep.blame.isVisible() and "none" in ep.blame_title.text()
    assert "fit for measurement" in w.verdict_label.text()
    # The status bar's verdict clicked brings the pane forward again.
    _raise(qtbot, w, "change")
    qtbot.mouseClick(w.verdict_label, Qt.LeftButton)
    qtbot.waitUntil(lambda: q.isVisible(), timeout=5000)
    # The residual plots: axes with units, a legend, exposure numbers from 1.
    _raise(qtbot, w, "residuals")
    r = w.residuals
    assert r.innov.getPlotItem().getAxis("left").labelText == "innovation (px)"
    assert r.nis.getPlotItem().getAxis("bottom").labelText == "exposure (order flown)"
    names = [label.text for _sample, label in r.nis.getPlotItem().legend.items]
    assert "NIS / dof, within the bound" in names and "bound: chi-square 99.9 %" in names
    assert any("check-point seam" in label.text for _s, label in r.innov.getPlotItem().legend.items)
    assert r.nis.getPlotItem().getAxis("bottom").tickStrings([0.0, 1.0, 2.5], 1, 1) == ["1", "2", ""]
    assert "Error model estimated" in r.model.text()
    assert r.verdict.text() == "map fit for measurement" and VERDICT_COLOURS["fit"] in r.verdict.styleSheet()
    _shot(r, "residuals-good.png", tmp_path)


def test_quality_panel_on_a_bad_run_and_the_frames_to_blame(qtbot, window, bad_run, pair_run, tmp_path):
    w = window
    _open(qtbot, w, bad_run)
    v = json.loads((bad_run / "run.json").read_text())["figures"]["before_verdict"]
    assert v["verdict"] == "not usable" and v["frames"]
    q = w.quality
    qtbot.waitUntil(lambda: q.isVisible(), timeout=5000)   # a map not fit brings the panel forward
    assert q.verdicts == {"before": "not usable"} and not q.banners["after"].isVisible()
    qtbot.wait(100)
    px = _shot(q, "quality-bad.png", tmp_path)
    assert _share_of(px, VERDICT_COLOURS["not usable"]) > 0.02, "the red verdict banner is in the panel"
    assert _share_of(px, VERDICT_COLOURS["fit"]) == 0.0
    ep = q.epochs["before"]
    assert "method none" in ep.model.text() and "did not run" in ep.nis_summary.text()
    assert ep.blame.count() == len(v["frames"])
    # A frame to blame clicked: selected in the flight path and on the map; the panel stays.
    _click_item(qtbot, ep.blame, 2)
    k = w.data.epochs["before"].names.index(v["frames"][2])
    assert w.flight.current == k and w.flight.epoch.currentData() == "before"
    assert w.residuals.selected == k
    xs, _ys = w.map.highlight.getData()
    assert xs is not None and len(xs) > 3
    assert q.isVisible() and w.flight.isVisible()
    # A single flight's Change pane says there is no second epoch, not "0.0 m² changed".
    c = w.change
    assert c.no_change.isVisibleTo(c) and "no second epoch" in c.no_change.text()
    assert "0.0 m²" not in c.area.text() and c.count.text() == "—"
    assert not c.slider.isEnabled() and not c.review_box.isVisibleTo(c) and not c.table.isVisibleTo(c)
    _raise(qtbot, w, "change")
    _shot(w, "single-flight-change-pane.png", tmp_path)
    # A pair opened next: the comparison is back.
    shutil.copytree(pair_run, tmp_path / "pair")
    _open(qtbot, w, tmp_path / "pair")
    assert not c.no_change.isVisibleTo(c) and c.slider.isEnabled() and "m²" in c.area.text()
    assert c.table.isVisibleTo(c) and c.table.rowCount() == len(w.review.rows) > 0


def test_swipe_sides_labelled_and_the_divider_kept_in_view(qtbot, window, good_run, tmp_path):
    w = window
    _open(qtbot, w, good_run)
    c, m = w.change, w.map
    c.mode.setFocus()
    qtbot.keyClick(c.mode, Qt.Key_Up)          # after -> swipe
    assert m.mode == "swipe"
    labels = m.side_labels
    assert labels["before"].isVisible() and labels["after"].isVisible()
    assert "before" in labels["before"].toPlainText() and "after" in labels["after"].toPlainText()
    # The divider dragged to the survey's west edge, then a region far east of it chosen.
    b = w.data.before.bounds
    m.divider.setValue(b[0] + 1.0)
    rows = w.review.rows
    far = max(rows, key=lambda r: r["centroid_e"])
    table = c.table
    row = next(i for i in range(table.rowCount()) if int(table.item(i, 0).text()) == int(far["id"]))
    table.scrollToItem(table.item(row, 0))
    qtbot.mouseClick(table.viewport(), Qt.LeftButton, pos=table.visualItemRect(table.item(row, 0)).center())
    qtbot.wait(100)
    view = m.vb.viewRect()
    assert view.left() < m.divider.value() < view.right()
    assert m.divider.value() == pytest.approx((far["bbox_xmin"] + far["bbox_xmax"]) / 2)
    # The labels sit either side of the divider at the top of the view.
    assert labels["before"].pos().x() == pytest.approx(m.divider.value())
    assert view.top() <= labels["before"].pos().y() <= view.bottom()
    qtbot.wait(300)
    _shot(w, "swipe-labelled.png", tmp_path)
    # A pan that leaves the divider behind brings it back into the middle of the view.
    m.vb.translateBy(x=view.width() * 3)
    qtbot.wait(50)
    view = m.vb.viewRect()
    assert view.left() < m.divider.value() < view.right()
    qtbot.keyClick(c.mode, Qt.Key_Down)        # swipe -> after: the labels go
    assert not labels["before"].isVisible()


def test_region_table_filters_and_reporting_minimum(qtbot, window, good_run, tmp_path):
    w = window
    _open(qtbot, w, good_run)
    c = w.change
    everything = list(w.review.all_rows)
    areas = sorted(r["area_m2"] for r in everything)
    assert len(areas) >= 6
    assert len(w.review.rows) == len(everything)     # no minimum until one is set
    # The class list covers new construction and encroachment.
    classes = [c.review_class.itemData(i) for i in range(c.review_class.count())]
    assert "new construction" in classes and "encroachment" in classes
    # A reporting minimum typed in: smaller detected regions leave the table, the count says so.
    cut = float(np.round(areas[len(areas) // 2], 1)) + 0.1
    c.report_min.setFocus()
    c.report_min.selectAll()
    qtbot.keyClicks(c.report_min, f"{cut:.1f}")
    qtbot.keyClick(c.report_min, Qt.Key_Return)
    kept = [r for r in everything if r["area_m2"] >= cut]
    assert c.table.rowCount() == len(w.review.rows) == len(kept)
    below = len(everything) - len(kept)
    assert c.shown.text() == (f"{len(kept)} of {len(kept)} regions shown; {below} smaller than the reporting "
                              "minimum not reported")
    assert c.count.text() == str(len(kept))
    assert w.dirty and w.project.view["report_min_m2"] == pytest.approx(cut)
    # Review the first region as new construction (Next, the class chosen, Save review).
    c.next_button.click()
    first = w.review.rows[0]
    c.review_class.setCurrentIndex(c.review_class.findData("new construction"))
    c.review_apply.click()
    # Unreviewed only: the region just reviewed is not shown; Next walks the others.
    c.filter_status.setCurrentIndex(c.filter_status.findData("unreviewed"))
    ids = [int(r["id"]) for r in w.review.rows]
    assert int(first["id"]) not in ids and len(ids) == len(kept) - 1
    c.next_button.click()
    assert int(w.review.rows[w.review.index]["id"]) in ids
    # By class: only the region reviewed as new construction.
    c.filter_status.setCurrentIndex(c.filter_status.findData("all"))
    c.filter_class.setCurrentIndex(c.filter_class.findData("new construction"))
    assert [int(r["id"]) for r in w.review.rows] == [int(first["id"])]
    assert "new construction" in c.table.item(0, 5).text()
    # By size: only the regions at least that large.
    c.filter_class.setCurrentIndex(0)
    c.filter_size.setCurrentIndex(c.filter_size.findData(100.0))
    assert all(r["area_m2"] >= 100.0 for r in w.review.rows)
    assert len(w.review.rows) == sum(r["area_m2"] >= max(100.0, cut) for r in everything)
    c.filter_size.setCurrentIndex(0)
    # An edit with the filters on: two regions merged (click, Ctrl+click, Merge).
    n = len(w.review.rows)
    for k, mod in ((1, Qt.NoModifier), (2, Qt.ControlModifier)):
        rect = c.table.visualItemRect(c.table.item(k, 0))
        qtbot.mouseClick(c.table.viewport(), Qt.LeftButton, mod, rect.center())
    qtbot.mouseClick(c.merge_button, Qt.LeftButton)
    assert len(w.review.rows) == n - 1 and w.review.rows[w.review.index]["source"] == "merged"
    qtbot.wait(200)
    _shot(w, "review-after-edit.png", tmp_path)
    # The reporting minimum is the project's: saved with it.
    w.project.path = str(tmp_path / "p.wwi")
    w.files.save()
    from waterway_gui.core.project import load_project

    assert load_project(tmp_path / "p.wwi").view["report_min_m2"] == pytest.approx(cut)


def test_new_inspection_after_browse_screenshot(qtbot, window, monkeypatch, sim_small, tmp_path):
    dlg = window.new_inspection()
    qtbot.waitExposed(dlg)
    monkeypatch.setattr(QFileDialog, "getExistingDirectory", staticmethod(lambda *a, **k: str(sim_small / "before")))
    qtbot.mouseClick(dlg.folders["before"].browse, Qt.LeftButton)
    qtbot.waitUntil(lambda: dlg.table.item(0, 0).text() != "", timeout=30000)
    qtbot.waitUntil(lambda: dlg.status.text().startswith("Ready"), timeout=5000)
    assert dlg.run_button.isEnabled()
    _shot(dlg, "new-inspection-after-browse.png", tmp_path)
    dlg.reject()


def test_repeated_repairs_are_one_line_and_the_wheel_scrolls_the_pane(qtbot, window, good_run):
    from PySide6.QtCore import QPoint, QPointF
    from PySide6.QtGui import QWheelEvent
    from PySide6.QtWidgets import QApplication

    w = window
    _open(qtbot, w, good_run)
    _raise(qtbot, w, "quality")
    ep = w.quality.epochs["before"]
    quirk = [{"image": f"DJI_07{k}.JPG", "problem": "gimbal angles recorded as all zeros",
              "action": "flight yaw used, nadir camera assumed", "kind": "repair"} for k in range(53, 61)]
    ep._repairs(quirk + [{"image": "DJI_0999.JPG", "problem": "yaw 180° off", "action": "left as recorded (suspect)",
                          "kind": "suspect"}])
    text = ep.repairs.text()
    assert "8 repair(s), 1 suspect(s)" in text and text.count("all zeros") == 1
    assert "8 frames (DJI_0753.JPG, DJI_0754.JPG, DJI_0755.JPG …)" in text and "DJI_0999.JPG: yaw" in text
    # The wheel over the NIS plot is left to the pane (Qt passes an ignored wheel event to the
    # parent: the scroll area); the plot's range stays (tried in a real X window: the pane scrolls).
    y_range = ep.nis.getPlotItem().viewRange()[1]
    centre = ep.nis.rect().center()
    ev = QWheelEvent(QPointF(centre), QPointF(ep.nis.mapToGlobal(centre)), QPoint(0, 0), QPoint(0, -120),
                     Qt.NoButton, Qt.NoModifier, Qt.NoScrollPhase, False)
    QApplication.sendEvent(ep.nis.viewport(), ev)
    assert not ev.isAccepted()
    assert ep.nis.getPlotItem().viewRange()[1] == y_range


def test_the_pdf_exported_from_the_window_lists_what_the_table_reports(qtbot, window, good_run, tmp_path):
    from pypdf import PdfReader

    w = window
    _open(qtbot, w, good_run)
    c = w.change
    areas = sorted(r["area_m2"] for r in w.review.all_rows)
    cut = float(np.round(areas[len(areas) // 2], 1)) + 0.1
    c.report_min.setValue(cut)
    c.report_min.editingFinished.emit()
    below = sum(a < cut for a in areas)
    assert below and c.table.rowCount() == len(areas) - below
    pdf = tmp_path / "report.pdf"
    with qtbot.waitSignal(w.task_done, timeout=120000, check_params_cb=lambda n, ok: n == "report") as sig:
        w.exports.export_report_to(pdf)
    assert sig.args[1] is True
    text = " ".join(" ".join((page.extract_text() or "").split()) for page in PdfReader(pdf).pages)
    assert f"{below} regions below {cut:g} m² not listed" in text
