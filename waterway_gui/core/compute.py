"""Where the per-frame and per-tile tasks of a step run: the executor seam.

A step hands :func:`run_tasks` a module-level function, the context every task shares (poses,
camera, grid...) and the list of task items; the results come back in item order, with a bounded
number in flight (memory stays a few tasks' worth) and the run's cancellation polled every 0.2 s.
Three places can run them:

- ``Compute()`` (default): local worker processes, one per core. The shared context is sent to
  each worker once, when it starts; a worker that dies fails the step with a clear error and
  leaves no half-written output (every output is written to a temporary name first).
- ``Compute(workers=1)``: in this process, one task after another (small jobs, tests, debugging).
- ``Compute(scheduler="tcp://host:8786")``: a Dask distributed cluster. The context is scattered
  to every worker once; a worker lost mid-run has its tasks recomputed by the others. The
  workers must see the survey images and the run folder under the same paths (a shared drive).

A task function is called as ``fn(context, item)`` and must be importable by name (a worker
process or a cluster worker imports it), as must everything in the context.
"""

from __future__ import annotations

import itertools
import logging
import multiprocessing
import os
import pickle
import sys
import threading
import time
from collections import deque
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any

from .errors import WaterwayError
from .memory import Budget, tree_rss_mb
from .memory import release_heap as _release_heap
from .progress import Progress

POLL_S = 0.2
# How long the pool's manager is given to fail the tasks of a dead worker before the seam does.
DEATH_GRACE_S = 0.5
CONNECT_TIMEOUT_S = 10
# Below this much work (output pixels) the default runs tasks in this process: starting worker
# processes (about 2 s each, mostly imports) would cost more than they save.
INLINE_MAX_PX = 25_000_000
# The working set of one task in a worker when a pass does not say (a frame of 5 MP and its warp).
TASK_MB = 150

_CONTEXT: dict[int, Any] = {}
log = logging.getLogger(__name__)


class ComputeError(WaterwayError):
    """A worker process or the cluster failed (not the data)."""


def default_workers() -> int:
    """Worker processes by default: one per core this process may use."""
    try:
        return max(len(os.sched_getaffinity(0)), 1)
    except AttributeError:
        return max(os.cpu_count() or 1, 1)


@dataclass(frozen=True)
class Compute:
    """Where tasks run: ``scheduler`` a Dask scheduler address (``tcp://host:8786``), else
    ``workers`` local processes (None: one per core, as many as ``memory_mb``, the budget of the
    whole process tree, leaves room for; 1: in this process)."""

    scheduler: str | None = None
    workers: int | None = None
    memory_mb: float | None = None

    def __post_init__(self) -> None:
        if self.workers is not None and int(self.workers) < 1:
            raise ComputeError(f"the number of workers must be at least 1, not {self.workers}")
        if self.scheduler is not None and not str(self.scheduler).strip():
            raise ComputeError("the Dask scheduler address is empty")

    @property
    def local_workers(self) -> int:
        """Local worker processes this compute uses at most (without a scheduler)."""
        return int(self.workers) if self.workers else default_workers()

    def workers_for(self, task_mb: float = TASK_MB, grows_mb: float = 0.0) -> int:
        """The local worker processes a pass starts: the explicit count, else one per core as
        far as the memory budget leaves room for workers of tasks of ``task_mb`` beside what the
        process tree holds now and what the step adds to this process (``grows_mb``, see
        :meth:`.memory.Budget.workers`; no budget: one per core)."""
        if self.workers or self.memory_mb is None:
            return self.local_workers
        return Budget(self.memory_mb).workers(default_workers(), task_mb, grows_mb=grows_mb)

    def describe(self) -> str:
        """Where the tasks run, for a log line."""
        if self.scheduler:
            return f"Dask cluster at {self.scheduler}"
        n = self.local_workers
        return "this process" if n == 1 else f"{n} local worker processes"


