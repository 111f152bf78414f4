"""Dockable panes: layers, flight path, EKF residuals, log (the change pane: :mod:`.change_pane`)."""

from __future__ import annotations

import numpy as np
import pyqtgraph as pg
from PySide6.QtCore import QCoreApplication, Qt, Signal
from PySide6.QtWidgets import (
    QAbstractItemView,
    QComboBox,
    QHBoxLayout,
    QLabel,
    QListWidget,
    QListWidgetItem,
    QPlainTextEdit,
    QPushButton,
    QSlider,
    QVBoxLayout,
    QWidget,
)

from ..core.deliver.report_survey import VERDICT_COLOURS
from .mapview import metre_axes
from .rundata import RunData

STRIP_COLOURS = [(31, 119, 180), (255, 127, 14), (44, 160, 44), (214, 39, 40), (148, 103, 189),
                 (140, 86, 75), (227, 119, 194), (127, 127, 127)]


class LayersPane(QWidget):
    """Layer list with visibility checkboxes, opacity and order (top item drawn on top)."""

    changed = Signal()

    def __init__(self, parent=None) -> None:
        super().__init__(parent)
        self.list = QListWidget()
        self.list.setDragDropMode(QAbstractItemView.InternalMove)
        for name in (self.tr("Change map"), self.tr("Footprints"), self.tr("DOMs (before/after)")):
            item = QListWidgetItem(name)
            item.setFlags(item.flags() | Qt.ItemIsUserCheckable)
            item.setCheckState(Qt.Checked)
            item.setData(Qt.UserRole, 1.0)
            self.list.addItem(item)
        self.opacity = QSlider(Qt.Horizontal)
        self.opacity.setRange(0, 100)
        self.opacity.setValue(100)
        up, down = QPushButton(self.tr("Up")), QPushButton(self.tr("Down"))
        up.clicked.connect(lambda: self._move(-1))
        down.clicked.connect(lambda: self._move(1))
        row = QHBoxLayout()
        row.addWidget(QLabel(self.tr("Opacity")))
        row.addWidget(self.opacity)
        row.addWidget(up)
        row.addWidget(down)
        lay = QVBoxLayout(self)
        lay.addWidget(self.list)
        lay.addLayout(row)
        self.list.itemChanged.connect(lambda *_: self.changed.emit())
        self.list.currentItemChanged.connect(self._current)
        self.opacity.valueChanged.connect(self._opacity)
        self.list.model().rowsMoved.connect(lambda *_: self.changed.emit())

    def _current(self, item, _prev=None) -> None:
        if item is not None:
            self.opacity.blockSignals(True)
            self.opacity.setValue(int(100 * float(item.data(Qt.UserRole))))
            self.opacity.blockSignals(False)

    def _opacity(self, v: int) -> None:
        item = self.list.currentItem()
        if item is not None:
            item.setData(Qt.UserRole, v / 100.0)
            self.changed.emit()

    def _move(self, step: int) -> None:
        row = self.list.currentRow()
        if row < 0 or not (0 <= row + step < self.list.count()):
            return
        item = self.list.takeItem(row)
        self.list.insertItem(row + step, item)
        self.list.setCurrentRow(row + step)
        self.changed.emit()

    def layers(self) -> list[tuple[int, bool, float]]:
        """(layer index in creation order, visible, opacity), top first."""
        names = [self.tr("Change map"), self.tr("Footprints"), self.tr("DOMs (before/after)")]
        out = []
        for i in range(self.list.count()):
            it = self.list.item(i)
            out.append((names.index(it.text()), it.checkState() == Qt.Checked, float(it.data(Qt.UserRole))))
        return out


