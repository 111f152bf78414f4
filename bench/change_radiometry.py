"""Change detection on real imagery: F1, precision, recall and region count against truth, for
the paper's plain multi-band difference (the baseline, same run) and this project's methods.

Cases:
- ``dsifn``: the 10 real DSIFN pairs (256x256 tiles, real seasons and camera response), each
  written as a GeoTIFF pair on a nominal 0.5 m grid; pixels pooled over the pairs.
- ``survey dsifn sN``: whole surveys rendered from the DSIFN tiles by the simulator (10 %
  overlap, POS errors), refined and orthorectified by the pipeline; the after epoch shows the
  tiles' after images with their real radiometric differences; truth is the simulator's mask.
- ``survey demo``: the built-in synthetic survey, where the epochs differ only by the changes
  (and the simulator's small gain).
- ``demo + radiometry``: the demo's after DOM with a gain/gamma/white-balance change and
  synthetic cast shadows, the same truth.

Usage: python bench/change_radiometry.py [--data DIR] [--cache DIR] [--quick]
Prints one row per case and method; the ratio column is F1 over the plain method's in that case.
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import cv2
import numpy as np
import rasterio
from PIL import Image
from rasterio.transform import from_origin

from waterway_gui.core.actions import detect
from waterway_gui.core.change import ChangeOptions
from waterway_gui.core.config import run_config
from waterway_gui.core.pipeline import run_pipeline
from waterway_gui.core.runfolder import RunFolder
from waterway_gui.core.sim.evaluate import evaluate_against_truth, scores
from waterway_gui.core.sim.simulate import SimConfig, simulate

PLAIN = dict(method="difference", threshold="otsu", normalize=False, smooth_sigma_px=0, morph_radius_px=0,
             close_radius_px=0, min_area_m2=0, merge_m=0, hysteresis=1.0, coregister=False, auto_water=False, edge_px=0)
METHODS = {
    "paper plain (difference, Otsu)": PLAIN,
    "difference, Otsu, hysteresis 0.6": dict(method="difference", threshold="otsu"),
    "irmad, Otsu, hysteresis 0.6": dict(method="irmad", threshold="otsu"),
    "irmad, chi2 p=0.999, hysteresis 0.6": dict(method="irmad", threshold="chi2"),
}


def _write(path: Path, rgb: np.ndarray) -> None:
    with rasterio.open(path, "w", driver="GTiff", width=rgb.shape[1], height=rgb.shape[0], count=3,
                       dtype="uint8", crs="EPSG:32649", transform=from_origin(500000, 3300000, 0.5, 0.5)) as ds:
        ds.write(np.moveaxis(rgb, 2, 0))


def true_regions(mask: np.ndarray) -> int:
    """Number of true changes: 8-connected components of the truth mask."""
    return cv2.connectedComponents(mask.astype(np.uint8), connectivity=8)[0] - 1


def dsifn_case(data: Path, tmp: Path, kw: dict) -> tuple[dict, int, int]:
    d = data / "change_pairs_dsifn"
    preds, labels, nreg, ntrue = [], [], 0, 0
    for p in sorted((d / "A").glob("*.png")):
        a, b = tmp / f"{p.stem}_a.tif", tmp / f"{p.stem}_b.tif"
        if not b.exists():
            _write(a, np.asarray(Image.open(p).convert("RGB")))
            _write(b, np.asarray(Image.open(d / "B" / p.name).convert("RGB")))
        res = detect(a, b, tmp / "o", ChangeOptions(**{**dict(coregister=False, auto_water=False,
                                                                      edge_px=0), **kw}))
        nreg += len(res.regions)
        with rasterio.open(RunFolder(tmp / "o").change_mask) as m:
            preds.append(m.read(1) == 1)
        lab = np.asarray(Image.open(d / "label" / p.name).convert("L")) > 127
        labels.append(lab)
        ntrue += true_regions(lab)
    return scores(np.concatenate([x.ravel() for x in preds]), np.concatenate([x.ravel() for x in labels])), nreg, ntrue


def survey_doms(cache: Path, name: str, cfg: SimConfig) -> Path:
    """Simulate a survey pair and run the pipeline up to the DOMs (cached between runs)."""
    root = cache / name
    run = root / "run"
    if not RunFolder(run).dom("after").exists():
        if not (root / "survey" / "truth" / "scene.json").exists():
            simulate(root / "survey", cfg)
        run_pipeline(run_config({"before": str(root / "survey" / "before"), "after": str(root / "survey" / "after"),
                                 "out": str(run)}), steps=["refine", "dom"])
    return root


def radiometric_copy(dom: Path, out: Path, seed: int = 0) -> Path:
    """The DOM with a gain/gamma/white-balance change and synthetic cast shadows."""
    rng = np.random.default_rng(seed)
    with rasterio.open(dom) as src:
        prof = src.profile
        rgb = src.read().astype(np.float32)
        mask = src.read_masks(1)
    x = np.clip(rgb / 255.0, 0, 1) ** 1.25 * 255.0
    x *= np.array([1.12, 1.0, 0.85], np.float32)[:, None, None]
    x = x * 0.9 + 12.0
    h, w = x.shape[1:]
    shade = np.ones((h, w), np.float32)
    for _ in range(12):
        cx, cy, r = rng.integers(0, w), rng.integers(0, h), rng.integers(15, 60)
        cv2.ellipse(shade, (int(cx), int(cy)), (int(r), int(r // 2)), float(rng.uniform(0, 180)), 0, 360, 0.45, -1)
    shade = cv2.GaussianBlur(shade, (0, 0), 3)
    x *= shade[None]
    with rasterio.open(out, "w", **prof) as dst:
        dst.write(np.clip(np.rint(x), 0, 255).astype(np.uint8))
        dst.write_mask(mask)
    return out


def survey_case(root: Path, kw: dict, after: Path | None = None) -> tuple[dict, int, int]:
    run = RunFolder(root / "run")
    out = root / "detect"
    res = detect(run.dom("before"), after or run.dom("after"), out, ChangeOptions(**kw))
    ev = evaluate_against_truth(RunFolder(out).change_mask, root / "survey" / "truth" / "change_mask.tif")
    with rasterio.open(root / "survey" / "truth" / "change_mask.tif") as t:
        ntrue = true_regions(t.read(1) > 0)
    return ev, len(res.regions), ntrue


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", default=str(Path(__file__).resolve().parents[2] / "shared" / "data" / "real"))
    ap.add_argument("--cache", default=str(Path(tempfile.gettempdir()) / "waterway_bench_change"))
    ap.add_argument("--quick", action="store_true", help="DSIFN pairs and one rendered survey only")
    ap.add_argument("--skip-pairs", action="store_true", help="rendered surveys only")
    args = ap.parse_args()
    data, cache = Path(args.data), Path(args.cache)
    cache.mkdir(parents=True, exist_ok=True)
    cases = {} if args.skip_pairs else {"dsifn pairs": lambda kw: dsifn_case(data, cache / "dsifn", kw)}
    (cache / "dsifn").mkdir(exist_ok=True)
    seeds = [1] if args.quick else [1, 2]
    for s in seeds:
        root = survey_doms(cache, f"dsifn_s{s}", SimConfig(seed=s, texture="dsifn", texture_dir=str(data)))
        cases[f"survey dsifn s{s}"] = lambda kw, root=root: survey_case(root, kw)
    if not args.quick:
        demo = survey_doms(cache, "demo", SimConfig())
        cases["survey demo"] = lambda kw: survey_case(demo, kw)
        shaded = radiometric_copy(RunFolder(demo / "run").dom("after"), cache / "demo_after_radiometry.tif")
        cases["demo + radiometry"] = lambda kw: survey_case(demo, kw, shaded)
    print(f"{'case':<20} {'method':<34} {'F1':>6} {'ratio':>6} {'prec':>6} {'rec':>6} {'regions':>8} {'true':>5}")
    for case, fn in cases.items():
        base = None
        for name, kw in METHODS.items():
            s, nreg, ntrue = fn(kw)
            base = s["f1"] if base is None else base
            ratio = s["f1"] / base if base else float("nan")
            print(f"{case:<20} {name:<34} {s['f1']:6.3f} {ratio:6.2f} {s['precision']:6.3f} {s['recall']:6.3f} "
                  f"{nreg:8d} {ntrue:5d}", flush=True)


if __name__ == "__main__":
    main()
