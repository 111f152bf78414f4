"""The executor seam: local worker processes, in-process, and a Dask cluster give the same DOM
and the same change mask; a worker that dies mid-run fails the step without leaving a half
written output (and the rerun completes); a lost Dask worker's tasks are recomputed by the
others; Cancel stops a run within a second."""

from __future__ import annotations

import os
import shutil
import signal
import threading
import time
from pathlib import Path

import numpy as np
import pytest
import rasterio

from waterway_gui.core.actions import detect
from waterway_gui.core.compute import Compute, ComputeError, hold, release, run_tasks
from waterway_gui.core.errors import Cancelled
from waterway_gui.core.georef.blocks import make_ground
from waterway_gui.core.ortho.mosaic import MosaicOptions, survey_mosaic
from waterway_gui.core.pipeline import RunConfig, run_pipeline
from waterway_gui.core.progress import CancelToken, Progress
from waterway_gui.core.runfolder import RunFolder
from waterway_gui.core.survey.reader import read_survey

SMALL_BLOCKS = MosaicOptions(block_tiles=1)   # one 512 px tile per task: many tasks from a small survey


def square(context: int, item: int) -> tuple[int, int]:
    """A task: the item, its square plus the context, and the worker's process id."""
    return item * item + context, os.getpid()


def slow(context: float, item: int) -> int:
    time.sleep(context)
    return item


def die_on_three(context: None, item: int) -> int:
    if item == 3:
        os.kill(os.getpid(), signal.SIGKILL)
    time.sleep(0.05)
    return item


def nap(context: float, item: int) -> int:
    time.sleep(context)
    return os.getpid()


def _read(path: Path) -> tuple[np.ndarray, np.ndarray]:
    with rasterio.open(path) as ds:
        return ds.read(), ds.read_masks(1)


@pytest.fixture(scope="module")
def cluster():
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                                  silence_logs=40) as c:
        yield c


def test_results_come_back_in_order_from_worker_processes():
    out = list(run_tasks(Compute(workers=2), square, 10, range(40)))
    assert [v for v, _ in out] == [i * i + 10 for i in range(40)]
    pids = {p for _, p in out}
    assert os.getpid() not in pids and 1 <= len(pids) <= 2
    inline = list(run_tasks(Compute(workers=1), square, 10, range(5)))
    assert [p for _, p in inline] == [os.getpid()] * 5


def test_small_jobs_stay_in_process_unless_workers_are_asked_for():
    small = list(run_tasks(Compute(), square, 0, range(6), work_px=1e6))
    assert {p for _, p in small} == {os.getpid()}
    asked = list(run_tasks(Compute(workers=2), square, 0, range(6), work_px=1e6))
    assert os.getpid() not in {p for _, p in asked}


def test_a_worker_that_dies_fails_the_tasks_with_a_clear_error():
    with pytest.raises(ComputeError, match="worker process stopped"):
        list(run_tasks(Compute(workers=2), die_on_three, None, range(8)))


def test_a_worker_death_the_pool_misses_still_fails_the_tasks(monkeypatch):
    """CPython's pool notices a dead worker through the sentinels its manager thread waits on; a
    death it misses leaves that worker's task unfinished for ever (a CI run once hung in a step
    waiting so). Here the manager is made blind to deaths: the seam's own check must still
    fail the tasks with the clear error, within two seconds, and stop the other worker."""
    import concurrent.futures.process as cfp
    import multiprocessing
    from multiprocessing.connection import wait as wait_ready

    from waterway_gui.core.compute import DEATH_GRACE_S

    blind = [True]
    original = cfp._ExecutorManagerThread.wait_result_broken_or_wakeup

    def blind_wait(self):
        while blind:
            if wait_ready([self.result_queue._reader, self.thread_wakeup._reader], timeout=0.05):
                return original(self)      # a result or a wakeup: never reported as broken
        return original(self)

    monkeypatch.setattr(cfp._ExecutorManagerThread, "wait_result_broken_or_wakeup", blind_wait)
    token = CancelToken()
    guard = threading.Timer(10.0, token.cancel)     # without the check: Cancelled, not a hang
    before = set(multiprocessing.active_children())
    workers, when = [], {}
    try:
        with pytest.raises(ComputeError, match="worker process stopped"):
            for pid in run_tasks(Compute(workers=2), nap, 0.3, range(12), Progress(token=token)):
                if not workers:
                    workers = [p for p in multiprocessing.active_children() if p not in before]
                    os.kill(pid, signal.SIGKILL)
                    when["kill"] = time.perf_counter()
                    guard.start()
        # About 1 s normally; the 10 s guard turns a missed death into Cancelled, not this.
        assert time.perf_counter() - when["kill"] < DEATH_GRACE_S + 4.0
    finally:
        guard.cancel()
        blind.clear()
    assert len(workers) == 2
    deadline = time.perf_counter() + 5.0
    while any(p.is_alive() for p in workers) and time.perf_counter() < deadline:
        time.sleep(0.05)
    assert not any(p.is_alive() for p in workers), "the other worker was stopped"


