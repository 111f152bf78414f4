"""The New inspection dialog: pick the flights, see what they hold and what is wrong with them
at once, choose where the outputs go and how the ground is known, then run. A view over
:mod:`waterway_gui.core.georef.intake`; nothing here reads an image itself."""

from __future__ import annotations

from concurrent.futures import Future, ThreadPoolExecutor
from pathlib import Path

from PySide6.QtCore import QT_TRANSLATE_NOOP, QSettings, QStandardPaths, QTimer, Signal
from PySide6.QtWidgets import (
    QCheckBox,
    QComboBox,
    QDialog,
    QDialogButtonBox,
    QDoubleSpinBox,
    QFileDialog,
    QFormLayout,
    QGroupBox,
    QHBoxLayout,
    QHeaderView,
    QLabel,
    QLineEdit,
    QMessageBox,
    QPlainTextEdit,
    QPushButton,
    QSizePolicy,
    QTableWidget,
    QTableWidgetItem,
    QVBoxLayout,
    QWidget,
)

from ..core.georef.intake import (
    SurveySummary,
    default_run_folder,
    on_removable_media,
    pair_problem,
    summarize_survey,
)
from ..core.project import Project
from ..core.refine import METHODS as REFINE_METHODS

EPOCHS = ("before", "after")


def _fmt(v, spec: str = ".1f") -> str:
    return "—" if v is None else format(v, spec)


class PathRow(QWidget):
    """A line edit with a Browse… button for a folder or a file; ``chosen`` is emitted when a
    path is picked with Browse… (the edit's ``textChanged`` follows every other change)."""

    chosen = Signal(str)

    def __init__(self, kind: str, caption: str, filters: str = "", parent=None) -> None:
        super().__init__(parent)
        self.kind, self.caption, self.filters = kind, caption, filters
        self.edit = QLineEdit()
        self.browse = QPushButton(self.tr("Browse…"))
        self.browse.clicked.connect(self._pick)
        lay = QHBoxLayout(self)
        lay.setContentsMargins(0, 0, 0, 0)
        lay.addWidget(self.edit, 1)
        lay.addWidget(self.browse)

    def _pick(self) -> None:
        start = self.edit.text() or QStandardPaths.writableLocation(QStandardPaths.HomeLocation)
        if self.kind == "folder":
            path = QFileDialog.getExistingDirectory(self, self.caption, start)
        else:
            path, _ = QFileDialog.getOpenFileName(self, self.caption, start, self.filters)
        if path:
            self.edit.setText(path)
            self.chosen.emit(path)

    def text(self) -> str | None:
        t = self.edit.text().strip()
        return t or None


