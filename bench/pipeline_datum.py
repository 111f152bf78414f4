"""Change detection against the truth with the block datum from the GNSS positions (default)
and as the solver left it (``--datum solver``), over several simulated survey pairs.

For each seed: the co-registration residual between the epochs, the offset of the before DOM
against the true orthophoto (px; the GNSS bias, which nothing without ground control removes)
and F1 of the change mask against the truth at D > 15, D > 25, D > 35 and Otsu; "aligned" F1
shifts the truth by that offset first, so it scores the change map rather than the GNSS bias.
Baseline: ``datum="solver"`` in the same process.
Usage: python bench/pipeline_datum.py [SEED ...]   (default seeds 1 2 3; 3 x 10 frames, scale 0.15)
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

import numpy as np
import rasterio
from rasterio.enums import Resampling
from rasterio.vrt import WarpedVRT

from waterway_gui.core.actions import rethreshold
from waterway_gui.core.config import run_config
from waterway_gui.core.georef.registration import block_shifts
from waterway_gui.core.pipeline import run_pipeline
from waterway_gui.core.sim.evaluate import evaluate_against_truth
from waterway_gui.core.sim.simulate import SimConfig, simulate

THRESHOLDS = (15.0, 25.0, 35.0, "otsu")


def dom_offset(dom: Path, truth_ortho: Path) -> tuple[float, float]:
    """Median shift (px) of the DOM against the true orthophoto, by block phase correlation."""
    with rasterio.open(dom) as ds, rasterio.open(truth_ortho) as t:
        with WarpedVRT(t, crs=ds.crs, transform=ds.transform, width=ds.width, height=ds.height,
                       resampling=Resampling.bilinear) as v:
            ref = v.read().mean(axis=0)
        sh = block_shifts(ref, ds.read().mean(axis=0), ds.read_masks(1) > 0, 256)
    return float(np.median(sh[:, 2])), float(np.median(sh[:, 3]))


def one(tmp: Path, seed: int) -> None:
    src = tmp / f"sim{seed}"
    simulate(src, SimConfig(seed=seed, scale=0.15))
    truth = src / "truth"
    for datum in ("solver", "gnss"):
        out = tmp / f"out{seed}_{datum}"
        doc = run_pipeline(run_config({"before": str(src / "before"), "after": str(src / "after"), "out": str(out),
                                       "datum": datum}), steps=("refine", "dom", "detect"))
        dx, dy = dom_offset(out / "before_dom.tif", truth / "before_ortho.tif")
        cells = []
        for th in THRESHOLDS:
            rethreshold(out, th)
            mask, want = out / "change_mask.tif", truth / "change_mask.tif"
            cells.append(f"{evaluate_against_truth(mask, want)['f1']:.3f}/"
                         f"{evaluate_against_truth(mask, want, (dx, dy))['f1']:.3f}")
        print(f"{seed:>4} {datum:<7} {doc['figures']['coreg_residual_px']:9.3f} {np.hypot(dx, dy):10.1f} "
              + " ".join(f"{c:>13}" for c in cells), flush=True)


def main(seeds: list[int]) -> None:
    print(f"{'seed':>4} {'datum':<7} {'coreg px':>9} {'offset px':>10} "
          + " ".join(f"{'F1 ' + str(t) + ' raw/al':>13}" for t in THRESHOLDS))
    with tempfile.TemporaryDirectory() as tmp:
        for seed in seeds:
            one(Path(tmp), seed)


if __name__ == "__main__":
    main([int(a) for a in sys.argv[1:]] or [1, 2, 3])
