"""The main window: menus, toolbar, status bar, dockable panes around the map; every long step
runs in a worker (:mod:`.tasks`) and the window never blocks; the review and the threshold slider
have their own controllers (:mod:`.review_controller`, :mod:`.threshold`)."""

from __future__ import annotations

import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
from PySide6.QtCore import QSettings, Qt, QTimer, Signal
from PySide6.QtGui import QAction, QKeySequence
from PySide6.QtWidgets import (
    QDockWidget,
    QLabel,
    QMainWindow,
    QMessageBox,
)

from ..core.georef.check import check_line
from ..core.georef.verdict import verdict_line
from ..core.pipeline import RunConfig, run_config_for, run_pipeline
from ..core.project import Project
from ..core.runfolder import RunFolder
from ..core.survey.geodesy import OUTPUT_CRS_CHOICES, WorkingCRS, gk3_central_meridian
from .advanced import AdvancedSettings
from .change_pane import ChangePane
from .exports import Exports
from .mapview import MapView
from .new_inspection import NewInspectionDialog, project_file_for
from .panes import (
    FlightPathPane,
    LayersPane,
    LogPane,
    ResidualPane,
    epoch_label,
    verdict_style,
    verdict_text,
)
from .project_files import ProjectFiles
from .quality_pane import QualityPane, VerdictLabel, worst_verdict
from .review_controller import ReviewController
from .rundata import MAX_DISPLAY, RunData, load_run
from .tasks import ProgressWidget, TaskRunner
from .threshold import ThresholdController
from .worker import LogForwarder

