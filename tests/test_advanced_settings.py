"""Process → Advanced settings: a page generated from the configuration tree, stored in the
project, reaching the run's configuration (pytest-qt, offscreen)."""

import os

import pytest

os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")

from PySide6.QtWidgets import QCheckBox, QComboBox, QDoubleSpinBox, QLineEdit, QSpinBox  # noqa: E402

from waterway_gui.core.config import ADVANCED_HIDDEN, RunConfig  # noqa: E402
from waterway_gui.core.project import Project, load_project  # noqa: E402
from waterway_gui.core.settings import describe  # noqa: E402


@pytest.fixture
def page(qtbot, window, tmp_path):
    window.project = Project(before=str(tmp_path / "b"), run_dir=str(tmp_path / "run"))
    window.project.set("change.threshold", 20.0)
    dlg = window.advanced_settings()
    qtbot.addWidget(dlg)
    return dlg


def test_the_page_has_a_field_of_its_kind_for_every_setting_of_the_tree(page):
    shown = {leaf.key: leaf for leaf in describe(RunConfig) if leaf.key not in ADVANCED_HIDDEN}
    assert set(page.editors) == set(shown)
    kinds = {"bool": QCheckBox, "choice": QComboBox, "int": QSpinBox}
    for key, leaf in shown.items():
        finite = leaf.kind == "float" and not leaf.optional and leaf.default != float("inf")
        want = kinds.get(leaf.kind, QDoubleSpinBox if finite else QLineEdit)   # inf (tau_s): typed
        assert isinstance(page.editors[key].widget, want), key
    assert page.editors["change.threshold"].widget.text() == "20"   # the project's value
    assert page.editors["refine"].widget.currentData() == "ekf-rts"
    assert page.tabs.count() == 6


def test_changing_fields_stores_them_in_the_project_and_reaches_the_run(qtbot, window, page, tmp_path):
    ed = page.editors
    ed["ekf.sweeps"].widget.setValue(5)
    ed["ekf.adapt"].widget.setChecked(False)
    ed["robust.min_inliers"].widget.setValue(10)
    ed["match.ratio"].widget.setValue(0.7)
    ed["ekf.tau_s"].widget.setText("300")
    ed["datum"].widget.setCurrentIndex(ed["datum"].widget.findData("solver"))
    ed["change.weights"].widget.setText("1, 2, 1")
    ed["mosaic.overviews"].widget.setText("2, 4")
    ed["ekf.lag"].widget.setValue(6)
    with qtbot.waitSignal(page.finished, timeout=5000):
        page.accept()
    assert window.dirty
    s = window.project.settings
    assert s["ekf"] == {"sweeps": 5, "adapt": False, "tau_s": 300.0, "lag": 6}
    assert (s["robust"], s["match"], s["datum"]) == ({"min_inliers": 10}, {"ratio": 0.7}, "solver")
    assert s["change"] == {"threshold": 20.0, "weights": [1.0, 2.0, 1.0]} and s["mosaic"] == {"overviews": [2, 4]}
    cfg = window.run_config()
    assert (cfg.ekf.sweeps, cfg.ekf.tau_s, cfg.robust.min_inliers, cfg.match.ratio) == (5, 300.0, 10, 0.7)
    assert cfg.mosaic.overviews == (2, 4) and cfg.change.weights == (1.0, 2.0, 1.0)
    path = window.project.save(tmp_path / "p.wwi")
    assert load_project(path).settings == s
    again = window.advanced_settings()
    qtbot.addWidget(again)
    assert again.editors["ekf.sweeps"].widget.value() == 5
    again.restore_defaults()
    assert again.apply() and window.project.settings == {}


def test_a_value_outside_its_domain_is_named_and_changes_nothing(qtbot, window, page):
    before = dict(window.project.settings)
    page.editors["ekf.gate"].widget.setValue(1.5)
    page.accept()
    assert page.isVisible() and "ekf.gate" in page.problem.text()
    assert page.tabs.currentWidget().isAncestorOf(page.editors["ekf.gate"].widget)
    page.editors["ekf.gate"].widget.setValue(0.99)
    page.editors["gsd"].widget.setText("fine")
    page.accept()
    assert "gsd" in page.problem.text() and window.project.settings == before
    page.reject()


def _labels(page) -> dict:
    """The page's label of each setting (the form's label beside its field)."""
    from PySide6.QtWidgets import QFormLayout, QLabel

    out = {}
    for k in range(page.tabs.count()):
        form = page.tabs.widget(k).widget().layout()
        assert isinstance(form, QFormLayout)
        for row in range(form.rowCount()):
            label = form.itemAt(row, QFormLayout.LabelRole).widget()
            field = form.itemAt(row, QFormLayout.FieldRole).widget()
            assert isinstance(label, QLabel) and label.buddy() is field
            out[field.objectName()] = label
    return out


def test_every_field_has_a_human_label_and_tooltip_from_one_place(page):
    """Labels and tooltips come from core/config_help.py (one entry per setting of the tree,
    none for a setting that is not there), never the raw field name."""
    from waterway_gui.core.config_help import HELP

    shown = {leaf.key for leaf in describe(RunConfig) if leaf.key not in ADVANCED_HIDDEN}
    assert set(HELP) == shown
    labels = _labels(page)
    assert set(labels) == shown
    for key, label in labels.items():
        text, tip = HELP[key]
        assert label.text() == text and text != key.rpartition(".")[2], key
        assert page.editors[key].widget.toolTip().startswith(tip) and key in label.toolTip(), key
    assert labels["ekf.sweeps"].text() == "Maximum sweeps"
    assert page.editors["ekf.lag"].widget.toolTip().endswith("ekf.lag, default unset")


def test_the_page_in_chinese_has_every_label_tooltip_and_tab_translated(qtbot, qapp, window, tmp_path):
    from waterway_gui.core.config_help import HELP
    from waterway_gui.gui.i18n import install_translator

    tr = install_translator(qapp, "zh_CN")
    assert tr is not None
    try:
        window.project = Project(before=str(tmp_path / "b"), run_dir=str(tmp_path / "run"))
        dlg = window.advanced_settings()
        qtbot.addWidget(dlg)
        english = {text for pair in HELP.values() for text in pair}
        for key, label in _labels(dlg).items():
            tip = dlg.editors[key].widget.toolTip().split("\n")[0]
            assert label.text() not in english and tip not in english, key
            assert any("\u4e00" <= ch <= "\u9fff" for ch in label.text() + tip), key
        tabs = [dlg.tabs.tabText(k) for k in range(dlg.tabs.count())]
        assert tabs[0] == "运行" and dlg.windowTitle() == "高级设置"
        assert dlg.editors["ekf.lag"].widget.specialValueText() == "未设置"
    finally:
        qapp.removeTranslator(tr)
