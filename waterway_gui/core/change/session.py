"""The threshold slider's side of the core, for an application that keeps a detection open: the
run's threshold index loaded once (:mod:`.levels`), and one thread for the application's life
on which the re-thresholds run one at a time inside one held pool of worker processes
(:func:`..compute.hold`), so that no release starts a pool (about 2 s of imports each)."""

from __future__ import annotations

import logging
import queue
import threading
from collections.abc import Callable
from concurrent.futures import Future
from pathlib import Path
from typing import Any

from ..compute import Compute, ComputeError, hold
from ..errors import WaterwayError
from ..runfolder import RunFolder
from .detect import run_options
from .levels import Figures, ThresholdIndex

log = logging.getLogger(__name__)


class JobThread:
    """Runs jobs one after another on one thread that holds a pool of local worker processes for
    its whole life (the workers start with the first job that needs them and end with
    :meth:`close`, or with this process). A job that finds the pool broken (a worker killed)
    fails, and the next one gets a new pool."""

    def __init__(self, compute: Compute | None = None) -> None:
        self.compute = compute or Compute()
        self._jobs: queue.Queue = queue.Queue()
        self._thread = threading.Thread(target=self._loop, name="waterway-threshold-jobs", daemon=True)
        self._thread.start()

    def _loop(self) -> None:
        serving = True
        while serving:
            with hold(self.compute):
                serving = self._serve()

    def _serve(self) -> bool:
        """Run jobs until told to stop (False) or until the pool broke (True: a new one)."""
        while True:
            job = self._jobs.get()
            if job is None:
                return False
            fut, fn = job
            if not fut.set_running_or_notify_cancel():
                continue
            try:
                fut.set_result(fn())
            except ComputeError as e:
                fut.set_exception(e)
                return True
            except BaseException as e:  # noqa: BLE001 - the caller gets it through the future
                fut.set_exception(e)

    def submit(self, fn: Callable[[], Any]) -> Future:
        """Queue ``fn()``; its future."""
        if not self._thread.is_alive():
            raise RuntimeError("the threshold job thread is closed")
        fut: Future = Future()
        self._jobs.put((fut, fn))
        return fut

    def run(self, fn: Callable[[], Any]) -> Any:
        """``fn()`` on the job thread; its result (or its exception, raised here)."""
        return self.submit(fn).result()

    def close(self, timeout: float = 10.0) -> None:
        """End the thread after the jobs queued (the pool's workers exit with it)."""
        if self._thread.is_alive():
            self._jobs.put(None)
            self._thread.join(timeout)


class SliderIndex:
    """The threshold index of one run folder, for the figures of a slider move: loaded once (and
    again when the folder's index file changes), with the run's own detect options."""

    def __init__(self, run_dir: str | Path) -> None:
        self.names = RunFolder(run_dir)
        self._stamp: tuple[int, int] | None = None
        self._index: ThresholdIndex | None = None

    def index(self) -> ThresholdIndex | None:
        """The run's index as its file is now (None when the run has none, or one built for
        other detect options than the run's)."""
        path = self.names.change_levels
        try:
            st = path.stat()
        except OSError:
            self._stamp, self._index = None, None
            return None
        stamp = (st.st_mtime_ns, st.st_size)
        if stamp != self._stamp:
            index = ThresholdIndex.load(path)
            gsd = abs(index.meta["transform"][0]) if index is not None else 1.0
            self._index = index if index is not None and index.holds_for(run_options(self.names), gsd) else None
            self._stamp = stamp
            if self._index is not None:
                self._warm(self._index)
        return self._index

    def _warm(self, index: ThresholdIndex) -> None:
        """The run's own threshold labelled and its regions traced on a thread of their own
        (about 0.5 s at 128 Mpx): the first slider moves then trace only the regions they
        change. A move asked meanwhile waits for it (the index's lock)."""
        try:
            t = float(self.names.figures().get("threshold"))
        except (WaterwayError, OSError, KeyError, TypeError, ValueError):
            return

        def warm() -> None:
            try:
                index.warm(t)
            except Exception:  # noqa: BLE001 - a move asks again and reports what fails
                log.debug("warming the threshold index failed", exc_info=True)

        threading.Thread(target=warm, name="waterway-threshold-warm", daemon=True).start()

    def figures(self, t: float, regions: bool = False) -> Figures | None:
        """The exact figures at threshold ``t``, or None when the index does not answer it."""
        index = self.index()
        if index is None or not index.covers(t):
            return None
        return index.figures(t, regions)[0]
