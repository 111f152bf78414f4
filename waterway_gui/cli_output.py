"""Terminal output of ``waterway-inspect``: one-line messages (``say``), the progress bar on a
terminal or time-stamped progress lines elsewhere, and the logging set-up of ``-q`` / ``-v``.

Kept apart from the argument checks (``cli_args``, ``cli_checks``), which print through it; it
imports no other CLI module.
"""

from __future__ import annotations

import math
import sys
import time

from .core.progress import Progress

_bar_open = False


def say(line: str) -> None:
    """Write one line on stderr (after ending a progress bar that is still open)."""
    global _bar_open
    if _bar_open:
        sys.stderr.write("\n")
        _bar_open = False
    text = " ".join(part.strip() for part in str(line).splitlines() if part.strip())
    print(text if len(text) <= 2000 else text[:2000] + " ...", file=sys.stderr, flush=True)


def _eta(seconds: float | None) -> str:
    if seconds is None or not math.isfinite(seconds):
        return ""
    m, s = divmod(int(round(seconds)), 60)
    return f"ETA {m // 60:d}:{m % 60:02d}:{s:02d}" if m >= 60 else f"ETA {m:d}:{s:02d}"


class ProgressPrinter:
    """Progress on stderr: a bar with the step's ETA on a terminal; elsewhere (a log file, CI,
    nohup) plain time-stamped lines, at most every ``interval_s`` and when a step ends, for the
    steps that last more than ``quiet_start_s``; nothing when quiet."""

    def __init__(self, quiet: bool = False, interval_s: float = 10.0, tty: bool | None = None,
                 quiet_start_s: float = 1.0) -> None:
        self.quiet = quiet
        self.interval_s = interval_s
        self.quiet_start_s = quiet_start_s
        self.tty = tty
        # Step -> (when it began, its last fraction). A step reported again later at a fraction
        # no lower (the DOM step finishing its first DOM's copy after the second DOM) keeps its
        # start; one that falls back (begun anew: a campaign's next reach) starts again.
        self._steps: dict[str, tuple[float, float]] = {}
        self._last_line = 0.0

    @staticmethod
    def _eta_s(now: float, t0: float, fraction: float) -> float | None:
        elapsed = now - t0
        return elapsed * (1 - fraction) / fraction if fraction > 0.02 and elapsed > 1.0 else None

    def __call__(self, step: str, fraction: float, message: str) -> None:
        global _bar_open
        if self.quiet:
            return
        now = time.monotonic()
        t0, last = self._steps.get(step, (now, -1.0))
        if fraction < last:
            t0 = now
        self._steps[step] = (t0, fraction)
        eta = _eta(self._eta_s(now, t0, fraction)) if fraction < 1.0 else ""
        tty = sys.stderr.isatty() if self.tty is None else self.tty
        if tty:
            bar = "#" * int(30 * fraction)
            sys.stderr.write(f"\r{step[:14]:<14} [{bar:<30}] {100 * fraction:5.1f}% {eta:<12} {message[:34]:<34}")
            if fraction >= 1.0:
                sys.stderr.write("\n")
            _bar_open = fraction < 1.0
            sys.stderr.flush()
        elif now - t0 >= self.quiet_start_s and (
                fraction >= 1.0 or now - self._last_line >= self.interval_s):
            # A step shorter than quiet_start_s prints nothing: a log shows the work that takes time.
            self._last_line = now
            stamp = time.strftime("%H:%M:%S")
            where = f"{step}: " if step else ""
            print(f"{stamp} {where}{100 * fraction:3.0f}% {message}" + (f" ({eta})" if eta else ""),
                  file=sys.stderr, flush=True)


PRINTER = ProgressPrinter()


def configure_output(quiet: bool = False, verbose: int = 0) -> None:
    """-q: no progress and no information lines (warnings and errors still); -v: the core's
    information (steps reused, finished); -vv: debugging detail."""
    import logging

    PRINTER.quiet = quiet
    level = logging.WARNING if quiet else (logging.DEBUG if verbose > 1 else logging.INFO)
    root = logging.getLogger("waterway_gui")
    root.setLevel(level)
    if not any(getattr(h, "waterway_cli", False) for h in root.handlers):
        handler = logging.StreamHandler(_SayStream())
        handler.setFormatter(logging.Formatter("%(message)s"))
        handler.waterway_cli = True
        root.addHandler(handler)
        root.propagate = False


class _SayStream:
    """A stream for logging that writes through :func:`say` (a progress bar is ended first)."""

    def write(self, text: str) -> None:
        if text.strip():
            say(text)

    def flush(self) -> None:
        return None


def _progress() -> Progress:
    return Progress(PRINTER)
