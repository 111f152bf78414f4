"""Inspector review: classify three regions, save, reopen, rerun detection, report."""

import os

os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")

import shutil  # noqa: E402

import pytest  # noqa: E402
from pypdf import PdfReader  # noqa: E402
from PySide6.QtCore import QSettings  # noqa: E402

from waterway_gui.core.change import apply_threshold  # noqa: E402
from waterway_gui.core.report import build_report  # noqa: E402
from waterway_gui.core.review import attach, export_reviewed, load_reviews  # noqa: E402
from waterway_gui.gui.main_window import MainWindow  # noqa: E402


@pytest.fixture(scope="module")
def run_dir(sim_small, tmp_path_factory):
    from waterway_gui.cli import main

    out = tmp_path_factory.mktemp("review_run") / "run"
    assert main(["run", str(sim_small / "before"), str(sim_small / "after"), "--out", str(out),
                 "--threshold", "20"]) == 0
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
        w.open_path(work)
    assert len(w.data.regions) >= 3, "the test survey must give at least three regions"
    decisions = [("erosion", 3, "dike head gone"), ("deposition", 2, "new sand"), ("false alarm", 0, "wet rock shine")]
    for cls, sev, comment in decisions:
        w.review_step(1)
        c = w.change
        c.review_class.setCurrentIndex(c.review_class.findData(cls))
        c.review_severity.setValue(sev)
        c.review_comment.setText(comment)
        c.review_apply.click()
    assert (work / "review.json").exists()
    ids = [int(r["id"]) for r in w.data.regions[:3]]
    # Reopen in a new window: the reviews are back.
    w2 = _window(qtbot, tmp_path)
    with qtbot.waitSignal(w2.run_loaded, timeout=60000):
        w2.open_path(work)
    assert {w2.attached[i].change_class for i in ids} == {"erosion", "deposition", "false alarm"}
    # Rerun detection with a slightly different threshold: regions get new ids and shapes.
    apply_threshold(work, 21.5)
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
