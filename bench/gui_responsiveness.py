"""GUI responsiveness while the worker runs the pipeline: event-loop stalls of the main window.

A 10 ms timer in the GUI thread records the interval between its ticks; a stall is how much an
interval exceeds 10 ms. Baseline, in the same process: the same timer over an idle event loop
for 3 s. Then refine + DOM + detect on a small simulated pair run in the window's worker.
Usage: QT_QPA_PLATFORM=offscreen python bench/gui_responsiveness.py [--frames-per-strip N]
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from scratch import scratch_dir  # noqa: E402

os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")


class Meter:
    """Intervals between ticks of a 10 ms timer, in seconds."""

    def __init__(self):
        from PySide6.QtCore import QTimer

        self.timer = QTimer()
        self.timer.setInterval(10)
        self.gaps: list[float] = []
        self.last = time.perf_counter()
        self.timer.timeout.connect(self.tick)
        self.timer.start()

    def tick(self) -> None:
        now = time.perf_counter()
        self.gaps.append(now - self.last)
        self.last = now

    def summary(self) -> dict:
        g = np.asarray(self.gaps) * 1000
        return {"ticks": len(g), "p50_ms": float(np.median(g)), "p99_ms": float(np.percentile(g, 99)),
                "max_ms": float(g.max()), "over_100ms": int((g > 100).sum())}


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--frames-per-strip", type=int, default=4)
    args = ap.parse_args()
    from PySide6.QtCore import QEventLoop, QSettings, QTimer
    from PySide6.QtWidgets import QApplication

    from waterway_gui.core.project import Project
    from waterway_gui.core.sim.simulate import SimConfig, simulate
    from waterway_gui.gui.main_window import MainWindow

    sys.setswitchinterval(0.002)  # as waterway-gui does
    _app = QApplication.instance() or QApplication(sys.argv[:1])  # kept alive for the run
    tmp = scratch_dir()
    simulate(tmp / "sim", SimConfig(n_strips=3, frames_per_strip=args.frames_per_strip, scale=0.1, seed=3))
    win = MainWindow(QSettings(str(tmp / "s.ini"), QSettings.IniFormat))
    win.resize(1366, 768)
    win.show()

    loop = QEventLoop()
    idle = Meter()
    QTimer.singleShot(3000, loop.quit)
    loop.exec()
    idle.timer.stop()
    base = idle.summary()

    win.project = Project(before=str(tmp / "sim" / "before"), after=str(tmp / "sim" / "after"),
                          run_dir=str(tmp / "run"))
    busy = Meter()
    win.run_loaded.connect(loop.quit)
    t0 = time.perf_counter()
    win.run_steps(("refine", "dom", "detect"))
    loop.exec()
    busy.timer.stop()
    run = busy.summary()
    print(f"run: {time.perf_counter() - t0:.1f} s, frames {3 * args.frames_per_strip} per epoch")
    print(f"{'':10s}{'ticks':>8s}{'p50 ms':>9s}{'p99 ms':>9s}{'max ms':>9s}{'>100 ms':>9s}")
    for name, s in (("idle", base), ("pipeline", run)):
        print(f"{name:10s}{s['ticks']:8d}{s['p50_ms']:9.1f}{s['p99_ms']:9.1f}{s['max_ms']:9.1f}{s['over_100ms']:9d}")
    print(f"ratio pipeline/idle: p99 {run['p99_ms'] / base['p99_ms']:.1f}x, max {run['max_ms'] / base['max_ms']:.1f}x")
    win.close()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