ORG, APP = "WaterwayInspector", "Waterway Inspector"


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
        self.data: RunData | None = None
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
        self.review = ReviewController(self)
        self.files = ProjectFiles(self)
        self.exports = Exports(self)
        self.thresholds = ThresholdController(self)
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
        self.verdict_label = VerdictLabel("")
        self.verdict_label.setObjectName("verdict")
        self.verdict_label.setCursor(Qt.PointingHandCursor)
        self.progress = ProgressWidget()
        for w in (self.coord_label, self.value_label):
            sb.addWidget(w)
        for w in (self.verdict_label, self.gsd_label, self.epsg_label, self.progress):
            sb.addPermanentWidget(w)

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
        self.act_open = self._action(f, self.tr("&Open project…"), self.files.open_dialog, QKeySequence.Open)
        self.act_save = self._action(f, self.tr("&Save project"), self.files.save, QKeySequence.Save)
        f.addSeparator()
        self._action(f, self.tr("Add &before survey…"), lambda: self.files.add_survey("before"))
        self._action(f, self.tr("Add &after survey…"), lambda: self.files.add_survey("after"))
        self._action(f, self.tr("Open &run folder…"), self.files.open_run_dialog)
        f.addSeparator()
        self.act_report = self._action(f, self.tr("Export PDF &report…"), self.exports.export_report, "Ctrl+P")
        self._action(f, self.tr("Export change &polygons / GeoTIFF…"), self.exports.export_changes, "Ctrl+E")
        self.recent_menu = f.addMenu(self.tr("Recent projects"))
        self.files.refresh_recent()
        f.addSeparator()
        self._action(f, self.tr("&Quit"), self.close, QKeySequence.Quit)
        e = mb.addMenu(self.tr("&Edit"))
        self.act_undo = self._action(e, self.tr("&Undo review edit"), lambda: self.review.undo(-1), QKeySequence.Undo)
        self.act_redo = self._action(e, self.tr("&Redo review edit"), lambda: self.review.undo(1), QKeySequence.Redo)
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
        self._action(p, self.tr("Reviewer &name…"), self.review.set_reviewer)
        self._action(p, self.tr("Processing c&luster…"), self.choose_scheduler)
        self.act_advanced = self._action(p, self.tr("&Advanced settings…"), self.advanced_settings)
        v = mb.addMenu(self.tr("&View"))
        for dock in self.docks.values():
            v.addAction(dock.toggleViewAction())
        h = mb.addMenu(self.tr("&Help"))
        self._action(h, self.tr("&About"), self.exports.about)
        self._action(h, self.tr("&Keyboard shortcuts"), self.exports.shortcuts, "F1")
        tb = self.addToolBar(self.tr("Main"))
        tb.setObjectName("toolbar_main")
        for act in (self.act_open, self.act_save, self.act_all, self.act_cancel, self.act_report):
            tb.addAction(act)

    def _connect(self) -> None:
        self.map.cursor_moved.connect(self._cursor)
        self.map.detail_failed.connect(lambda why: self.log.log(f"map detail could not be read: {why}"))
        self.flight.selected.connect(self.select_exposure)
        self.quality.frame_chosen.connect(self.select_frame_to_blame)
        self.verdict_label.clicked.connect(self.docks["quality"].raise_)
        self.change.mode_changed.connect(self.map.set_mode)
        self.change.threshold_moved.connect(self.thresholds.moved)
        self.change.threshold_released.connect(self.thresholds.released)
        self.change.auto_chosen.connect(self.thresholds.auto)
        self.change.region_clicked.connect(self.review.zoom_region)
        self.change.weights_changed.connect(self._weights)
        self.change.method_changed.connect(self._method)
        self.change.prev_button.clicked.connect(lambda: self.review.step(-1))
        self.change.next_button.clicked.connect(lambda: self.review.step(1))
        self.change.review_apply.clicked.connect(self.review.save_current)
        self.change.draw_button.clicked.connect(lambda: self.review.start_sketch("polygon"))
        self.change.split_button.clicked.connect(lambda: self.review.start_sketch("line"))
        self.change.merge_button.clicked.connect(self.review.merge)
        self.change.filters_changed.connect(self.review.refilter)
        self.change.delete_button.clicked.connect(self.review.delete)
        self.map.sketch_finished.connect(self.review.sketch_done)
        self.map.sketch_changed.connect(lambda n: self.change.show_sketch_state(self.map.sketch_kind, n))
        for key, step in ((QKeySequence(Qt.Key_PageDown), 1), (QKeySequence(Qt.Key_PageUp), -1)):
            act = QAction(self)
            act.setShortcut(key)
            act.triggered.connect(lambda _=False, s=step: self.review.step(s))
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

    def run_config(self) -> RunConfig:
        """The run the project asks for (a single flight when it has no after survey)."""
        if not self.project.before:
            raise ValueError(self.tr("Start a new inspection or add the before survey first (File menu)."))
        cfg = run_config_for(self.project)
        return replace(cfg, scheduler=self.scheduler())

    def scheduler(self) -> str | None:
        """The Dask scheduler the runs use (Process → Processing cluster), None: this computer."""
        return str(self.settings.value("scheduler") or "").strip() or None

    def choose_scheduler(self, _checked: bool = False, address: str | None = None) -> None:
        """Process → Processing cluster: a Dask scheduler address for the per-tile work of the
        next runs (stored with QSettings); empty runs it on this computer's cores."""
        if address is None:
            from PySide6.QtWidgets import QInputDialog

            address, ok = QInputDialog.getText(
                self, self.tr("Processing cluster"),
                self.tr("Dask scheduler address (tcp://host:8786); its workers must see the surveys and "
                        "the run folder under the same paths. Empty: this computer's cores."),
                text=self.scheduler() or "")
            if not ok:
                return
        self.settings.setValue("scheduler", address.strip())
        where = address.strip() or self.tr("this computer")
        self.log.log(self.tr("Processing on: {0}").format(where))

    def crs_choices(self) -> list[tuple[int | None, str]]:
        """Output CRS offered (the core's list): UTM (automatic), CGCS2000 geographic, the
        CGCS2000 3-degree GK zones, each with its label."""
        def label(code: int | None) -> str:
            if code is None:
                return self.tr("UTM zone of the survey (WGS 84, automatic)")
            if code == 4490:
                return self.tr("CGCS2000 geographic, EPSG:4490 (computed in its Gauss-Krüger zone)")
            return self.tr("EPSG:{0}, CGCS2000 3-degree Gauss-Krüger, central meridian {1}° E").format(
                code, gk3_central_meridian(code))

        return [(code, label(code)) for code in OUTPUT_CRS_CHOICES]

    def choose_crs(self, _checked: bool = False, code: int | None | str = "ask") -> None:
        """Choose the output CRS of the project (used by the next run of the pipeline)."""
        choices = self.crs_choices()
        if code == "ask":
            from PySide6.QtWidgets import QInputDialog

            labels = [t for _, t in choices]
            current = next((k for k, (c, _) in enumerate(choices) if c == self.project.get("crs_epsg")), 0)
            label, ok = QInputDialog.getItem(self, self.tr("Output CRS"),
                                             self.tr("DOMs, change rasters and polygons are written in:"),
                                             labels, current, False)
            if not ok:
                return
            code = choices[labels.index(label)][0]
        self.project.set("crs_epsg", code)
        self.dirty = True
        self.log.log(f"output CRS: {'UTM (automatic)' if code is None else f'EPSG:{code}'}; "
                     "rerun the pipeline to apply it")

    def advanced_settings(self, _checked: bool = False) -> AdvancedSettings:
        """Process → Advanced settings: every setting of the run (the configuration tree), stored
        in the project; returns the dialog (shown, not modal: tests drive it)."""
        dlg = AdvancedSettings(self.project, self)

        def done(result: int) -> None:
            if result and dlg.changed:
                self.dirty = True
                self.log.log(self.tr("advanced settings changed; rerun the pipeline to apply them"))

        dlg.finished.connect(done)
        dlg.show()
        self._advanced = dlg
        return dlg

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
        lang = self.exports.report_language()
        sources = self.project.run_config()[1]

        def work(progress):
            doc = run_pipeline(cfg, progress, steps, sources)
            report = RunFolder(cfg.out).report_pdf
            if lang != "en" and "report" in steps and report.exists():
                # The run writes its report in English; the interface's language replaces it.
                from ..core.deliver.report import build_report

                build_report(cfg.out, report, title=cfg.title, lang=lang)
            return doc

        self.tasks.start("run" if len(steps) > 1 else steps[0], work,
                         lambda _doc: self.load_run_folder(Path(cfg.out)))

    def load_run_folder(self, run_dir: Path) -> None:
        self.tasks.start("load", lambda progress: load_run(run_dir, self.display_size), self._show_run)

    def _show_verdict(self, f: dict) -> None:
        """The maps' verdicts in the status bar, in colour (the worst decides the colour)."""
        worst = worst_verdict(f)
        if worst is None:
            self.verdict_label.setText("")
            self.verdict_label.setToolTip("")
            return
        verdicts = {e: f[f"{e}_verdict"] for e in self.quality.verdicts if isinstance(f.get(f"{e}_verdict"), dict)}
        self.verdict_label.setText(" · ".join(f"{epoch_label(e)}: {verdict_text(v['verdict'])}"
                                              for e, v in verdicts.items()))
        self.verdict_label.setStyleSheet(verdict_style(worst) + "QLabel { padding: 0 6px; }")
        self.verdict_label.setToolTip("\n".join(f"{e}: {v['reason']}" for e, v in verdicts.items())
                                      + "\n" + self.tr("Click for the map's quality."))

    def _show_run(self, data: RunData) -> None:
        self.data = data
        self.crs = WorkingCRS(data.epsg)
        self.clear_cursor_readout()
        self.gsd_label.setText(self.tr("GSD {0:.3f} m").format(data.gsd))
        out_epsg = data.run.get("output_crs_epsg") or data.epsg
        self.epsg_label.setText(f"EPSG:{data.epsg}" + (f" → EPSG:{out_epsg}" if out_epsg != data.epsg else ""))
        self.map.set_data(data)
        self.change.show_comparison("after" in data.epochs or data.after is not None, data.magnitude is not None)
        self.flight.set_data(data)
        self.residuals.set_data(data, "before")
        f = data.run.get("figures", {})
        self.quality.set_data(data)
        self._show_verdict(f)
        for name in ("before", "after"):
            if f"{name}_frames" not in f:
                continue
            c = f.get(f"{name}_seam_check")
            if c:
                self.log.log(check_line(name, c))
            line = verdict_line(name, f.get(f"{name}_verdict") or {})
            if line:
                self.log.log(f"warning: {line}")
            reps = f.get(f"{name}_repairs", [])
            self.log.log(f"{name}: {len(reps)} POS repair(s)" + ("" if reps else " (no gross error found)"))
            for r in reps:
                self.log.log(f"  {r['image']}: {r['problem']} -> {r['action']}")
        change = (data.run.get("parameters") or {}).get("change") or {}
        self.change.set_method_options(f.get("change_method", change.get("method", "difference")),
                                       change.get("ignore_shadows", False), change.get("ignore_vegetation", False),
                                       change.get("auto_water", True))
        view = self.project.view or {}
        # The threshold in force is the run folder's (its regions are those shown), auto or manual.
        self.thresholds.show_run()
        if view.get("mode"):
            self.change.set_mode(view["mode"])
        self.change.set_report_minimum(float(view.get("report_min_m2", 0.0)))
        if data.magnitude is not None:
            self.change.set_figures(f.get("changed_area_m2", 0.0), f.get("common_area_m2"),
                                    int(f.get("regions", len(data.regions))), True)
        else:
            self.change.show_comparison("after" in data.epochs or data.after is not None, False)
        if data.magnitude is None or worst_verdict(f) not in (None, "fit"):
            self.docks["quality"].raise_()
        self.review.load()
        self._apply_layers()
        ref = data.before or data.after
        if ref is not None:
            QTimer.singleShot(80, lambda: self.map.vb.setRange(
                _rect_of(ref.bounds), padding=0.02))
        QTimer.singleShot(150, self.run_loaded.emit)

    # -- change pane --------------------------------------------------------------------------------
    def _weights(self, weights: tuple) -> None:
        self.project.set("change.weights", tuple(weights))
        self.dirty = True
        self.run_steps(("detect",))

    def _method(self, options: dict) -> None:
        """Detect again with the method, shadow and vegetation handling chosen in the pane."""
        for key, value in options.items():
            self.project.set(f"change.{key.removeprefix('change_')}", value)
        self.project.set("change.threshold", "auto")
        self.dirty = True
        self.run_steps(("detect",))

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
    def select_exposure(self, epoch: str, k: int, show_residuals: bool = True) -> None:
        """Select an exposure everywhere: flight path, residual pane, footprint on the map (and
        bring the residual pane forward unless told not to)."""
        self.flight.show_epoch(epoch)
        self.flight.highlight(k)
        self.residuals.highlight(epoch, k)
        ep = self.data.epochs.get(epoch) if self.data else None
        if ep is not None and k < len(ep.footprints):
            self.map.highlight_polygon(ep.footprints[k])
        if show_residuals:
            self.docks["residuals"].raise_()

    def select_frame_to_blame(self, epoch: str, k: int) -> None:
        """A frame clicked in the quality pane: selected in the flight path and on the map, the
        quality pane kept in front."""
        self.select_exposure(epoch, k, show_residuals=False)
        self.docks["flight"].raise_()

    def clear_cursor_readout(self) -> None:
        """No coordinate or value under the cursor until it moves over the run now shown (a
        previous run's figures would read as this run's CRS)."""
        self.coord_label.setText(self.tr("E — N —"))
        self.value_label.setText("")

    def _cursor(self, e: float, n: float) -> None:
        text = self.tr("E {0:,.1f}  N {1:,.1f}").format(e, n)
        if self.crs is not None:
            lat, lon = self.crs.to_geographic(e, n)
            text += f"  ({lat:.6f}°, {lon:.6f}°)"
        self.coord_label.setText(text)
        self.value_label.setText(self.map.value_at(e, n))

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


def _rect_of(bounds):
    from PySide6.QtCore import QRectF

    return QRectF(bounds[0], bounds[1], bounds[2] - bounds[0], bounds[3] - bounds[1])


def composite_pixels(window: MainWindow) -> np.ndarray | None:
    """The base-layer array currently shown (for tests and screenshots)."""
    return window.map.composed()
