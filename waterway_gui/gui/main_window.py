"""The main window: menus, toolbar, status bar, dockable panes around the map; every long step
runs in a :class:`Worker` and the window never blocks."""

from __future__ import annotations

import copy
import sys
from pathlib import Path

import numpy as np
from PySide6.QtCore import QSettings, Qt, QTimer, Signal
from PySide6.QtGui import QAction, QKeySequence
from PySide6.QtWidgets import (
    QDockWidget,
    QFileDialog,
    QHBoxLayout,
    QLabel,
    QMainWindow,
    QMessageBox,
    QProgressBar,
    QPushButton,
    QWidget,
)

from .. import __version__
from ..core.actions import rethreshold
from ..core.georef.check import check_line
from ..core.georef.intake import default_run_folder
from ..core.pipeline import RunConfig, run_pipeline
from ..core.project import Project, load_project, path_or_none
from ..core.runfolder import RunFolder
from ..core.survey.geodesy import WorkingCRS
from .mapview import MapView
from .new_inspection import NewInspectionDialog, project_file_for
from .panes import ChangePane, FlightPathPane, LayersPane, LogPane, ResidualPane, quick_figures
from .rundata import MAX_DISPLAY, RunData, load_regions, load_run, read_view
from .worker import LogForwarder, Worker

ORG, APP = "WaterwayInspector", "Waterway Inspector"


def shape_area(geometry: dict) -> float:
    from shapely.geometry import shape

    return float(shape(geometry).area)


def outline(geometry: dict) -> np.ndarray:
    """Exterior rings of a polygon or multipolygon as one NaN-separated (N, 2) array."""
    from shapely.geometry import shape

    g = shape(geometry)
    parts = list(g.geoms) if hasattr(g, "geoms") else [g]
    rings = [np.vstack([np.asarray(p.exterior.coords), [[np.nan, np.nan]]]) for p in parts if not p.is_empty]
    return np.vstack(rings) if rings else np.zeros((0, 2))


class ProgressWidget(QWidget):
    """Permanent status-bar widget: step, percent and Cancel ("Cancelling…" until stopped)."""

    cancel_requested = Signal()

    def __init__(self, parent=None) -> None:
        super().__init__(parent)
        self.label = QLabel(self.tr("Ready"))
        self.bar = QProgressBar()
        self.bar.setRange(0, 100)
        self.bar.setFixedWidth(160)
        self.button = QPushButton(self.tr("Cancel"))
        self.button.setEnabled(False)
        self.button.clicked.connect(self._cancel)
        lay = QHBoxLayout(self)
        lay.setContentsMargins(0, 0, 0, 0)
        lay.addWidget(self.label)
        lay.addWidget(self.bar)
        lay.addWidget(self.button)

    def _cancel(self) -> None:
        self.button.setText(self.tr("Cancelling…"))
        self.button.setEnabled(False)
        self.cancel_requested.emit()

    def busy(self, step: str, fraction: float, message: str) -> None:
        self.label.setText(f"{step}: {message}"[:70])
        self.bar.setValue(int(100 * fraction))
        if self.button.text() == self.tr("Cancel"):
            self.button.setEnabled(True)

    def idle(self, text: str) -> None:
        self.label.setText(text)
        self.bar.setValue(0)
        self.button.setText(self.tr("Cancel"))
        self.button.setEnabled(False)


