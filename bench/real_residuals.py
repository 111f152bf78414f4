"""What remains on a real consumer flight once the POS error model is learnt (issue #37, item 5):
lens distortion where no DewarpData is written, rolling shutter, relief. Measured on the real
Mavic Mini frames of ../shared/data/real (FC7303, 4000x2250, one strip, no DewarpData, no
FlightX/Y/ZSpeed in its XMP), independently of the solvers: SIFT matches between consecutive
frames, a plane homography fitted to them.

- Lens: the matches undistorted with a radial k1 (k2 = 0) from -0.15 to +0.05 before the
  homography; the median residual of the same match set at each k1. A lens that needs a model
  shows a clear minimum away from 0.
- Relief: the residual distribution at the best k1 (median, p90, p99 in px) against the parallax
  that objects 5 and 10 m tall give over the pair's baseline (B * dh / (H - dh) / GSD).
- Rolling shutter: the ground speed from consecutive GNSS fixes and times, and the image motion
  during an assumed 30 ms readout (v * 30 ms / GSD), with the share of it a pinhole adjustment
  cannot absorb across a 10 % forward-overlap band.
Usage: python bench/real_residuals.py [--data DIR] [--max-dim PX] [--readout-ms MS]
"""

from __future__ import annotations

import argparse
import os
import sys
import warnings
from pathlib import Path

import cv2
import numpy as np

from waterway_gui.core.georef.blocks import image_loader
from waterway_gui.core.georef.matching import MatchOptions, detect_features
from waterway_gui.core.refine.robust import _matches as ratio_matches
from waterway_gui.core.survey.reader import read_survey

DATA = Path(os.environ.get("WATERWAY_REAL_DATA", Path(__file__).resolve().parents[2] / "shared" / "data" / "real"))
K1S = (-0.15, -0.10, -0.05, -0.02, 0.0, 0.02, 0.05)


def undistort(uv: np.ndarray, cam, k1: float) -> np.ndarray:
    """Pixels undistorted by a radial k1 about the principal point (back in pixels)."""
    K = np.array([[cam.fx, 0, cam.cx], [0, cam.fy, cam.cy], [0, 0, 1]])
    if k1 == 0:
        return uv.copy()
    out = cv2.undistortPoints(uv.reshape(-1, 1, 2).astype(np.float64), K, np.array([k1, 0, 0, 0, 0.0]), P=K)
    return out.reshape(-1, 2)


def homography_residuals(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Residuals (px in b) of the least-squares homography of a fixed match set."""
    H, _ = cv2.findHomography(a, b, 0)
    p = cv2.perspectiveTransform(a.reshape(-1, 1, 2), H).reshape(-1, 2)
    return np.hypot(*(p - b).T)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", type=Path, default=DATA)
    ap.add_argument("--max-dim", type=int, default=2000)
    ap.add_argument("--readout-ms", type=float, default=30.0)
    a = ap.parse_args()
    folder = a.data / "dji_mavic_mini_ilkeston"
    if not folder.is_dir():
        print(f"no real Mavic Mini frames at {folder}", file=sys.stderr)
        return 2
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        s = read_survey(folder)
    cam, xs = s.camera, s.exposures
    load = image_loader(s)
    opts = MatchOptions(max_dim=a.max_dim, n_features=8000)
    feats = [detect_features(load(k), opts) for k in range(len(xs))]
    pos = s.grid_positions()
    height = float(np.median(pos[:, 2] - s.ground_z))
    gsd = height / cam.fx
    print(f"{len(xs)} frames {cam.width}x{cam.height}, f {cam.fx:.0f} px, height {height:.1f} m above take-off, "
          f"GSD {100 * gsd:.2f} cm, distortion in metadata: {cam.has_distortion}")
    per_k1: dict[float, list[float]] = {k: [] for k in K1S}
    resid_all, rows = [], []
    for k in range(len(xs) - 1):
        ua, ub = (m.astype(np.float64) for m in ratio_matches(feats[k], feats[k + 1]))
        if len(ua) < 20:
            print(f"  {xs[k].name}-{xs[k + 1].name}: {len(ua)} matches, skipped")
            continue
        _, inl = cv2.findHomography(ua, ub, cv2.RANSAC, 8.0)
        keep = inl.ravel().astype(bool)
        ua, ub = ua[keep], ub[keep]
        meds = {}
        for k1 in K1S:
            r = homography_residuals(undistort(ua, cam, k1), undistort(ub, cam, k1))
            meds[k1] = float(np.median(r))
            per_k1[k1].append(meds[k1])
        r0 = homography_residuals(ua, ub)
        resid_all.append(r0)
        dt = (xs[k + 1].time - xs[k].time).total_seconds() if xs[k].time and xs[k + 1].time else float("nan")
        base = float(np.hypot(*(pos[k + 1, :2] - pos[k, :2])))
        rows.append((base, dt))
        print(f"  {xs[k].name}-{xs[k + 1].name}: {keep.sum()} inliers, median residual by k1 "
              + " ".join(f"{k1:+.2f}:{m:.2f}" for k1, m in meds.items())
              + f"  baseline {base:.1f} m in {dt:.1f} s")
    if not resid_all:
        print("no pair matched")
        return 1
    print("\nlens (median over pairs of the pair's median residual, px):")
    for k1 in K1S:
        print(f"  k1 {k1:+.2f}: {np.median(per_k1[k1]):.2f}")
    best = min(K1S, key=lambda k1: np.median(per_k1[k1]))
    print(f"  best k1 {best:+.2f}: {np.median(per_k1[best]) / np.median(per_k1[0.0]):.2f}x the residual at k1 = 0")
    r = np.concatenate(resid_all)
    base = float(np.median([b for b, _ in rows]))
    print(f"\nrelief: homography residuals over {len(r)} matches: median {np.median(r):.2f}, p90 "
          f"{np.percentile(r, 90):.2f}, p99 {np.percentile(r, 99):.2f} px; baseline {base:.1f} m")
    for dh in (5.0, 10.0):
        print(f"  parallax of an object {dh:g} m tall: {base * dh / (height - dh) / gsd:.1f} px")
    speeds = [b / dt for b, dt in rows if dt and np.isfinite(dt)]
    if speeds:
        v = float(np.median(speeds))
        move = v * a.readout_ms / 1000 / gsd
        band = 0.1 * cam.height
        print(f"\nrolling shutter: ground speed {v:.1f} m/s (from GNSS fixes); in a {a.readout_ms:g} ms readout the "
              f"image moves {move:.1f} px over the frame height; across a 10 % overlap band the part a "
              f"pinhole pose cannot absorb is {move * band / cam.height:.2f} px")
    return 0


if __name__ == "__main__":
    sys.exit(main())
