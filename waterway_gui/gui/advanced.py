"""Process → Advanced settings…: every setting of the run's configuration tree on one page of
tabs, generated from the dataclasses (:func:`core.settings.describe`): a check box for a boolean,
a list for a choice, a spin box for a whole number or a finite number, a text field for the
rest, each with its human label and tooltip (:mod:`core.config_help`, translated in the context
``AdvancedSettings``). OK stores what differs from the defaults in the project
(``Project.settings``); a new field of the tree appears here with its label and tooltip added
in that one place."""

from __future__ import annotations

import math
from typing import Any

from PySide6.QtCore import QCoreApplication
from PySide6.QtWidgets import (
    QCheckBox,
    QComboBox,
    QDialog,
    QDialogButtonBox,
    QDoubleSpinBox,
    QFormLayout,
    QLabel,
    QLineEdit,
    QScrollArea,
    QSpinBox,
    QTabWidget,
    QVBoxLayout,
    QWidget,
)

from ..core.config import ADVANCED_HIDDEN, RunConfig
from ..core.config_help import help_of
from ..core.project import Project
from ..core.settings import Leaf, SettingError, describe

UNSET = -1            # a whole number's spin box at its minimum: unset (None)
_INT_MAX = 2 ** 31 - 1


def translated(text: str) -> str:
    """``text`` (a label, tooltip or tab title of the page) in the interface's language."""
    return QCoreApplication.translate("AdvancedSettings", text)


def _is_finite_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


class Editor:
    """One setting's widget: shows a value and reads it back (``ValueError`` if unreadable)."""

    def __init__(self, leaf: Leaf) -> None:
        self.leaf = leaf
        self.widget = self._make(leaf)

    def _make(self, leaf: Leaf) -> QWidget:
        if leaf.kind == "bool":
            return QCheckBox()
        if leaf.kind == "choice":
            box = QComboBox()
            for c in leaf.choices:
                box.addItem(c, c)
            return box
        if leaf.kind == "int":
            spin = QSpinBox()
            spin.setRange(UNSET if leaf.optional else -_INT_MAX, _INT_MAX)
            if leaf.optional:
                spin.setSpecialValueText(translated("unset"))
            return spin
        if leaf.kind == "float" and not leaf.optional and _is_finite_number(leaf.default):
            spin = QDoubleSpinBox()
            spin.setRange(-1e9, 1e9)
            spin.setDecimals(6)
            return spin
        edit = QLineEdit()
        edit.setPlaceholderText(translated("unset") if leaf.optional else "")
        return edit

    def set(self, value: Any) -> None:
        """Show ``value``."""
        w = self.widget
        if isinstance(w, QCheckBox):
            w.setChecked(bool(value))
        elif isinstance(w, QComboBox):
            w.setCurrentIndex(max(0, w.findData(value)))
        elif isinstance(w, QSpinBox):
            w.setValue(UNSET if value is None else int(value))
        elif isinstance(w, QDoubleSpinBox):
            w.setValue(float(value))
        else:
            w.setText(_text(value))

    def get(self) -> Any:
        """The value shown, as the setting's kind has it."""
        w = self.widget
        if isinstance(w, QCheckBox):
            return w.isChecked()
        if isinstance(w, QComboBox):
            return w.currentData()
        if isinstance(w, QSpinBox):
            return None if self.leaf.optional and w.value() == UNSET else w.value()
        if isinstance(w, QDoubleSpinBox):
            return w.value()
        return _parse(w.text().strip(), self.leaf)


def _text(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, (tuple, list)):
        return ", ".join(f"{v:g}" if isinstance(v, float) else str(v) for v in value)
    return f"{value:g}" if isinstance(value, float) else str(value)