class MainWindow(QMainWindow):
    """Waterway Inspector's main window."""

    run_loaded = Signal()
    task_done = Signal(str, bool)

    def __init__(self, settings: QSettings | None = None) -> None:
        super().__init__()
        # Workers run Python too: hand the interpreter back to the GUI thread often.
        sys.setswitchinterval(0.002)
        self.settings = settings or QSettings(ORG, APP)
        self.app_name = self.tr("Waterway Inspector")
        self.setWindowTitle(self.app_name)
        self.project = Project()
        self.dirty = False               # the project has changes not saved to its file
        self.errors_shown = 0            # error dialogs shown (batch use exits non-zero after one)
        self._unreadable_review: Path | None = None
        self.data: RunData | None = None
        self.worker: Worker | None = None
        self.threshold_worker: Worker | None = None
        self.reviews = None
        self._history: list = []         # the review as saved after each edit (undo / redo)
        self._history_pos = 0
        self.attached: dict = {}
        self.review_rows: list[dict] = []
        self.display_size = MAX_DISPLAY  # overview size; zoomed views read the visible window
        self.review_index = -1
        self._pending_threshold: float | None = None
        self.crs: WorkingCRS | None = None
        self.map = MapView()
        self.setCentralWidget(self.map)
        self.layers = LayersPane()
        self.flight = FlightPathPane()
        self.residuals = ResidualPane()
        self.change = ChangePane()
        self.log = LogPane()
        self.docks = {}
        for key, title, widget, area in (
                ("layers", self.tr("Layers"), self.layers, Qt.LeftDockWidgetArea),
                ("flight", self.tr("Flight path"), self.flight, Qt.LeftDockWidgetArea),
                ("change", self.tr("Change"), self.change, Qt.RightDockWidgetArea),
                ("residuals", self.tr("EKF residuals"), self.residuals, Qt.RightDockWidgetArea),
                ("log", self.tr("Log"), self.log, Qt.BottomDockWidgetArea)):
            dock = QDockWidget(title, self)
            dock.setObjectName(f"dock_{key}")
            dock.setWidget(widget)
            self.addDockWidget(area, dock)
            self.docks[key] = dock
        self.tabifyDockWidget(self.docks["change"], self.docks["residuals"])
        self.docks["change"].raise_()
        self.map.setMinimumWidth(480)
        self.log.setMinimumHeight(60)
        self.layers.setMinimumHeight(110)
        self._build_status()
        self._build_actions()
        self._connect()
        self.setAcceptDrops(True)
        self.core_log = LogForwarder(self)
        self.core_log.line.connect(self.log.log)
        self.core_log.attach()
        geom, state = self.settings.value("geometry"), self.settings.value("windowState")
        self._restored = state is not None
        if geom is not None:
            self.restoreGeometry(geom)
        if state is not None:
            self.restoreState(state)

    def showEvent(self, ev) -> None:
        super().showEvent(ev)
        if not self._restored:
            self._restored = True
            QTimer.singleShot(0, self.default_layout)

    def default_layout(self) -> None:
        """Side panes narrow, log short, the map gets the rest."""
        w = self.width()
        self.resizeDocks([self.docks["layers"], self.docks["flight"]], [int(w * 0.24)] * 2, Qt.Horizontal)
        self.resizeDocks([self.docks["change"]], [int(w * 0.3)], Qt.Horizontal)
        self.resizeDocks([self.docks["log"]], [90], Qt.Vertical)
        self.resizeDocks([self.docks["layers"], self.docks["flight"]], [130, 400], Qt.Vertical)

    # -- construction -------------------------------------------------------------------------
    def _build_status(self) -> None:
        sb = self.statusBar()
        self.coord_label = QLabel(self.tr("E — N —"))
        self.value_label = QLabel("")
        self.gsd_label = QLabel(self.tr("GSD —"))
        self.epsg_label = QLabel("EPSG —")
        self.progress = ProgressWidget()
        for w in (self.coord_label, self.value_label):
            sb.addWidget(w)
        for w in (self.gsd_label, self.epsg_label, self.progress):
            sb.addPermanentWidget(w)
        self.progress.cancel_requested.connect(self.cancel)

    def _action(self, menu, text, slot, shortcut=None, tip=None) -> QAction:
        act = QAction(text, self)
        if shortcut:
            act.setShortcut(QKeySequence(shortcut))
        if tip:
            act.setStatusTip(tip)
        act.triggered.connect(slot)
        menu.addAction(act)
        return act

    def _build_actions(self) -> None:
        mb = self.menuBar()
        f = mb.addMenu(self.tr("&File"))
        self.act_new = self._action(f, self.tr("&New inspection…"), self.new_inspection, QKeySequence.New,
                                    self.tr("Pick the flights, check them, choose the options and run"))
        self.act_open = self._action(f, self.tr("&Open project…"), self.open_project_dialog, QKeySequence.Open)
        self.act_save = self._action(f, self.tr("&Save project"), self.save_project, QKeySequence.Save)
        f.addSeparator()
        self._action(f, self.tr("Add &before survey…"), lambda: self.add_survey("before"))
        self._action(f, self.tr("Add &after survey…"), lambda: self.add_survey("after"))
        self._action(f, self.tr("Open &run folder…"), self.open_run_dialog)
        f.addSeparator()
        self.act_report = self._action(f, self.tr("Export PDF &report…"), self.export_report, "Ctrl+P")
        self._action(f, self.tr("Export change &polygons / GeoTIFF…"), self.export_changes, "Ctrl+E")
        self.recent_menu = f.addMenu(self.tr("Recent projects"))
        self._refresh_recent()
        f.addSeparator()
        self._action(f, self.tr("&Quit"), self.close, QKeySequence.Quit)
        e = mb.addMenu(self.tr("&Edit"))
        self.act_undo = self._action(e, self.tr("&Undo review edit"), lambda: self.review_undo(-1), QKeySequence.Undo)
        self.act_redo = self._action(e, self.tr("&Redo review edit"), lambda: self.review_undo(1), QKeySequence.Redo)
        self.act_undo.setEnabled(False)
        self.act_redo.setEnabled(False)
        p = mb.addMenu(self.tr("&Process"))
        self.act_refine = self._action(p, self.tr("&Refine POS"), lambda: self.run_steps(("refine",)), "F5")
        self.act_dom = self._action(p, self.tr("Build &DOMs"), lambda: self.run_steps(("dom",)), "F6")
        self.act_detect = self._action(p, self.tr("Detect &changes"), lambda: self.run_steps(("detect",)), "F7")
        self.act_all = self._action(p, self.tr("Run &all"), lambda: self.run_steps(("refine", "dom", "detect")), "F9")
        self.act_cancel = self._action(p, self.tr("&Cancel"), self.cancel, "Esc")
        p.addSeparator()
        self.act_crs = self._action(p, self.tr("Output C&RS..."), self.choose_crs)
        self._action(p, self.tr("Reviewer &name…"), self.set_reviewer)
        v = mb.addMenu(self.tr("&View"))
        for dock in self.docks.values():
            v.addAction(dock.toggleViewAction())
        h = mb.addMenu(self.tr("&Help"))
        self._action(h, self.tr("&About"), self.about)
        self._action(h, self.tr("&Keyboard shortcuts"), self.shortcuts, "F1")
        tb = self.addToolBar(self.tr("Main"))
        tb.setObjectName("toolbar_main")
        for act in (self.act_open, self.act_save, self.act_all, self.act_cancel, self.act_report):
            tb.addAction(act)

    def _connect(self) -> None:
        self.map.cursor_moved.connect(self._cursor)
        self.map.detail_failed.connect(lambda why: self.log.log(f"map detail could not be read: {why}"))
        self.flight.selected.connect(self.select_exposure)
        self.change.mode_changed.connect(self.map.set_mode)
        self.change.threshold_moved.connect(self._threshold_moved)
        self.change.threshold_released.connect(self._threshold_released)
        self.change.region_clicked.connect(self._zoom_region)
        self.change.weights_changed.connect(self._weights)
        self.change.method_changed.connect(self._method)
        self.change.prev_button.clicked.connect(lambda: self.review_step(-1))
        self.change.next_button.clicked.connect(lambda: self.review_step(1))
        self.change.review_apply.clicked.connect(self.review_save)
        self.change.draw_button.clicked.connect(lambda: self._start_sketch("polygon"))
        self.change.split_button.clicked.connect(lambda: self._start_sketch("line"))
        self.change.merge_button.clicked.connect(self.review_merge)
        self.change.delete_button.clicked.connect(self.review_delete)
        self.map.sketch_finished.connect(self._sketch_done)
        self.map.sketch_changed.connect(lambda n: self.change.show_sketch_state(self.map.sketch_kind, n))
        for key, step in ((QKeySequence(Qt.Key_PageDown), 1), (QKeySequence(Qt.Key_PageUp), -1)):
            act = QAction(self)
            act.setShortcut(key)
            act.triggered.connect(lambda _=False, s=step: self.review_step(s))
            self.addAction(act)
        self.layers.changed.connect(self._apply_layers)

    # -- project --------------------------------------------------------------------------------
    def new_project(self) -> None:
        self.project = Project()
        self.data = None
        self.setWindowTitle(self.app_name)

    def new_inspection(self) -> NewInspectionDialog:
        """Open the New inspection dialog (window-modal, not blocking); Run starts the inspection."""
        dlg = NewInspectionDialog(None, self.settings, self)
        dlg.accepted.connect(lambda: self.start_inspection(dlg.project()))
        self._new_dialog = dlg
        dlg.open()
        return dlg

    def start_inspection(self, project: Project) -> None:
        """Save the new inspection's project file in its run folder and run every step (a single
        flight: its DOM, seams and report)."""
        try:
            Path(project.run_dir).mkdir(parents=True, exist_ok=True)
            self._remember(project.save(project_file_for(project.run_dir, project.name)))
        except OSError as exc:
            self.error(self.tr("cannot write to the output folder: {0}").format(exc))
            return
        self.project = project
        self.dirty = False
        self.data = None
        self.setWindowTitle(f"{project.name} — {self.app_name}")
        self.log.log(f"new inspection {project.name!r}: before {project.before}, "
                     f"after {project.after or '(none yet)'}, outputs in {project.run_dir}")
        self.run_steps(("refine", "dom", "detect", "report"))

    def dragEnterEvent(self, ev) -> None:
        if ev.mimeData().hasUrls() and all(u.isLocalFile() for u in ev.mimeData().urls()):
            ev.acceptProposedAction()

    def dropEvent(self, ev) -> None:
        paths = [Path(u.toLocalFile()) for u in ev.mimeData().urls() if u.isLocalFile()]
        if paths:
            ev.acceptProposedAction()
            self.open_dropped(paths)

    def open_dropped(self, paths: list[Path]) -> None:
        """A project file or run folder dropped on the window opens; one or two image folders
        start a New inspection with them as the before (and after) flight."""
        first = paths[0]
        if first.suffix == ".wwi" or RunFolder(first).run_json.exists():
            self.open_path(first)
            return
        folders = [p for p in paths if p.is_dir()][:2]
        if not folders:
            self.error(self.tr("Drop a project file, a run folder or the image folders of a flight."))
            return
        dlg = self.new_inspection()
        for epoch, folder in zip(("before", "after"), folders):
            dlg.folders[epoch].edit.setText(str(folder))
            dlg.inspect(epoch)

    def open_project_dialog(self) -> None:
        path, _ = QFileDialog.getOpenFileName(self, self.tr("Open project"), "", self.tr("Projects (*.wwi)"))
        if path:
            self.open_path(path)

    def open_run_dialog(self) -> None:
        path = QFileDialog.getExistingDirectory(self, self.tr("Open run folder"))
        if path:
            self.open_path(path)

    def open_path(self, path: str | Path) -> bool:
        """Open a project file or a run folder (errors become a dialog, never a crash); True when
        a run is being loaded (``run_loaded`` or a failed ``task_done`` follows)."""
        path = Path(path)
        if path.is_dir() and not RunFolder(path).run_json.exists():
            self.error(self.tr("{0} is not a run folder (it has no run.json): open a run folder or a "
                               "project file, or start File → New inspection").format(path))
            return False
        try:
            if path.is_dir():
                self.project = Project(name=path.name, run_dir=str(path))
            else:
                self.project = load_project(path)
                self._remember(path)
        except Exception as exc:  # noqa: BLE001 - shown to the user
            self.error(str(exc))
            return False
        self.dirty = False
        self.setWindowTitle(f"{self.project.name} — {self.app_name}")
        if self.project.run_dir and RunFolder(self.project.resolve(self.project.run_dir)).run_json.exists():
            self.load_run_folder(self.project.resolve(self.project.run_dir))
            return True
        return False

    def save_project(self) -> None:
        if not self.project.path:
            path, _ = QFileDialog.getSaveFileName(self, self.tr("Save project"), "inspection.wwi",
                                                  self.tr("Projects (*.wwi)"))
            if not path:
                return
            self.project.path = path
        self.project.view = {"mode": self.map.mode, "threshold": self.change.value(),
                             "auto": self.change.auto.isChecked()}
        try:
            self._remember(self.project.save())
            self.dirty = False
        except OSError as exc:
            self.error(self.tr("cannot save the project: {0}").format(exc))

    def _remember(self, path: Path) -> None:
        recent = [str(path)] + [p for p in (self.settings.value("recent") or []) if p != str(path)]
        self.settings.setValue("recent", recent[:8])
        self._refresh_recent()

    def _refresh_recent(self) -> None:
        self.recent_menu.clear()
        for p in self.settings.value("recent") or []:
            act = self.recent_menu.addAction(p)
            act.triggered.connect(lambda _=False, p=p: self.open_path(p))

    def add_survey(self, epoch: str) -> None:
        path = QFileDialog.getExistingDirectory(self, self.tr("Image folder of the {0} survey").format(epoch))
        if path:
            setattr(self.project, epoch, path)
            self.dirty = True
            self.log.log(f"{epoch} survey: {path}")

    def reviewer(self) -> str:
        """Who signs review edits: the name set in the settings, else the login name (getpass
        works on Windows too, where $USER is not set)."""
        name = self.settings.value("reviewer") or ""
        if not name:
            import getpass

            try:
                name = getpass.getuser()
            except (OSError, KeyError, ImportError):   # no login name in this environment
                name = ""
        return str(name)

    def set_reviewer(self, _checked: bool = False, name: str | None = None) -> None:
        """Settings → Reviewer name (stored with QSettings)."""
        if name is None:
            from PySide6.QtWidgets import QInputDialog

            name, ok = QInputDialog.getText(self, self.tr("Reviewer name"),
                                            self.tr("Name recorded with every review edit:"), text=self.reviewer())
            if not ok:
                return
        self.settings.setValue("reviewer", name.strip())

    # -- work -------------------------------------------------------------------------------------
    def busy(self) -> bool:
        """Whether a pipeline task is running (a worker whose Qt object is gone is not)."""
        import shiboken6

        return self.worker is not None and shiboken6.isValid(self.worker) and self.worker.isRunning()

    def start(self, name: str, task, on_done, quiet: bool = False) -> Worker | None:
        """Run ``task(progress)`` in a worker; ``on_done(result)`` runs on the GUI thread."""
        if self.busy():
            self.statusBar().showMessage(self.tr("A task is already running."), 3000)
            self.log.log(f"refused: {name} (a task is already running)")
            return None
        w = Worker(name, task, self)
        w.progressed.connect(self.progress.busy)
        w.finished_ok.connect(lambda res: self._done(name, on_done, res))
        w.failed.connect(lambda line, details: self._failed(name, line, details))
        w.cancelled.connect(lambda: self._cancelled(name))
        self.worker = w
        self.log.log(f"started: {name}")
        w.start()
        return w

    def _release_worker(self) -> None:
        """The worker's result signal is queued to this thread while its ``run`` is still
        returning: wait the moment it needs to end, so that ``busy()`` is False for the next task
        (otherwise the load that follows a run is refused at random, and nothing is shown)."""
        import shiboken6

        w = self.worker
        if w is not None and shiboken6.isValid(w):
            w.wait(10000)

    def _done(self, name, on_done, result) -> None:
        self._release_worker()
        self.progress.idle(self.tr("{0}: done").format(name))
        self.log.log(f"finished: {name}")
        try:
            on_done(result)
        finally:
            self.task_done.emit(name, True)

    def _failed(self, name: str, line: str, details: str) -> None:
        self._release_worker()
        self.progress.idle(self.tr("{0}: failed").format(name))
        self.log.log(details)
        self.error(line)
        self.task_done.emit(name, False)

    def _cancelled(self, name: str) -> None:
        self._release_worker()
        self.progress.idle(self.tr("{0}: cancelled").format(name))
        self.log.log(f"cancelled: {name}")
        self.task_done.emit(name, False)

    def cancel(self) -> None:
        """Esc: end a sketch on the map if one is being drawn, else cancel the running task."""
        if self.map.sketch_kind is not None:
            self.map.cancel_sketch()
        elif self.busy():
            self.worker.cancel()

    def error(self, line: str) -> None:
        """One-line error dialog (non-modal, so tests and batch use never hang on it)."""
        self.log.log(f"error: {line}")
        self.errors_shown += 1
        box = QMessageBox(QMessageBox.Warning, self.app_name, line, QMessageBox.Ok, self)
        box.setModal(False)
        box.show()
        self._last_error = box

    def run_config(self) -> RunConfig:
        """The run the project asks for (a single flight when it has no after survey)."""
        p = self.project
        if not p.before:
            raise ValueError(self.tr("Start a new inspection or add the before survey first (File menu)."))
        run_dir = p.resolve(p.run_dir) if p.run_dir else default_run_folder(p.resolve(p.before), p.path)
        p.run_dir = str(run_dir)
        change = p.change_options()
        return RunConfig(before=str(p.resolve(p.before)), after=path_or_none(p.resolve(p.after)), out=str(run_dir),
                         refine=p.refine, gsd=p.gsd, dem=path_or_none(p.resolve(p.dem)),
                         ground_elevation=p.ground_elevation, change=change, crs_epsg=p.crs_epsg, camera=p.camera,
                         title=p.name if p.name != Project.name else None)

    def crs_choices(self) -> list[tuple[int | None, str]]:
        """Output CRS offered: UTM (automatic), CGCS2000 geographic, the CGCS2000 3-degree GK zones."""
        out = [(None, self.tr("UTM zone of the survey (WGS 84, automatic)")),
               (4490, self.tr("CGCS2000 geographic, EPSG:4490 (computed in its Gauss-Krüger zone)"))]
        for code in range(4534, 4555):
            out.append((code, self.tr("EPSG:{0}, CGCS2000 3-degree Gauss-Krüger, central meridian {1}° E")
                        .format(code, 75 + 3 * (code - 4534))))
        return out

    def choose_crs(self, _checked: bool = False, code: int | None | str = "ask") -> None:
        """Choose the output CRS of the project (used by the next run of the pipeline)."""
        choices = self.crs_choices()
        if code == "ask":
            from PySide6.QtWidgets import QInputDialog

            labels = [t for _, t in choices]
            current = next((k for k, (c, _) in enumerate(choices) if c == self.project.crs_epsg), 0)
            label, ok = QInputDialog.getItem(self, self.tr("Output CRS"),
                                             self.tr("DOMs, change rasters and polygons are written in:"),
                                             labels, current, False)
            if not ok:
                return
            code = choices[labels.index(label)][0]
        self.project.crs_epsg = code
        self.dirty = True
        self.log.log(f"output CRS: {'UTM (automatic)' if code is None else f'EPSG:{code}'}; "
                     "rerun the pipeline to apply it")

    def run_steps(self, steps: tuple[str, ...]) -> None:
        """Run pipeline steps in the worker, then (re)load the run folder."""
        try:
            cfg = self.run_config()
        except ValueError as exc:
            self.error(str(exc))
            return
        if steps == ("detect",) and not cfg.after:
            self.error(self.tr("Change detection needs an after survey: add it (File menu), then run again."))
            return
        if steps == ("detect",):
            cfg.resume = False   # asked for again: detect even if nothing changed
        self.start("run" if len(steps) > 1 else steps[0],
                   lambda progress: run_pipeline(cfg, progress, steps),
                   lambda _doc: self.load_run_folder(Path(cfg.out)))

    def load_run_folder(self, run_dir: Path) -> None:
        self.start("load", lambda progress: load_run(run_dir, self.display_size), self._show_run)

    def _show_run(self, data: RunData) -> None:
        self.data = data
        self.crs = WorkingCRS(data.epsg)
        self.gsd_label.setText(self.tr("GSD {0:.3f} m").format(data.gsd))
        out_epsg = data.run.get("output_crs_epsg") or data.epsg
        self.epsg_label.setText(f"EPSG:{data.epsg}" + (f" → EPSG:{out_epsg}" if out_epsg != data.epsg else ""))
        self.map.set_data(data)
        self.flight.set_data(data)
        self.residuals.set_data(data, "before")
        f = data.run.get("figures", {})
        for name in ("before", "after"):
            if f"{name}_frames" not in f:
                continue
            c = f.get(f"{name}_seam_check")
            if c:
                self.log.log(check_line(name, c))
            reps = f.get(f"{name}_repairs", [])
            self.log.log(f"{name}: {len(reps)} POS repair(s)" + ("" if reps else " (no gross error found)"))
            for r in reps:
                self.log.log(f"  {r['image']}: {r['problem']} -> {r['action']}")
        thr = float(f.get("threshold") or 30.0)
        change = (data.run.get("parameters") or {}).get("change") or {}
        self.change.set_method_options(f.get("change_method", change.get("method", "difference")),
                                       change.get("ignore_shadows", False), change.get("ignore_vegetation", False))
        view = self.project.view or {}
        shown = float(view.get("threshold", thr)) if not view.get("auto", True) else thr
        self.change.auto.setChecked(bool(view.get("auto", True)))
        self.change.set_threshold(shown, auto_value=thr)
        if view.get("mode"):
            self.change.set_mode(view["mode"])
        self._recolour(shown)
        self.load_review()
        if data.regions or f:
            area = f.get("changed_area_m2", 0.0)
            cover = f.get("common_area_m2", 1.0) or 1.0
            self.change.set_figures(area, 100 * area / cover, int(f.get("regions", len(data.regions))), True)
        self._apply_layers()
        ref = data.before or data.after
        if ref is not None:
            QTimer.singleShot(80, lambda: self.map.vb.setRange(
                _rect_of(ref.bounds), padding=0.02))
        QTimer.singleShot(150, self.run_loaded.emit)

    # -- change pane --------------------------------------------------------------------------------
    def _class_bounds(self) -> list[float] | None:
        if self.data is None:
            return None
        return self.data.run.get("figures", {}).get("class_bounds")

    def _recolour(self, t: float) -> None:
        lut = self.map.threshold_lut(t, self._class_bounds())
        self.map.set_lut(lut)
        b = self._class_bounds()
        self.change.set_legend(lut, t, max(b[-1] if b else t + 60, t + 1))

    def _threshold_moved(self, t: float) -> None:
        """Instant: rebuild the 256-entry table and the approximate figures."""
        self._recolour(t)
        if self.data is not None and self.map.d8 is not None:
            area, pct, n = quick_figures(self.map.d8, self.data.mask_valid, t, self.data.magnitude.pixel,
                                         self.project.min_area_m2)
            self.change.set_figures(area, pct, n, exact=False)

    def _threshold_released(self, t: float) -> None:
        """On release: exact regions recomputed in a worker from the full-resolution D."""
        if self.data is None or not RunFolder(self.data.run_dir).change_magnitude.exists():
            return
        if self.threshold_worker is not None and self.threshold_worker.isRunning():
            self._pending_threshold = t
            return
        run_dir = self.data.run_dir
        self.project.threshold = t
        # The run's own detect options (those D was computed with); only the threshold changes.
        w = Worker("threshold", lambda progress: (rethreshold(run_dir, t, None, progress),
                                                  load_regions(run_dir),
                                                  read_view(RunFolder(run_dir).change_mask, self.data.magnitude.bounds,
                                                            max_size=max(self.map.d8.shape))), self)
        w.finished_ok.connect(self._threshold_done)
        w.failed.connect(lambda line, details: (self.log.log(details), self.error(line)))
        self.threshold_worker = w
        w.start()

    def _threshold_done(self, result) -> None:
        res, rows, _mask = result
        if self.data is not None:
            self.data.regions = rows
            self.data.run.setdefault("figures", {})["class_bounds"] = res.class_bounds
        self.load_review()
        cover = res.common_area_m2 or 1.0
        self.change.set_figures(res.changed_area_m2, 100 * res.changed_area_m2 / cover, len(res.regions), True)
        self._recolour(res.threshold)
        if self._pending_threshold is not None:
            t, self._pending_threshold = self._pending_threshold, None
            self._threshold_released(t)
        else:
            self.task_done.emit("threshold", True)

    # -- inspector review ---------------------------------------------------------------------
    def review_path(self) -> Path | None:
        return RunFolder(self.data.run_dir).review_json if self.data else None

    def load_review(self) -> None:
        """Read review.json and attach it to the current regions (by overlap)."""
        from ..core.deliver.review import ReviewSet, load_reviews
        from ..core.errors import WaterwayError

        self._unreadable_review = None
        try:
            self.reviews = load_reviews(self.review_path()) if self.data else None
        except WaterwayError as exc:
            # Show the run without its reviews; the file is kept (copied aside before the first
            # save would replace it), so nothing the inspector wrote is lost.
            self._unreadable_review = self.review_path()
            self.reviews = ReviewSet()
            self.error(self.tr("{0}: the reviews were not loaded; the file is kept and copied aside "
                               "before the next save").format(exc))
        self.review_index = -1
        self._history = [copy.deepcopy(self.reviews.reviews)] if self.reviews is not None else []
        self._history_pos = 0
        self._refresh_reviews()
        self._update_undo()

    def _refresh_reviews(self, select=None) -> None:
        """Recompute the reviewed region list (detected regions, minus those the inspector's own
        regions replace, plus those) and show it; optionally make the region of review ``select``
        the current one."""
        from ..core.deliver.review import reviewed_regions

        if self.data and self.reviews is not None and (self.data.regions or self.reviews.edits()):
            self.review_rows, self.attached = reviewed_regions(self.data.run_dir, self.reviews)
        else:
            self.review_rows, self.attached = [], {}
        self.change.set_regions(self.review_rows, {k: r.change_class for k, r in self.attached.items()})
        if select is None:
            return
        select_id = next((rid for rid, rev in self.attached.items() if rev is select), None)
        if select_id is not None:
            ids = [int(r["id"]) for r in self.review_rows]
            self.review_index = ids.index(select_id)
            self.review_step(0)

    def review_step(self, step: int) -> None:
        """Go to the next/previous region (largest first), show its review and outline it."""
        if not self.review_rows:
            return
        n = len(self.review_rows)
        if self.review_index < 0:
            self.review_index = 0 if step >= 0 else n - 1
        else:
            self.review_index = (self.review_index + step) % n
        r = self.review_rows[self.review_index]
        self.change.review_label.setText(self.tr("Region {0} of {1} (id {2}, {3:.1f} m²)").format(
            self.review_index + 1, n, r["id"], r["area_m2"]))
        rev = self.attached.get(int(r["id"]))
        c = self.change
        c.review_class.setCurrentIndex(max(c.review_class.findData(rev.change_class if rev else ""), 0))
        c.review_severity.setValue(rev.severity if rev else 0)
        c.review_comment.setText(rev.comment if rev else "")
        self._zoom_region(int(r["id"]))

    def _current_row(self) -> dict | None:
        if not self.data or self.reviews is None or not (0 <= self.review_index < len(self.review_rows)):
            return None
        return self.review_rows[self.review_index]

    def _save_reviews(self, what: str, record: bool = True) -> bool:
        """Write review.json atomically (and the review fields of the exports); on failure say so
        and keep the window as it was."""
        from ..core.deliver.review import save_review

        try:
            self._keep_unreadable_review()
            save_review(self.data.run_dir, self.reviews)
        except Exception as exc:  # noqa: BLE001 - shown to the user
            self.error(self.tr("Could not save the review: {0}").format(exc))
            return False
        self.log.log(what)
        if record:
            del self._history[self._history_pos + 1:]
            self._history.append(copy.deepcopy(self.reviews.reviews))
            self._history_pos = len(self._history) - 1
            self._update_undo()
        return True

    def _keep_unreadable_review(self) -> None:
        """Copy a review file that could not be read to ``review.unreadable-<time>.json`` before
        the first save replaces it."""
        path, self._unreadable_review = self._unreadable_review, None
        if path is not None and Path(path).exists():
            import shutil
            import time

            backup = Path(path).with_name(f"review.unreadable-{time.strftime('%Y%m%d-%H%M%S')}.json")
            shutil.copy2(path, backup)
            self.log.log(self.tr("the unreadable review file was kept as {0}").format(backup))

    def _update_undo(self) -> None:
        self.act_undo.setEnabled(self._history_pos > 0)
        self.act_redo.setEnabled(self._history_pos < len(self._history) - 1)

    def review_undo(self, step: int = -1) -> None:
        """Ctrl+Z / Ctrl+Shift+Z: go back to (or forward to) the review as it was saved before
        (after) the last edit; the restored review is saved again, so what is on disk is what
        is shown."""
        from ..core.deliver.review import ReviewSet

        pos = self._history_pos + step
        if self.reviews is None or not 0 <= pos < len(self._history):
            return
        self.reviews = ReviewSet(reviews=copy.deepcopy(self._history[pos]))
        if self._save_reviews("undo" if step < 0 else "redo", record=False):
            self._history_pos = pos
        self._refresh_reviews()
        self._update_undo()

    def review_save(self) -> None:
        """Store the current region's class/severity/comment, atomically, in review.json."""
        row = self._current_row()
        if row is None:
            return
        c = self.change
        try:
            rev = self.reviews.set(row["geometry"], c.review_class.currentData(), c.review_severity.value(),
                                   c.review_comment.text(), reviewer=self.reviewer(),
                                   source=row["source"])
        except Exception as exc:  # noqa: BLE001 - shown to the user
            self.error(str(exc))
            return
        if self._save_reviews(f"review saved: region {row['id']}: {rev.change_class} severity {rev.severity}"):
            self.attached[int(row["id"])] = rev
            self.change.set_regions(self.review_rows, {k: r.change_class for k, r in self.attached.items()})

    def _start_sketch(self, kind: str) -> None:
        if not self.data:
            return
        if kind == "line" and self._current_row() is None:
            self.error(self.tr("Choose the region to split first (Next/Previous or the table)."))
            return
        self.map.start_sketch(kind)

    def _sketch_done(self, kind: str, points: list) -> None:
        """A drawn polygon becomes a new region; a cut line splits the current region."""
        from ..core.deliver.review import ReviewError

        user = self.reviewer()
        try:
            if kind == "polygon":
                new = [self.reviews.add_manual(points, reviewer=user)]
                what = f"region drawn by hand: {shape_area(new[0].geometry):.1f} m²"
            else:
                row = self._current_row()
                if row is None:
                    return
                new = self.reviews.split(row["geometry"], points, reviewer=user)
                what = f"region {row['id']} split in {len(new)} parts"
        except ReviewError as exc:
            self.error(exc.one_line())
            return
        if self._save_reviews(what):
            self._refresh_reviews(new[0])

    def review_merge(self) -> None:
        """Merge the regions selected in the table into one."""
        from ..core.deliver.review import ReviewError

        ids = self.change.selected_ids()
        rows = {int(r["id"]): r for r in self.review_rows}
        try:
            merged = self.reviews.merge([rows[i]["geometry"] for i in ids if i in rows],
                                        reviewer=self.reviewer())
        except ReviewError as exc:
            self.error(exc.one_line())
            return
        if self._save_reviews(f"regions {', '.join(map(str, ids))} merged"):
            self._refresh_reviews(merged)

    def review_delete(self) -> None:
        """Delete the current region if the inspector made it (drawn, merged or split)."""
        row = self._current_row()
        if row is None or row["source"] == "detected":
            self.error(self.tr("Only regions drawn, merged or split by the inspector can be deleted; "
                               "mark a detected region as a false alarm instead."))
            return
        if self.reviews.remove_edit(row["geometry"]) and self._save_reviews(f"region {row['id']} deleted"):
            self.review_index = -1
            self.map.highlight_polygon(None)
            self._refresh_reviews()

    def _weights(self, weights: tuple) -> None:
        self.project.weights = tuple(weights)
        self.dirty = True
        self.run_steps(("detect",))

    def _method(self, options: dict) -> None:
        """Detect again with the method, shadow and vegetation handling chosen in the pane."""
        for key, value in options.items():
            setattr(self.project, key, value)
        self.project.threshold = "auto"
        self.dirty = True
        self.run_steps(("detect",))

    def _zoom_region(self, rid: int) -> None:
        """Zoom the map to a region and outline it."""
        if self.data is None:
            return
        for k, r in enumerate(self.review_rows):
            if int(r["id"]) == rid:
                self.map.zoom_to((r["bbox_xmin"], r["bbox_ymin"], r["bbox_xmax"], r["bbox_ymax"]))
                self.map.highlight_polygon(outline(r["geometry"]))
                if self.review_index != k:
                    self.review_index = k
                    self.review_step(0)
                return
        for r in self.data.regions:
            if r["id"] == rid:
                self.map.zoom_to((r["bbox_xmin"], r["bbox_ymin"], r["bbox_xmax"], r["bbox_ymax"]))
                return

    def _apply_layers(self) -> None:
        items = [self.map.overlay, None, self.map.base]
        n = len(self.layers.layers())
        for rank, (idx, visible, opacity) in enumerate(self.layers.layers()):
            z = 10 * (n - rank)
            if idx == 1:
                self.map.set_footprints_visible(visible)
                for it in self.map.footprint_items:
                    it.setZValue(z)
                    it.setOpacity(opacity)
                continue
            items[idx].setVisible(visible)
            items[idx].setOpacity(opacity)
            items[idx].setZValue(z)
        self.map.sync_detail()

    # -- selection and status -----------------------------------------------------------------------
    def select_exposure(self, epoch: str, k: int) -> None:
        """Select an exposure everywhere: flight path, residual pane, footprint on the map."""
        self.flight.highlight(k)
        self.residuals.highlight(epoch, k)
        ep = self.data.epochs.get(epoch) if self.data else None
        if ep is not None and k < len(ep.footprints):
            self.map.highlight_polygon(ep.footprints[k])
        self.docks["residuals"].raise_()

    def _cursor(self, e: float, n: float) -> None:
        text = self.tr("E {0:,.1f}  N {1:,.1f}").format(e, n)
        if self.crs is not None:
            lat, lon = self.crs.to_geographic(e, n)
            text += f"  ({lat:.6f}°, {lon:.6f}°)"
        self.coord_label.setText(text)
        self.value_label.setText(self.map.value_at(e, n))

    # -- export and help ------------------------------------------------------------------------------
    def export_changes(self) -> None:
        if self.data is None:
            self.error(self.tr("Open a run with a change map first."))
            return
        folder = QFileDialog.getExistingDirectory(self, self.tr("Export change polygons and rasters to"))
        if folder:
            self.export_changes_to(Path(folder))

    def export_changes_to(self, folder: Path) -> list[Path]:
        """The reviewed deliverables (region list with the review, COG rasters, report) into ``folder``."""
        from ..core.deliver.exports import export_deliverables

        out = export_deliverables(self.data.run_dir, folder)
        self.log.log(f"exported {len(out)} files to {folder}")
        return out

    def export_report(self) -> None:
        if self.data is None:
            self.error(self.tr("Open a run with a change map first."))
            return
        path, _ = QFileDialog.getSaveFileName(self, self.tr("Export PDF report"),
                                              str(RunFolder(self.data.run_dir).report_pdf), "PDF (*.pdf)")
        if path:
            self.export_report_to(Path(path))

    def export_report_to(self, path: Path) -> None:
        from ..core.deliver.report import build_report

        run_dir = self.data.run_dir
        self.start("report", lambda progress: build_report(run_dir, path, progress=progress),
                   lambda p: self.log.log(f"report written: {p}"))

    def about(self) -> None:
        QMessageBox.about(self, self.app_name, self.tr(
            "<b>Waterway Inspector {0}</b><br>EKF POS refinement, orthophoto mosaics and "
            "multi-band difference change detection for low-overlap UAV river surveys.").format(__version__))

    def shortcuts(self) -> None:
        QMessageBox.information(self, self.app_name, self.tr(
            "Ctrl+N new inspection · F5 refine POS · F6 build DOMs · F7 detect changes · F9 run all · Esc cancel<br>"
            "Ctrl+O open · Ctrl+S save · Ctrl+P PDF report · Ctrl+E export changes<br>"
            "Swipe view: drag the divider, ← / → nudge it (Shift: ten times further)"))

    def ask_to_save(self) -> bool:
        """Before closing with unsaved project changes: Save, Discard or Cancel. False: stay open.
        Nobody can answer on an offscreen display (batch, tests): the question is not asked."""
        from PySide6.QtWidgets import QApplication

        if not self.dirty or QApplication.platformName() in ("offscreen", "minimal"):
            return True
        answer = QMessageBox.question(
            self, self.app_name, self.tr("The project {0} has unsaved changes. Save them?").format(self.project.name),
            QMessageBox.Save | QMessageBox.Discard | QMessageBox.Cancel, QMessageBox.Save)
        if answer == QMessageBox.Cancel:
            return False
        if answer == QMessageBox.Save:
            self.save_project()
            return not self.dirty
        return True

    def closeEvent(self, ev) -> None:
        if not self.ask_to_save():
            ev.ignore()
            return
        self.core_log.detach()
        self.settings.setValue("geometry", self.saveGeometry())
        self.settings.setValue("windowState", self.saveState())
        for w in (self.worker, self.threshold_worker):
            if w is not None and w.isRunning():
                w.cancel()
                w.wait(5000)
        super().closeEvent(ev)


def _rect_of(bounds):
    from PySide6.QtCore import QRectF

    return QRectF(bounds[0], bounds[1], bounds[2] - bounds[0], bounds[3] - bounds[1])


def composite_pixels(window: MainWindow) -> np.ndarray | None:
    """The base-layer array currently shown (for tests and screenshots)."""
    return window.map.composed()
