"""Shared fixtures: small simulated surveys (session-scoped) and the real data folder."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from waterway_gui.core.sim.simulate import PosErrorModel, SimConfig, simulate

REAL = Path(__file__).resolve().parents[2] / "shared" / "data" / "real"
if not REAL.exists():
    REAL = Path(os.environ.get("WATERWAY_REAL_DATA", "/work/shared/data/real"))


@pytest.fixture(scope="session")
def real_data() -> Path:
    """The shared real data folder; skipped locally when absent, required on CI."""
    if not REAL.is_dir():
        if os.environ.get("CI"):
            pytest.fail(f"real data folder {REAL} missing on CI")
        pytest.skip(f"real data folder {REAL} not available")
    return REAL


def small_config(**kw) -> SimConfig:
    """A fast simulated survey: 3 strips x 4 frames of 528x396 px."""
    base = dict(n_strips=3, frames_per_strip=4, scale=0.1, seed=3)
    base.update(kw)
    return SimConfig(**base)


@pytest.fixture(scope="session")
def sim_small(tmp_path_factory) -> Path:
    """Simulated pair with the default POS errors."""
    out = tmp_path_factory.mktemp("sim_small")
    simulate(out, small_config())
    return out


@pytest.fixture(scope="session")
def sim_exact(tmp_path_factory) -> Path:
    """Simulated pair whose recorded POS is the true POS."""
    out = tmp_path_factory.mktemp("sim_exact")
    simulate(out, small_config(errors=PosErrorModel.zero()))
    return out


@pytest.fixture(scope="session")
def pair_run(sim_small, tmp_path_factory) -> Path:
    """One ``run`` of the small pair with the default options (title "Test reach"), shared by
    every test that only reads it; what the command printed is in ``../stdout.txt``. A test that
    changes a run folder works on a copy (``shutil.copytree``)."""
    import contextlib
    import io

    from waterway_gui.cli import main

    out = tmp_path_factory.mktemp("pair_run") / "run"
    printed = io.StringIO()
    with contextlib.redirect_stdout(printed):
        code = main(["run", str(sim_small / "before"), str(sim_small / "after"), "--out", str(out),
                     "--title", "Test reach"])
    assert code == 0, printed.getvalue()
    (out.parent / "stdout.txt").write_text(printed.getvalue())
    return out


@pytest.fixture
def window(qtbot, tmp_path):
    """A main window at 1366 x 768 with its own settings file; its workers are stopped after the test."""
    from PySide6.QtCore import QSettings

    from waterway_gui.gui.main_window import MainWindow

    w = MainWindow(QSettings(str(tmp_path / "settings.ini"), QSettings.IniFormat))
    qtbot.addWidget(w)
    w.resize(1366, 768)
    w.show()
    yield w
    for worker in (w.tasks.worker, w.thresholds.worker):
        if worker is not None and worker.isRunning():
            worker.cancel()
            worker.wait(10000)
