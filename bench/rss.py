"""Peak resident memory of this process and all its descendants (worker processes, GDAL
children), sampled from Linux /proc every 50 ms by a thread."""

from __future__ import annotations

import os
import threading
from collections.abc import Callable

_PAGE_KB = os.sysconf("SC_PAGE_SIZE") // 1024


def _stat_all() -> dict[int, tuple[int, int]]:
    """pid -> (parent pid, resident kB) of every process, from one read of ``/proc/PID/stat``
    each (fields 4 and 24), with plain ``os`` calls: the sampler runs beside the code it
    measures, in its process, so it must cost little (5.6 ms a sample through pathlib and
    ``status``, 11 % of a core at 50 ms)."""
    out: dict[int, tuple[int, int]] = {}
    for name in os.listdir("/proc"):
        if not name.isdigit():
            continue
        try:
            fd = os.open(f"/proc/{name}/stat", os.O_RDONLY)
            try:
                raw = os.read(fd, 1024)
            finally:
                os.close(fd)
            fields = raw.rsplit(b")", 1)[1].split()
            out[int(name)] = (int(fields[1]), int(fields[21]) * _PAGE_KB)
        except (OSError, IndexError, ValueError):
            continue
    return out


def tree_rss_mb(root: int | None = None) -> float:
    """RSS of ``root`` (default: this process) and its descendants, MB."""
    root = root or os.getpid()
    procs = _stat_all()
    kids: dict[int, list[int]] = {}
    for pid, (ppid, _) in procs.items():
        kids.setdefault(ppid, []).append(pid)
    total, todo = 0, [root]
    while todo:
        pid = todo.pop()
        total += procs.get(pid, (0, 0))[1]
        todo += kids.get(pid, [])
    return total / 1024.0


class PeakSampler:
    """``with PeakSampler(measure) as p: ...`` then ``p.peak``: the largest value ``measure()``
    returned, sampled every ``interval_s`` by a thread while the block ran (and at its ends)."""

    def __init__(self, measure: Callable[[], float], interval_s: float = 0.05) -> None:
        self.measure = measure
        self.interval = interval_s
        self.peak = 0.0
        self.base = 0.0
        self._stop = threading.Event()

    def _run(self) -> None:
        while not self._stop.is_set():
            self.peak = max(self.peak, self.measure())
            self._stop.wait(self.interval)

    def __enter__(self):
        self.base = self.measure()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self._stop.set()
        self._thread.join()
        self.peak = max(self.peak, self.measure())


class PeakRss(PeakSampler):
    """``with PeakRss() as p: ...`` then ``p.mb`` (peak of the tree) and ``p.base_mb`` (before)."""

    def __init__(self, interval_s: float = 0.05) -> None:
        super().__init__(tree_rss_mb, interval_s)

    @property
    def mb(self) -> float:
        return self.peak

    @property
    def base_mb(self) -> float:
        return self.base
