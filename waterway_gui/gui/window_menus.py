"""The main window's menus, toolbar and status bar, and how its panes' signals reach the
controllers (a mixin of :class:`~.main_window.MainWindow`)."""

from __future__ import annotations

from PySide6.QtCore import Qt
from PySide6.QtGui import QAction, QKeySequence
from PySide6.QtWidgets import QLabel

from .quality_pane import VerdictLabel
from .tasks import ProgressWidget


class WindowMenus:
    """Menus, toolbar, status bar and the panes' connections of the main window."""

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
        # The view model learns what the pane shows before a controller reads it.
        self.change.mode_changed.connect(self.map.set_mode)
        for signal, slot in ((self.change.mode_changed, None), (self.change.threshold_moved, self.thresholds.moved),
                             (self.change.threshold_released, self.thresholds.released),
                             (self.change.auto_chosen, self.thresholds.auto),
                             (self.change.filters_changed, self.review.refilter)):
            signal.connect(self._sync_view)
            if slot is not None:
                signal.connect(slot)
        self.change.region_clicked.connect(self.review.zoom_region)
        self.change.weights_changed.connect(self._weights)
        self.change.method_changed.connect(self._method)
        self.change.prev_button.clicked.connect(lambda: self.review.step(-1))
        self.change.next_button.clicked.connect(lambda: self.review.step(1))
        self.change.review_apply.clicked.connect(lambda: self.review.save_current(*self.change.review_form()))
        self.change.draw_button.clicked.connect(lambda: self.review.start_sketch("polygon"))
        self.change.split_button.clicked.connect(lambda: self.review.start_sketch("line"))
        self.change.merge_button.clicked.connect(lambda: self.review.merge(self.change.selected_ids()))
        self.change.delete_button.clicked.connect(self.review.delete)
        self.map.sketch_finished.connect(self.review.sketch_done)
        self.map.sketch_changed.connect(lambda n: self.change.show_sketch_state(self.map.sketch_kind, n))
        for key, step in ((QKeySequence(Qt.Key_PageDown), 1), (QKeySequence(Qt.Key_PageUp), -1)):
            act = QAction(self)
            act.setShortcut(key)
            act.triggered.connect(lambda _=False, s=step: self.review.step(s))
            self.addAction(act)
        self.layers.changed.connect(self._apply_layers)
