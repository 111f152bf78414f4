"""Translations: Qt's machinery, the locale chosen from the system or a setting."""

from __future__ import annotations

from pathlib import Path

from PySide6.QtCore import QLocale, QSettings, QTranslator

RESOURCES = Path(__file__).resolve().parents[1] / "resources" / "i18n"


def install_translator(app, language: str | None = None) -> QTranslator | None:
    """Install the translation for ``language`` (e.g. "zh_CN"), the saved setting or the locale."""
    lang = language or QSettings("WaterwayInspector", "Waterway Inspector").value("language") or QLocale.system().name()
    qm = RESOURCES / f"waterway_{lang}.qm"
    if not qm.exists():
        return None
    tr = QTranslator(app)
    if tr.load(str(qm)):
        app.installTranslator(tr)
        return tr
    return None
