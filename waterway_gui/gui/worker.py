"""Background worker: runs one core task in a QThread with the core's progress callback and
cancellation token; queued signals carry progress, the result or a one-line error to the GUI."""

from __future__ import annotations

import logging
import traceback
from collections.abc import Callable
from typing import Any

from PySide6.QtCore import QObject, QThread, Signal

from ..core.errors import Cancelled, WaterwayError, naming
from ..core.progress import CancelToken, Progress


class Worker(QThread):
    """Run ``task(progress)`` off the GUI thread; emits exactly one of finished/failed/cancelled."""

    progressed = Signal(str, float, str)
    finished_ok = Signal(object)
    failed = Signal(str, str)
    cancelled = Signal()

    def __init__(self, name: str, task: Callable[[Progress], Any], parent=None) -> None:
        super().__init__(parent)
        self.name = name
        self.task = task
        self.token = CancelToken()

    def cancel(self) -> None:
        """Ask the task to stop at its next progress check."""
        self.token.cancel()

    def run(self) -> None:  # noqa: D401 - Qt override
        progress = Progress(self.progressed.emit, self.token, self.name, min_interval_s=0.1)
        try:
            with naming(None):   # GDAL's "Read failed" as the reason it chained, naming the file
                result = self.task(progress)
        except Cancelled:
            self.cancelled.emit()
        except WaterwayError as exc:
            self.failed.emit(exc.one_line(), traceback.format_exc())
        except Exception as exc:  # the GUI must never crash on a task's bug: show it instead
            self.failed.emit(f"{type(exc).__name__}: {exc}", traceback.format_exc())
        else:
            if self.token.cancelled:
                self.cancelled.emit()
            else:
                self.finished_ok.emit(result)


class LogForwarder(QObject):
    """The core's log records (steps reused or finished), from whichever thread, as a queued
    signal of one line each, for the Log pane."""

    line = Signal(str)

    def __init__(self, parent=None) -> None:
        super().__init__(parent)
        self.handler = logging.Handler(logging.INFO)
        self.handler.emit = self._emit
        self.logger = logging.getLogger("waterway_gui")

    def _emit(self, record: logging.LogRecord) -> None:
        try:
            self.line.emit(record.getMessage())
        except RuntimeError:   # the window was deleted without closing: stop forwarding
            self.detach()

    def attach(self) -> None:
        """Start forwarding (the core logs at INFO and above)."""
        if self.logger.level in (logging.NOTSET,) or self.logger.level > logging.INFO:
            self.logger.setLevel(logging.INFO)
        self.logger.addHandler(self.handler)

    def detach(self) -> None:
        """Stop forwarding (the window is closing)."""
        self.logger.removeHandler(self.handler)
