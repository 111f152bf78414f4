"""The change map's threshold slider: while it moves, the colours follow at once from the
displayed D, and the exact changed area, region count, legend and region table follow from the
run's threshold index (the core's :class:`SliderIndex`, in a worker; a newer value waits for it,
and a figure of another value than the slider's is never shown). Below the index's floor the
figures say they come on release. On release, the core's re-threshold action writes the
deliverables on the application's one job thread, whose worker pool stays alive between
releases (a newer value waits for it). Auto asks the core for the method's own threshold again;
the run folder says which one is in force."""

from __future__ import annotations

import gc
from pathlib import Path

import numpy as np
from PySide6.QtCore import QCoreApplication, QEvent, QObject

from ..core.actions import rethreshold
from ..core.change.session import JobThread, SliderIndex
from ..core.runfolder import RunFolder
from .rundata import load_regions, read_view
from .viewmodel import RunView
from .worker import Worker


class ThresholdController(QObject):
    """Live recolouring, the exact figures of a move and the re-threshold of the run ``view``
    shows (:class:`~.viewmodel.RunView`; its ``parent``, the window, is watched for its close)."""

    def __init__(self, view: RunView, parent=None) -> None:
        super().__init__(parent)
        self.view = view
        self.worker: Worker | None = None          # the release
        self.figures_worker: Worker | None = None  # a move's figures, then its region table
        self._pending: float | str | None = None
        self._figures_pending: float | None = None
        self.jobs: JobThread | None = None
        self.slider_index: SliderIndex | None = None
        if parent is not None:
            parent.installEventFilter(self)
        app = QCoreApplication.instance()
        if app is not None:
            app.aboutToQuit.connect(self.close)

    def eventFilter(self, obj, event) -> bool:  # noqa: N802 - Qt override
        """The window closes: a move's figures are waited for (its thread must not outlive it)."""
        if obj is self.parent() and event.type() == QEvent.Close and self.figures_worker is not None:
            self._figures_pending = None
            self.figures_worker.wait(10000)
        return False

    def close(self) -> None:
        """The application ends: the job thread and its worker pool with it."""
        if self.jobs is not None:
            self.jobs.close()
            self.jobs = None

    def _start(self, w: Worker) -> None:
        # Cyclic garbage collected here, on the GUI thread, as the task runner does: a Qt
        # object deleted by a worker's collection deadlocks PySide6 against the GUI thread.
        gc.collect()
        w.start()

    def _figures(self) -> dict:
        return self.view.figures

    def _index(self) -> SliderIndex | None:
        data = self.view.data
        if data is None:
            return None
        if self.slider_index is None or self.slider_index.names.root != Path(data.run_dir):
            self.slider_index = SliderIndex(data.run_dir)
        return self.slider_index

    def class_bounds(self, t: float) -> list[float]:
        """The change classes' bounds of D at threshold ``t`` for the map's colours while the
        exact ones are computed: the run's own at the run's threshold; for another value, the
        run's layout as the detector makes it, from ``t`` times the run's grow fraction to the
        run's top class."""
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
        self.view.set_threshold(thr, auto=f.get("threshold_method") != "manual")
        self.recolour(thr)

    def recolour(self, t: float, bounds: list[float] | None = None) -> None:
        """The colour table and legend for threshold ``t`` (the classes ``bounds``, by default
        the run's own at its threshold)."""
        bounds = bounds or self.class_bounds(t)
        self.view.colour(t, bounds)

    def moved(self, t: float) -> None:
        """At once: the map's colour table; then the exact figures from the threshold index."""
        self.view.colour(t, self.class_bounds(t), legend=False)
        self._ask_figures(t)

    def _ask_figures(self, t: float) -> None:
        index = self._index()
        if index is None:
            return
        if self.figures_worker is not None and self.figures_worker.isRunning():
            self._figures_pending = t
            return
        w = Worker("figures", lambda _progress: (t, index.figures(t)), self)
        w.finished_ok.connect(self._figures_done)
        w.failed.connect(lambda line, details: self.view.log(details))
        self.figures_worker = w
        self._start(w)

    def _current(self, t: float) -> bool:
        return abs(self.view.threshold - t) < 1e-9

    def _next_figures(self) -> bool:
        """Ask for the value the slider moved to meanwhile, if any (True). The worker that
        reported is let end first: its result comes while its ``run`` still returns."""
        if self.figures_worker is not None:
            self.figures_worker.wait(10000)
        if self._figures_pending is None:
            return False
        t, self._figures_pending = self._figures_pending, None
        self._ask_figures(t)
        return True

    def _figures_done(self, result) -> None:
        t, fig = result
        if self._next_figures() or not self._current(t) or self.view.data is None:
            return
        if fig is None:
            self._unknown(t)
            return
        self.view.show_figures(fig.changed_area_m2, fig.common_area_m2, fig.count, True)
        self.recolour(t, fig.class_bounds)
        index = self.slider_index
        w = Worker("figures", lambda _progress: (t, index.figures(t, regions=True)), self)
        w.finished_ok.connect(self._table_done)
        w.failed.connect(lambda line, details: self.view.log(details))
        self.figures_worker = w
        self._start(w)

    def _unknown(self, t: float) -> None:
        """No exact figure of ``t`` before the release (below the index's floor, or a run folder
        without an index): none is shown, rather than one of another threshold."""
        self.view.notify("figures_pending", area=self.tr("exact figures on release (below the precomputed range)"),
                         legend=self.tr("Change classes of D at {0:.1f}: on release").format(t))
        self.view.show_regions([])

    def _table_done(self, result) -> None:
        t, fig = result
        if self._next_figures() or not self._current(t) or fig is None:
            return
        self.view.show_regions([{"id": r.id, "area_m2": r.area_m2, "centroid_e": r.centroid_e,
                                    "centroid_n": r.centroid_n, "mean_d": r.mean_d, "source": "detected"}
                                   for r in fig.regions])

    def auto(self) -> None:
        """Auto ticked: the detection's method finds the threshold again (exact, in a worker)."""
        self.released("auto")

    def released(self, t: float | str) -> None:
        """On release: the deliverables at ``t`` (a value of D, or "auto") written by the core
        on the job thread; the project's threshold changes (an unsaved change)."""
        data = self.view.data
        if data is None or not RunFolder(data.run_dir).change_magnitude.exists():
            return
        if self.worker is not None and self.worker.isRunning():
            self._pending = t
            return
        run_dir = data.run_dir
        self.view.set_setting("change.threshold", t)
        bounds, size = data.magnitude.bounds, max(data.magnitude.data.shape[:2])
        if self.jobs is None:
            self.jobs = JobThread()
            jobs = self.jobs
            self.destroyed.connect(lambda *_: jobs.close())
        jobs, slider = self.jobs, self._index()

        def task(progress):
            index = slider.index() if slider is not None else None
            # The run's own detect options (those D was computed with); only the threshold changes.
            res = jobs.run(lambda: rethreshold(run_dir, t, None, progress, index=index))
            return res, load_regions(run_dir), read_view(RunFolder(run_dir).change_mask, bounds, max_size=size)

        w = Worker("threshold", task, self)
        w.finished_ok.connect(self._done)
        w.failed.connect(lambda line, details: (self.view.log(details), self.view.error(line)))
        self.worker = w
        self._start(w)

    def _done(self, result) -> None:
        res, rows, _mask = result
        data = self.view.data
        if data is not None:
            data.regions = rows
            data.run.setdefault("figures", {}).update(
                threshold=res.threshold, threshold_method=res.threshold_method,
                grow_threshold=res.grow_threshold, class_bounds=res.class_bounds)
        self.view.show_figures(res.changed_area_m2, res.common_area_m2, len(res.regions), True)
        if self._pending is None:
            self.view.set_threshold(res.threshold, auto=res.threshold_method != "manual")
            self.recolour(res.threshold)
        self.view.notify("regions_changed")   # the review attaches itself to the new regions
        if self._pending is not None:
            t, self._pending = self._pending, None
            self.released(t)
        else:
            self.view.notify("task_done", name="threshold", ok=True)
