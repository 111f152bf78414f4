"""The main window observing its view model (:class:`~.viewmodel.RunView`): each event the
controllers cause is drawn in the widgets here, and what the panes show is written back into the
view model before a controller reads it (a mixin of :class:`~.main_window.MainWindow`)."""

from __future__ import annotations


class ViewObserver:
    """The window's side of the view model: events drawn, the panes' state kept in it."""

    def _on_view(self, event: str, **values) -> None:
        """One event of the view model: its handler ``_view_<event>`` draws it."""
        getattr(self, f"_view_{event}")(**values)

    def _sync_view(self, *_args) -> None:
        """What the panes show, into the view model: the map's mode, the threshold and whether
        it is the automatic one, the region table's filters."""
        self.view.mode = self.map.mode
        self.view.threshold = self.change.value()
        self.view.threshold_auto = self.change.auto.isChecked()
        self.view.filters = self.change.filters()

    # -- messages and requests ------------------------------------------------------------------
    def _view_log(self, line: str) -> None:
        self.log.log(line)

    def _view_error(self, line: str) -> None:
        self.error(line)

    def _view_title(self, name: str) -> None:
        self.setWindowTitle(f"{name} — {self.app_name}")

    def _view_recent(self, paths: list[str]) -> None:
        self.recent_menu.clear()
        for p in paths:
            act = self.recent_menu.addAction(p)
            act.triggered.connect(lambda _=False, p=p: self.files.open_path(p))

    def _view_load_run(self, run_dir) -> None:
        self.load_run_folder(run_dir)

    def _view_new_inspection(self, folders: dict) -> None:
        dlg = self.new_inspection()
        for epoch, folder in folders.items():
            dlg.folders[epoch].edit.setText(str(folder))
            dlg.inspect(epoch)

    def _view_task_done(self, name: str, ok: bool) -> None:
        self.task_done.emit(name, ok)

    # -- the threshold ---------------------------------------------------------------------------
    def _view_threshold(self, t: float, auto: bool | None) -> None:
        self.change.set_threshold(t, auto=auto)
        self._sync_view()

    def _view_colours(self, t: float, bounds: list[float], legend: bool) -> None:
        self.map.set_lut(self.map.threshold_lut(t, bounds))
        if legend:
            self.change.set_legend(bounds, t)

    def _view_figures(self, area_m2: float, common_m2: float | None, regions: int, exact: bool) -> None:
        self.change.set_figures(area_m2, common_m2, regions, exact)

    def _view_figures_pending(self, area: str, legend: str) -> None:
        self.change.show_pending_figures(area, legend)

    # -- the review ------------------------------------------------------------------------------
    def _view_regions(self, rows: list[dict], classes: dict) -> None:
        self.change.set_regions(rows, classes)

    def _view_regions_changed(self) -> None:
        self.review.load()

    def _view_region_count(self, regions: int) -> None:
        self.change.set_region_count(regions)

    def _view_filtered(self, shown: int, reported: int, below: int) -> None:
        self.change.show_filtered(shown, reported, below)

    def _view_current(self, label: str, review, row: int | None, zoom: tuple | None, outline,
                      table: bool) -> None:
        self.change.show_review(label, review)
        if row is None:
            self.change.table.clearSelection()
        elif table:
            self.change.show_row(row)
        if zoom is not None:
            self.map.zoom_to(zoom)
        self.map.highlight_polygon(outline)

    def _view_row(self, row: int) -> None:
        self.change.show_row(row)

    def _view_undo(self, can_undo: bool, can_redo: bool) -> None:
        self.act_undo.setEnabled(can_undo)
        self.act_redo.setEnabled(can_redo)

    def _view_sketch(self, kind: str) -> None:
        self.map.start_sketch(kind)
