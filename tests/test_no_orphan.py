"""No process outlives its command, no command leaves another's scratch behind, and a step's
outputs change all at once: worker processes and GDAL children end with the command however it
ends (SIGKILL included: Linux's ``PR_SET_PDEATHSIG``), SIGTERM is handled like Ctrl+C, every
command's start removes the staging and scratch files a killed command left in its output folder,
and a re-detect killed at any point leaves the old outputs or the new ones, never a mix."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
import uuid
import warnings
from collections.abc import Callable
from pathlib import Path

import pytest

from waterway_gui.core.errors import WaterwayWarning

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
TAG = "WATERWAY_TEST_TAG"


@pytest.fixture(scope="module")
def tiny(tmp_path_factory) -> Path:
    """A 2 x 2 frame simulated pair."""
    from waterway_gui.core.sim.simulate import SimConfig, simulate

    out = tmp_path_factory.mktemp("orphan_sim")
    simulate(out, SimConfig(n_strips=2, frames_per_strip=2, scale=0.08))
    return out


def _state(pid: int) -> tuple[str, int] | None:
    """State letter and parent id of a process (None: gone)."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    fields = stat.rsplit(")", 1)[1].split()
    return fields[0], int(fields[1])


def _tagged(tag: str) -> list[int]:
    """Live processes (not zombies) whose environment carries ``TAG=tag``: the command's
    process and everything it started, wherever they were reparented to."""
    mark = f"{TAG}={tag}".encode()
    found = []
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            env = (d / "environ").read_bytes()
        except OSError:
            continue
        st = _state(int(d.name))
        if mark in env.split(b"\0") and st is not None and st[0] != "Z":
            found.append(int(d.name))
    return found


def _children(pid: int, tag: str) -> list[int]:
    return [p for p in _tagged(tag) if (st := _state(p)) is not None and st[1] == pid]


def _start(argv: list[str], tag: str) -> subprocess.Popen:
    env = dict(os.environ, **{TAG: tag})
    return subprocess.Popen([sys.executable, "-m", "waterway_gui.cli", *argv], env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)


def kill_when(p: subprocess.Popen, ready: Callable[[], bool], poll: float = 0.005) -> None:
    """SIGKILL ``p`` once ``ready()`` holds (or once it has ended by itself), then reap it."""
    try:
        while p.poll() is None and not ready():
            time.sleep(poll)
        p.send_signal(signal.SIGKILL)
        p.wait(10)
    finally:
        p.communicate()