def test_cancel_stops_worker_tasks_within_a_second():
    token = CancelToken()
    got, when = [], {}
    with pytest.raises(Cancelled):
        for v in run_tasks(Compute(workers=2), slow, 0.3, range(100), Progress(token=token)):
            got.append(v)
            if len(got) == 3:
                when["cancel"] = time.perf_counter()
                token.cancel()
    assert time.perf_counter() - when["cancel"] < 1.0
    assert len(got) == 3


def test_a_held_pool_serves_every_pass_with_its_own_context_and_still_cancels():
    compute = Compute(workers=2)
    with hold(compute):
        first = list(run_tasks(compute, square, 10, range(8)))
        second = list(run_tasks(compute, square, 1000, range(8)))   # a new context for the next pass
        token = CancelToken()
        got, when = [], {}
        with pytest.raises(Cancelled):
            for v in run_tasks(compute, slow, 0.3, range(100), Progress(token=token)):
                got.append(v)
                if len(got) == 2:
                    when["cancel"] = time.perf_counter()
                    token.cancel()
        assert time.perf_counter() - when["cancel"] < 1.0
        after_cancel = list(run_tasks(compute, square, 7, range(4)))   # the pool lives on
        release(compute)                                              # ended early: its workers exit
        after_release = {pid for _, pid in run_tasks(compute, square, 0, range(4))}
    assert [v for v, _ in first] == [k * k + 10 for k in range(8)]
    assert [v for v, _ in second] == [k * k + 1000 for k in range(8)]
    assert [v for v, _ in after_cancel] == [k * k + 7 for k in range(4)]
    pids = {pid for _, pid in first + second + after_cancel}
    assert len(pids) <= 2 and os.getpid() not in pids       # the same two workers throughout
    assert not after_release & pids
    for pid in pids:
        with pytest.raises(ProcessLookupError):
            os.kill(pid, 0)
    outside = {pid for _, pid in run_tasks(compute, square, 0, range(8))}
    assert not outside & pids                                # released: a new pool without the hold


def test_bad_compute_settings_are_refused():
    with pytest.raises(ComputeError, match="at least 1"):
        Compute(workers=0)
    with pytest.raises(ComputeError, match="empty"):
        Compute(scheduler=" ")


def test_unreachable_scheduler_is_a_clear_error(monkeypatch):
    pytest.importorskip("distributed")
    monkeypatch.setattr("waterway_gui.core.compute.CONNECT_TIMEOUT_S", 1)
    with pytest.raises(ComputeError, match="cannot reach the Dask scheduler"):
        list(run_tasks(Compute(scheduler="tcp://127.0.0.1:9"), square, 0, range(3)))


def _dom(survey_dir: Path, out: Path, compute: Compute) -> Path:
    s = read_survey(survey_dir)
    poses = s.poses()
    res = survey_mosaic(s, poses, make_ground(s), out, SMALL_BLOCKS, compute=compute)
    assert len(res.frames_used) == len(s.exposures)
    return out


def test_dask_cluster_gives_the_same_dom_and_change_mask(sim_small, pair_run, cluster, tmp_path):
    where = {"inline": Compute(workers=1), "local": Compute(workers=2),
             "dask": Compute(scheduler=cluster.scheduler_address)}
    doms = {k: _read(_dom(sim_small / "before", tmp_path / f"dom_{k}.tif", c)) for k, c in where.items()}
    with rasterio.open(tmp_path / "dom_inline.tif") as ds:
        assert ds.width * ds.height > 6 * 512 * 512, "the DOM must span several blocks"
    for k in ("local", "dask"):
        assert np.array_equal(doms[k][0], doms["inline"][0]), k
        assert np.array_equal(doms[k][1], doms["inline"][1]), k
    run = RunFolder(pair_run)
    masks = {}
    for k, c in where.items():
        res = detect(run.dom("before"), run.dom("after"), tmp_path / f"det_{k}", compute=c)
        masks[k] = (_read(RunFolder(tmp_path / f"det_{k}").change_mask)[0], len(res.regions))
    assert masks["inline"][0].shape[1] * masks["inline"][0].shape[2] > 1024 * 1024, "several windows"
    assert masks["inline"][1] > 0
    for k in ("local", "dask"):
        assert np.array_equal(masks[k][0], masks["inline"][0]), k
        assert masks[k][1] == masks["inline"][1]


