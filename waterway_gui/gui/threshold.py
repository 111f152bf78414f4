"""The change map's threshold slider: while it moves, the colours and approximate figures
follow at once from the displayed D; on release, the core's re-threshold action recomputes the
exact regions from the full-resolution D in a worker (a newer value waits for it). Auto asks the
core for the method's own threshold again; the run folder says which one is in force."""

from __future__ import annotations

import numpy as np
from PySide6.QtCore import QObject

from ..core.actions import rethreshold
from ..core.runfolder import RunFolder
from .change_pane import quick_figures
from .rundata import load_regions, read_view
from .worker import Worker


class ThresholdController(QObject):
    """Live recolouring and the exact re-threshold of the run shown in ``window``."""

    def __init__(self, window) -> None:
        super().__init__(window)
        self.w = window
        self.worker: Worker | None = None
        self._pending: float | str | None = None

    def _figures(self) -> dict:
        return self.w.data.run.get("figures", {}) if self.w.data is not None else {}

    def class_bounds(self, t: float) -> list[float]:
        """The change classes' bounds of D at threshold ``t``: the run's own (its legend and
        change classes raster) at the run's threshold; for another value, the run's layout as
        the detector makes it: from ``t`` times the run's grow fraction to the run's top class."""
        f = self._figures()
        b, thr = f.get("class_bounds"), f.get("threshold")
        if not b or len(b) < 2 or not thr:
            return [float(v) for v in np.linspace(t, t + 60, 6)]
        if abs(float(thr) - t) < 1e-6:
            return [float(v) for v in b]
        grow = float(f.get("grow_threshold") or b[0]) / float(thr)
        low = t * grow
        return [float(v) for v in np.linspace(low, max(float(b[-1]), low + 1e-3), len(b))]

    def show_run(self) -> None:
        """The threshold in force in the run shown: its value and whether it is the automatic one."""
        f = self._figures()
        thr = float(f.get("threshold") or 30.0)
        self.w.change.set_threshold(thr, auto=f.get("threshold_method") != "manual")
        self.recolour(thr)

    def recolour(self, t: float) -> None:
        """The colour table and legend for threshold ``t``."""
        bounds = self.class_bounds(t)
        self.w.map.set_lut(self.w.map.threshold_lut(t, bounds))
        self.w.change.set_legend(bounds, t)

    def moved(self, t: float) -> None:
        """Instant: rebuild the 256-entry table and the approximate figures."""
        self.recolour(t)
        data, view = self.w.data, self.w.map
        if data is not None and view.d8 is not None:
            area, pct, n = quick_figures(view.d8, data.mask_valid, t, data.magnitude.pixel,
                                         self.w.project.min_area_m2)
            self.w.change.set_figures(area, pct, n, exact=False)

    def auto(self) -> None:
        """Auto ticked: the detection's method finds the threshold again (exact, in a worker)."""
        self.released("auto")

    def released(self, t: float | str) -> None:
        """On release: exact regions recomputed in a worker from the full-resolution D at ``t``
        (a value of D, or "auto"); the project's threshold changes (an unsaved change)."""
        data = self.w.data
        if data is None or not RunFolder(data.run_dir).change_magnitude.exists():
            return
        if self.worker is not None and self.worker.isRunning():
            self._pending = t
            return
        run_dir = data.run_dir
        if self.w.project.threshold != t:
            self.w.project.threshold = t
            self.w.dirty = True
        bounds, size = data.magnitude.bounds, max(self.w.map.d8.shape)
        # The run's own detect options (those D was computed with); only the threshold changes.
        w = Worker("threshold", lambda progress: (rethreshold(run_dir, t, None, progress),
                                                  load_regions(run_dir),
                                                  read_view(RunFolder(run_dir).change_mask, bounds,
                                                            max_size=size)), self.w)
        w.finished_ok.connect(self._done)
        w.failed.connect(lambda line, details: (self.w.log.log(details), self.w.error(line)))
        self.worker = w
        w.start()

    def _done(self, result) -> None:
        res, rows, _mask = result
        if self.w.data is not None:
            self.w.data.regions = rows
            self.w.data.run.setdefault("figures", {}).update(
                threshold=res.threshold, threshold_method=res.threshold_method,
                grow_threshold=res.grow_threshold, class_bounds=res.class_bounds)
        cover = res.common_area_m2 or 1.0
        self.w.change.set_figures(res.changed_area_m2, 100 * res.changed_area_m2 / cover, len(res.regions), True)
        if self._pending is None:
            self.w.change.set_threshold(res.threshold, auto=res.threshold_method != "manual")
        self.recolour(self.w.change.value() if self._pending is not None else res.threshold)
        self.w.review.load()
        if self._pending is not None:
            t, self._pending = self._pending, None
            self.released(t)
        else:
            self.w.task_done.emit("threshold", True)
