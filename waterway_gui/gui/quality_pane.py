"""The map's quality in plain sight: per epoch the verdict in colour (from the check points, the
core's :mod:`~waterway_gui.core.georef.verdict`), the seams at the check points and on the
fitted ties in pixels and metres, the error model the refinement estimated beside the assumed
one, the NIS against its bound with what the bound means, the POS repairs and suspects, and the
frames to blame (a click selects the frame in the flight path). A view of run.json's figures and
the residual table: nothing is computed here."""

from __future__ import annotations

from html import escape

import numpy as np
import pyqtgraph as pg
from PySide6.QtCore import Qt, Signal
from PySide6.QtWidgets import (
    QLabel,
    QListWidget,
    QListWidgetItem,
    QScrollArea,
    QTabWidget,
    QVBoxLayout,
    QWidget,
)

from .panes import ExposureAxis, draw_nis, epoch_label, nis_explanation, verdict_style, verdict_text
from .rundata import EpochData, RunData

WORST_FIRST = ("not usable", "unverified", "visible seams", "fit")
EPOCHS = ("before", "after")


def worst_verdict(figures: dict) -> str | None:
    """The worst of the epochs' verdicts in ``figures`` (None when the run has none)."""
    found = [v["verdict"] for e in EPOCHS if isinstance(v := figures.get(f"{e}_verdict"), dict)
             and v.get("verdict") in WORST_FIRST]
    return min(found, key=WORST_FIRST.index) if found else None


def _px_m(px: float | None, gsd: float) -> str:
    if px is None or not np.isfinite(px):
        return "—"
    return f"{px:.2f} px ({px * gsd:.2f} m)"


class VerdictLabel(QLabel):
    """The status bar's verdict: a click brings the Map quality pane forward."""

    clicked = Signal()

    def mousePressEvent(self, ev) -> None:
        if ev.button() == Qt.LeftButton:
            self.clicked.emit()
        super().mousePressEvent(ev)


class SummaryPlot(pg.PlotWidget):
    """A plot that summarises and is not explored: the wheel scrolls the pane holding it."""

    def __init__(self, **kw) -> None:
        super().__init__(**kw)
        self.setMouseEnabled(x=False, y=False)
        self.setMenuEnabled(False)
        self.hideButtons()

    def wheelEvent(self, ev) -> None:
        ev.ignore()