class NewInspectionDialog(QDialog):
    """Folders, survey table and warnings, output folder and processing options in one place."""

    ROWS = (("images", QT_TRANSLATE_NOOP("NewInspectionDialog", "Images with a position")),
            ("skipped", QT_TRANSLATE_NOOP("NewInspectionDialog", "Files left out")),
            ("camera", QT_TRANSLATE_NOOP("NewInspectionDialog", "Camera")),
            ("size", QT_TRANSLATE_NOOP("NewInspectionDialog", "Image size (px)")),
            ("focal", QT_TRANSLATE_NOOP("NewInspectionDialog", "Focal length (px)")),
            ("intrinsics", QT_TRANSLATE_NOOP("NewInspectionDialog", "Intrinsics from")),
            ("strips", QT_TRANSLATE_NOOP("NewInspectionDialog", "Flight strips")),
            ("start", QT_TRANSLATE_NOOP("NewInspectionDialog", "First exposure")),
            ("end", QT_TRANSLATE_NOOP("NewInspectionDialog", "Last exposure")),
            ("height", QT_TRANSLATE_NOOP("NewInspectionDialog", "Height above ground (m)")),
            ("gsd", QT_TRANSLATE_NOOP("NewInspectionDialog", "Native GSD (m)")),
            ("rtk", QT_TRANSLATE_NOOP("NewInspectionDialog", "RTK fixed frames")))
    EPOCH_NAMES = (QT_TRANSLATE_NOOP("NewInspectionDialog", "before"),
                   QT_TRANSLATE_NOOP("NewInspectionDialog", "after"))
    TYPING_PAUSE_MS = 700   # a folder typed or pasted is read once the text stops changing this long

    def __init__(self, project: Project | None = None, settings: QSettings | None = None, parent=None) -> None:
        super().__init__(parent)
        self.setWindowTitle(self.tr("New inspection"))
        self.settings = settings
        self.summaries: dict[str, SurveySummary | None] = {e: None for e in EPOCHS}
        self._pool = ThreadPoolExecutor(max_workers=1)
        self._pending: dict[str, Future] = {}
        self._read_keys: dict[str, tuple] = {}      # what each summary (or pending read) is of
        self._debounce = {e: QTimer(self) for e in EPOCHS}   # a read after typing stops
        self._asked_removable: str | None = None
        self._out_edited = False
        p = project or Project()
        self.name = QLineEdit(p.name if p.name != Project.name else "")
        self.name.setPlaceholderText(self.tr("e.g. Jiayu reach, spur dikes 3–7"))
        self.folders = {e: PathRow("folder", self.tr("Image folder of the {0} flight").format(e)) for e in EPOCHS}
        self.folders["after"].edit.setPlaceholderText(self.tr("optional: a later flight of the same reach"))
        self.out = PathRow("folder", self.tr("Output (run) folder"))
        self.dem = PathRow("file", self.tr("DEM"), self.tr("GeoTIFF (*.tif *.tiff)"))
        self.use_ground = QCheckBox(self.tr("Ground / water elevation (m)"))
        self.ground = QDoubleSpinBox()
        self.ground.setRange(-500.0, 9000.0)
        self.ground.setDecimals(2)
        self.gsd = QDoubleSpinBox()
        self.gsd.setRange(0.0, 10.0)
        self.gsd.setDecimals(3)
        self.gsd.setSingleStep(0.01)
        self.gsd.setSpecialValueText(self.tr("automatic (native)"))
        self.dom_compression = QComboBox()
        self.dom_compression.addItem(self.tr("lossless (DEFLATE)"), "deflate")
        self.dom_compression.addItem(self.tr("JPEG: about a sixth of the size, for sending"), "jpeg")
        self.method = QComboBox()
        labels = {"ekf-rts": self.tr("EKF + RTS smoother (the paper's method)"),
                  "ekf": self.tr("EKF, forward pass only"), "ba": self.tr("bundle adjustment"),
                  "none": self.tr("none: the recorded POS")}
        for m in REFINE_METHODS:
            self.method.addItem(labels.get(m, m), m)
        self.camera = QLineEdit(p.get("camera") or "")
        self.camera.setPlaceholderText(self.tr("automatic: the DJI wide camera (_W), else the most frames"))
        self.aoi = PathRow("file", self.tr("Area of interest"), self.tr("GeoJSON (*.geojson *.json)"))
        self.water = PathRow("file", self.tr("Water mask"), self.tr("GeoJSON or raster (*.geojson *.json *.tif)"))
        self.table = QTableWidget(len(self.ROWS), 2)
        self.table.setHorizontalHeaderLabels([self.tr("Before"), self.tr("After")])
        self.table.setVerticalHeaderLabels([self.tr(t) for _, t in self.ROWS])
        self.table.horizontalHeader().setSectionResizeMode(QHeaderView.Stretch)
        self.table.setEditTriggers(QTableWidget.NoEditTriggers)
        self.table.setWordWrap(True)
        self.messages = QPlainTextEdit()
        self.messages.setReadOnly(True)
        self.status = QLabel()
        self.buttons = QDialogButtonBox()
        self.run_button = self.buttons.addButton(self.tr("Run"), QDialogButtonBox.AcceptRole)
        self.buttons.addButton(self.tr("Cancel"), QDialogButtonBox.RejectRole)
        self.buttons.accepted.connect(self.accept)
        self.buttons.rejected.connect(self.reject)
        self._timer = QTimer(self)
        self._timer.setInterval(100)
        self._timer.timeout.connect(self._collect)
        self._layout()
        self._fill(p)
        for e in EPOCHS:
            self._debounce[e].setSingleShot(True)
            self._debounce[e].setInterval(self.TYPING_PAUSE_MS)
            self._debounce[e].timeout.connect(lambda e=e: self.inspect(e))
            self.folders[e].edit.editingFinished.connect(lambda e=e: self.inspect(e))
            self.folders[e].edit.textChanged.connect(lambda _t, e=e: self._folder_changed(e))
            self.folders[e].chosen.connect(lambda _p, e=e: self.inspect(e))
        for w in (self.dem.edit, self.camera):
            w.editingFinished.connect(lambda: [self.inspect(e) for e in EPOCHS])
        self.use_ground.toggled.connect(self.ground.setEnabled)
        self.use_ground.toggled.connect(lambda _on: [self.inspect(e) for e in EPOCHS])
        self.ground.editingFinished.connect(lambda: [self.inspect(e) for e in EPOCHS])
        self.out.edit.textEdited.connect(lambda _t: setattr(self, "_out_edited", True))
        self._update_state()

    def _layout(self) -> None:
        flights = QGroupBox(self.tr("Flights"))
        f = QFormLayout(flights)
        f.addRow(self.tr("Inspection name"), self.name)
        f.addRow(self.tr("Before flight"), self.folders["before"])
        f.addRow(self.tr("After flight"), self.folders["after"])
        f.addRow(self.tr("Camera (file name pattern)"), self.camera)
        opts = QGroupBox(self.tr("Processing"))
        o = QFormLayout(opts)
        o.addRow(self.tr("Output folder"), self.out)
        o.addRow(self.tr("DEM (optional)"), self.dem)
        o.addRow(self.use_ground, self.ground)
        o.addRow(self.tr("Output GSD (m)"), self.gsd)
        o.addRow(self.tr("DOM storage"), self.dom_compression)
        o.addRow(self.tr("POS refinement"), self.method)
        o.addRow(self.tr("Area of interest (optional)"), self.aoi)
        o.addRow(self.tr("Water mask (optional)"), self.water)
        # Two columns, so that the dialog fits a 1366 x 768 laptop screen with every row shown.
        left = QVBoxLayout()
        left.addWidget(flights)
        left.addWidget(self.table)
        left.addWidget(QLabel(self.tr("Warnings and problems")))
        left.addWidget(self.messages, 1)
        right = QVBoxLayout()
        right.addWidget(opts)
        right.addStretch(1)
        self.status.setWordWrap(True)
        right.addWidget(self.status)
        right.addWidget(self.buttons)
        cols = QHBoxLayout(self)
        cols.addLayout(left, 3)
        cols.addLayout(right, 2)
        self.status.setMinimumHeight(3 * self.status.fontMetrics().height())
        self.table.setMinimumHeight(self.table.verticalHeader().defaultSectionSize() * (len(self.ROWS) + 3))
        self.table.setSizePolicy(QSizePolicy.Expanding, QSizePolicy.Minimum)
        self.resize(1180, 660)

    def _fill(self, p: Project) -> None:
        for e in EPOCHS:
            value = getattr(p, e)
            if value:
                self.folders[e].edit.setText(str(p.resolve(value)))
        if p.run_dir:
            self.out.edit.setText(str(p.resolve(p.run_dir)))
            self._out_edited = True
        self.dem.edit.setText(str(p.resolve(p.dem)) if p.dem else "")
        ground = p.get("ground_elevation")
        self.use_ground.setChecked(ground is not None)
        self.ground.setEnabled(ground is not None)
        self.ground.setValue(ground or 0.0)
        self.gsd.setValue(p.get("gsd") or 0.0)
        self.dom_compression.setCurrentIndex(max(0, self.dom_compression.findData(p.get("dom_compression"))))
        self.method.setCurrentIndex(max(0, self.method.findData(p.get("refine"))))
        self.aoi.edit.setText(str(p.resolve(p.aoi)) if p.aoi else "")
        self.water.edit.setText(str(p.resolve(p.water_mask)) if p.water_mask else "")
        for e in EPOCHS:
            if self.folders[e].text():
                self.inspect(e)

    # -- reading the flights (in a thread: a large card takes seconds) ---------------------------
    def _folder_changed(self, epoch: str) -> None:
        """The folder's text changed (typed, pasted, picked, set): what was read of the previous
        text is dropped and the new text is read once it stops changing."""
        self.summaries[epoch] = None
        self._pending.pop(epoch, None)
        self._read_keys.pop(epoch, None)
        if epoch == "before" and not self._out_edited:
            before = self.folders["before"].text()
            self.out.edit.setText(str(default_run_folder(before, None, self._documents())) if before else "")
        if self.folders[epoch].text():
            self._debounce[epoch].start()
        else:
            self._debounce[epoch].stop()
        self._show()

    def _documents(self) -> str:
        return QStandardPaths.writableLocation(QStandardPaths.DocumentsLocation)

    def _read_key(self, epoch: str) -> tuple:
        """What a read of ``epoch`` depends on: its folder, the ground, the DEM and the camera."""
        ground = self.ground.value() if self.use_ground.isChecked() else None
        return (self.folders[epoch].text(), ground, self.dem.text(), self.camera.text().strip() or None)

    def inspect(self, epoch: str) -> None:
        """Read the flight's folder in the background; the table fills when it is done. A read of
        the same folder with the same options, done or under way, is not started again."""
        self._debounce[epoch].stop()
        folder = self.folders[epoch].text()
        if not folder:
            self.summaries[epoch] = None
            self._read_keys.pop(epoch, None)
            self._show()
            return
        key = self._read_key(epoch)
        if self._read_keys.get(epoch) == key and (epoch in self._pending or self.summaries[epoch] is not None):
            return
        self._read_keys[epoch] = key
        self.summaries[epoch] = None
        self._pending[epoch] = self._pool.submit(summarize_survey, folder, None, *key[1:])
        self.status.setText(self.tr("Reading the {0} flight…").format(self.tr(epoch)))
        self._timer.start()
        self._update_state()

    def _collect(self) -> None:
        for epoch, fut in list(self._pending.items()):
            if fut.done():
                del self._pending[epoch]
                self.summaries[epoch] = fut.result()
        if not self._pending:
            self._timer.stop()
        self._show()

    def wait_ready(self, timeout_ms: int = 60000) -> bool:
        """Block until every folder is read (tests, and Run pressed while reading); a folder still
        being typed is read now."""
        for e in EPOCHS:
            if self._debounce[e].isActive():
                self.inspect(e)
        for fut in list(self._pending.values()):
            fut.result(timeout=timeout_ms / 1000)
        self._collect()
        return not self._pending

    def _show(self) -> None:
        lines = []
        for col, e in enumerate(EPOCHS):
            s = self.summaries[e]
            values = self._column(s) if s is not None else {}
            for row, (key, _label) in enumerate(self.ROWS):
                item = QTableWidgetItem(values.get(key, ""))
                item.setToolTip(values.get(key, ""))
                self.table.setItem(row, col, item)
            if s is None:
                continue
            if s.error:
                lines.append(self.tr("{0}: cannot be used: {1}").format(self.tr(e), s.error))
            lines += [f"{self.tr(e)}: {w}" for w in s.warnings]
            if s.skipped:
                lines.append(self.tr("{0}: {1} file(s) left out: {2}").format(
                    self.tr(e), len(s.skipped), ", ".join(s.skipped[:5])))
        if pair := self._pair_problem():
            lines.append(self.tr("{0}: cannot be used: {1}").format(self.tr("after"), pair))
        self.table.resizeRowsToContents()
        self.messages.setPlainText("\n".join(lines) if lines else self.tr("No warning."))
        self._update_state()

    def _column(self, s: SurveySummary) -> dict[str, str]:
        return {"images": str(s.images), "skipped": str(len(s.skipped)), "camera": s.camera, "size": s.size,
                "focal": _fmt(s.focal_px), "intrinsics": s.intrinsics_from, "strips": str(s.strips),
                "start": s.start or "—", "end": s.end or "—", "height": _fmt(s.height_above_ground_m),
                "gsd": _fmt(s.gsd_m, ".3f"), "rtk": str(s.rtk)}

    def _pair_problem(self) -> str | None:
        """Why the two flights read are not one reach's epochs (the run's own overlap check)."""
        if not self.folders["after"].text():
            return None
        return pair_problem(self.summaries["before"], self.summaries["after"])

    def _reading(self) -> bool:
        """A folder is being read, or is to be read once its text stops changing."""
        return bool(self._pending) or any(t.isActive() for t in self._debounce.values())

    def _update_state(self) -> None:
        ok, why = self.can_run()
        self.run_button.setEnabled(ok or self._reading())
        if self._reading():
            epoch = next((e for e in EPOCHS if e in self._pending or self._debounce[e].isActive()), "before")
            self.status.setText(self.tr("Reading the {0} flight…").format(self.tr(epoch)))
        else:
            self.status.setText(why or (self.tr("Ready: one flight gives its DOM, seams and report; add the "
                                                "after flight later to detect changes.")
                                        if not self.folders["after"].text() else
                                        self.tr("Ready: both flights, their DOMs, the change map and the report.")))

    def can_run(self) -> tuple[bool, str]:
        """Whether Run may start, and why not."""
        before = self.summaries["before"]
        if not self.folders["before"].text():
            return False, self.tr("Choose the folder of the before flight.")
        for e in EPOCHS:
            s = self.summaries[e]
            if self.folders[e].text() and s is not None and not s.usable:
                return False, self.tr("The {0} flight cannot be used (see Warnings and problems).").format(self.tr(e))
        for e in EPOCHS:
            if self.folders[e].text() and self.summaries[e] is None:
                return False, self.tr("The {0} flight is not read yet.").format(self.tr(e))
        if before is None:
            return False, ""
        if self._pair_problem():
            return False, self.tr("The {0} flight cannot be used (see Warnings and problems).").format(self.tr("after"))
        if not self.out.text():
            return False, self.tr("Choose the output folder.")
        return True, ""

    # -- result -------------------------------------------------------------------------------------
    def accept(self) -> None:
        self.wait_ready()
        ok, why = self.can_run()
        if not ok:
            QMessageBox.warning(self, self.windowTitle(), why)
            return
        out = self.out.text()
        if on_removable_media(out) and self._asked_removable != out:
            answer = QMessageBox.question(
                self, self.windowTitle(),
                self.tr("The output folder {0} is on removable media (a memory card or USB drive): outputs "
                        "are slow to write there and lost with the card. Write there anyway?").format(out))
            if answer != QMessageBox.Yes:
                return
            self._asked_removable = out
        self._stop_reading()
        self._pool.shutdown(wait=False)
        super().accept()

    def reject(self) -> None:
        self._stop_reading()
        self._pool.shutdown(wait=False, cancel_futures=True)
        super().reject()

    def _stop_reading(self) -> None:
        """No read starts once the dialog is closed (its pool is shut down)."""
        for t in (*self._debounce.values(), self._timer):
            t.stop()

    def project(self) -> Project:
        """The project the dialog describes (absolute paths; saved by the caller)."""
        name = self.name.text().strip() or Path(self.folders["before"].text() or "inspection").name
        p = Project(name=name, before=self.folders["before"].text(), after=self.folders["after"].text(),
                    run_dir=self.out.text(), dem=self.dem.text(), aoi=self.aoi.text(), water_mask=self.water.text())
        for key, value in (("refine", self.method.currentData()), ("gsd", self.gsd.value() or None),
                           ("dom_compression", self.dom_compression.currentData()),
                           ("ground_elevation", self.ground.value() if self.use_ground.isChecked() else None),
                           ("camera", self.camera.text().strip() or None)):
            p.set(key, value)
        return p


def project_file_for(run_dir: str | Path, name: str) -> Path:
    """Where a new inspection's project file is saved: in its run folder, named after it."""
    safe = "".join(c if c.isalnum() or c in "-_ " else "_" for c in name).strip() or "inspection"
    return Path(run_dir) / f"{safe}.wwi"