class FlightPathPane(QWidget):
    """Raw and refined exposure positions per epoch; click an exposure to select it."""

    selected = Signal(str, int)

    def __init__(self, parent=None) -> None:
        super().__init__(parent)
        self.plot = pg.PlotWidget(axisItems=metre_axes())
        self.plot.setAspectLocked(True)
        self.plot.setLabel("bottom", self.tr("Easting (m)"))
        self.plot.setLabel("left", self.tr("Northing (m)"))
        self.plot.addLegend(offset=(-5, -5))
        self.epoch = QComboBox()
        self.epoch.addItem(self.tr("before"), "before")
        self.epoch.addItem(self.tr("after"), "after")
        self.epoch.currentIndexChanged.connect(lambda *_: self.refresh())
        lay = QVBoxLayout(self)
        top = QHBoxLayout()
        top.addWidget(QLabel(self.tr("Epoch")))
        top.addWidget(self.epoch)
        top.addStretch(1)
        lay.addLayout(top)
        lay.addWidget(self.plot)
        self.data: RunData | None = None
        self.sel = pg.ScatterPlotItem(size=16, pen=pg.mkPen((0, 230, 255), width=3), brush=None)
        self.current = -1

    def set_data(self, data: RunData) -> None:
        self.data = data
        self.refresh()

    def refresh(self) -> None:
        self.plot.clear()
        if not self.data or self.epoch.currentData() not in self.data.epochs:
            return
        ep = self.data.epochs[self.epoch.currentData()]
        self.plot.plot(ep.raw[:, 0], ep.raw[:, 1], pen=None, symbol="x", symbolSize=7,
                       symbolPen=pg.mkPen((150, 150, 150)), name=self.tr("raw POS"))
        for s in np.unique(ep.strips):
            sel = ep.strips == s
            c = STRIP_COLOURS[int(s) % len(STRIP_COLOURS)]
            self.plot.plot(ep.refined[sel, 0], ep.refined[sel, 1], pen=pg.mkPen(c, width=1))
        spots = [{"pos": ep.refined[k], "data": k, "brush": pg.mkBrush(STRIP_COLOURS[int(ep.strips[k]) % 8]),
                  "size": 9} for k in range(len(ep.names))]
        pts = pg.ScatterPlotItem(spots=spots, pen=pg.mkPen("k"), name=self.tr("refined POS"))
        pts.sigClicked.connect(self._clicked)
        self.plot.addItem(pts)
        named = [k for k, st in enumerate(ep.check_status) if st in ("disagrees", "unverified")]
        if named:
            # Frames the check points contradict (red) or cannot verify (amber), by name.
            for k in named:
                bad = ep.check_status[k] == "disagrees"
                ring = pg.ScatterPlotItem([ep.refined[k, 0]], [ep.refined[k, 1]], size=22, brush=None,
                                          pen=pg.mkPen((220, 30, 30) if bad else (230, 160, 0), width=3))
                self.plot.addItem(ring)
                label = pg.TextItem(ep.names[k], color=(220, 30, 30) if bad else (230, 160, 0), anchor=(0, 1))
                label.setPos(ep.refined[k, 0], ep.refined[k, 1])
                self.plot.addItem(label)
            self.plot.plot([], [], pen=None, symbol="o", symbolSize=12, symbolBrush=None,
                           symbolPen=pg.mkPen((220, 30, 30), width=2), name=self.tr("check: disagrees"))
        self.sel = pg.ScatterPlotItem(size=18, pen=pg.mkPen((0, 230, 255), width=3), brush=None)
        self.plot.addItem(self.sel)
        if self.current >= 0:
            self.highlight(self.current)

    def show_epoch(self, epoch: str) -> None:
        """Show the flight path of ``epoch`` (before | after)."""
        i = self.epoch.findData(epoch)
        if i >= 0 and i != self.epoch.currentIndex():
            self.epoch.setCurrentIndex(i)

    def _clicked(self, item, points, *args) -> None:
        if len(points):
            self.selected.emit(self.epoch.currentData(), int(points[0].data()))

    def highlight(self, k: int) -> None:
        self.current = k
        if self.data and self.epoch.currentData() in self.data.epochs:
            ep = self.data.epochs[self.epoch.currentData()]
            if 0 <= k < len(ep.names):
                self.sel.setData([ep.refined[k, 0]], [ep.refined[k, 1]])