GDAL_CACHE_MB = 128
# A worker's own: it reads each window once or twice. Measured on the 5 MP bench pair's detect
# (185 Mpx): the process tree's peak 2191 MB with 256 MB in every process, 1338 MB with 64 MB,
# 18.0-17.9 s against 18.5-21.7 s (the same hour, alternating).
WORKER_GDAL_CACHE_MB = 64
# Set in the environment when the entry point chose GDAL's cache (the user did not): a worker
# then takes its own, smaller one.
_OWN_CACHE_ENV = "WATERWAY_GDAL_CACHE_CHOSEN"


# GDAL's block cache of a step's own rasterio.Env (the mosaic's and detect's writes, overview
# builds): 256 MB took the detect bench's peak RSS from 1868 to 1962 MB for no measurable speed.
STEP_CACHE_MB = 64


def cache_env(mb: int = STEP_CACHE_MB) -> dict[str, int]:
    """``rasterio.Env`` options for a GDAL block cache of ``mb`` megabytes. rasterio hands an
    integer ``GDAL_CACHEMAX`` to ``GDALSetCacheMax64``, which counts bytes (the environment
    variable and GDAL's config option count megabytes below 100000): ``GDAL_CACHEMAX=256`` in an
    Env left a 256-byte cache, every block decoded again for each read that touched it."""
    return {"GDAL_CACHEMAX": int(mb) * 1024 * 1024}


def bound_gdal_cache(mb: int = GDAL_CACHE_MB) -> None:
    """Cap GDAL's block cache for this process (and the workers it spawns) unless the user set
    ``GDAL_CACHEMAX``: GDAL's default, 5 % of the machine's memory, is taken by every process and
    a run reads each block once or twice (measured: detect's peak 890 → 745 MB on a 128 Mpx
    pair). GDAL reads the setting when its cache is first used, so the entry points call this
    first thing."""
    if "GDAL_CACHEMAX" not in os.environ:
        os.environ["GDAL_CACHEMAX"] = str(int(mb))
        os.environ[_OWN_CACHE_ENV] = "1"


_single_threaded = False


def single_threaded() -> None:
    """Make this worker process use one thread in OpenCV and BLAS: the workers are the
    parallelism, and each library's own pool on top of them makes every one of them several
    times slower (measured: 5x on the mosaic's warping with 2 workers on 2 cores)."""
    global _single_threaded
    if _single_threaded:
        return
    import cv2
    from threadpoolctl import threadpool_limits

    cv2.setNumThreads(1)
    threadpool_limits(1)
    # GDAL's block cache defaults to 5 % of the machine's memory in every process; a worker
    # reads each window once, so a small cache keeps N workers' memory bounded (one the user
    # set is kept).
    if os.environ.get(_OWN_CACHE_ENV) or "GDAL_CACHEMAX" not in os.environ:
        os.environ["GDAL_CACHEMAX"] = str(WORKER_GDAL_CACHE_MB)
    _single_threaded = True


# prctl(2) option: the signal the kernel sends this process when its parent (thread) ends.
PR_SET_PDEATHSIG = 1
# What a child is told its parent's process id is (a child of a frozen executable or of
# ``subprocess`` checks it after asking for the signal: the parent may be gone already).
PARENT_PID_ENV = "WATERWAY_PARENT_PID"


def die_with_parent(parent_pid: int | None = None) -> bool:
    """Make this (child) process end when the process that started it ends, however it ends
    (SIGKILL included): on Linux the kernel sends SIGKILL at the parent's death
    (``PR_SET_PDEATHSIG``). ``parent_pid``: the parent it was started by; if that parent is
    already gone (it died before this call), exit now. Elsewhere nothing is done (False).

    The signal comes when the *thread* that started the child ends: the pools and the GDAL
    children are started and waited for by the thread that runs the step."""
    if not sys.platform.startswith("linux"):
        return False
    import ctypes
    import signal

    try:
        libc = ctypes.CDLL(None, use_errno=True)
        if libc.prctl(PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0) != 0:
            return False
    except (OSError, AttributeError):
        return False
    if parent_pid is not None and os.getppid() != parent_pid:
        os._exit(1)
    return True


