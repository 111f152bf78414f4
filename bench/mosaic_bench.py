"""Mosaicking throughput and memory: frames per second, peak RSS, time split (decode, warp,
blend, write, overviews) against frame count and mosaic size.

Each configuration runs in a fresh subprocess so its peak RSS is its own; the baseline in the
same process is a plain decode of the same frames (cv2.imread), so "x decode" says how many
times a bare decode the whole mosaic costs.
Usage: python bench/mosaic_bench.py [SURVEY_DIR]   (default: simulate a 3x10 survey)
"""

from __future__ import annotations

import json
import resource
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
from scratch import scratch_dir  # noqa: E402


def child(survey: str, n: int, gsd: float, out: str) -> None:
    import cv2

    from waterway_gui.core.georef.blocks import make_ground
    from waterway_gui.core.ortho.mosaic import MosaicOptions, survey_mosaic
    from waterway_gui.core.survey.reader import read_survey

    s = read_survey(survey)
    rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    frames = list(range(min(n, len(s.exposures))))
    t0 = time.perf_counter()
    for k in frames:
        cv2.imread(str(s.exposures[k].path))
    t_decode = time.perf_counter() - t0
    poses = s.poses()
    res = survey_mosaic(s, poses, make_ground(s), out, MosaicOptions(gsd=gsd), include=frames)
    rss1 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    print(json.dumps({"frames": len(frames), "gsd": gsd, "size": f"{res.grid.width}x{res.grid.height}",
                      "mpx": res.grid.width * res.grid.height / 1e6, "timings": res.timings,
                      "baseline_decode_s": t_decode, "rss_before_mb": rss0 / 1024, "peak_rss_mb": rss1 / 1024}))


def main() -> None:
    if len(sys.argv) > 2 and sys.argv[1] == "--child":
        child(sys.argv[2], int(sys.argv[3]), float(sys.argv[4]), sys.argv[5])
        return
    tmp = scratch_dir()
    survey = sys.argv[1] if len(sys.argv) > 1 else None
    if survey is None:
        from waterway_gui.core.sim.simulate import SimConfig, simulate

        simulate(tmp / "sim", SimConfig(n_strips=3, frames_per_strip=10))
        survey = str(tmp / "sim" / "before")
    print(f"{'frames':>6} {'GSD m':>6} {'mosaic':>11} {'Mpx':>6} {'total s':>8} {'fps':>6} {'decode':>7} {'warp':>6} "
          f"{'blend':>6} {'write':>6} {'ovr':>5} {'x decode':>8} {'peak RSS MB':>11} {'imports MB':>10}")
    for n, gsd in ((6, 0.13), (15, 0.13), (30, 0.13), (30, 0.065)):
        out = subprocess.run([sys.executable, __file__, "--child", survey, str(n), str(gsd), str(tmp / f"m{n}_{gsd}.tif")],
                             capture_output=True, text=True, check=True).stdout.strip().splitlines()[-1]
        r = json.loads(out)
        t = r["timings"]
        print(f"{r['frames']:6d} {r['gsd']:6.3f} {r['size']:>11} {r['mpx']:6.1f} {t['total']:8.2f} "
              f"{r['frames'] / t['total']:6.2f} {t['decode']:7.2f} {t['warp']:6.2f} {t['blend']:6.2f} {t['write']:6.2f} "
              f"{t['overviews']:5.2f} {t['total'] / max(r['baseline_decode_s'], 1e-9):8.1f} {r['peak_rss_mb']:11.0f} "
              f"{r['rss_before_mb']:10.0f}", flush=True)


if __name__ == "__main__":
    main()
