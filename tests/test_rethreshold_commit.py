"""A re-threshold (the inspector's slider released) commits its outputs at once (issue 40, item
1): killed at any point, the run folder holds the old mask, regions and figures or the new
ones, never the new mask beside the old region list."""

from __future__ import annotations

import hashlib
import json
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest
import rasterio

from tests.test_no_orphan import kill_when, tiny, tiny_run  # noqa: F401  (fixtures)
from waterway_gui.core.runfolder import STAGING_PREFIX, RunFolder


def _threshold_set(run: Path) -> dict[str, str]:
    """What a re-threshold changes, by content: the mask and colour rasters' pixels, the
    region files, the legend and the threshold and region count in run.json."""
    folder = RunFolder(run)
    out = {}
    for p in (folder.change_mask, folder.change_color):
        with rasterio.open(p) as ds:
            out[p.name] = hashlib.sha256(ds.read().tobytes()).hexdigest()
    for p in (folder.changes_csv, folder.changes_geojson, folder.change_legend):
        out[p.name] = hashlib.sha256(p.read_bytes()).hexdigest()
    figures = json.loads(folder.run_json.read_text())["figures"]
    out["run.json"] = f"{figures['threshold']:.6f} {figures['regions']}"
    return out


def _rethreshold_code(run: Path, t: float) -> str:
    return ("import sys\n"
            "from waterway_gui.core.actions import rethreshold\n"
            f"rethreshold({str(run)!r}, {t!r})\n")


@pytest.fixture(scope="module")
def sets(tiny_run, tmp_path_factory):  # noqa: F811
    """The run's set (old) and the set of a re-threshold well above its own (new)."""
    run = tmp_path_factory.mktemp("rethreshold") / "run"
    shutil.copytree(tiny_run, run)
    t = 1.5 * json.loads((run / "run.json").read_text())["figures"]["threshold"]
    done = subprocess.run([sys.executable, "-c", _rethreshold_code(run, t)], capture_output=True, text=True,
                          timeout=300)
    assert done.returncode == 0, done.stderr
    old, new = _threshold_set(tiny_run), _threshold_set(run)
    assert old["run.json"] != new["run.json"] and old["change_mask.tif"] != new["change_mask.tif"]
    assert not list(run.glob(f"{STAGING_PREFIX}*"))
    return old, new, t


@pytest.mark.parametrize("delay", [0.0, 0.15, 0.4, 1.0, None])
def test_a_killed_rethreshold_leaves_the_old_set_or_the_new_one(delay, tiny_run, sets, tmp_path):  # noqa: F811
    """SIGKILL ``delay`` s after the re-threshold's staging folder appears (None: as soon as
    the switch's journal is written), then a command's start: all old or all new."""
    old, new, t = sets
    run = tmp_path / "run"
    shutil.copytree(tiny_run, run)
    p = subprocess.Popen([sys.executable, "-c", _rethreshold_code(run, t)], stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True)
    seen: list[float] = []

    def ready() -> bool:
        if delay is None:
            return bool(list(run.glob(".*.commit.json")))
        if not list(run.glob(f"{STAGING_PREFIX}*")):
            return False
        seen[:] = seen or [time.monotonic()]
        return time.monotonic() - seen[0] >= delay

    kill_when(p, ready, poll=0.002)
    RunFolder(run).clean_stale()      # what the next command does first
    got = _threshold_set(run)
    print(f"killed after {delay} s: {'old' if got == old else 'new' if got == new else 'MIXED'} set")
    assert got in (old, new), {k: ("old" if got[k] == old[k] else "new" if got[k] == new[k] else "?") for k in got}
    assert not list(run.glob(f"{STAGING_PREFIX}*")) and not list(run.glob(".*.commit.json"))
