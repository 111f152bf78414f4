"""The change map's threshold slider: while it moves, the colours and approximate figures
follow at once from the displayed D; on release, the core's re-threshold action recomputes the
exact regions from the full-resolution D in a worker (a newer value waits for it)."""

from __future__ import annotations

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
        self._pending: float | None = None

    def _class_bounds(self) -> list[float] | None:
        if self.w.data is None:
            return None
        return self.w.data.run.get("figures", {}).get("class_bounds")

    def recolour(self, t: float) -> None:
        """The colour table and legend for threshold ``t``."""
        view = self.w.map
        b = self._class_bounds()
        lut = view.threshold_lut(t, b)
        view.set_lut(lut)
        self.w.change.set_legend(lut, t, max(b[-1] if b else t + 60, t + 1))

    def moved(self, t: float) -> None:
        """Instant: rebuild the 256-entry table and the approximate figures."""
        self.recolour(t)
        data, view = self.w.data, self.w.map
        if data is not None and view.d8 is not None:
            area, pct, n = quick_figures(view.d8, data.mask_valid, t, data.magnitude.pixel,
                                         self.w.project.min_area_m2)
            self.w.change.set_figures(area, pct, n, exact=False)

    def released(self, t: float) -> None:
        """On release: exact regions recomputed in a worker from the full-resolution D."""
        data = self.w.data
        if data is None or not RunFolder(data.run_dir).change_magnitude.exists():
            return
        if self.worker is not None and self.worker.isRunning():
            self._pending = t
            return
        run_dir = data.run_dir
        self.w.project.threshold = t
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
            self.w.data.run.setdefault("figures", {})["class_bounds"] = res.class_bounds
        self.w.review.load()
        cover = res.common_area_m2 or 1.0
        self.w.change.set_figures(res.changed_area_m2, 100 * res.changed_area_m2 / cover, len(res.regions), True)
        self.recolour(res.threshold)
        if self._pending is not None:
            t, self._pending = self._pending, None
            self.released(t)
        else:
            self.w.task_done.emit("threshold", True)