class ExposureAxis(pg.AxisItem):
    """Exposure numbers as the inspector counts them (from 1, in the order flown), integers only."""

    def tickStrings(self, values, scale, spacing):
        return [f"{v + 1:.0f}" if abs(v - round(v)) < 1e-6 else "" for v in values]

    def tickSpacing(self, minVal, maxVal, size):
        return [(s, 0) for s, _ in super().tickSpacing(minVal, maxVal, size) if s >= 1] or [(1.0, 0)]


NIS_BELOW, NIS_ABOVE, NIS_BOUND = (40, 110, 200), (210, 40, 40), (220, 60, 60)


def epoch_label(epoch: str) -> str:
    """The translated name of an epoch, capitalised."""
    return {"before": QCoreApplication.translate("Verdict", "Before"),
            "after": QCoreApplication.translate("Verdict", "After")}.get(epoch, epoch)


def verdict_text(key: str) -> str:
    """The translated verdict of a map (the core's keys, georef.verdict.TEXT)."""
    return {"fit": QCoreApplication.translate("Verdict", "fit for measurement"),
            "visible seams": QCoreApplication.translate("Verdict", "usable with visible seams"),
            "not usable": QCoreApplication.translate("Verdict", "not usable"),
            "unverified": QCoreApplication.translate("Verdict", "unverified (no check point)"),
            "none": QCoreApplication.translate("Verdict", "not judged (the run folder predates the verdict)"),
            }.get(key, key)


def verdict_style(key: str) -> str:
    """The style sheet of a label showing a verdict: white on the report's verdict colour."""
    return f"QLabel {{ color: white; background: {VERDICT_COLOURS.get(key, '#555555')}; }}"


def nis_explanation(gate: float) -> str:
    """What the NIS and its bound mean, in one line."""
    return QCoreApplication.translate(
        "NIS", "NIS/dof: how far each exposure's ties disagree with the POS the filter predicted, in units of "
        "the assumed error model (about 1: as assumed). Dashed: its {0:g} % chi-square bound; above it the "
        "flight's errors exceed the assumed model there. Many above: the assumed model is too tight for this "
        "flight and the refinement estimates its own; the check points, not the NIS, decide the verdict."
    ).format(100 * gate)


def draw_nis(plot: pg.PlotWidget, nis: np.ndarray, bound: np.ndarray, gate: float) -> None:
    """NIS/dof per exposure against its chi-square bound: below it blue, above it red, the
    bound dashed; with a legend."""
    x = np.arange(len(nis))
    ok = np.isfinite(nis)
    above = ok & np.isfinite(bound) & (nis > bound)
    plot.plot(x[ok & ~above], nis[ok & ~above], pen=None, symbol="o", symbolSize=7, symbolPen=None,
              symbolBrush=NIS_BELOW, name=QCoreApplication.translate("NIS", "NIS / dof, within the bound"))
    if above.any():
        plot.plot(x[above], nis[above], pen=None, symbol="t", symbolSize=9, symbolPen=NIS_ABOVE,
                  symbolBrush=NIS_ABOVE, name=QCoreApplication.translate("NIS", "NIS / dof, above the bound"))
    plot.plot(x, bound, pen=pg.mkPen(NIS_BOUND, width=2, style=Qt.DashLine), connect="finite",
              name=QCoreApplication.translate("NIS", "bound: chi-square {0:g} %").format(100 * gate))
    top = np.nanmax(np.r_[nis[ok], bound[np.isfinite(bound)], 1.0])
    plot.setYRange(0.0, 1.55 * top, padding=0)   # room for the legend above the points
    plot.setXRange(-0.5, len(nis) - 0.5, padding=0.02)


