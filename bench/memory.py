"""Peak resident memory of the whole process tree (this process, its worker processes and GDAL
children), step by step, against the run's memory budget: the demo (simulation and run, as
``waterway-inspect demo`` does them), a 2 x 35 frame pair of 5 MP and a 2 x 300 frame pair of
20 MP (frames simulated at 0.8 MP and upsampled keeping their metadata, bench/bigframes.py, as
the speed benches make them). The tree is sampled every 0.1 s by a thread and each sample is
attributed to the step the core last reported; the baseline is this process's resident size
before the run, measured in the same process.

With ``--compare CHECKOUT`` (a git worktree of an earlier version) each case's run is then made
by ``waterway-inspect run`` of this version and of that one alternately (``--rounds`` each,
the same survey, the same hour), and their wall times and process-tree peaks are printed with
the ratio: the memory bought must not cost the speed.

Usage: python bench/memory.py [demo|5mp|20mp-35|20mp ...] [--budget MB] [--cache DIR] [--frames N]
       [--steps refine dom detect report] [--resume] [--compare CHECKOUT [--rounds N]]

Each step is printed with its peak, its first sample (what the process carried in from the steps
before) and this process's own resident size at the step's peak (the rest was in workers).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import threading
import time
from pathlib import Path

from waterway_gui.core.memory import DEFAULT_BUDGET_MB, tree_rss_mb
from waterway_gui.core.pipeline import STEPS

sys.path.insert(0, str(Path(__file__).parent))

from bigframes import big_survey  # noqa: E402

CASES = {
    # name: (megapixels of a frame (None: the demo's own simulation), strips, frames per strip)
    "demo": (None, 3, 10),
    "5mp": (5.0, 5, 7),
    "20mp-35": (20.0, 5, 7),
    "20mp": (20.0, 10, 30),
}


def own_rss_mb() -> float:
    """This process's resident size alone, MB (``/proc/self/statm``; 0 where it is not there)."""
    import os

    try:
        with open("/proc/self/statm") as f:
            return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2 ** 20
    except (OSError, ValueError, IndexError):
        return 0.0


class StepPeaks:
    """Tree RSS sampled by a thread, the peak kept per step name, with the step's first sample
    (what it began with: what the process carried in from the steps before) and this process's
    own resident size at the step's peak (the rest was in workers)."""

    def __init__(self, interval_s: float = 0.1) -> None:
        self.current = "start"
        self.peaks: dict[str, float] = {}
        self.entry: dict[str, float] = {}
        self.main: dict[str, float] = {}
        self.interval = interval_s
        self._stop = threading.Event()

    def callback(self, step: str, fraction: float, message: str) -> None:
        self.current = step or "run"

    def _run(self) -> None:
        while not self._stop.is_set():
            step, mb, own = self.current, tree_rss_mb(), own_rss_mb()
            self.entry.setdefault(step, mb)
            if mb >= self.peaks.get(step, 0.0):
                self.peaks[step], self.main[step] = mb, own
            self._stop.wait(self.interval)

    def __enter__(self) -> StepPeaks:
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self._stop.set()
        self._thread.join()


def run_case(name: str, root: Path, budget: float, frames: int | None, steps: tuple[str, ...] | None = None,
             resume: bool = False) -> None:
    from waterway_gui.core.config import run_config
    from waterway_gui.core.pipeline import run_pipeline
    from waterway_gui.core.progress import Progress
    from waterway_gui.core.sim.simulate import SimConfig, simulate

    mp, strips, per_strip = CASES[name]
    if frames:
        strips = max(1, round(frames / per_strip))
    n = strips * per_strip
    survey = root / name / "survey"
    base = tree_rss_mb()
    meter = StepPeaks()
    t0 = time.perf_counter()
    with meter:
        if mp is not None:
            meter.current = "simulate (bigframes)"
            big_survey(survey, mp, strips, per_strip)
        elif not (survey / "truth" / "scene.json").exists():
            simulate(survey, SimConfig(seed=7, n_strips=strips, frames_per_strip=per_strip),
                     Progress(lambda s, f, m: meter.callback("simulate", f, m), min_interval_s=0.0))
        t_sim = time.perf_counter() - t0
        doc = run_pipeline(run_config({"before": str(survey / "before"), "after": str(survey / "after"),
                                       "out": str(root / name / "run"), "resume": resume, "memory_mb": budget}),
                           Progress(meter.callback, min_interval_s=0.0), **({"steps": steps} if steps else {}))
    seconds = time.perf_counter() - t0
    peak = max(meter.peaks.values())
    print(f"\n{name}: 2 x {n} frames; simulation {t_sim:.0f} s, run {seconds - t_sim:.0f} s; "
          f"baseline {base:.0f} MB; peak of the process tree {peak:.0f} MB = "
          f"{peak / budget:.2f} x the {budget:.0f} MB budget ({peak / base:.1f} x the baseline)")
    print(f"  {'step':<22} {'peak MB':>8} {'x budget':>9} {'entry MB':>9} {'main MB':>8}")
    for step, mb in sorted(meter.peaks.items(), key=lambda kv: -kv[1]):
        print(f"  {step:<22} {mb:8.0f} {mb / budget:9.2f} {meter.entry[step]:9.0f} {meter.main[step]:8.0f}")
    recorded = doc.get("memory_mb", {})
    if recorded:
        print("  run.json memory_mb: " + ", ".join(f"{k} {v:.0f}" for k, v in recorded.items()))


