"""The main window: menus, toolbar, status bar, dockable panes around the map; every long step
runs in a worker (:mod:`.tasks`) and the window never blocks; the review and the threshold slider
have their own controllers (:mod:`.review_controller`, :mod:`.threshold`), which change the run's
view model (:mod:`.viewmodel`) that the window observes (:mod:`.window_view`). The menus are built
in :mod:`.window_menus`, the runs started in :mod:`.window_run`, a run shown in :mod:`.window_show`."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
from PySide6.QtCore import QSettings, Qt, QTimer, Signal
from PySide6.QtWidgets import QDockWidget, QMainWindow, QMessageBox

from ..core.project import Project
from ..core.survey.geodesy import WorkingCRS
from .change_pane import ChangePane
from .exports import Exports
from .mapview import MapView
from .new_inspection import NewInspectionDialog, project_file_for
from .panes import FlightPathPane, LayersPane, LogPane, ResidualPane
from .project_files import ProjectFiles
from .quality_pane import QualityPane
from .review_controller import ReviewController
from .rundata import MAX_DISPLAY, RunData
from .tasks import TaskRunner
from .threshold import ThresholdController
from .viewmodel import RunView
from .window_menus import WindowMenus
from .window_run import RunControls
from .window_show import RunDisplay
from .window_view import ViewObserver
from .worker import LogForwarder

ORG, APP = "WaterwayInspector", "Waterway Inspector"


class MainWindow(QMainWindow, WindowMenus, RunControls, RunDisplay, ViewObserver):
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
        # What is shown, selected and reviewed: the controllers change it, the window draws it.
        self.view = RunView(self.app_name)
        self.view.observe(self._on_view)
        self.errors_shown = 0            # error dialogs shown (batch use exits non-zero after one)
        self.display_size = MAX_DISPLAY  # overview size; zoomed views read the visible window
        self.crs: WorkingCRS | None = None
        self.map = MapView()
        self.setCentralWidget(self.map)
        self.layers = LayersPane()
        self.flight = FlightPathPane()
        self.residuals = ResidualPane()
        self.change = ChangePane()
        self.quality = QualityPane()
        self.log = LogPane()
        self.docks = {}
        for key, title, widget, area in (
                ("layers", self.tr("Layers"), self.layers, Qt.LeftDockWidgetArea),
                ("flight", self.tr("Flight path"), self.flight, Qt.LeftDockWidgetArea),
                ("change", self.tr("Change"), self.change, Qt.RightDockWidgetArea),
                ("quality", self.tr("Map quality"), self.quality, Qt.RightDockWidgetArea),
                ("residuals", self.tr("EKF residuals"), self.residuals, Qt.RightDockWidgetArea),
                ("log", self.tr("Log"), self.log, Qt.BottomDockWidgetArea)):
            dock = QDockWidget(title, self)
            dock.setObjectName(f"dock_{key}")
            dock.setWidget(widget)
            self.addDockWidget(area, dock)
            self.docks[key] = dock
        self.tabifyDockWidget(self.docks["change"], self.docks["quality"])
        self.tabifyDockWidget(self.docks["quality"], self.docks["residuals"])
        self.docks["change"].raise_()
        self.map.setMinimumWidth(480)
        self.log.setMinimumHeight(60)
        self.layers.setMinimumHeight(110)
        self._build_status()
        self.tasks = TaskRunner(self.progress, self.log.log, self.error,
                                lambda text: self.statusBar().showMessage(text, 3000), self)
        self.tasks.finished.connect(self.task_done.emit)
        self.review = ReviewController(self.view, self.settings, self)
        self.files = ProjectFiles(self.view, self.settings, self)
        self.exports = Exports(self.view, self.tasks, self)
        self.thresholds = ThresholdController(self.view, self)
        self._build_actions()
        self._connect()
        self._sync_view()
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

    # -- the view model's state, as the window's ----------------------------------------------------
    @property
    def data(self) -> RunData | None:
        """The run folder shown (None before one is opened)."""
        return self.view.data

    @data.setter
    def data(self, data: RunData | None) -> None:
        self.view.data = data

    @property
    def project(self) -> Project:
        return self.view.project

    @project.setter
    def project(self, project: Project) -> None:
        self.view.project = project

    @property
    def dirty(self) -> bool:
        """The project has changes not saved to its file."""
        return self.view.dirty

    @dirty.setter
    def dirty(self, dirty: bool) -> None:
        self.view.dirty = dirty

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
            self.files.remember(project.save(project_file_for(project.run_dir, project.name)))
        except OSError as exc:
            self.error(self.tr("cannot write to the output folder: {0}").format(exc))
            return
        self.project = project
        self.dirty = False
        self.data = None
        self.crs = None
        self.quality.clear()
        self.clear_cursor_readout()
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
            self.files.open_dropped(paths)

    # -- work -------------------------------------------------------------------------------------
    def cancel(self) -> None:
        """Esc: end a sketch on the map if one is being drawn, else cancel the running task."""
        if self.map.sketch_kind is not None:
            self.map.cancel_sketch()
        else:
            self.tasks.cancel()

    def error(self, line: str) -> None:
        """One-line error dialog (non-modal, so tests and batch use never hang on it)."""
        self.log.log(f"error: {line}")
        self.errors_shown += 1
        box = QMessageBox(QMessageBox.Warning, self.app_name, line, QMessageBox.Ok, self)
        box.setModal(False)
        box.show()
        self._last_error = box

    def closeEvent(self, ev) -> None:
        if not self.files.ask_to_save():
            ev.ignore()
            return
        self.core_log.detach()
        self.settings.setValue("geometry", self.saveGeometry())
        self.settings.setValue("windowState", self.saveState())
        for w in (self.tasks.worker, self.thresholds.worker):
            if w is not None and w.isRunning():
                w.cancel()
                w.wait(5000)
        super().closeEvent(ev)



def composite_pixels(window: MainWindow) -> np.ndarray | None:
    """The base-layer array currently shown (for tests and screenshots)."""
    return window.map.composed()