def test_a_lost_dask_worker_is_replaced_and_the_dom_is_the_same(sim_small, cluster, tmp_path):
    from distributed import Client

    ref = _read(_dom(sim_small / "before", tmp_path / "ref.tif", Compute(workers=1)))
    with Client(cluster.scheduler_address) as client:
        pids = list(client.run(os.getpid).values())
    killed = []

    def kill_one(step, fraction, message):
        if message.startswith("block 2/") and not killed:
            os.kill(pids[0], signal.SIGKILL)
            killed.append(pids[0])

    s = read_survey(sim_small / "before")
    poses = s.poses()
    survey_mosaic(s, poses, make_ground(s), tmp_path / "dom.tif", SMALL_BLOCKS,
                  progress=Progress(kill_one, min_interval_s=0.0), compute=Compute(scheduler=cluster.scheduler_address))
    assert killed
    got = _read(tmp_path / "dom.tif")
    assert np.array_equal(got[0], ref[0]) and np.array_equal(got[1], ref[1])


def _worker_pids() -> list[int]:
    """This process's children that are multiprocessing workers."""
    me, out = os.getpid(), []
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            ppid = int((d / "stat").read_text().rsplit(")", 1)[1].split()[1])
            cmd = (d / "cmdline").read_bytes()
        except (OSError, IndexError, ValueError):
            continue
        if ppid == me and b"spawn_main" in cmd:
            out.append(int(d.name))
    return out


def test_a_worker_killed_mid_run_leaves_the_run_folder_whole(sim_small, tmp_path):
    src = tmp_path / "survey"
    shutil.copytree(sim_small, src)
    cfg = RunConfig(before=str(src / "before"), after=str(src / "after"), out=str(tmp_path / "run"),
                    gsd=0.13, workers=2)   # 4 mosaic blocks: the DOM step runs in workers
    killed, others = [], set(_worker_pids())   # e.g. a Dask cluster's processes

    def kill_worker(step, fraction, message):
        if step == "DOM after" and message.startswith("block 1/") and not killed:
            pids = [p for p in _worker_pids() if p not in others]
            assert pids, "the DOM step runs in worker processes"
            os.kill(pids[0], signal.SIGKILL)
            killed.append(pids[0])

    with pytest.raises(ComputeError):
        run_pipeline(cfg, Progress(kill_worker, min_interval_s=0.0), steps=("dom",))
    assert killed
    run = RunFolder(tmp_path / "run")
    assert not run.dom("after").exists(), "no half-written after DOM"
    assert not run.step_doc("dom").exists(), "the step is not recorded as done"
    left = [p.name for p in run.root.iterdir() if ".partial" in p.name or ".tiles." in p.name]
    assert left == []
    # The rerun completes; the before DOM it made is a whole GeoTIFF.
    doc = run_pipeline(cfg, steps=("dom",))
    assert "dom_after" in doc["timings_s"]
    for epoch in ("before", "after"):
        with rasterio.open(run.dom(epoch)) as ds:
            assert ds.count == 3 and (ds.read_masks(1) > 0).mean() > 0.3


def test_gdal_cache_is_capped_unless_the_user_set_it(monkeypatch):
    from waterway_gui.core.compute import GDAL_CACHE_MB, bound_gdal_cache

    monkeypatch.delenv("GDAL_CACHEMAX", raising=False)
    bound_gdal_cache()
    assert os.environ["GDAL_CACHEMAX"] == str(GDAL_CACHE_MB)
    monkeypatch.setenv("GDAL_CACHEMAX", "2048")
    bound_gdal_cache()
    assert os.environ["GDAL_CACHEMAX"] == "2048"


def test_a_cache_env_gives_gdal_that_many_megabytes():
    """GDAL's own cache size (``GDALGetCacheMax64``, in bytes, as rasterio reports it) inside the
    Env the steps use: megabytes, not the bytes a bare integer would give."""
    from rasterio._env import get_gdal_config

    from waterway_gui.core.compute import cache_env

    with rasterio.Env(**cache_env(64)):
        assert get_gdal_config("GDAL_CACHEMAX") == 64 * 1024 * 1024
    with rasterio.Env(GDAL_CACHEMAX=64):
        assert get_gdal_config("GDAL_CACHEMAX") == 64     # the trap: 64 bytes
