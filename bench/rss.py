"""Peak resident memory of this process and all its descendants (worker processes, GDAL
children), sampled from Linux /proc every 0.25 s by a thread."""

from __future__ import annotations

import os
import threading
from collections.abc import Callable

_PAGE_KB = os.sysconf("SC_PAGE_SIZE") // 1024


_TICK_S = 1.0 / os.sysconf("SC_CLK_TCK")


def _stat_all(cpu: bool = False) -> dict[int, tuple[int, float]]:
    """pid -> (parent pid, resident kB) of every process, from one read of ``/proc/PID/stat``
    each (fields 4 and 24), with plain ``os`` calls: the sampler runs beside the code it
    measures, in its process, so it must cost little (5.6 ms a sample through pathlib and
    ``status``, 11 % of a core at 50 ms). ``cpu``: (parent pid, user + system CPU seconds of
    the process and of its children it has waited for) instead (fields 14 to 17)."""
    out: dict[int, tuple[int, float]] = {}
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
            if cpu:
                out[int(name)] = (int(fields[1]), sum(int(f) for f in fields[11:15]) * _TICK_S)
            else:
                out[int(name)] = (int(fields[1]), int(fields[21]) * _PAGE_KB)
        except (OSError, IndexError, ValueError):
            continue
    return out


def _tree_sum(procs: dict[int, tuple[int, float]], root: int | None) -> float:
    """The sum of ``procs``' values over ``root`` (default: this process) and its descendants."""
    kids: dict[int, list[int]] = {}
    for pid, (ppid, _) in procs.items():
        kids.setdefault(ppid, []).append(pid)
    total, todo = 0.0, [root or os.getpid()]
    while todo:
        pid = todo.pop()
        total += procs.get(pid, (0, 0))[1]
        todo += kids.get(pid, [])
    return total


def tree_rss_mb(root: int | None = None) -> float:
    """RSS of ``root`` (default: this process) and its descendants, MB."""
    return _tree_sum(_stat_all(), root) / 1024.0


def tree_cpu_s(root: int | None = None) -> float:
    """CPU seconds (user + system) used so far by ``root`` (default: this process), its live
    descendants and the children they have waited for: a difference of two calls is the CPU a
    step took on every core, worker processes and GDAL's children included."""
    return _tree_sum(_stat_all(cpu=True), root)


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
    """``with PeakRss() as p: ...`` then ``p.mb`` (peak of the tree) and ``p.base_mb`` (before).
    Every 0.25 s: a sample reads every /proc/PID/stat, 4.2 ms with 77 processes in a slow hour,
    which at 50 ms took 8 % of a core from the step it measured (and not from the floors the
    benches measure after it, outside the sampler)."""

    def __init__(self, interval_s: float = 0.25) -> None:
        super().__init__(tree_rss_mb, interval_s)

    @property
    def mb(self) -> float:
        return self.peak

    @property
    def base_mb(self) -> float:
        return self.base