class EpochQuality(QWidget):
    """The quality of one epoch's map."""

    frame_chosen = Signal(str, int)   # epoch, exposure index in the flight path

    def __init__(self, epoch: str, parent=None) -> None:
        super().__init__(parent)
        self.epoch = epoch
        self.names: list[str] = []
        self.reason = QLabel()
        self.seams = QLabel()
        self.model = QLabel()
        self.nis_summary = QLabel()
        self.nis_help = QLabel()
        self.repairs = QLabel()
        self.blame_title = QLabel()
        for label in (self.reason, self.seams, self.model, self.nis_summary, self.nis_help, self.repairs):
            label.setWordWrap(True)
            label.setTextFormat(Qt.RichText)
            label.setTextInteractionFlags(Qt.TextSelectableByMouse)
        self.nis_help.setStyleSheet("QLabel { color: #555; }")
        self.nis = SummaryPlot(axisItems={"bottom": ExposureAxis("bottom")})
        self.nis.setBackground("w")
        self.nis.setMinimumHeight(150)
        self.nis.setMaximumHeight(190)
        self.nis.setLabel("left", self.tr("NIS / dof"))
        self.nis.setLabel("bottom", self.tr("exposure (order flown)"))
        self.nis.addLegend(offset=(5, 1), colCount=2, labelTextColor=(40, 40, 40), brush=(255, 255, 255, 200))
        self.blame = QListWidget()
        self.blame.itemClicked.connect(self._clicked)
        lay = QVBoxLayout(self)
        lay.setContentsMargins(4, 4, 4, 4)
        for w in (self.reason, self.seams, self.model, self.nis_summary, self.nis, self.nis_help, self.repairs,
                  self.blame_title, self.blame):
            lay.addWidget(w)
        lay.addStretch(1)

    def set_figures(self, figures: dict, params: dict, ep: EpochData | None, gsd: float) -> None:
        """Show the epoch's figures (run.json) and residual table."""
        e = self.epoch
        v = figures.get(f"{e}_verdict") or {}
        gsd = float(v.get("gsd_m") or (figures.get(f"{e}_check") or {}).get("gsd") or gsd or 0.0)
        self.names = list(ep.names) if ep is not None else []
        self.reason.setText(escape(v.get("reason", "")) if v else self.tr("No verdict: this run folder was made "
                                                                          "before the map verdict existed."))
        self._seams(figures, gsd, params.get("refine") != "none")
        self._model(figures.get(f"{e}_error_model"), params)
        self._nis(ep, float((params.get("ekf") or {}).get("gate") or 0.999))
        self._repairs(figures.get(f"{e}_repairs") or [])
        self._blame(v.get("frames") or [], ep)

    def _seams(self, f: dict, gsd: float, refined: bool) -> None:
        e = self.epoch
        head = "<tr><th></th>" + "".join(f"<th>{t}</th>" for t in (
            self.tr("median"), self.tr("p95"), self.tr("points"))) + "</tr>"
        rows = []
        for key, label in (("check", self.tr("check points (never used by the solver)")),
                           ("refined", self.tr("fitted ties, refined POS")),
                           ("raw", self.tr("fitted ties, raw POS"))):
            d = f.get(f"{e}_seam_{key}")
            if not d or (key == "refined" and not refined):
                continue
            rows.append(f"<tr><td>{label}</td><td>{_px_m(d.get('median_px'), gsd)}</td>"
                        f"<td>{_px_m(d.get('p95_px'), gsd)}</td><td align='right'>{d.get('count', 0)}</td></tr>")
        title = self.tr("Seams between frames (camera pixels, metres on the ground at {0:.3f} m GSD)").format(gsd)
        self.seams.setText(f"<b>{title}</b><table cellspacing='4'>{head}{''.join(rows)}</table>")

    def _model(self, em: dict | None, params: dict) -> None:
        title = self.tr("Error model: estimated from the ties / assumed")
        if not em:
            why = (self.tr("not estimated: the POS was not refined (method none)") if params.get("refine") == "none"
                   else self.tr("not estimated in this run"))
            self.model.setText(f"<b>{title}</b><br>{why}")
            return
        est, ass = em.get("estimated", {}), em.get("assumed", {})
        rows = []
        for key, label, unit in (("noise_yaw_deg", self.tr("yaw noise per exposure"), "°"),
                                 ("noise_tilt_deg", self.tr("tilt noise per exposure"), "°"),
                                 ("noise_h_m", self.tr("horizontal noise per exposure"), " m"),
                                 ("noise_v_m", self.tr("height noise per exposure"), " m"),
                                 ("tie_px", self.tr("tie point noise"), " px")):
            if key in est and key in ass:
                ratio = est[key] / ass[key] if ass[key] else float("nan")
                mark = " <b>↑</b>" if ratio > 1.5 else ""
                rows.append(f"<tr><td>{label}</td><td align='right'>{est[key]:.2f}{unit}</td>"
                            f"<td align='right'>{ass[key]:.2f}{unit}</td><td>{mark}</td></tr>")
        c = em.get("chi2") or {}
        lines = [self.tr("↑ the flight's errors are more than 1.5 times the assumed ones")] if any(
            "↑" in r for r in rows) else []
        if "ground_offset_m" in em:
            lines.append(self.tr("ground against the take-off point: {0:+.2f} m").format(em["ground_offset_m"]))
        if (gt := em.get("ground_tilt")) and gt.get("applied", True):
            lines.append(self.tr("ground slope: {0:.2f} ± {1:.2f} %, up towards {2:.0f}° (grid)")
                         .format(gt["percent"], gt["sigma_percent"], gt["uphill_deg"]))
        elif gt:
            lines.append(self.tr("ground level: a slope of {0:.2f} ± {1:.2f} % not seen")
                         .format(gt["percent"], gt["sigma_percent"]))
        if c.get("ratio") is not None:
            lo, hi = (c.get("bounds") or [float("nan")] * 2)[:2]
            verdict = self.tr("consistent") if c.get("consistent") else self.tr("not within the bounds")
            lines.append(self.tr("normalised residuals χ²/dof {0:.2f} (bounds {1:.2f}–{2:.2f}: {3}), {4} round(s)")
                         .format(c["ratio"], lo, hi, verdict, em.get("rounds", 0)))
        head = "<tr><th></th>" + "".join(f"<th>{t}</th>" for t in (
            self.tr("estimated"), self.tr("assumed"), "")) + "</tr>"
        self.model.setText(f"<b>{title}</b><table cellspacing='4'>{head}{''.join(rows)}</table>"
                           + "<br>".join(lines))

    def _nis(self, ep: EpochData | None, gate: float) -> None:
        self.nis.clear()
        r = ep.residuals if ep is not None else {}
        nis, bound = r.get("nis"), r.get("nis_bound")
        ok = np.isfinite(nis) & np.isfinite(bound) if nis is not None and bound is not None else None
        if ok is None or not ok.any():
            self.nis.setVisible(False)
            self.nis_summary.setText(self.tr("<b>NIS</b>: none (the filter did not run: the POS was not refined)"))
            self.nis_help.setVisible(False)
            return
        self.nis.setVisible(True)
        self.nis_help.setVisible(True)
        draw_nis(self.nis, nis, bound, gate)
        above = int((nis[ok] > bound[ok]).sum())
        self.nis_summary.setText(self.tr("<b>NIS</b> above its bound at {0} of {1} exposures (median NIS/dof {2:.2f}, "
                                         "bound {3:.2f}–{4:.2f})").format(
            above, int(ok.sum()), float(np.median(nis[ok])), float(bound[ok].min()), float(bound[ok].max())))
        self.nis_help.setText(escape(nis_explanation(gate)))

    def _repairs(self, reps: list[dict]) -> None:
        fixed = [r for r in reps if r.get("kind", "repair") == "repair"]
        suspects = [r for r in reps if r.get("kind") == "suspect"]
        lines = [self.tr("<b>POS check</b>: {0} repair(s), {1} suspect(s) left as recorded").format(
            len(fixed), len(suspects))]
        groups: dict[tuple[str, str], list[str]] = {}
        for r in fixed + suspects:
            groups.setdefault((r["problem"], r["action"]), []).append(r["image"])
        for (problem, action), images in groups.items():
            # The same finding on many frames (a firmware quirk) is one line, not one per frame.
            names = ", ".join(images[:3]) + (" …" if len(images) > 3 else "")
            who = names if len(images) == 1 else self.tr("{0} frames ({1})").format(len(images), names)
            lines.append(f"&nbsp;&nbsp;{escape(who)}: {escape(problem)} → {escape(action)}")
        self.repairs.setText("<br>".join(lines))

    def _blame(self, frames: list[str], ep: EpochData | None) -> None:
        self.blame.clear()
        self.blame_title.setText(self.tr("<b>Frames to blame</b> ({0}), worst first; click one to select it in "
                                         "the flight path").format(len(frames)) if frames
                                 else self.tr("<b>Frames to blame</b>: none"))
        self.blame.setVisible(bool(frames))
        rows = min(max(len(frames), 1), 6)
        self.blame.setFixedHeight(rows * (self.blame.fontMetrics().height() + 2) + 8)
        status = dict(zip(ep.names, ep.check_status)) if ep is not None else {}
        check = dict(zip(ep.names, ep.residuals.get("check_px", []))) if ep is not None else {}
        words = {"disagrees": self.tr("disagrees with its neighbours"),
                 "unverified": self.tr("no check point with a neighbour")}
        for name in frames:
            px = check.get(name)
            what = words.get(status.get(name, ""), self.tr("check median {0}").format(
                f"{px:.2f} px" if px is not None and np.isfinite(px) else "—"))
            item = QListWidgetItem(f"{name}: {what}")
            item.setData(Qt.UserRole, self.names.index(name) if name in self.names else -1)
            item.setForeground(Qt.darkRed)
            self.blame.addItem(item)

    def _clicked(self, item: QListWidgetItem) -> None:
        k = int(item.data(Qt.UserRole))
        if k >= 0:
            self.frame_chosen.emit(self.epoch, k)


