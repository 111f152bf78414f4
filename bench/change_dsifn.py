"""Pooled pixel F1 of the detect step on the real DSIFN pairs, for several variants.

Each 256x256 pair is written as a GeoTIFF pair on a nominal 0.5 m UTM grid and run through
``actions.detect`` exactly as the CLI would; predictions and labels are pooled over all pairs.
Usage: python bench/change_dsifn.py [DATA_DIR]
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

import numpy as np
import rasterio
from PIL import Image
from rasterio.transform import from_origin

from waterway_gui.core.actions import detect
from waterway_gui.core.change import ChangeOptions
from waterway_gui.core.sim.evaluate import scores

DATA = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(__file__).resolve().parents[2] / "shared/data/real/change_pairs_dsifn"

VARIANTS = {
    "plain (paper: no normalisation, Otsu)": dict(normalize=False, smooth_sigma_px=0, morph_radius_px=0, close_radius_px=0,
                                                 min_area_m2=0, coregister=False, auto_water=False, edge_px=0),
    "normalised, Otsu": dict(normalize=True, smooth_sigma_px=0, morph_radius_px=0, close_radius_px=0, min_area_m2=0,
                             coregister=False, auto_water=False, edge_px=0),
    "normalised, smoothed, cleaned, Otsu": dict(coregister=False, auto_water=False, edge_px=0),
    "normalised, smoothed, cleaned, k-sigma": dict(threshold="ksigma", coregister=False, auto_water=False, edge_px=0),
    "normalised, smoothed, cleaned, Otsu on log D": dict(threshold="otsu-log", coregister=False, auto_water=False, edge_px=0),
    "default options": dict(),
}


def _write(path: Path, rgb: np.ndarray) -> None:
    with rasterio.open(path, "w", driver="GTiff", width=rgb.shape[1], height=rgb.shape[0], count=3,
                       dtype="uint8", crs="EPSG:32649", transform=from_origin(500000, 3300000, 0.5, 0.5)) as ds:
        ds.write(np.moveaxis(rgb, 2, 0))


def run(data: Path = DATA) -> dict[str, dict]:
    """Scores per variant."""
    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        pairs = sorted((data / "A").glob("*.png"))
        for p in pairs:
            _write(tmp / f"{p.stem}_a.tif", np.asarray(Image.open(p).convert("RGB")))
            _write(tmp / f"{p.stem}_b.tif", np.asarray(Image.open(data / "B" / p.name).convert("RGB")))
        for name, kw in VARIANTS.items():
            preds, labels = [], []
            for p in pairs:
                detect(tmp / f"{p.stem}_a.tif", tmp / f"{p.stem}_b.tif", tmp / "o", ChangeOptions(**kw))
                with rasterio.open(tmp / "o" / "change_mask.tif") as m:
                    preds.append(m.read(1) == 1)
                labels.append(np.asarray(Image.open(data / "label" / p.name).convert("L")) > 127)
            out[name] = scores(np.concatenate([x.ravel() for x in preds]), np.concatenate([x.ravel() for x in labels]))
    return out


if __name__ == "__main__":
    for name, s in run().items():
        print(f"{name:<45} F1 {s['f1']:.3f}  precision {s['precision']:.3f}  recall {s['recall']:.3f}  IoU {s['iou']:.3f}")