def _cli_run(checkout: Path, survey: Path, out: Path) -> tuple[float, float]:
    """Wall seconds and process-tree peak (MB) of ``waterway-inspect run`` of ``checkout``."""
    import os
    import subprocess

    from waterway_gui.core.memory import PeakSampler

    env = dict(os.environ, PYTHONPATH=str(checkout))
    env.pop("GDAL_CACHEMAX", None)
    env.pop("WATERWAY_GDAL_CACHE_CHOSEN", None)
    env.pop("MALLOC_ARENA_MAX", None)
    cmd = [sys.executable, "-m", "waterway_gui.cli", "run", str(survey / "before"), str(survey / "after"),
           "--out", str(out), "--force", "-q"]
    t0 = time.perf_counter()
    with PeakSampler(interval_s=0.1) as meter:
        done = subprocess.run(cmd, env=env, capture_output=True, text=True)
    if done.returncode != 0:
        raise SystemExit(f"{checkout}: run failed: {done.stdout[-500:]} {done.stderr[-500:]}")
    return time.perf_counter() - t0, meter.peak - meter.base


def compare(name: str, root: Path, checkout: Path, rounds: int) -> None:
    """This version against ``checkout`` on the case's survey, alternately."""
    survey = root / name / "survey"
    here = Path(__file__).resolve().parent.parent
    runs: dict[str, list[tuple[float, float]]] = {"this": [], "earlier": []}
    for k in range(rounds):
        for label, tree in (("this", here), ("earlier", checkout)):
            runs[label].append(_cli_run(tree, survey, root / name / f"compare_{label}"))
            print(f"  round {k + 1} {label}: {runs[label][-1][0]:.0f} s, peak {runs[label][-1][1]:.0f} MB", flush=True)
    t_this = sorted(t for t, _ in runs["this"])
    t_old = sorted(t for t, _ in runs["earlier"])
    m_this = max(m for _, m in runs["this"])
    m_old = max(m for _, m in runs["earlier"])
    print(f"{name}: this version {t_this[0]:.0f}-{t_this[-1]:.0f} s, peak {m_this:.0f} MB; {checkout}: "
          f"{t_old[0]:.0f}-{t_old[-1]:.0f} s, peak {m_old:.0f} MB; best-of ratio {t_this[0] / t_old[0]:.2f}x "
          f"the time, {m_this / m_old:.2f}x the memory")


def main() -> None:
    from waterway_gui.core.compute import bound_gdal_cache
    from waterway_gui.core.memory import bound_heap

    # As the CLI and the GUI do first thing: two heap arenas, GDAL's cache bounded.
    bound_heap()
    bound_gdal_cache()
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("cases", nargs="*", default=["demo", "5mp"], choices=sorted(CASES))
    ap.add_argument("--budget", type=float, default=DEFAULT_BUDGET_MB)
    ap.add_argument("--frames", type=int, help="frames per flight instead of the case's own")
    ap.add_argument("--steps", nargs="+", choices=STEPS, help="only these steps of the run (default all)")
    ap.add_argument("--resume", action="store_true",
                    help="reuse the steps the case's run folder has finished (their peaks are in its step records)")
    ap.add_argument("--cache", default=str(Path(tempfile.gettempdir()) / "waterway_bench_memory2"))
    ap.add_argument("--compare", metavar="CHECKOUT", help="an earlier version's checkout to time against")
    ap.add_argument("--rounds", type=int, default=2)
    args = ap.parse_args()
    for name in args.cases:
        run_case(name, Path(args.cache), args.budget, args.frames, tuple(args.steps) if args.steps else None,
                 args.resume)
        if args.compare:
            compare(name, Path(args.cache), Path(args.compare).resolve(), args.rounds)


if __name__ == "__main__":
    main()
