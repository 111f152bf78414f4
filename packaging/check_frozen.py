"""Check what packaging/smoke.sh made with the frozen application (run with any Python that has
rasterio and Pillow, e.g. the build venv): the CLI demo's run folder and the GUI screenshots.

Usage: python packaging/check_frozen.py CLI_DEMO_DIR SCREENSHOT.png [SCREENSHOT.png ...]
"""

from __future__ import annotations

import json
import re
import sys
from pathlib import Path

import numpy as np
import rasterio
from PIL import Image


def check_run(out: Path) -> list[str]:
    """Problems found in a run folder written by the frozen ``waterway-inspect demo``."""
    problems = []
    doc = json.loads((out / "run.json").read_text())
    for name in ("before_dom.tif", "after_dom.tif", "change_magnitude.tif", "change_mask.tif"):
        with rasterio.open(out / name) as ds:
            if ds.crs is None or not ds.crs.is_projected:
                problems.append(f"{name}: no projected CRS ({ds.crs})")
            if ds.width < 100 or ds.height < 100:
                problems.append(f"{name}: only {ds.width}x{ds.height} px")
            if name.endswith("_dom.tif"):
                if not ds.overviews(1):
                    problems.append(f"{name}: no internal overviews")
                img = ds.read(1, out_shape=(ds.height // 8, ds.width // 8))
                if float(img.std()) < 5:
                    problems.append(f"{name}: looks blank (std {img.std():.1f})")
    n_regions = sum(1 for _ in (out / "changes.csv").open()) - 1
    pdf = (out / "report.pdf").read_bytes()
    pages = len(re.findall(rb"/Type\s*/Page[^s]", pdf))
    if not pdf.startswith(b"%PDF") or pages < 3:
        problems.append(f"report.pdf: {pages} pages")
    fig = doc["figures"]
    if fig["regions"] != n_regions:
        problems.append(f"run.json says {fig['regions']} regions, changes.csv holds {n_regions}")
    print(f"run folder: EPSG:{doc['crs_epsg']}, {n_regions} regions, {fig['changed_area_m2']:.0f} m2 changed, "
          f"report {pages} pages ({len(pdf) / 1e6:.1f} MB); before seams median "
          f"{fig['before_seam_raw']['median_px']:.2f} px raw, {fig['before_seam_refined']['median_px']:.2f} px refined")
    return problems


def check_screenshot(png: Path) -> list[str]:
    """Problems found in a window screenshot: wrong size, a blank or mostly uniform window."""
    img = np.asarray(Image.open(png).convert("RGB")).astype(np.int16)
    h, w = img.shape[:2]
    centre = img[h // 4: 3 * h // 4, w // 4: 3 * w // 4]
    distinct = len(np.unique(centre.reshape(-1, 3) // 8, axis=0))
    print(f"{png.name}: {w}x{h}, {distinct} distinct colours in the centre")
    problems = []
    if w < 800 or h < 600:
        problems.append(f"{png.name}: {w}x{h}")
    if distinct < 50:
        problems.append(f"{png.name}: the centre of the window shows almost nothing ({distinct} colours)")
    return problems


def main(argv: list[str]) -> int:
    problems = check_run(Path(argv[1]))
    for png in argv[2:]:
        problems += check_screenshot(Path(png))
    for p in problems:
        print("FAIL:", p)
    print("frozen outputs OK" if not problems else f"{len(problems)} problem(s)")
    return 1 if problems else 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv))