def _wait_for_workers(p: subprocess.Popen, tag: str, timeout: float = 60.0) -> list[int]:
    """The command's worker processes once it has started one (and it is still running)."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        assert p.poll() is None, f"the command ended before it started a worker: {p.communicate()}"
        kids = _children(p.pid, tag)
        if kids:
            return kids
        time.sleep(0.05)
    raise AssertionError("no worker process started")


def _none_left(tag: str, timeout: float = 5.0) -> list[int]:
    end = time.monotonic() + timeout
    left = _tagged(tag)
    while left and time.monotonic() < end:
        time.sleep(0.1)
        left = _tagged(tag)
    return left


def _ortho_argv(tiny: Path, out: Path) -> list[str]:
    return ["ortho", str(tiny / "before"), "--out", str(out), "--workers", "2"]


@pytest.mark.parametrize("delay", [0.0, 1.0])
def test_sigkill_mid_run_leaves_no_worker_process(tiny, tmp_path, delay):
    """SIGKILL of ``ortho`` while its workers start (0 s) or run (1 s later): a couple of seconds
    later none of its processes is left."""
    tag = uuid.uuid4().hex
    p = _start(_ortho_argv(tiny, tmp_path / "dom.tif"), tag)
    try:
        workers = _wait_for_workers(p, tag)
        time.sleep(delay)
        p.send_signal(signal.SIGKILL)
        p.wait(10)
        left = _none_left(tag)
        assert not left, f"left running after SIGKILL: {left} (workers were {workers})"
    finally:
        for pid in _tagged(tag):
            os.kill(pid, signal.SIGKILL)
        p.communicate()


def test_sigterm_is_handled_like_ctrl_c(tiny, tmp_path):
    """SIGTERM mid-run: one line, exit 143, its workers gone and no scratch or partial output
    left beside the output."""
    tag = uuid.uuid4().hex
    out = tmp_path / "ortho" / "dom.tif"
    out.parent.mkdir()
    p = _start(_ortho_argv(tiny, out), tag)
    try:
        _wait_for_workers(p, tag)
        time.sleep(0.5)
        p.send_signal(signal.SIGTERM)
        _stdout, err = p.communicate(timeout=60)
    finally:
        for pid in _tagged(tag):
            os.kill(pid, signal.SIGKILL)
    assert p.returncode == 143, err
    assert err.strip().splitlines()[-1] == "terminated" and "Traceback" not in err, err
    assert not _none_left(tag)
    assert sorted(q.name for q in out.parent.iterdir() if q.name.startswith(".")) == []


def test_a_gdal_child_ends_with_its_parent(tmp_path):
    """The GDAL children (overviews, COG copies) ask for the signal first thing: a child started
    as :func:`~waterway_gui.core.ortho.overviews.run_child` starts one, by a parent that is
    then SIGKILLed, is gone within a second or two."""
    tag = uuid.uuid4().hex
    child = ("from waterway_gui.core.compute import die_with_parent_from_env; die_with_parent_from_env(); "
             "import time; time.sleep(60)")
    parent = ("import subprocess, sys, time\n"
              "from waterway_gui.core.compute import child_env\n"
              f"c = subprocess.Popen([sys.executable, '-c', {child!r}], env=child_env())\n"
              "print(c.pid, flush=True)\n"
              "time.sleep(60)\n")
    p = subprocess.Popen([sys.executable, "-c", parent], env=dict(os.environ, **{TAG: tag}), stdout=subprocess.PIPE,
                         text=True)
    try:
        kid = int(p.stdout.readline())
        time.sleep(1.0)          # the child is in its sleep, the signal asked for
        assert _state(kid) is not None
        p.send_signal(signal.SIGKILL)
        p.wait(10)
        assert not _none_left(tag), "the child outlived its parent"
    finally:
        for pid in _tagged(tag):
            os.kill(pid, signal.SIGKILL)
        p.communicate()


def test_a_child_whose_parent_is_already_gone_exits(tmp_path):
    """The parent may die between the child's start and its request: the child checks."""
    code = ("import os; from waterway_gui.core.compute import die_with_parent; "
            "die_with_parent(os.getppid() + 1_000_000); print('still here')")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert p.returncode == 1 and "still here" not in p.stdout, (p.returncode, p.stdout, p.stderr)


def test_main_restores_the_previous_sigterm_handler(tmp_path, capsys):
    from waterway_gui.cli import main

    before = signal.getsignal(signal.SIGTERM)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", WaterwayWarning)
        main(["info", str(tmp_path / "nope")])
    assert signal.getsignal(signal.SIGTERM) is before


# --- scratch left by killed commands ----------------------------------------------------------

@pytest.fixture(scope="module")
def tiny_run(tiny, tmp_path_factory) -> Path:
    """A complete run folder of the tiny pair (no refinement, to be quick)."""
    from waterway_gui.cli import main

    out = tmp_path_factory.mktemp("orphan_run") / "run"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", WaterwayWarning)
        assert main(["run", str(tiny / "before"), str(tiny / "after"), "--out", str(out), "--refine", "none",
                     "-q"]) == 0
    return out


def _leftovers(folder: Path, *names: str) -> list[Path]:
    """What a killed command leaves beside its outputs ``names``: atomic partials and their GDAL
    sidecars, the COG writer's tile spill and overview planes, detect's raw scratch."""
    folder.mkdir(parents=True, exist_ok=True)
    made = []
    for k, name in enumerate(names):
        for suffix in (".partial", ".partial.aux.xml", ".tiles", ".ovr1", ".ovrtiles", ".raw", ".raw.vrt"):
            p = folder / f".{name}.k{k}x{suffix}"
            p.write_bytes(b"half written")
            made.append(p)
    return made


def _main(argv: list[str], capsys) -> tuple[int, str]:
    """The command run in this process: its exit code and what it wrote on stderr (with capsys)."""
    from waterway_gui.cli import main

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", WaterwayWarning)
        code = main(argv)
    return code, capsys.readouterr().err if capsys is not None else ""