class QualityPane(QWidget):
    """The verdict of each epoch's map in colour above the details of each (one tab per epoch)."""

    frame_chosen = Signal(str, int)

    def __init__(self, parent=None) -> None:
        super().__init__(parent)
        self.placeholder = QLabel(self.tr("Open a run folder or run an inspection: how well its maps fit "
                                          "together is shown here."))
        self.placeholder.setWordWrap(True)
        self.banners = {e: QLabel() for e in EPOCHS}
        self.tabs = QTabWidget()
        self.epochs = {e: EpochQuality(e) for e in EPOCHS}
        for e, w in self.epochs.items():
            w.frame_chosen.connect(self.frame_chosen.emit)
            scroll = QScrollArea()
            scroll.setWidgetResizable(True)
            scroll.setWidget(w)
            self.tabs.addTab(scroll, epoch_label(e))
        lay = QVBoxLayout(self)
        lay.addWidget(self.placeholder)
        for e, b in self.banners.items():
            b.setObjectName(f"verdict_{e}")
            b.setWordWrap(True)
            b.setVisible(False)
            lay.addWidget(b)
        lay.addWidget(self.tabs, 1)
        self.tabs.setVisible(False)
        self.verdicts: dict[str, str] = {}

    def set_data(self, data: RunData) -> None:
        """Show the quality of every epoch the run refined."""
        f = data.run.get("figures", {})
        params = data.run.get("parameters", {})
        shown = [e for e in EPOCHS if f"{e}_frames" in f or e in data.epochs]
        self.verdicts = {}
        for k, e in enumerate(EPOCHS):
            on = e in shown
            self.banners[e].setVisible(on)
            self.tabs.setTabVisible(k, on)
            if not on:
                continue
            v = f.get(f"{e}_verdict") or {}
            key = v.get("verdict", "none")
            self.verdicts[e] = key
            self.banners[e].setText(self.tr("{0}: map {1}").format(epoch_label(e), verdict_text(key)))
            self.banners[e].setStyleSheet(verdict_style(key) + "QLabel { font-weight: bold; padding: 6px; }")
            self.epochs[e].set_figures(f, params, data.epochs.get(e), data.gsd)
        self.placeholder.setVisible(not shown)
        self.tabs.setVisible(bool(shown))
        worst = worst_verdict(f)
        bad = next((k for k, e in enumerate(EPOCHS) if e in shown and self.verdicts.get(e) == worst), None)
        if bad is not None:
            self.tabs.setCurrentIndex(bad)

    def clear(self) -> None:
        """No run shown."""
        self.verdicts = {}
        for b in self.banners.values():
            b.setVisible(False)
        self.tabs.setVisible(False)
        self.placeholder.setVisible(True)


__all__ = ["QualityPane", "EpochQuality", "VerdictLabel", "SummaryPlot", "worst_verdict"]
