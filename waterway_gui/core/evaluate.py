"""Accuracy of a change mask against a truth mask (pixel precision, recall, F1, IoU)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import rasterio
from rasterio.enums import Resampling
from rasterio.vrt import WarpedVRT


def scores(pred: np.ndarray, truth: np.ndarray, valid: np.ndarray | None = None) -> dict:
    """Pixel precision, recall, F1 and IoU of boolean masks."""
    v = np.ones(pred.shape, bool) if valid is None else valid
    p, t = pred[v].astype(bool), truth[v].astype(bool)
    tp, fp, fn = float((p & t).sum()), float((p & ~t).sum()), float((~p & t).sum())
    prec = tp / (tp + fp) if tp + fp else 0.0
    rec = tp / (tp + fn) if tp + fn else 0.0
    f1 = 2 * prec * rec / (prec + rec) if prec + rec else 0.0
    iou = tp / (tp + fp + fn) if tp + fp + fn else 0.0
    return {"precision": prec, "recall": rec, "f1": f1, "iou": iou, "tp": tp, "fp": fp, "fn": fn}


def evaluate_against_truth(mask_path: str | Path, truth_path: str | Path,
                           shift_px: tuple[float, float] = (0.0, 0.0)) -> dict:
    """Scores of ``change_mask.tif`` (1 change, 0 none, 255 nodata) against a truth raster;
    ``shift_px`` moves the truth by (dx, dy) mask pixels first (to score a map whose DOM keeps a
    known offset, e.g. the GNSS bias, against truth in true coordinates)."""
    with rasterio.open(mask_path) as m:
        pred = m.read(1)
        tr = m.transform * rasterio.Affine.translation(-shift_px[0], -shift_px[1])
        with rasterio.open(truth_path) as t, WarpedVRT(t, crs=m.crs, transform=tr, width=m.width,
                                                       height=m.height, resampling=Resampling.nearest) as vt:
            truth = vt.read(1)
            tvalid = vt.read_masks(1) > 0
    valid = (pred != 255) & tvalid
    return scores(pred == 1, truth > 0, valid)