def _commands(tiny: Path, run: Path, tmp: Path) -> dict[str, tuple[list[str], Path, tuple[str, ...]]]:
    """Each command writing outputs: its arguments, its output folder and the outputs' names."""
    dom = tmp / "ortho" / "dom.tif"
    return {
        "ortho": (["ortho", str(tiny / "before"), "--out", str(dom)], dom.parent, ("dom.tif", "dom.footprints.geojson")),
        "refine": (["refine", str(tiny / "before"), "--method", "none", "--out", str(tmp / "refine" / "pos.csv"),
                    "--residuals", str(tmp / "refine" / "res.csv")], tmp / "refine", ("pos.csv", "res.csv")),
        "detect": (["detect", str(run / "before_dom.tif"), str(run / "after_dom.tif"), "--out", str(tmp / "det")],
                   tmp / "det", ("change_magnitude.tif", "change_mask.tif", "change_state", "changes.geojson")),
        "report": (["report", str(run), "--out", str(tmp / "rep" / "r.pdf"), "--max-regions", "1"], tmp / "rep",
                   ("r.pdf",)),
        "export": (["export", str(run), "--to", str(tmp / "exp")], tmp / "exp",
                   ("before_dom.tif", "changes_reviewed.geojson", "inspection.gpkg")),
    }


COMMANDS = ["ortho", "refine", "detect", "report", "export"]


@pytest.mark.parametrize("command", COMMANDS)
def test_every_command_removes_the_scratch_a_killed_one_left(command, tiny, tiny_run, tmp_path, capsys):
    """Each command's start removes the staging and scratch an earlier killed command left beside
    its outputs; another program's hidden files in the folder stay."""
    run = tmp_path / "run"
    import shutil

    shutil.copytree(tiny_run, run)
    argv, folder, names = _commands(tiny, run, tmp_path)[command]
    left = _leftovers(folder, *names)
    other = folder / ".holiday.jpg.partial"
    other.write_bytes(b"not ours")
    code, err = _main(argv, capsys)
    assert code == 0, err
    assert [p.name for p in left if p.exists()] == []
    assert other.exists() and not (folder / ".run.lock").exists()


@pytest.mark.parametrize("command", ["ortho", "detect"])
def test_a_folder_a_live_process_holds_keeps_its_scratch(command, tiny, tiny_run, tmp_path, capsys):
    """While the process holding the folder's lock is alive, its files are not stale: a command
    writing a single file there leaves them alone, one writing the folder is refused."""
    argv, folder, names = _commands(tiny, tiny_run, tmp_path)[command]
    left = _leftovers(folder, *names)
    live = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        (folder / ".run.lock").write_text(str(live.pid))
        code, err = _main(argv, capsys)
    finally:
        live.kill()
        live.wait()
    assert all(p.exists() for p in left)
    if command == "detect":
        assert code == 2 and f"another run (process {live.pid})" in err, err
    else:
        assert code == 0, err


def test_a_killed_ortho_leaves_nothing_after_the_next_one(tiny, tmp_path):
    """The issue's case end to end: ortho SIGKILLed while it writes, then ortho again into the
    same place: no hidden scratch file is left and no process of either."""
    tag = uuid.uuid4().hex
    out = tmp_path / "o" / "dom.tif"
    out.parent.mkdir()
    argv = ["ortho", str(tiny / "before"), "--out", str(out), "--workers", "2"]
    p = _start(argv, tag)
    try:
        end = time.monotonic() + 60
        while not any(q.name.startswith(".dom.tif.") for q in out.parent.iterdir()):
            assert p.poll() is None and time.monotonic() < end, "ortho never wrote its scratch"
            time.sleep(0.02)
        p.send_signal(signal.SIGKILL)
        p.wait(10)
    finally:
        p.communicate()
    assert any(q.name.startswith(".") for q in out.parent.iterdir()), "the kill left no scratch to clean"
    again = _start(argv, tag)
    _out, err = again.communicate(timeout=120)
    assert again.returncode == 0, err
    assert [q.name for q in out.parent.iterdir() if q.name.startswith(".")] == []
    assert not _none_left(tag)


# --- a re-detect switches its outputs at once ------------------------------------------------------

def _change_set(run: Path) -> dict[str, str]:
    """The detect step's outputs in ``run`` by content (pixels of the rasters, bytes of the rest)."""
    import hashlib

    import rasterio

    from waterway_gui.core.runfolder import RunFolder

    out = {}
    for p in RunFolder(run).change_outputs():
        if not p.exists():
            continue
        if p.suffix == ".tif":
            with rasterio.open(p) as ds:
                out[p.name] = hashlib.sha256(ds.read().tobytes()).hexdigest()
        else:
            out[p.name] = hashlib.sha256(p.read_bytes()).hexdigest()
    return out


REDETECT = ["--weights", "1,2,1", "--min-area", "2"]