def die_with_parent_from_env() -> None:
    """:func:`die_with_parent` for a child whose parent put its process id in
    :data:`PARENT_PID_ENV` (the GDAL children of :mod:`.ortho.overviews`)."""
    text = os.environ.pop(PARENT_PID_ENV, "")
    if text.isdigit():
        die_with_parent(int(text))


def child_env(env: dict[str, str] | None = None) -> dict[str, str]:
    """The environment of a child process that is to end with this one (:func:`die_with_parent_from_env`)."""
    return {**(os.environ if env is None else env), PARENT_PID_ENV: str(os.getpid())}


def _held_worker(parent_pid: int) -> None:
    """Initialiser of a held pool's worker: ends with its parent, one thread."""
    die_with_parent(parent_pid)
    single_threaded()


_keys = itertools.count(1)
# Worker pools kept by :func:`hold` for the passes of one step: thread -> (pool, workers).
_held: dict[int, tuple[ProcessPoolExecutor, int]] = {}


@contextmanager
def hold(compute: Compute | None, task_mb: float = TASK_MB, grows_mb: float = 0.0) -> Iterator[None]:
    """Keep one pool of local worker processes for every :func:`run_tasks` inside the block, so
    that a step of several passes (detect: shift field, difference, three region passes) starts
    its workers once, not once per pass (about 2 s each). Each task then carries its context
    pickled once by this process; a worker unpickles it once per pass. Nothing is held for a
    Dask cluster, in-process runs or when a pool is already held."""
    compute = compute or Compute()
    key = threading.get_ident()
    if compute.scheduler is not None or compute.local_workers == 1 or key in _held:
        yield
        return
    n = compute.workers_for(task_mb, grows_mb)
    _log_choice(compute, n, task_mb, grows_mb)
    if n == 1:
        yield
        return
    # No process starts until a task is submitted: holding for a job run in process costs nothing.
    pool = ProcessPoolExecutor(max_workers=n, mp_context=_mp_context(), initializer=_held_worker,
                               initargs=(os.getpid(),))
    _held[key] = (pool, n)
    try:
        yield
    finally:
        release(compute)


def release(compute: Compute | None) -> None:
    """End the pool :func:`hold` keeps for this thread now (its workers exit and give their memory
    back), for a step whose remaining work runs elsewhere; a later task inside the block runs as
    if nothing were held."""
    held = _held.pop(threading.get_ident(), None)
    if held is not None:
        held[0].shutdown(wait=True, cancel_futures=True)


def _log_choice(compute: Compute, n: int, task_mb: float, grows_mb: float = 0.0) -> None:
    """Say what the budget chose when it is fewer workers than cores."""
    if compute.memory_mb is not None and not compute.workers and n < default_workers():
        log.info("memory budget %.0f MB: %d worker process(es) instead of %d (tasks of about %.0f MB "
                 "each beside %.0f MB in use and %.0f MB the step adds to this process)", compute.memory_mb, n,
                 default_workers(), task_mb, tree_rss_mb(), grows_mb)


def _call_held(fn: Callable, key: int, blob: bytes, item: Any) -> Any:
    context = _CONTEXT.get(key)
    if context is None:
        _CONTEXT.clear()   # one pass at a time: the previous pass's context is done
        _release_heap()
        context = _CONTEXT[key] = pickle.loads(blob)
    return fn(context, item)


def _install(key: int, context: Any, parent_pid: int | None = None) -> None:
    """Worker process initialiser: ends with its parent, one thread per worker, the shared
    context once."""
    die_with_parent(parent_pid)
    single_threaded()
    _CONTEXT[key] = context


def _call_local(fn: Callable, key: int, item: Any) -> Any:
    return fn(_CONTEXT[key], item)


def _call_dask(fn: Callable, context: Any, item: Any) -> Any:
    single_threaded()
    return fn(context, item)


