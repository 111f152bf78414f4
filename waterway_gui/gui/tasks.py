"""Running the core's long actions off the GUI thread: one pipeline task at a time in a
:class:`Worker`, its progress and Cancel in the status bar, its end reported once."""

from __future__ import annotations

import gc
from collections.abc import Callable
from typing import Any

from PySide6.QtCore import QObject, Signal
from PySide6.QtWidgets import QHBoxLayout, QLabel, QProgressBar, QPushButton, QWidget

from .worker import Worker


class ProgressWidget(QWidget):
    """Permanent status-bar widget: step, percent and Cancel ("Cancelling…" until stopped)."""

    cancel_requested = Signal()

    def __init__(self, parent=None) -> None:
        super().__init__(parent)
        self.label = QLabel(self.tr("Ready"))
        self.bar = QProgressBar()
        self.bar.setRange(0, 100)
        self.bar.setFixedWidth(160)
        self.button = QPushButton(self.tr("Cancel"))
        self.button.setEnabled(False)
        self.button.clicked.connect(self._cancel)
        lay = QHBoxLayout(self)
        lay.setContentsMargins(0, 0, 0, 0)
        lay.addWidget(self.label)
        lay.addWidget(self.bar)
        lay.addWidget(self.button)

    def _cancel(self) -> None:
        self.button.setText(self.tr("Cancelling…"))
        self.button.setEnabled(False)
        self.cancel_requested.emit()

    def busy(self, step: str, fraction: float, message: str) -> None:
        self.label.setText(f"{step}: {message}"[:70])
        self.bar.setValue(int(100 * fraction))
        if self.button.text() == self.tr("Cancel"):
            self.button.setEnabled(True)

    def idle(self, text: str) -> None:
        self.label.setText(text)
        self.bar.setValue(0)
        self.button.setText(self.tr("Cancel"))
        self.button.setEnabled(False)


class TaskRunner(QObject):
    """One pipeline task at a time: ``start`` refuses a second while one runs; ``finished(name,
    ok)`` follows every task that started (after its ``on_done`` ran, when it succeeded)."""

    finished = Signal(str, bool)

    def __init__(self, progress: ProgressWidget, log: Callable[[str], None], error: Callable[[str], None],
                 notify: Callable[[str], None], parent=None) -> None:
        super().__init__(parent)
        self.progress = progress
        self.log = log
        self.error = error
        self.notify = notify
        self.worker: Worker | None = None
        progress.cancel_requested.connect(self.cancel)

    def busy(self) -> bool:
        """Whether a task is running (a worker whose Qt object is gone is not)."""
        import shiboken6

        return self.worker is not None and shiboken6.isValid(self.worker) and self.worker.isRunning()

    def start(self, name: str, task: Callable[[Any], Any], on_done: Callable[[Any], None]) -> Worker | None:
        """Run ``task(progress)`` in a worker; ``on_done(result)`` runs on the GUI thread."""
        if self.busy():
            self.notify(self.tr("A task is already running."))
            self.log(f"refused: {name} (a task is already running)")
            return None
        # Cyclic garbage is collected here, on the GUI thread: collected by the worker's thread
        # instead, a Qt object in it is deleted there, and PySide6 deadlocks when the GUI thread
        # deletes another at the same time (seen: a window's actions against a worker's GC).
        gc.collect()
        w = Worker(name, task, self.parent())
        w.progressed.connect(self.progress.busy)
        w.finished_ok.connect(lambda res: self._done(name, on_done, res))
        w.failed.connect(lambda line, details: self._failed(name, line, details))
        w.cancelled.connect(lambda: self._cancelled(name))
        self.worker = w
        self.log(f"started: {name}")
        w.start()
        return w

    def cancel(self) -> None:
        """Ask the running task to stop (it ends at its next progress report)."""
        if self.busy():
            self.worker.cancel()

    def _release_worker(self) -> None:
        """The worker's result signal is queued to this thread while its ``run`` is still
        returning: wait the moment it needs to end, so that ``busy()`` is False for the next task
        (otherwise the load that follows a run is refused at random, and nothing is shown)."""
        import shiboken6

        w = self.worker
        if w is not None and shiboken6.isValid(w):
            w.wait(10000)

    def _done(self, name: str, on_done: Callable[[Any], None], result: Any) -> None:
        """The task succeeded: ``on_done`` shows its result; if that fails, the failure is shown
        like the task's own and ``finished(name, False)`` still follows (nothing waits forever)."""
        self._release_worker()
        self.progress.idle(self.tr("{0}: done").format(name))
        self.log(f"finished: {name}")
        try:
            on_done(result)
        except Exception as exc:  # noqa: BLE001 - the window must stay usable: show it instead
            import traceback

            from ..core.errors import WaterwayError

            line = exc.one_line() if isinstance(exc, WaterwayError) else f"{type(exc).__name__}: {exc}"
            self.progress.idle(self.tr("{0}: failed").format(name))
            self.log(traceback.format_exc())
            self.error(self.tr("{0} could not be shown: {1}").format(name, line))
            self.finished.emit(name, False)
            return
        self.finished.emit(name, True)

    def _failed(self, name: str, line: str, details: str) -> None:
        self._release_worker()
        self.progress.idle(self.tr("{0}: failed").format(name))
        self.log(details)
        self.error(line)
        self.finished.emit(name, False)

    def _cancelled(self, name: str) -> None:
        self._release_worker()
        self.progress.idle(self.tr("{0}: cancelled").format(name))
        self.log(f"cancelled: {name}")
        self.finished.emit(name, False)