def _parse(text: str, leaf: Leaf) -> Any:
    """A text field's value: unset when empty (if allowed), numbers where the kind says."""
    if not text and leaf.optional:
        return None
    if leaf.kind == "list":
        items = [t.strip() for t in text.split(",") if t.strip()]
        whole = all(isinstance(v, int) for v in (leaf.default or ()))
        return tuple(int(t) if whole else float(t) for t in items)
    if leaf.kind == "float":
        return float(text)
    if leaf.kind == "int":
        return int(text)
    if leaf.kind == "float|str":
        try:
            return float(text)
        except ValueError:
            return text
    return text


# The tabs: a subtree's name and its title (the top level's settings on the first).
TABS = {"": "Run", "ekf": "Refinement (EKF)", "robust": "POS check", "match": "Tie matching",
        "mosaic": "Mosaic", "change": "Change detection"}


class AdvancedSettings(QDialog):
    """Every setting of the project's run, generated from the configuration tree."""

    def __init__(self, project: Project, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.setWindowTitle(self.tr("Advanced settings"))
        self.project = project
        self.editors: dict[str, Editor] = {}
        self.changed = False            # whether OK changed the project's settings
        self.tabs = QTabWidget()
        forms: dict[str, QFormLayout] = {}
        for leaf in describe(RunConfig):
            if leaf.key in ADVANCED_HIDDEN:
                continue
            group = leaf.key.rpartition(".")[0]
            if group not in forms:
                page = QWidget()
                forms[group] = QFormLayout(page)
                scroll = QScrollArea()
                scroll.setWidgetResizable(True)
                scroll.setWidget(page)
                self.tabs.addTab(scroll, translated(TABS.get(group, group)))
            editor = Editor(leaf)
            editor.set(project.get(leaf.key))
            editor.widget.setObjectName(leaf.key)
            label, tip = (translated(text) if text else "" for text in help_of(leaf.key))
            tip = "\n".join(filter(None, (tip, self.tr("{0}, default {1}").format(
                leaf.key, _text(leaf.default) or translated("unset")))))
            editor.widget.setToolTip(tip)
            name = QLabel(label)
            name.setToolTip(tip)
            name.setBuddy(editor.widget)
            forms[group].addRow(name, editor.widget)
            self.editors[leaf.key] = editor
        self.problem = QLabel()
        self.problem.setWordWrap(True)
        self.problem.setStyleSheet("color: #b00020")
        buttons = QDialogButtonBox(QDialogButtonBox.Ok | QDialogButtonBox.Cancel | QDialogButtonBox.RestoreDefaults)
        buttons.accepted.connect(self.accept)
        buttons.rejected.connect(self.reject)
        buttons.button(QDialogButtonBox.RestoreDefaults).clicked.connect(self.restore_defaults)
        layout = QVBoxLayout(self)
        layout.addWidget(self.tabs)
        layout.addWidget(self.problem)
        layout.addWidget(buttons)
        self.resize(560, 640)

    def restore_defaults(self) -> None:
        """Every field back at its default (stored on OK)."""
        for editor in self.editors.values():
            editor.set(editor.leaf.default)

    def apply(self) -> bool:
        """Store the values in the project (what equals a default is dropped); False, with the
        problem shown, if one is unreadable or outside its domain (the project unchanged)."""
        trial = Project(settings=dict(self.project.settings))
        try:
            for key, editor in self.editors.items():
                try:
                    value = editor.get()
                except ValueError:
                    raise SettingError(f"cannot read {editor.widget.text()!r}", key) from None
                if value != trial.get(key):
                    trial.set(key, value)
        except SettingError as exc:
            self.problem.setText(exc.one_line())
            self.tabs.setCurrentWidget(self._tab_of(exc.key))
            return False
        self.changed = trial.settings != self.project.settings
        self.project.settings = trial.settings
        return True

    def _tab_of(self, key: str) -> QWidget:
        editor = self.editors.get(key)
        widget = editor.widget if editor else self.tabs.currentWidget()
        for k in range(self.tabs.count()):
            if self.tabs.widget(k).isAncestorOf(widget):
                return self.tabs.widget(k)
        return self.tabs.currentWidget()

    def accept(self) -> None:
        if self.apply():
            super().accept()
