"""The detect step on a large synthetic DOM pair (default 20000 x 20000 px): wall time and peak
RSS, with the ratio to a plain numpy pass over the same data in the same process (read both
DOMs window by window and compute D = sqrt(mean((b - a)^2)) only).
Usage: python bench/detect_big.py [SIZE]
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import cv2
import numpy as np
import rasterio
from rasterio.transform import from_origin
from rasterio.windows import Window

sys.path.insert(0, str(Path(__file__).parent))

from rss import PeakRss  # noqa: E402
from scratch import scratch_dir  # noqa: E402

from waterway_gui.core.actions import detect  # noqa: E402
from waterway_gui.core.change import ChangeOptions  # noqa: E402
from waterway_gui.core.compute import bound_gdal_cache  # noqa: E402

TILE = 2048


def make_pair(folder: Path, size: int) -> tuple[Path, Path]:
    """Textured pair with a 2 % brightness change, a small shift and square changes."""
    rng = np.random.default_rng(0)
    paths = (folder / "before.tif", folder / "after.tif")
    prof = dict(driver="GTiff", width=size, height=size, count=3, dtype="uint8", crs="EPSG:32649",
                transform=from_origin(500000, 3400000, 0.1, 0.1), tiled=True, blockxsize=512, blockysize=512,
                compress="deflate")
    with rasterio.open(paths[0], "w", **prof) as b, rasterio.open(paths[1], "w", **prof) as a:
        for r in range(0, size, TILE):
            for c in range(0, size, TILE):
                h, w = min(TILE, size - r), min(TILE, size - c)
                small = rng.normal(120, 30, (3, h // 8 + 2, w // 8 + 2)).astype(np.float32)
                tex = np.stack([cv2.resize(x, (w + 16, h + 16), interpolation=cv2.INTER_CUBIC) for x in small])
                tex += rng.normal(0, 6, tex.shape).astype(np.float32)
                bb = np.clip(tex[:, :h, :w], 0, 255).astype(np.uint8)
                aa = np.clip(tex[:, 1:h + 1, 2:w + 2] * 1.02 + 3, 0, 255)
                if (r // TILE + c // TILE) % 3 == 0:
                    aa[:, 300:420, 500:640] = np.array([200, 80, 60])[:, None, None]
                win = Window(c, r, w, h)
                b.write(bb, window=win)
                a.write(aa.astype(np.uint8), window=win)
    return paths


def numpy_pass(b_path: Path, a_path: Path) -> float:
    t0 = time.perf_counter()
    with rasterio.open(b_path) as b, rasterio.open(a_path) as a:
        for _, win in b.block_windows(1):
            x = b.read(window=win).astype(np.float32)
            y = a.read(window=win).astype(np.float32)
            np.sqrt(((y - x) ** 2).mean(axis=0))
    return time.perf_counter() - t0


def main(size: int = 20000) -> None:
    # GDAL's block cache as waterway-inspect and waterway-gui set it (unless GDAL_CACHEMAX is
    # given): the default, 5 % of the machine's memory, fills while the pair is written.
    bound_gdal_cache()
    tmp = scratch_dir()
    t0 = time.perf_counter()
    b, a = make_pair(tmp, size)
    print(f"synthetic {size}x{size} pair written in {time.perf_counter() - t0:.0f} s")
    t_np = numpy_pass(b, a)
    with PeakRss() as peak:
        t0 = time.perf_counter()
        res = detect(b, a, tmp / "out", ChangeOptions())
        t_det = time.perf_counter() - t0
    print(f"plain numpy pass: {t_np:.1f} s; detect: {t_det:.1f} s ({t_det / t_np:.1f}x); "
          f"{len(res.regions)} regions; peak RSS {peak.mb:.0f} MB of the process and its workers and "
          f"children (before detect {peak.base_mb:.0f} MB, {(peak.mb - peak.base_mb) * 2**20 / size**2:.1f} "
          "bytes per pixel)")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 20000)
