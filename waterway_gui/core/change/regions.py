"""Changed regions from a thresholded change magnitude, in horizontal row blocks (bounded memory).

Each row block is labelled on its own; labels that touch across row block borders are joined with a
graph connected-components pass, so a region spanning row blocks is one region. Then per-region
statistics, the minimum-area filter, the mask/colour rasters and the polygons are produced row block
by row block. Memory is bounded by one row block, whatever the size of the DOM.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import cv2
import numpy as np
import rasterio
from rasterio.features import shapes
from rasterio.windows import Window
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from shapely.geometry import mapping, shape
from shapely.ops import unary_union

from ..atomic import atomic_path
from ..progress import Progress
from ..runfolder import RunFolder

STRIP_PIXELS = 4_000_000


def row_blocks(height: int, width: int) -> list[tuple[int, int]]:
    """Row ranges of the row blocks for a raster of this size."""
    rows = max(128, int(STRIP_PIXELS // max(width, 1)))
    return [(r, min(r + rows, height)) for r in range(0, height, rows)]


def extract(mask_rows: Callable[[int, int], np.ndarray], valid_rows: Callable[[int, int], np.ndarray],
            d_rows: Callable[[int, int], np.ndarray], profile: dict, transform, workdir: Path,
            min_px: float, progress: Progress, seed: float = 0.0) -> dict:
    """Label, filter and measure the regions; return their pixel statistics and the label raster.

    ``mask_rows(r0, r1)``, ``valid_rows(r0, r1)`` and ``d_rows(r0, r1)`` give the cleaned
    change mask (at the grow level of the hysteresis), the analysed area and D for a range of
    rows. A region is kept if it has ``min_px`` pixels of which a quarter (at least one) reach
    ``seed`` (hysteresis thresholding: seeded at the high level, grown to the low one; a single
    noisy pixel above the seed level does not make a region).
    """
    height, width = profile["height"], profile["width"]
    parts = row_blocks(height, width)
    label_path = workdir / ".labels.tif"
    edges_a, edges_b = [], []
    next_label = 1
    prev = None
    with rasterio.open(label_path, "w", driver="GTiff", width=width, height=height, count=1, dtype="int32",
                       crs=profile.get("crs"), transform=transform, tiled=True, blockxsize=256,
                       blockysize=256, compress="deflate") as lab_ds:
        for k, (r0, r1) in enumerate(parts):
            progress.update(0.70 + 0.08 * k / len(parts), "labelling regions")
            n, lab = cv2.connectedComponents(mask_rows(r0, r1).astype(np.uint8), connectivity=8, ltype=cv2.CV_32S)
            lab = np.where(lab > 0, lab + (next_label - 1), 0).astype(np.int32)
            next_label += n - 1
            if prev is not None:
                for dx in (-1, 0, 1):
                    a = prev[max(0, -dx): width - max(0, dx)]
                    b = lab[0, max(0, dx): width - max(0, -dx)]
                    both = (a > 0) & (b > 0)
                    edges_a.append(a[both])
                    edges_b.append(b[both])
            lab_ds.write(lab, 1, window=Window(0, r0, width, r1 - r0))
            prev = lab[-1].copy()
    n_lab = next_label
    ea = np.concatenate(edges_a) if edges_a else np.zeros(0, np.int64)
    eb = np.concatenate(edges_b) if edges_b else np.zeros(0, np.int64)
    graph = coo_matrix((np.ones(len(ea)), (ea, eb)), shape=(n_lab, n_lab))
    _, root = connected_components(graph, directed=False)
    n_root = int(root.max()) + 1 if len(root) else 1
    area = np.zeros(n_root)
    dsum = np.zeros(n_root)
    dmax = np.zeros(n_root)
    seeds = np.zeros(n_root)
    with rasterio.open(label_path) as lab_ds:
        for k, (r0, r1) in enumerate(parts):
            progress.update(0.78 + 0.05 * k / len(parts), "measuring regions")
            lab = lab_ds.read(1, window=Window(0, r0, width, r1 - r0))
            sel = lab > 0
            rid = root[lab[sel]]
            d = d_rows(r0, r1)[sel]
            area += np.bincount(rid, minlength=n_root)
            dsum += np.bincount(rid, weights=d, minlength=n_root)
            seeds += np.bincount(rid, weights=(d > seed), minlength=n_root)
            np.maximum.at(dmax, rid, d)
    # Label 0 (background) has its own root: never a region.
    keep = (area >= max(min_px, 1)) & (seeds >= max(1.0, min_px / 4))
    keep[root[0]] = False
    return {"root": root, "keep": keep, "area_px": area, "dsum": dsum, "dmax": dmax,
            "label_path": label_path, "parts": parts}


def write_outputs(stats: dict, valid_rows, d_rows, profile: dict, transform, outdir: Path,
                  bounds_fn: Callable[[np.ndarray], list[float]], palette_fn, progress: Progress) -> tuple[list[float], dict, float]:
    """Final mask, colour raster and polygons per kept region; returns class bounds, the
    geometries per region root and the changed pixel count."""
    width = profile["width"]
    root, keep, parts = stats["root"], stats["keep"], stats["parts"]
    prof = {k: v for k, v in profile.items() if k not in ("count", "dtype", "nodata")}
    hist_edges = np.linspace(0, 256, 1025)
    hist = np.zeros(1024)
    geoms: dict[int, list] = {}
    changed = 0

    def kept(lab_ds, k: int, r0: int, r1: int, what: str, start: float):
        """Labels and the kept-region mask of one row block."""
        progress.update(start + 0.07 * k / len(parts), what)
        win = Window(0, r0, width, r1 - r0)
        lab = lab_ds.read(1, window=win)
        return win, lab, (lab > 0) & keep[root[lab]]

    with rasterio.open(stats["label_path"]) as lab_ds:
        with atomic_path(RunFolder(outdir).change_mask) as tmp:
            with rasterio.open(tmp, "w", count=1, dtype="uint8", nodata=255, **prof) as mdst:
                for k, (r0, r1) in enumerate(parts):
                    win, lab, final = kept(lab_ds, k, r0, r1, "writing the change mask", 0.83)
                    valid = valid_rows(r0, r1)
                    mdst.write(np.where(valid, final.astype(np.uint8), 255).astype(np.uint8), 1, window=win)
                    changed += int(final.sum())
                    if final.any():
                        hist += np.histogram(d_rows(r0, r1)[final], bins=hist_edges)[0]
                        ids = np.where(final, root[lab], 0).astype(np.int32)
                        wt = rasterio.windows.transform(win, transform)
                        for geom, val in shapes(ids, mask=final, transform=wt, connectivity=8):
                            geoms.setdefault(int(val), []).append(shape(geom))
        bounds = bounds_fn(hist)
        palette = palette_fn(len(bounds) - 1)
        with atomic_path(RunFolder(outdir).change_color) as tmp:
            with rasterio.open(tmp, "w", count=4, dtype="uint8", photometric="RGB", **prof) as cdst:
                cdst.colorinterp = [rasterio.enums.ColorInterp.red, rasterio.enums.ColorInterp.green,
                                    rasterio.enums.ColorInterp.blue, rasterio.enums.ColorInterp.alpha]
                for k, (r0, r1) in enumerate(parts):
                    win, _, final = kept(lab_ds, k, r0, r1, "writing the colour map", 0.90)
                    rgba = np.zeros((4,) + final.shape, np.uint8)
                    if final.any():   # classes only where a region is (most of a map is not)
                        cls = np.clip(np.searchsorted(bounds, d_rows(r0, r1)[final], side="right") - 1, 0,
                                      len(bounds) - 2)
                        for b in range(3):
                            rgba[b][final] = palette[cls, b]
                        rgba[3][final] = 255
                    cdst.write(rgba, window=win)
    stats["label_path"].unlink(missing_ok=True)
    return bounds, {r: mapping(unary_union(g)) for r, g in geoms.items()}, changed