def _redetect_argv(run: Path) -> list[str]:
    return ["detect", str(run / "before_dom.tif"), str(run / "after_dom.tif"), "--out", str(run), *REDETECT]


@pytest.fixture(scope="module")
def change_sets(tiny_run, tmp_path_factory) -> tuple[dict[str, str], dict[str, str]]:
    """The detect outputs of the run (old) and of the re-detect with other weights (new)."""
    import shutil

    run = tmp_path_factory.mktemp("redetect") / "run"
    shutil.copytree(tiny_run, run)
    from waterway_gui.cli import main

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", WaterwayWarning)
        assert main([*_redetect_argv(run), "-q"]) == 0
    old, new = _change_set(tiny_run), _change_set(run)
    assert old != new and set(old) == set(new)
    return old, new


@pytest.mark.parametrize("staged", [0, 3, 6, 99])
def test_a_killed_redetect_leaves_the_old_set_or_the_new_one(staged, tiny_run, change_sets, tmp_path):
    """SIGKILL of a re-detect (other band weights) when its staging folder holds ``staged``
    files (99: at its end, the switch included), then a command's start: the change outputs are
    all the old ones or all the new ones, never a mix; no staging folder is left."""
    import shutil

    from waterway_gui.core.runfolder import STAGING_PREFIX, RunFolder

    old, new = change_sets
    run = tmp_path / "run"
    shutil.copytree(tiny_run, run)
    tag = uuid.uuid4().hex
    p = _start(_redetect_argv(run), tag)

    def ready() -> bool:
        stages = [d for d in run.glob(f"{STAGING_PREFIX}*") if d.is_dir()]
        return bool(stages) and len(list(stages[0].iterdir())) >= staged

    kill_when(p, ready)
    RunFolder(run).clean_stale()      # what the next command does first
    got = _change_set(run)
    print(f"killed with {staged} staged: {'old' if got == old else 'new' if got == new else 'MIXED'} set")
    assert got in (old, new), sorted(k for k in got if got[k] != old.get(k) and got[k] != new.get(k)) or \
        f"mixed: old {sorted(k for k in got if got[k] == old[k])}, new {sorted(k for k in got if got[k] == new[k])}"
    assert not list(run.glob(f"{STAGING_PREFIX}*")) and not list(run.glob(".*.commit.json"))


def test_a_switch_killed_half_way_is_completed_by_the_next_command(tiny_run, change_sets, tmp_path):
    """The one window where the folder holds a mix on disk: the switch itself, killed after a
    few files moved. Its journal was written first: the next command completes it (all new)."""
    import shutil

    old, new = change_sets
    run = tmp_path / "run"
    shutil.copytree(tiny_run, run)
    code = ("import os, signal, sys\n"
            "from waterway_gui.core import runfolder\n"
            "real = runfolder._switch\n"
            "def dying(root, doc):\n"
            "    real(root, dict(doc, moves=doc['moves'][:3], drops=[]))\n"
            "    os.kill(os.getpid(), signal.SIGKILL)\n"
            "runfolder._switch = dying\n"
            "from waterway_gui.cli import main\n"
            f"sys.exit(main({_redetect_argv(run) + ['-q']!r}))\n")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert p.returncode == -signal.SIGKILL, p.stderr
    mixed = _change_set(run)
    assert mixed not in (old, new), "the kill came before or after the switch"
    code, err = _main(["report", str(run), "--out", str(tmp_path / "r.pdf"), "--max-regions", "1"], None)
    assert code == 0, err
    assert _change_set(run) == new


def test_an_interrupted_switch_in_process_is_completed_on_the_way_out(tiny_run, change_sets, tmp_path,
                                                                      monkeypatch, capsys):
    """Ctrl+C (or SIGTERM) in the middle of the switch: the switch is completed before the
    command ends (exit 130), all new."""
    import shutil

    from waterway_gui.core import runfolder

    old, new = change_sets
    run = tmp_path / "run"
    shutil.copytree(tiny_run, run)
    real, calls = runfolder._switch, []

    def interrupted(root, doc):
        calls.append(1)
        if len(calls) == 1:
            real(root, dict(doc, moves=doc["moves"][:3], drops=[]))
            raise KeyboardInterrupt
        return real(root, doc)

    monkeypatch.setattr(runfolder, "_switch", interrupted)
    code, err = _main([*_redetect_argv(run), "-q"], capsys)
    assert code == 130 and len(calls) == 2, err
    assert _change_set(run) == new and not list(run.glob(".staging-*"))