def _mp_context():
    # Never fork: the GUI's worker thread (Qt, GDAL's caches) would be copied mid-state.
    return multiprocessing.get_context("spawn")


_dask_clients: dict[str, Any] = {}


def _dask_client(address: str):
    """One client per scheduler address for the life of the process."""
    try:
        from distributed import Client
    except ImportError as e:
        raise ComputeError("a Dask scheduler was given but the 'distributed' package is not installed "
                           "(pip install 'waterway-gui[cluster]')") from e
    client = _dask_clients.get(address)
    if client is None or client.status in ("closed", "closing"):
        try:
            client = Client(address, timeout=f"{CONNECT_TIMEOUT_S}s", set_as_default=False)
        except OSError as e:
            raise ComputeError(f"cannot reach the Dask scheduler at {address}: {e}") from e
        _dask_clients[address] = client
    return client


def _dask_threads(address: str) -> int:
    info = _dask_client(address).scheduler_info()
    return sum(int(w.get("nthreads", 1)) for w in info.get("workers", {}).values())


def run_tasks(compute: Compute | None, fn: Callable[[Any, Any], Any], context: Any, items: Iterable[Any],
              progress: Progress | None = None, in_flight: int | None = None,
              work_px: float | None = None, task_mb: float = TASK_MB) -> Iterator[Any]:
    """``fn(context, item)`` for every item, where ``compute`` says; yields the results in item
    order. At most ``in_flight`` tasks (default 2 per worker) are submitted ahead of the one the
    caller waits for. ``work_px`` (the output pixels of the whole job): under ``INLINE_MAX_PX``
    the default compute runs the tasks here (an explicit worker count or scheduler is obeyed).
    Raises :class:`Cancelled` when the progress's token is set (pending tasks are dropped),
    :class:`ComputeError` when a worker dies (local) or the cluster fails."""
    compute = compute or Compute()
    progress = progress or Progress()
    items = list(items)
    if not items:
        return
    small = compute.workers is None and work_px is not None and work_px < INLINE_MAX_PX
    held = _held.get(threading.get_ident())
    if compute.scheduler is not None:
        yield from _run_dask(compute.scheduler, fn, context, items, progress, in_flight)
        return
    workers = 1 if compute.local_workers == 1 or len(items) == 1 or small else (
        held[1] if held is not None else compute.workers_for(task_mb))
    if held is None and workers < compute.local_workers and not small and len(items) > 1:
        _log_choice(compute, workers, task_mb)
    if workers == 1:
        for item in items:
            progress.check()
            yield fn(context, item)
        return
    yield from _run_local(workers, fn, context, items, progress, in_flight)


def _drain(submit: Callable[[Any], Future], items: list, progress: Progress, ahead: int,
           check: Callable[[], None] | None = None) -> Iterator[Future]:
    """Submit ``items`` keeping ``ahead`` futures in flight; yield them, finished, in order.
    ``check`` (e.g. a dead-worker check) is called with the cancellation every poll."""
    queue: deque[Future] = deque()
    it = iter(items)
    try:
        for item in it:
            queue.append(submit(item))
            if len(queue) >= ahead:
                break
        while queue:
            progress.check()
            head = queue[0]
            while not head.done():
                progress.check()
                if check is not None:
                    check()
                # The head only: waiting on the whole queue returned at once whenever a later
                # task was done first, and the loop spun (3 % of the detect bench's samples).
                wait((head,), timeout=POLL_S)
            queue.popleft()
            for item in it:
                queue.append(submit(item))
                break
            yield head
    finally:
        # Cancelled, failed or abandoned: what has not started is not run (a held pool lives on).
        for fut in queue:
            fut.cancel()


_DIED = ("a worker process stopped before finishing its task (killed, or out of memory); "
         "nothing was written in its place: run the step again")


