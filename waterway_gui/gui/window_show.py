"""What the main window shows of a run folder once loaded: the map, the panes, the verdict in the
status bar, the log's summary, the layers; the selection of an exposure and the cursor's readout
(a mixin of :class:`~.main_window.MainWindow`)."""

from __future__ import annotations

from PySide6.QtCore import QTimer

from ..core.georef.check import check_line
from ..core.georef.verdict import verdict_line
from ..core.survey.geodesy import WorkingCRS
from .panes import epoch_label, verdict_style, verdict_text
from .quality_pane import worst_verdict
from .rundata import RunData


class RunDisplay:
    """The run shown: its data in every pane, its layers, the exposure selected, the cursor."""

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
        self._sync_view()
        self.review.load()
        self._apply_layers()
        ref = data.before or data.after
        if ref is not None:
            QTimer.singleShot(80, lambda: self.map.vb.setRange(
                _rect_of(ref.bounds), padding=0.02))
        QTimer.singleShot(150, self.run_loaded.emit)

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


def _rect_of(bounds):
    from PySide6.QtCore import QRectF

    return QRectF(bounds[0], bounds[1], bounds[2] - bounds[0], bounds[3] - bounds[1])
