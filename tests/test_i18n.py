"""The interface in Chinese: no English string left in the main window, menus and panes."""

import os
import re

os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")

import defusedxml.ElementTree as SafeET  # noqa: E402
from PySide6.QtCore import QSettings  # noqa: E402
from PySide6.QtWidgets import (  # noqa: E402
    QAbstractButton,
    QComboBox,
    QDockWidget,
    QGroupBox,
    QLabel,
    QTableWidget,
)

from waterway_gui.gui.i18n import RESOURCES, install_translator  # noqa: E402
from waterway_gui.gui.main_window import MainWindow  # noqa: E402


def _english_sources() -> set[str]:
    root = SafeET.parse(RESOURCES / "waterway_zh_CN.ts").getroot()
    return {m.find("source").text for m in root.iter("message")}


def _visible_strings(w: MainWindow) -> list[str]:
    out = [w.windowTitle()]
    for menu_action in w.menuBar().actions():
        out.append(menu_action.text())
        menu = menu_action.menu()
        for a in menu.actions() if menu else []:
            out.append(a.text())
    for cls, get in ((QDockWidget, lambda x: [x.windowTitle()]), (QLabel, lambda x: [x.text()]),
                     (QAbstractButton, lambda x: [x.text()]), (QGroupBox, lambda x: [x.title()]),
                     (QComboBox, lambda x: [x.itemText(i) for i in range(x.count())]),
                     (QTableWidget, lambda x: [x.horizontalHeaderItem(i).text() for i in range(x.columnCount())])):
        for widget in w.findChildren(cls):
            out += get(widget)
    for item in w.layers.list.findItems("*", __import__("PySide6.QtCore").QtCore.Qt.MatchWildcard):
        out.append(item.text())
    return [s for s in out if s and re.search("[A-Za-z]{2,}", re.sub(r"<[^>]+>|EPSG|GSD|NIS|EKF|POS|Otsu|GeoTIFF|PDF|R |G |B ", "", s))]


def test_chinese_interface_has_no_untranslated_string(qtbot, qapp, tmp_path):
    tr = install_translator(qapp, "zh_CN")
    assert tr is not None, "zh_CN translation missing from the package"
    try:
        w = MainWindow(QSettings(str(tmp_path / "s.ini"), QSettings.IniFormat))
        qtbot.addWidget(w)
        english = _english_sources()
        leftovers = [s for s in _visible_strings(w) if s.replace("&", "") in {e.replace("&", "") for e in english}
                     or re.fullmatch(r"[\x00-\x7f]+", s)]
        assert not leftovers, f"untranslated: {leftovers}"
        assert w.menuBar().actions()[0].text() == "文件(&F)"
    finally:
        qapp.removeTranslator(tr)


def test_english_stays_the_default(qtbot, tmp_path):
    w = MainWindow(QSettings(str(tmp_path / "s.ini"), QSettings.IniFormat))
    qtbot.addWidget(w)
    assert w.menuBar().actions()[0].text() == "&File"


def test_new_inspection_dialog_in_chinese(qtbot, qapp, tmp_path):
    from waterway_gui.gui.new_inspection import NewInspectionDialog

    tr = install_translator(qapp, "zh_CN")
    try:
        dlg = NewInspectionDialog()
        qtbot.addWidget(dlg)
        english = {e.replace("&", "") for e in _english_sources()}
        shown = [dlg.windowTitle(), dlg.status.text(), *(dlg.table.verticalHeaderItem(k).text()
                                                        for k in range(dlg.table.rowCount()))]
        for cls, get in ((QLabel, lambda x: [x.text()]), (QAbstractButton, lambda x: [x.text()]),
                         (QGroupBox, lambda x: [x.title()]),
                         (QComboBox, lambda x: [x.itemText(i) for i in range(x.count())])):
            for widget in dlg.findChildren(cls):
                shown += get(widget)
        shown = [s for s in shown if s and re.search("[A-Za-z]{2,}", re.sub(r"EKF|RTS|POS|GSD|DEM|RTK", "", s))]
        leftovers = [s for s in shown if s.replace("&", "") in english or re.fullmatch(r"[\x00-\x7f]+", s)]
        assert not leftovers, f"untranslated: {leftovers}"
        assert dlg.windowTitle() == "新建巡检"
    finally:
        qapp.removeTranslator(tr)
