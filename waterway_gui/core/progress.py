"""Progress reporting and cancellation shared by every long step of the core.

A step receives a :class:`Progress` object: it reports ``(fraction, message)`` through a plain
callback and checks a :class:`CancelToken` between units of work. The GUI turns the callback
into queued Qt signals; the CLI prints a terminal bar. The core knows nothing of either.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field

from .errors import Cancelled

ProgressCallback = Callable[[str, float, str], None]
"""``callback(step, fraction 0..1, message)``."""


class CancelToken:
    """A thread-safe flag that a running step checks between units of work."""

    def __init__(self) -> None:
        self._event = threading.Event()

    def cancel(self) -> None:
        """Ask the running step to stop at its next check."""
        self._event.set()

    @property
    def cancelled(self) -> bool:
        """True once :meth:`cancel` was called."""
        return self._event.is_set()

    def check(self) -> None:
        """Raise :class:`Cancelled` if cancellation was requested."""
        if self._event.is_set():
            raise Cancelled()


def _ignore(step: str, fraction: float, message: str) -> None:
    return None


@dataclass
class Progress:
    """Progress of one step, throttled so a fast loop does not flood the receiver."""

    callback: ProgressCallback = _ignore
    token: CancelToken = field(default_factory=CancelToken)
    step: str = ""
    min_interval_s: float = 0.05
    _last: float = 0.0

    def for_step(self, step: str) -> Progress:
        """A view of this progress for a named sub-step, sharing callback and token."""
        return Progress(self.callback, self.token, step, self.min_interval_s)

    def update(self, fraction: float, message: str = "", force: bool = False) -> None:
        """Report progress (0..1) and check for cancellation."""
        self.token.check()
        now = time.monotonic()
        if force or fraction >= 1.0 or now - self._last >= self.min_interval_s:
            self._last = now
            self.callback(self.step, max(0.0, min(1.0, fraction)), message)

    def check(self) -> None:
        """Raise :class:`Cancelled` if cancellation was requested."""
        self.token.check()
