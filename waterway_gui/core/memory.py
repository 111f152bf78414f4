"""Memory of the process tree: what a run uses (resident size of this process and every worker
and GDAL child it started, sampled from Linux ``/proc``), what the machine has free, and the
budget a run keeps to, from which steps choose their worker count and block sizes.

A laptop has 8 GB, shared with a browser and QGIS: a run is given a budget for its whole
process tree (``RunConfig.memory_mb``, default 1.5 GB) and each step sizes itself to fit it,
slower with fewer workers rather than killed."""

from __future__ import annotations

import os
import sys
import threading
from collections.abc import Callable
from dataclasses import dataclass

DEFAULT_BUDGET_MB = 1500
# Resident size of one worker process once it has imported numpy, OpenCV, rasterio and the
# core (measured: 160-190 MB on Linux, Python 3.11) plus the working set of one task at the
# sizes the steps choose under a budget (a frame of 20 MP and its warp, a 4 Mpx row block).
WORKER_BASE_MB = 190
_PAGE_KB = os.sysconf("SC_PAGE_SIZE") // 1024 if hasattr(os, "sysconf") else 4
_TICK_S = 1.0 / os.sysconf("SC_CLK_TCK") if hasattr(os, "sysconf") else 0.01


def _stat_all(cpu: bool = False) -> dict[int, tuple[int, float]]:
    """pid -> (parent pid, resident kB) of every process, from one read of ``/proc/PID/stat``
    each (fields 4 and 24), with plain ``os`` calls: the sampler runs beside the code it
    measures, in its process, so it must cost little. ``cpu``: (parent pid, user + system CPU
    seconds of the process and of its children it has waited for) instead (fields 14 to 17)."""
    out: dict[int, tuple[int, float]] = {}
    try:
        names = os.listdir("/proc")
    except OSError:
        return out
    for name in names:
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
    """Resident size of ``root`` (default: this process) and its descendants, MB (0 where
    ``/proc`` is not there: the figure is then not recorded)."""
    return _tree_sum(_stat_all(), root) / 1024.0


def tree_cpu_s(root: int | None = None) -> float:
    """CPU seconds (user + system) used so far by ``root`` (default: this process), its live
    descendants and the children they have waited for."""
    return _tree_sum(_stat_all(cpu=True), root)


def available_mb() -> float:
    """Memory the machine can give without swapping (``MemAvailable``), MB; infinite where
    unknown."""
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) / 1024.0
    except OSError:
        pass
    return float("inf")


class PeakSampler:
    """``with PeakSampler(measure) as p: ...`` then ``p.peak``: the largest value ``measure()``
    returned, sampled every ``interval_s`` by a thread while the block ran (and at its ends)."""

    def __init__(self, measure: Callable[[], float] = tree_rss_mb, interval_s: float = 0.25) -> None:
        self.measure = measure
        self.interval = interval_s
        self.peak = 0.0
        self.base = 0.0
        self._stop = threading.Event()

    def _run(self) -> None:
        while not self._stop.is_set():
            self.peak = max(self.peak, self.measure())
            self._stop.wait(self.interval)

    def __enter__(self) -> PeakSampler:
        self.base = self.measure()
        self.peak = self.base
        self._thread = threading.Thread(target=self._run, daemon=True, name="peak-rss")
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join()
        self.peak = max(self.peak, self.measure())


@dataclass(frozen=True)
class Budget:
    """The memory a run's process tree may use, MB, and what it leaves for workers."""

    memory_mb: float = DEFAULT_BUDGET_MB

    def usable_mb(self) -> float:
        """The budget, or what the machine has free if that is less (less 10 % for others)."""
        return min(float(self.memory_mb), 0.9 * available_mb())

    def workers(self, wanted: int, task_mb: float, main_mb: float | None = None, grows_mb: float = 0.0) -> int:
        """How many worker processes fit: ``wanted`` (one per core) at most, each costing
        ``WORKER_BASE_MB`` + ``task_mb``, beside this process's resident size (``main_mb``,
        measured now by default) and what the step adds to it besides its workers while they run
        (``grows_mb``: its own working set, children other than the workers; detect's main
        process went from 230-320 MB at its start to 550-1080 MB). At least one: a step then runs
        in this process alone, slower but within the budget."""
        main = (tree_rss_mb() if main_mb is None else main_mb) + max(float(grows_mb), 0.0)
        room = self.usable_mb() - main
        fit = int(room // (WORKER_BASE_MB + max(task_mb, 0.0)))
        return max(1, min(int(wanted), fit))

    def describe(self, step: str, workers: int, wanted: int, detail: str = "") -> str:
        """The log line that says what a step chose under the budget."""
        fewer = f" (of {wanted}: the budget leaves room for {workers})" if workers < wanted else ""
        extra = f", {detail}" if detail else ""
        return f"{step}: memory budget {self.memory_mb:.0f} MB, {workers} worker(s){fewer}{extra}"


def release_heap() -> None:
    """Collect cyclic garbage and give the C heap's free memory back to the system: glibc keeps
    freed blocks of up to 32 MB for reuse (its mmap threshold grows with each large array
    freed), so a step's peak stayed resident into the next step (the demo's refine left 660 MB
    of which 410 MB were free heap). Nothing more to do elsewhere."""
    import gc

    gc.collect()
    if not sys.platform.startswith("linux"):
        return
    import ctypes

    try:
        ctypes.CDLL("libc.so.6").malloc_trim(0)
    except (OSError, AttributeError):
        pass


HEAP_ARENAS = 2


def bound_heap(arenas: int = HEAP_ARENAS) -> None:
    """At most ``arenas`` glibc heap arenas in this process and (by the environment) in every
    process it starts: each thread that allocates (OpenCV's, the BLAS's) otherwise gets an
    arena of its own, up to eight per core, and the freed memory stays in them. Measured on the
    demo's refinement: 752 MB peak resident with the default, 510 MB with two arenas, the same
    CPU time (20.5 against 20.7 s user). Called first thing by the CLI and the GUI."""
    os.environ.setdefault("MALLOC_ARENA_MAX", str(arenas))
    if not sys.platform.startswith("linux"):
        return
    import ctypes

    try:
        ctypes.CDLL("libc.so.6").mallopt(-8, int(arenas))   # M_ARENA_MAX
    except (OSError, AttributeError):
        pass


def supported() -> bool:
    """True where the process tree's memory can be measured (Linux ``/proc``)."""
    return sys.platform.startswith("linux") and os.path.isdir("/proc/self")
