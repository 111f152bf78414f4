"""The change pane: method, threshold slider and legend, swipe, the region table and the review
form."""

from __future__ import annotations

from PySide6.QtCore import QItemSelectionModel, Qt, Signal
from PySide6.QtWidgets import (
    QAbstractItemView,
    QCheckBox,
    QComboBox,
    QDoubleSpinBox,
    QFormLayout,
    QGroupBox,
    QHBoxLayout,
    QLabel,
    QLineEdit,
    QPushButton,
    QSizePolicy,
    QSlider,
    QSpinBox,
    QTableWidget,
    QTableWidgetItem,
    QVBoxLayout,
    QWidget,
)

from ..core.change.outputs import coverage_share_pct, legend_classes
from ..core.deliver.review import CLASSES


class ChangePane(QWidget):
    """Threshold slider + spin box, swipe mode, band weights, legend, figures and region table."""

    threshold_moved = Signal(float)
    threshold_released = Signal(float)
    auto_chosen = Signal()          # Auto ticked: the method's own threshold again
    mode_changed = Signal(str)
    region_clicked = Signal(int)
    weights_changed = Signal(tuple)
    method_changed = Signal(dict)
    filters_changed = Signal()      # the region table's filters or the reporting minimum changed

    def __init__(self, parent=None) -> None:
        super().__init__(parent)
        self._build_method()
        wrow = self._build_threshold()
        self._build_figures()
        self._build_table()
        self._build_filters()
        self._build_notice()
        form = self._control_form(wrow)
        self._build_legend_box()
        self._build_review_widgets()
        self._review_layout()
        lay = QVBoxLayout(self)
        lay.addWidget(self.no_change)
        lay.addLayout(form)
        lay.addWidget(self.legend_box)
        lay.addLayout(self.filter_row)
        lay.addWidget(self.table, 1)
        lay.addWidget(self.shown)
        lay.addWidget(self.review_box)
        self.slider.valueChanged.connect(self._slider)
        self.slider.sliderReleased.connect(lambda: self.threshold_released.emit(self.value()))
        self.spin.editingFinished.connect(self._spin)
        self.auto.toggled.connect(self._auto)

    def _build_method(self) -> None:
        """The change method and what it leaves out, and the button that detects again."""
        self.method = QComboBox()
        self.method.addItem(self.tr("Difference (paper)"), "difference")
        self.method.addItem(self.tr("IR-MAD (robust to lighting)"), "irmad")
        self.shadows = QCheckBox(self.tr("Ignore moved shadows"))
        self.vegetation = QCheckBox(self.tr("Ignore vegetation"))
        self.water = QCheckBox(self.tr("Ignore calm water"))
        self.water.setChecked(True)
        self.water.setToolTip(self.tr("Surfaces smooth in both epochs are left out as water; untick to "
                                      "find a sand bar deposited on calm water"))
        self.detect_again = QPushButton(self.tr("Detect again"))
        self.detect_again.clicked.connect(lambda: self.method_changed.emit(self.method_options()))

    def _build_threshold(self) -> QHBoxLayout:
        """The view mode, the threshold slider, spin box and Auto, and the band weights (their row)."""
        self.mode = QComboBox()
        for key, text in (("before", self.tr("before")), ("swipe", self.tr("swipe")),
                          ("after", self.tr("after")), ("difference", self.tr("difference"))):
            self.mode.addItem(text, key)
        self.mode.setCurrentIndex(2)
        self.mode.currentIndexChanged.connect(lambda *_: self.mode_changed.emit(self.mode.currentData()))
        self.slider = QSlider(Qt.Horizontal)
        self.slider.setRange(1, 2550)
        self.spin = QDoubleSpinBox()
        self.spin.setRange(0.1, 255.0)
        self.spin.setDecimals(1)
        self.spin.setSingleStep(0.5)
        self.auto = QCheckBox(self.tr("Auto"))
        self.auto.setChecked(True)
        self.weights = [QDoubleSpinBox() for _ in range(3)]
        wrow = QHBoxLayout()
        for w, name in zip(self.weights, ("R", "G", "B")):
            w.setRange(0.0, 10.0)
            w.setValue(1.0)
            w.setSingleStep(0.1)
            w.setPrefix(f"{name} ")  # band letters are the same in every language
            wrow.addWidget(w)
        self.apply_weights = QPushButton(self.tr("Apply weights"))
        self.apply_weights.clicked.connect(lambda: self.weights_changed.emit(tuple(w.value() for w in self.weights)))
        wrow.addWidget(self.apply_weights)
        return wrow

    def _build_figures(self) -> None:
        """The changed area, region count and legend labels."""
        self.area = QLabel("—")
        self.count = QLabel("—")
        self.legend = QLabel()
        self.legend.setWordWrap(True)
        self.legend.setTextFormat(Qt.RichText)

    def _build_table(self) -> None:
        """The region table: one compact row a region, clicked to go to it."""
        self.table = QTableWidget(0, 6)
        self.table.setHorizontalHeaderLabels([self.tr("id"), self.tr("area m²"), self.tr("E"), self.tr("N"),
                                              self.tr("mean D"), self.tr("review")])
        self.table.setEditTriggers(QAbstractItemView.NoEditTriggers)
        self.table.setSelectionBehavior(QAbstractItemView.SelectRows)
        self.table.setSelectionMode(QAbstractItemView.ExtendedSelection)
        self.table.verticalHeader().setVisible(False)
        # Compact rows: a reach's regions are read down the table, as many as fit.
        self.table.verticalHeader().setDefaultSectionSize(self.fontMetrics().height() + 6)
        self.table.cellClicked.connect(lambda r, _c: self.region_clicked.emit(int(self.table.item(r, 0).text())))

    def _build_notice(self) -> None:
        """The notice shown when nothing changed."""
        self.no_change = QLabel()
        self.no_change.setWordWrap(True)
        self.no_change.setObjectName("no_change")
        self.no_change.setStyleSheet("QLabel { background: #fff3cd; color: #5c4400; padding: 6px; }")
        self.no_change.setVisible(False)
        self.no_change.setSizePolicy(QSizePolicy.Preferred, QSizePolicy.Maximum)

    def _control_form(self, wrow: QHBoxLayout) -> QFormLayout:
        """The form of the controls and figures above the legend."""
        form = QFormLayout()
        form.addRow(self.tr("View"), self.mode)
        trow = QHBoxLayout()
        trow.addWidget(self.slider, 1)
        trow.addWidget(self.spin)
        trow.addWidget(self.auto)
        form.addRow(self.tr("Threshold D"), trow)
        form.addRow(self.tr("Band weights"), wrow)
        # Two short rows: the pane must fit a 1366-px laptop screen beside the map.
        mrow, orow = QHBoxLayout(), QHBoxLayout()
        mrow.addWidget(self.method, 1)
        mrow.addWidget(self.detect_again)
        orow.addWidget(self.shadows)
        orow.addWidget(self.vegetation)
        orow.addWidget(self.water)
        form.addRow(self.tr("Change method"), mrow)
        form.addRow("", orow)
        form.addRow(self.tr("Changed area"), self.area)
        form.addRow(self.tr("Regions"), self.count)
        return form

    def _build_legend_box(self) -> None:
        """The legend's group box."""
        self.legend_box = box = QGroupBox(self.tr("Legend"))
        bl = QVBoxLayout(box)
        bl.addWidget(self.legend)

    def _build_review_widgets(self) -> None:
        """The review form's widgets: navigation, class, severity, comment and the edits."""
        self.review_box = QGroupBox(self.tr("Review"))
        self.review_label = QLabel(self.tr("No region selected."))
        self.prev_button = QPushButton(self.tr("Previous"))
        self.next_button = QPushButton(self.tr("Next"))
        self.review_class = QComboBox()
        self.review_class.addItem(self.tr("(unreviewed)"), "")
        for c in CLASSES:
            self.review_class.addItem(self.class_label(c), c)
        self.review_severity = QSpinBox()
        self.review_severity.setRange(1, 3)
        self.review_comment = QLineEdit()
        self.review_comment.setPlaceholderText(self.tr("comment"))
        self.review_apply = QPushButton(self.tr("Save review"))
        self.draw_button = QPushButton(self.tr("Draw region"))
        self.draw_button.setToolTip(self.tr("Draw a region the detector missed: click its corners on the map, "
                                            "double-click or Enter to finish, Esc to cancel"))
        self.split_button = QPushButton(self.tr("Split"))
        self.split_button.setToolTip(self.tr("Cut the current region in parts along a line drawn across it"))
        self.merge_button = QPushButton(self.tr("Merge selected"))
        self.merge_button.setToolTip(self.tr("Merge the regions selected in the table (Ctrl+click) into one"))
        self.delete_button = QPushButton(self.tr("Delete"))
        self.delete_button.setToolTip(self.tr("Undo an edit: delete the current drawn, merged or split region"))
        self.sketch_hint = QLabel()
        self.sketch_hint.setWordWrap(True)
        self.sketch_hint.setVisible(False)

    def _review_layout(self) -> None:
        """The review form's rows."""
        rl = QFormLayout(self.review_box)
        nav = QHBoxLayout()
        nav.addWidget(self.prev_button)
        nav.addWidget(self.review_label, 1)
        nav.addWidget(self.next_button)
        rl.addRow(nav)
        # Class and severity on one row: the region table above needs the height.
        srow = QHBoxLayout()
        srow.addWidget(self.review_class, 1)
        srow.addWidget(QLabel(self.tr("Severity (1–3, 3 most severe)")))
        srow.addWidget(self.review_severity)
        rl.addRow(self.tr("Class"), srow)
        crow = QHBoxLayout()
        crow.addWidget(self.review_comment, 1)
        crow.addWidget(self.review_apply)
        rl.addRow(self.tr("Comment"), crow)
        edit_row = QHBoxLayout()
        for b in (self.draw_button, self.split_button, self.merge_button, self.delete_button):
            edit_row.addWidget(b)
        rl.addRow(edit_row)
        rl.addRow(self.sketch_hint)

    def value(self) -> float:
        return self.slider.value() / 10.0

    def class_label(self, key: str) -> str:
        """The translated name of a change class (literal tr() calls, so lupdate finds them)."""
        labels = {"erosion": self.tr("erosion"), "scour": self.tr("scour"), "deposition": self.tr("deposition"),
                  "rockfall / collapse": self.tr("rockfall / collapse"),
                  "revetment or dike damage": self.tr("revetment or dike damage"),
                  "new construction": self.tr("new construction"),
                  "encroachment": self.tr("encroachment on the waterway"),
                  "vegetation": self.tr("vegetation"), "water-level effect": self.tr("water-level effect"),
                  "false alarm": self.tr("false alarm"), "other": self.tr("other")}
        return labels.get(key, key)

    def _build_filters(self) -> None:
        """The region table's filters (review status, class, size) and the reporting minimum area."""
        self.filter_status = QComboBox()
        for key, text in (("all", self.tr("all regions")), ("unreviewed", self.tr("unreviewed")),
                          ("reviewed", self.tr("reviewed"))):
            self.filter_status.addItem(text, key)
        self.filter_class = QComboBox()
        self.filter_class.addItem(self.tr("any class"), "")
        for c in CLASSES:
            self.filter_class.addItem(self.class_label(c), c)
        self.filter_size = QComboBox()
        self.filter_size.addItem(self.tr("any size"), 0.0)
        for m2 in (10, 50, 100, 500, 1000):
            self.filter_size.addItem(f"≥ {m2} m²", float(m2))
        self.report_min = QDoubleSpinBox()
        self.report_min.setRange(0.0, 100000.0)
        self.report_min.setDecimals(1)
        self.report_min.setSingleStep(5.0)
        self.report_min.setSuffix(" m²")
        self.report_min.setSpecialValueText(self.tr("0 (all)"))
        self.report_min.setToolTip(self.tr("Reporting minimum area: smaller regions are left out of the review "
                                           "list (slivers of a few m² are rarely worth a report line)"))
        self.filter_status.setToolTip(self.tr("Show only the unreviewed (or the reviewed) regions"))
        self.filter_class.setToolTip(self.tr("Show only the regions reviewed as this class"))
        self.filter_size.setToolTip(self.tr("Show only the regions at least this large"))
        self.shown = QLabel()
        self.shown.setStyleSheet("QLabel { color: #555; }")
        # One short row: the pane must still fit a 1366 x 768 laptop screen beside the map.
        self.filter_row = QHBoxLayout()
        self.report_label = QLabel(self.tr("Report ≥"))
        self.filter_row.addWidget(self.report_label)
        self.filter_row.addWidget(self.report_min)
        for w in (self.filter_status, self.filter_class, self.filter_size):
            w.setSizeAdjustPolicy(QComboBox.AdjustToMinimumContentsLengthWithIcon)
            w.setMinimumContentsLength(7)
            self.filter_row.addWidget(w, 1)
            w.currentIndexChanged.connect(lambda *_: self.filters_changed.emit())
        self.report_min.editingFinished.connect(self.filters_changed.emit)

    def filters(self) -> dict:
        """The region table's filters: review status, class, smallest area shown (m²) and the
        reporting minimum area (m²)."""
        return {"status": self.filter_status.currentData(), "class": self.filter_class.currentData(),
                "min_area_m2": float(self.filter_size.currentData()), "report_min_m2": self.report_min.value()}

    def set_report_minimum(self, m2: float) -> None:
        """Show the project's reporting minimum area without signalling a change."""
        self.report_min.blockSignals(True)
        self.report_min.setValue(float(m2))
        self.report_min.blockSignals(False)

    def show_filtered(self, shown: int, reported: int, below: int) -> None:
        """How many regions the table shows of those reported, and how many fall below the
        reporting minimum."""
        text = self.tr("{0} of {1} regions shown").format(shown, reported)
        if below:
            text += self.tr("; {0} smaller than the reporting minimum not reported").format(below)
        self.shown.setText(text)

    def show_comparison(self, two_epochs: bool, change_map: bool) -> None:
        """Say plainly when there is nothing to compare (a single flight) or no change map yet,
        instead of figures of nothing; the change controls are off then."""
        if not two_epochs:
            text = self.tr("One flight: there is no second epoch to compare it with, so no change map. Add the "
                           "after flight (File → Add after survey…) and Run all (F9).")
        elif not change_map:
            text = self.tr("No change map yet: Detect changes (F7).")
        else:
            text = ""
        self.no_change.setText(text)
        self.no_change.setVisible(bool(text))
        for w in (self.slider, self.spin, self.auto, self.method, self.detect_again, self.apply_weights,
                  self.shadows, self.vegetation, self.water, *self.weights):
            w.setEnabled(change_map)
        # Nothing to review without a change map: the region table and the review form go.
        for w in (self.legend_box, self.table, self.shown, self.review_box, self.report_min, self.filter_status,
                  self.filter_class, self.filter_size, self.report_label):
            w.setVisible(change_map)
        if not change_map:
            self.area.setText("—")
            self.count.setText("—")

    def set_mode(self, key: str) -> None:
        """Select a view mode by its key (before | swipe | after | difference)."""
        i = self.mode.findData(key)
        if i >= 0:
            self.mode.setCurrentIndex(i)

    def set_threshold(self, t: float, auto: bool | None = None) -> None:
        """Show threshold ``t`` (and whether it is the automatic one) without signalling a change."""
        widgets = (self.slider, self.spin, self.auto)
        for w in widgets:
            w.blockSignals(True)
        self.slider.setValue(int(round(t * 10)))
        self.spin.setValue(t)
        if auto is not None:
            self.auto.setChecked(auto)
        for w in widgets:
            w.blockSignals(False)

    def _slider(self, v: int) -> None:
        self.spin.blockSignals(True)
        self.spin.setValue(v / 10.0)
        self.spin.blockSignals(False)
        if self.auto.isChecked():
            self.auto.blockSignals(True)
            self.auto.setChecked(False)
            self.auto.blockSignals(False)
        self.threshold_moved.emit(v / 10.0)
        if not self.slider.isSliderDown():
            self.threshold_released.emit(v / 10.0)

    def _spin(self) -> None:
        self.slider.setValue(int(round(self.spin.value() * 10)))

    def _auto(self, on: bool) -> None:
        """Ticked: back to the automatic threshold; unticked: the value shown becomes a manual one."""
        if on:
            self.auto_chosen.emit()
        else:
            self.threshold_released.emit(self.value())

    def method_options(self) -> dict:
        """The detect options chosen in the pane (method, shadow, vegetation and water handling)."""
        return {"change_method": self.method.currentData(), "ignore_shadows": self.shadows.isChecked(),
                "ignore_vegetation": self.vegetation.isChecked(), "auto_water": self.water.isChecked()}

    def set_method_options(self, method: str, shadows: bool, vegetation: bool, water: bool = True) -> None:
        """Show the options a run was made with."""
        k = self.method.findData(method)
        if k >= 0:
            self.method.setCurrentIndex(k)
        self.shadows.setChecked(bool(shadows))
        self.vegetation.setChecked(bool(vegetation))
        self.water.setChecked(bool(water))

    def set_figures(self, area_m2: float, common_m2: float | None, regions: int, exact: bool) -> None:
        """The changed area, its share of the common coverage (``common_m2``) and the region count."""
        mark = "" if exact else "≈ "
        pct = coverage_share_pct(area_m2, common_m2)
        self.area.setText(mark + (self.tr("{0:,.1f} m² ({1:.2f} % of the common coverage)").format(area_m2, pct)
                                  if pct is not None else f"{area_m2:,.1f} m²"))
        self.count.setText(f"{mark}{regions}")

    def set_region_count(self, regions: int) -> None:
        """The number of regions in the review list (after the inspector's edits)."""
        self.count.setText(str(regions))

    def set_legend(self, bounds: list[float], threshold: float) -> None:
        """The change classes as the report's legend gives them (same bounds, same labels)."""
        cells = [f"<span style='background-color: rgb({c[0]},{c[1]},{c[2]});'>&nbsp;&nbsp;&nbsp;&nbsp;</span>"
                 f" {label}" for label, c in legend_classes(bounds)]
        # One line of swatches: the region table below needs the height more than the legend.
        self.legend.setText(self.tr("Change classes of D, regions seeded above {0:.1f}:").format(threshold)
                            + "<br>" + "&nbsp;&nbsp;".join(cells))

    def set_regions(self, rows: list[dict], classes: dict[int, str] | None = None) -> None:
        """Fill the region table; inspector-made regions are marked (drawn, merged, split)."""
        classes = classes or {}
        made = {"manual": self.tr("drawn"), "merged": self.tr("merged"), "split": self.tr("split")}
        self.table.setRowCount(len(rows))
        for i, r in enumerate(rows):
            review = self.class_label(classes.get(int(r["id"]), ""))
            if r.get("source") in made:
                review = f"{review} ({made[r['source']]})" if review else made[r["source"]]
            mean_d = float(r["mean_d"])
            for j, v in enumerate((str(r["id"]), f"{r['area_m2']:.1f}", f"{r['centroid_e']:.1f}",
                                   f"{r['centroid_n']:.1f}", f"{mean_d:.1f}" if mean_d == mean_d else "—", review)):
                self.table.setItem(i, j, QTableWidgetItem(v))
        self.table.resizeColumnsToContents()
        # The rows are other regions now: a selection made before would name the wrong ones.
        self.table.clearSelection()

    def show_review(self, label: str, review=None) -> None:
        """The review form: ``label`` over the class, severity and comment of ``review`` (None:
        the form empty)."""
        self.review_label.setText(label)
        self.review_class.setCurrentIndex(max(self.review_class.findData(review.change_class if review else ""), 0))
        self.review_severity.setValue(review.severity if review and review.severity
                                      else self.review_severity.minimum())
        self.review_comment.setText(review.comment if review else "")

    def review_form(self) -> tuple[str, int, str]:
        """What the review form holds: class, severity and comment."""
        return self.review_class.currentData(), self.review_severity.value(), self.review_comment.text()

    def show_pending_figures(self, area: str, legend: str) -> None:
        """No exact figure for the value shown before the release: ``area`` and ``legend`` say
        so, and the count is open."""
        self.area.setText(area)
        self.count.setText("…")
        self.legend.setText(legend)

    def show_row(self, row: int) -> None:
        """Highlight row ``row`` (the current region) alone, and scroll it into view."""
        if not 0 <= row < self.table.rowCount():
            self.table.clearSelection()
            return
        self.table.selectionModel().setCurrentIndex(
            self.table.model().index(row, 0), QItemSelectionModel.ClearAndSelect | QItemSelectionModel.Rows)
        self.table.scrollToItem(self.table.item(row, 0))

    def selected_ids(self) -> list[int]:
        """Ids of the regions selected in the table, in table order."""
        rows = sorted({ix.row() for ix in self.table.selectionModel().selectedRows()})
        return [int(self.table.item(r, 0).text()) for r in rows]

    def show_sketch_state(self, kind: str | None, points: int) -> None:
        """Tell the inspector what the map expects while a region or a cut line is drawn."""
        self.sketch_hint.setVisible(kind is not None and points >= 0)
        if kind is None or points < 0:
            self.sketch_hint.setText("")
        elif kind == "polygon":
            self.sketch_hint.setText(self.tr("Drawing a region: {0} point(s). Click the corners on the map; "
                                             "double-click or Enter to finish, Backspace to undo, Esc to cancel.")
                                     .format(points))
        else:
            self.sketch_hint.setText(self.tr("Cut line: {0} point(s). Click across the region; double-click or "
                                             "Enter to cut, Esc to cancel.").format(points))