class ResidualPane(QWidget):
    """Per exposure: innovation and check-point seam (px), NIS against its chi-square bound, ties
    used/rejected; the estimated error model beside the assumed one."""

    def __init__(self, parent=None) -> None:
        super().__init__(parent)
        self.epoch_box = QComboBox()
        self.epoch_box.addItem(self.tr("before"), "before")
        self.epoch_box.addItem(self.tr("after"), "after")
        self.epoch_box.currentIndexChanged.connect(self._epoch_chosen)
        self.innov = pg.PlotWidget(axisItems={"bottom": ExposureAxis("bottom")})
        self.innov.setLabel("left", self.tr("innovation (px)"))
        self.innov.setLabel("bottom", self.tr("exposure (order flown)"))
        self.innov.addLegend(offset=(5, 1), colCount=2)
        self.nis = pg.PlotWidget(axisItems={"bottom": ExposureAxis("bottom")})
        self.nis.setLabel("left", self.tr("NIS / dof"))
        self.nis.setLabel("bottom", self.tr("exposure (order flown)"))
        self.nis.addLegend(offset=(5, 1), colCount=2)
        self.nis.setXLink(self.innov)
        self.verdict = QLabel()
        self.verdict.setVisible(False)
        self.model = QLabel()
        self.model.setWordWrap(True)
        self.help = QLabel()
        self.help.setWordWrap(True)
        self.info = QLabel(self.tr("Select an exposure in the flight path."))
        self.info.setWordWrap(True)
        top = QHBoxLayout()
        top.addWidget(QLabel(self.tr("Epoch")))
        top.addWidget(self.epoch_box)
        top.addWidget(self.verdict, 1)
        lay = QVBoxLayout(self)
        lay.addLayout(top)
        lay.addWidget(self.innov, 1)
        lay.addWidget(self.nis, 1)
        lay.addWidget(self.help)
        lay.addWidget(self.model)
        lay.addWidget(self.info)
        self.lines = [pg.InfiniteLine(angle=90, pen=pg.mkPen((0, 200, 255), width=2)) for _ in range(2)]
        for ln in self.lines:
            ln.setVisible(False)   # until an exposure is selected
        self.data: RunData | None = None
        self.epoch = "before"
        self.selected = -1

    def _epoch_chosen(self, *_args) -> None:
        if self.data is not None and self.epoch_box.currentData() != self.epoch:
            self.set_data(self.data, self.epoch_box.currentData())

    def set_data(self, data: RunData, epoch: str = "before") -> None:
        self.data, self.epoch = data, epoch
        self.epoch_box.blockSignals(True)
        self.epoch_box.setCurrentIndex(max(self.epoch_box.findData(epoch), 0))
        self.epoch_box.blockSignals(False)
        self.innov.clear()
        self.nis.clear()
        f = data.run.get("figures", {})
        self.model.setText(self.model_text(f.get(f"{epoch}_error_model")))
        v = (f.get(f"{epoch}_verdict") or {}).get("verdict")
        self.verdict.setVisible(v is not None)
        if v is not None:
            self.verdict.setText(self.tr("map {0}").format(verdict_text(v)))
            self.verdict.setStyleSheet(verdict_style(v) + "QLabel { padding: 2px 6px; }")
        ep = data.epochs.get(epoch)
        if ep is None or not ep.residuals:
            self.help.setText("")
            return
        gate = float(((data.run.get("parameters") or {}).get("ekf") or {}).get("gate") or 0.999)
        filtered = bool(np.isfinite(ep.residuals["nis"]).any())
        self.help.setText(nis_explanation(gate) if filtered else self.tr(
            "The filter did not run (POS refinement: none): no innovation and no NIS; the check points still "
            "measure the seams."))
        x = np.arange(len(ep.names))
        r = ep.residuals
        bars = pg.BarGraphItem(x=x, height=np.nan_to_num(r["innovation_px"]), width=0.7, brush=(90, 160, 220))
        self.innov.addItem(bars)
        top = np.nanmax(np.r_[r["innovation_px"][np.isfinite(r["innovation_px"])], r.get("check_px", [np.nan]), 1.0])
        self.innov.setYRange(0.0, 1.35 * top, padding=0)   # room for the legend above the bars
        self.innov.plotItem.legend.addItem(bars, self.tr("tie innovation (px)"))
        check = r.get("check_px")
        if check is not None and np.isfinite(check).any():
            # The independent figure: seam error at check points the solver never saw; frames the
            # check names are drawn large and red.
            bad = np.array([st == "disagrees" for st in ep.check_status] or [False] * len(x), bool)
            ok = np.isfinite(check)
            self.innov.plot(x[ok & ~bad], check[ok & ~bad], pen=None, symbol="d", symbolSize=7,
                            symbolBrush=(240, 150, 40), name=self.tr("check-point seam (px)"))
            if (ok & bad).any():
                self.innov.plot(x[ok & bad], check[ok & bad], pen=None, symbol="x", symbolSize=14,
                                symbolBrush=(220, 30, 30), symbolPen=pg.mkPen((220, 30, 30), width=2),
                                name=self.tr("check: disagrees"))
        if filtered:
            draw_nis(self.nis, r["nis"], r["nis_bound"], gate)
        self.innov.addItem(self.lines[0])
        self.nis.addItem(self.lines[1])
        if self.selected >= 0:
            self.highlight(epoch, self.selected)

    def model_text(self, em: dict | None) -> str:
        """The error model the refinement estimated, beside the assumed one, in one line."""
        if not em:
            return ""
        est, ass = em.get("estimated", {}), em.get("assumed", {})
        parts = [f"{label} {est[k]:.2f}{unit} ({ass[k]:.2f})" for k, label, unit in (
            ("noise_yaw_deg", self.tr("yaw"), "°"), ("noise_tilt_deg", self.tr("tilt"), "°"),
            ("noise_v_m", self.tr("height"), " m"), ("tie_px", self.tr("ties"), " px")) if k in est and k in ass]
        ratio = (em.get("chi2") or {}).get("ratio")
        chi = f"; χ²/dof {ratio:.2f}" if ratio is not None else ""
        return self.tr("Error model estimated (assumed): {0}").format(", ".join(parts)) + chi

    def highlight(self, epoch: str, k: int) -> None:
        self.selected = k
        if self.data is None:
            return
        if epoch != self.epoch:
            self.set_data(self.data, epoch)
        for ln in self.lines:
            ln.setValue(k)
            ln.setVisible(True)
        ep = self.data.epochs.get(epoch)
        if ep is not None and ep.residuals and 0 <= k < len(ep.names):
            r = ep.residuals
            self.info.setText(self.tr("{0} #{1} {2}: innovation {3:.2f} px, NIS {4:.2f} (bound {5:.2f}), "
                                      "ties {6:.0f} used / {7:.0f} rejected, correction dE {8:+.2f} m dN {9:+.2f} m "
                                      "dyaw {10:+.2f}°").format(
                epoch, k + 1, ep.names[k], r["innovation_px"][k], r["nis"][k], r["nis_bound"][k],
                r["ties_used"][k], r["ties_rejected"][k], r["d_e"][k], r["d_n"][k], r["d_yaw"][k])
                + self._check_text(ep, k))

    def _check_text(self, ep, k: int) -> str:
        check = ep.residuals.get("check_px")
        status = ep.check_status[k] if k < len(ep.check_status) else ""
        if check is None or not status:
            return ""
        words = {"ok": self.tr("agrees with its neighbours"), "disagrees": self.tr("DISAGREES with its neighbours"),
                 "unverified": self.tr("no check point with a neighbour")}
        value = self.tr("n/a") if not np.isfinite(check[k]) else f"{check[k]:.2f} px"
        return self.tr("; check points {0}: {1}").format(value, words.get(status, status))

    def highlighted(self) -> float:
        return self.lines[0].value()


class LogPane(QPlainTextEdit):
    """Details of warnings and errors (the dialogs show one line)."""

    def __init__(self, parent=None) -> None:
        super().__init__(parent)
        self.setReadOnly(True)
        self.setMaximumBlockCount(5000)

    def log(self, text: str) -> None:
        self.appendPlainText(text)


__all__ = ["LayersPane", "FlightPathPane", "ResidualPane", "LogPane", "ExposureAxis", "draw_nis",
           "nis_explanation"]
