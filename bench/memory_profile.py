"""Peak resident memory of a whole run, step by step: the demo survey pair (or any simulated
pair) through ``run_pipeline``, RSS sampled every 20 ms by a thread and attributed to the step
and message the core last reported. Prints the steps by their peak, and the run's peak
against the process's resident size before the run (the baseline of the same process).

Usage: python bench/memory_profile.py [--cache DIR] [--top N]
"""

from __future__ import annotations

import argparse
import tempfile
import threading
import time
from pathlib import Path


def rss_mb() -> float:
    """Resident set size of this process (Linux /proc), MB."""
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024.0
    return float("nan")


def main() -> None:
    from waterway_gui.core.pipeline import RunConfig, run_pipeline
    from waterway_gui.core.progress import Progress
    from waterway_gui.core.sim.simulate import SimConfig, simulate

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cache", default=str(Path(tempfile.gettempdir()) / "waterway_bench_memory"))
    ap.add_argument("--top", type=int, default=12)
    args = ap.parse_args()
    root = Path(args.cache)
    if not (root / "survey" / "truth" / "scene.json").exists():
        simulate(root / "survey", SimConfig())
    run = root / "run"
    current = ["start", ""]
    peaks: dict[tuple[str, str], float] = {}
    stop = threading.Event()

    def sample() -> None:
        while not stop.is_set():
            key = (current[0], current[1].split(" ")[0] if current[1] else "")
            peaks[key] = max(peaks.get(key, 0.0), rss_mb())
            time.sleep(0.02)

    def callback(step: str, fraction: float, message: str) -> None:
        current[0], current[1] = step, message

    base = rss_mb()
    t = threading.Thread(target=sample, daemon=True)
    t.start()
    t0 = time.perf_counter()
    run_pipeline(RunConfig(before=str(root / "survey" / "before"), after=str(root / "survey" / "after"),
                           out=str(run), resume=False), Progress(callback, min_interval_s=0.0))
    seconds = time.perf_counter() - t0
    stop.set()
    t.join()
    peak = max(peaks.values())
    print(f"baseline RSS before the run {base:.0f} MB; run {seconds:.0f} s, peak RSS {peak:.0f} MB "
          f"({peak / base:.1f} x the baseline)")
    print(f"{'step':<20} {'message (first word)':<24} {'peak MB':>8}")
    for (step, msg), mb in sorted(peaks.items(), key=lambda kv: -kv[1])[:args.top]:
        print(f"{step:<20} {msg:<24} {mb:8.0f}")


if __name__ == "__main__":
    main()