class _WorkerWatch:
    """Makes a dead worker of ``pool`` fail the step. The pool's manager thread notices a death
    by the worker's sentinel, but only of the workers it knew when it began to wait (``submit``
    wakes it before starting a new worker); once on CI a killed worker's task never finished and
    the step waited for 80 minutes (the cause was not established; not reproduced in 6 runs
    here), and a death it misses after the dead worker's last task leaves the step to finish as
    if nothing happened. :meth:`check`, every poll while a task is waited for: on a dead sentinel
    it wakes the manager, which then sees the death, fails the tasks and stops the other workers
    itself; if it has not within ``DEATH_GRACE_S`` the check stops them and raises
    :class:`ComputeError`. :meth:`finish`, after the last result: a worker found dead then
    fails the step too. A worker exits only when the pool shuts down (``max_tasks_per_child`` is
    never set here), so an exit while tasks are run is a death. Sentinels are only looked at:
    nothing is reaped behind the pool's back."""

    def __init__(self, pool: ProcessPoolExecutor) -> None:
        self.pool = pool
        self.first_seen: float | None = None

    def _dead(self) -> tuple[list, set]:
        from multiprocessing.connection import wait as wait_ready

        workers = list((getattr(self.pool, "_processes", None) or {}).values())
        ready = set(wait_ready([p.sentinel for p in workers], timeout=0)) if workers else set()
        return workers, ready

    def _fail(self, workers: list, ready: set) -> None:
        for p in workers:
            if p.sentinel not in ready:
                p.terminate()
        raise ComputeError(_DIED)

    def check(self) -> None:
        workers, ready = self._dead()
        if not ready or getattr(self.pool, "_broken", False):
            return
        if self.first_seen is None:
            self.first_seen = time.monotonic()
            wakeup = getattr(self.pool, "_executor_manager_thread_wakeup", None)
            if wakeup is not None:
                wakeup.wakeup()
            return
        if time.monotonic() - self.first_seen >= DEATH_GRACE_S:
            self._fail(workers, ready)

    def finish(self) -> None:
        """No task is outstanding now: the survivors can be stopped at once."""
        workers, ready = self._dead()
        if ready:
            self._fail(workers, ready)


def _run_local(workers: int, fn, context, items, progress, in_flight) -> Iterator[Any]:
    key = next(_keys)
    held = _held.get(threading.get_ident())
    if held is not None:
        pool = held[0]
        blob = pickle.dumps(context, protocol=pickle.HIGHEST_PROTOCOL)

        def submit(item):
            return pool.submit(_call_held, fn, key, blob, item)
    else:
        pool = ProcessPoolExecutor(max_workers=min(workers, len(items)), mp_context=_mp_context(),
                                   initializer=_install, initargs=(key, context, os.getpid()))

        def submit(item):
            return pool.submit(_call_local, fn, key, item)
    ok = False
    try:
        watch = _WorkerWatch(pool)
        for fut in _drain(submit, items, progress, in_flight or 2 * workers, watch.check):
            yield fut.result()
        watch.finish()
        ok = True
    except BrokenProcessPool as e:
        raise ComputeError(_DIED) from e
    finally:
        # Cancelled or failed: drop what has not started; the running tasks finish on their own.
        # A held pool is its holder's to shut down (a broken one stays broken until then).
        if held is None:
            pool.shutdown(wait=ok, cancel_futures=True)


def _run_dask(address: str, fn, context, items, progress, in_flight) -> Iterator[Any]:
    client = _dask_client(address)
    shared = client.scatter(context, broadcast=True, hash=False)
    pool = client.get_executor(pure=False)
    try:
        ahead = in_flight or 2 * max(_dask_threads(address), 1)
        for fut in _drain(lambda item: pool.submit(_call_dask, fn, shared, item), items, progress, ahead):
            try:
                result = fut.result()
            except WaterwayError:
                raise
            except Exception as e:
                raise ComputeError(f"a task failed on the Dask cluster at {address}: {e}") from e
            yield result
    finally:
        pool.shutdown(wait=False)
        client.cancel([shared])
