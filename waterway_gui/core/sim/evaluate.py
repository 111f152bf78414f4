"""Accuracy against the simulator's truth: a change mask against a truth mask (pixel precision,
recall, F1, IoU) and the geometry of a DOM against the true orthophoto (block shifts)."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import rasterio
from rasterio.enums import Resampling
from rasterio.vrt import WarpedVRT

from ..survey.pos import PosRecord
from ..survey.reader import Survey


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


def survey_with_true_pos(survey: Survey, truth_poses: str | Path) -> Survey:
    """The survey with the simulator's true poses (``truth/{epoch}_poses.json``) as its POS: the
    DOM it gives is the floor of any refinement (rendering, resampling and mosaicking only)."""
    table = {}
    for r in json.loads(Path(truth_poses).read_text()):
        t = r["true"]
        table[r["recorded"]["image"]] = PosRecord(r["recorded"]["image"], t["lat"], t["lon"], t["z"],
                                                  t["yaw"], t["pitch"], t["roll"])
    return survey.with_pos(table, "truth poses")


def _phase_shift(ref: np.ndarray, mov: np.ndarray, win: np.ndarray) -> tuple[float, float, float]:
    (dx, dy), resp = cv2.phaseCorrelate(ref - ref.mean(), mov - mov.mean(), win)
    return float(dx), float(dy), float(resp)


def _shifted_block(img: np.ndarray, x: int, y: int, size: int, s: np.ndarray, margin: int = 8) -> np.ndarray:
    """``img(x' - s)`` over the ``size`` square block at (x, y): a cut at the nearest whole offset,
    the remainder (at most half a pixel) applied exactly, as a Fourier phase ramp, on a region
    ``margin`` wider (edge cells repeated outside the raster)."""
    h, w = img.shape
    n = np.rint(s).astype(int)
    f = s - n
    full = size + 2 * margin
    xs = np.clip(np.arange(x - n[0] - margin, x - n[0] - margin + full), 0, w - 1)
    ys = np.clip(np.arange(y - n[1] - margin, y - n[1] - margin + full), 0, h - 1)
    region = img[np.ix_(ys, xs)].astype(np.float64)
    fy, fx = np.fft.fftfreq(full)[:, None], np.fft.fftfreq(full)[None, :]
    out = np.fft.ifft2(np.fft.fft2(region) * np.exp(-2j * np.pi * (fx * f[0] + fy * f[1]))).real
    return out[margin:margin + size, margin:margin + size]


def _ls_shift(ref: np.ndarray, mov: np.ndarray, win: np.ndarray) -> tuple[float, float]:
    """The small shift of ``mov`` against ``ref`` (``mov(x) = g ref(x - d) + c``) by windowed
    least squares on the gradient (one Gauss-Newton step; gain and offset solved with it)."""
    gy, gx = np.gradient(ref)
    w = np.sqrt(win).ravel()
    A = np.column_stack([ref.ravel(), np.ones(ref.size), -gx.ravel(), -gy.ravel()]) * w[:, None]
    p = np.linalg.lstsq(A, mov.ravel() * w, rcond=None)[0]
    return float(p[2] / p[0]), float(p[3] / p[0])


def _refine_shift(ref: np.ndarray, x: int, y: int, mov: np.ndarray, win: np.ndarray, s: np.ndarray,
                  iters: int = 10, tol: float = 0.002, max_move: float = 1.0) -> np.ndarray:
    """The shift of ``mov`` (the block at (x, y)) against ``ref``, refined from the phase
    correlation's ``s``: the reference is moved by the estimate (exactly, :func:`_shifted_block`)
    and the residual measured by windowed least squares (:func:`_ls_shift`), until under ``tol``.

    ``cv2.phaseCorrelate``'s sub-pixel peak is exact at whole-pixel shifts only: it weights every
    frequency alike (the blur before it does not low-pass a whitened spectrum) and takes a
    centroid, and errs by a content-dependent 0.1-0.3 px per block in between. Least squares
    weights the frequencies by the blocks' own energy. A block that does not converge, or moves
    more than ``max_move`` from ``s`` (an unstable match: water, no texture), keeps ``s``."""
    s0 = np.asarray(s, float)
    est = s0.copy()
    for _ in range(iters):
        dx, dy = _ls_shift(_shifted_block(ref, x, y, mov.shape[0], est), mov, win)
        est = est + (dx, dy)
        if not np.isfinite(est).all() or np.hypot(*(est - s0)) > max_move:
            return s0
        if np.hypot(dx, dy) < tol:
            return est
    return s0


def _stats(v: np.ndarray) -> dict:
    if not len(v):
        return {"median": float("nan"), "p95": float("nan"), "rms": float("nan")}
    return {"median": float(np.median(v)), "p95": float(np.percentile(v, 95)),
            "rms": float(np.sqrt(np.mean(v ** 2)))}


def _similarity_residuals(p: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, float, float]:
    """Residuals of the least-squares 2D similarity p -> q, its rotation (deg) and scale."""
    c = p.mean(axis=0)
    x, y = (p - c).T
    A = np.zeros((2 * len(p), 4))
    A[0::2] = np.column_stack([x, -y, np.ones_like(x), np.zeros_like(x)])
    A[1::2] = np.column_stack([y, x, np.zeros_like(x), np.ones_like(x)])
    a, b, tx, ty = np.linalg.lstsq(A, q.ravel(), rcond=None)[0]
    fit = (A @ np.array([a, b, tx, ty])).reshape(-1, 2)
    return q - fit, float(np.degrees(np.arctan2(b, a))), float(np.hypot(a, b))


def dom_geometry_error(dom_path: str | Path, truth_ortho_path: str | Path, block_m: float = 12.0,
                       min_response: float = 0.15, min_texture: float = 4.0,
                       min_valid: float = 0.95, refine: bool = True) -> dict:
    """Geometric error of a DOM against the true orthophoto, in DOM pixels, by block phase
    correlation (Hanning window) refined by least squares, independent of the pipeline's tie
    matching.

    The truth is resampled onto the DOM grid; blocks of about ``block_m`` metres valid in both
    and textured in both are correlated, those answering above ``min_response`` kept. A first
    pass on blocks four times larger gives the DOM's overall offset, from which each block
    searches (twice, re-centred), so offsets beyond a quarter block are still measured. With
    ``refine`` (default) each block's sub-pixel shift is then iterated to the point where the
    reference moved by it matches the block (:func:`_refine_shift`). Without it (the figures of
    earlier versions) the sub-pixel part is phase correlation's, whose error away from whole-pixel
    shifts reached 0.14-0.28 px per block and axis on a DOM without ground control (a few pixels
    off the truth): the bundle adjustment's DOM of the rendered real-imagery survey of
    ``bench/ekf_vs_ba.py`` read local p95 0.65 px, refined 0.20 px, and on its blocks off the
    water the refined shifts agree with the displacement its poses predict to 0.02 px RMS
    (0.2 px unrefined). Figures:
    ``raw`` shift magnitudes (with the GNSS offset of a block without ground control), ``shape``
    the residual after the best 2D similarity of block centres to shifted centres (the DOM's
    internal distortion), ``local`` the shift difference between 4-neighbour blocks (what a
    seam shows), ``matched_fraction`` of the tested blocks (a scrambled DOM matches few).
    """
    with rasterio.open(dom_path) as ds:
        dom = ds.read().astype(np.float32).mean(axis=0)
        valid = ds.read_masks(1) > 0
        gsd = abs(ds.transform.a)
        with rasterio.open(truth_ortho_path) as t, WarpedVRT(
                t, crs=ds.crs, transform=ds.transform, width=ds.width, height=ds.height,
                resampling=Resampling.bilinear) as vt:
            ref = vt.read().astype(np.float32).mean(axis=0)
            rvalid = vt.read_masks(1) > 0
    # Suppress frequencies near Nyquist, where resampling aliases bias the sub-pixel peak.
    dom, ref = cv2.GaussianBlur(dom, (0, 0), 1.0), cv2.GaussianBlur(ref, (0, 0), 1.0)
    h, w = dom.shape
    # cv2.phaseCorrelate pads odd or non-optimal sizes and is then half a pixel off: even
    # optimal DFT sizes only.
    b = max(int(round(block_m / gsd)), 16)
    while b % 2 or cv2.getOptimalDFTSize(b) != b:
        b += 1

    def cut(img, m, x, y, size):
        if x < 0 or y < 0 or x + size > w or y + size > h or m[y:y + size, x:x + size].mean() < min_valid:
            return None
        a = img[y:y + size, x:x + size].astype(np.float64)
        return a if a.std() >= min_texture else None

    big = 4 * b
    win_big = cv2.createHanningWindow((big, big), cv2.CV_64F)
    coarse = []
    for y in range(0, h - big + 1, big):
        for x in range(0, w - big + 1, big):
            a, m = cut(ref, rvalid, x, y, big), cut(dom, valid, x, y, big)
            if a is not None and m is not None:
                dx, dy, resp = _phase_shift(a, m, win_big)
                if resp >= min_response:
                    coarse.append((dx, dy))
    g = np.rint(np.median(coarse, axis=0)).astype(int) if coarse else np.zeros(2, int)
    win = cv2.createHanningWindow((b, b), cv2.CV_64F)
    rows, tested = [], 0
    for i, y in enumerate(range(0, h - b + 1, b)):
        for j, x in enumerate(range(0, w - b + 1, b)):
            m = cut(dom, valid, x, y, b)
            if m is None or cut(ref, rvalid, x, y, b) is None or cut(ref, rvalid, x - g[0], y - g[1], b) is None:
                continue
            tested += 1
            off, res = g.copy(), None
            for _ in range(2):
                a = cut(ref, rvalid, x - off[0], y - off[1], b)
                if a is None:
                    break
                res = _phase_shift(a, m, win)
                if np.hypot(res[0], res[1]) <= 2.0:
                    break
                off = off + np.rint(res[:2]).astype(int)
                res = None
            if res is not None and res[2] >= min_response:
                s = off + np.array(res[:2])
                if refine:
                    s = _refine_shift(ref, x, y, m, win, s)
                rows.append((i, j, x + b / 2, y + b / 2, s[0], s[1]))
    r = np.array(rows).reshape(-1, 6)
    d = r[:, 4:6]
    out = {"blocks": len(r), "tested": tested, "matched_fraction": len(r) / tested if tested else 0.0,
           "block_px": b, "gsd_m": gsd,
           "offset_px": [float(v) for v in np.median(d, axis=0)] if len(r) else [float("nan")] * 2,
           "raw": _stats(np.hypot(d[:, 0], d[:, 1]))}
    if len(r) >= 3:
        resid, rot, scale = _similarity_residuals(r[:, 2:4], r[:, 2:4] + d)
        out["shape"] = _stats(np.hypot(resid[:, 0], resid[:, 1]))
        out["similarity"] = {"rotation_deg": rot, "scale": scale}
    else:
        out["shape"] = _stats(np.array([]))
        out["similarity"] = {"rotation_deg": float("nan"), "scale": float("nan")}
    index = {(int(i), int(j)): k for k, (i, j) in enumerate(r[:, :2])}
    diffs = [np.hypot(*(d[k] - d[index[(i + di, j + dj)]]))
             for (i, j), k in index.items() for di, dj in ((0, 1), (1, 0)) if (i + di, j + dj) in index]
    out["local"] = {**_stats(np.array(diffs)), "pairs": len(diffs)}
    return out
