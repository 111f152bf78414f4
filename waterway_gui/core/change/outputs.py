"""The change map's colours (the paper's gradient-based segmented colouring, Fig. 8) and the
region list as GeoJSON (EPSG:4326, RFC 7946) and CSV, most significant region first."""

from __future__ import annotations

import csv
import io
import json
from dataclasses import fields
from pathlib import Path

import numpy as np
import shapely
from shapely.geometry import mapping, shape

from ..atomic import write_text_atomic
from ..runfolder import RunFolder
from .options import Region

# Light yellow to deep red.
CLASS_COLOURS = np.array([[255, 245, 160], [254, 204, 92], [253, 141, 60], [227, 26, 28],
                          [128, 0, 38]], np.uint8)
REGION_COLUMNS = ["id", "significance", "area_m2", "perimeter_m", "centroid_e", "centroid_n", "lat", "lon",
                  "mean_d", "max_d", "bbox_xmin", "bbox_ymin", "bbox_xmax", "bbox_ymax"]


def coverage_share_pct(changed_area_m2: float, common_area_m2: float | None) -> float | None:
    """The changed area as a percentage of the common coverage (None without a coverage): the
    one share the report, the Change pane and the threshold slider state."""
    if not common_area_m2:
        return None
    return 100.0 * float(changed_area_m2) / float(common_area_m2)


def palette(n: int) -> np.ndarray:
    """``n`` class colours from light yellow to deep red."""
    x = np.linspace(0, 1, n)
    xp = np.linspace(0, 1, len(CLASS_COLOURS))
    return np.stack([np.interp(x, xp, CLASS_COLOURS[:, k]) for k in range(3)], axis=1).astype(np.uint8)


def colour_lut(bounds: list[float], dmax: float = 256.0, size: int = 256) -> np.ndarray:
    """RGBA lookup table over D in [0, dmax): transparent below the threshold, classes above."""
    centres = (np.arange(size) + 0.5) * dmax / size
    lut = np.zeros((size, 4), np.uint8)
    cls = np.clip(np.searchsorted(bounds, centres, side="right") - 1, 0, len(bounds) - 2)
    above = centres > bounds[0]
    pal = palette(len(bounds) - 1)
    lut[above, :3] = pal[cls[above]]
    lut[above, 3] = 255
    return lut


def legend_classes(bounds: list[float]) -> list[tuple[str, tuple[int, int, int]]]:
    """The change classes' legend, the same in the GUI and the report: each class's range of D
    ("42.0 – 66.5") and its colour."""
    pal = palette(len(bounds) - 1)
    return [(f"{lo:.1f} – {hi:.1f}", (int(c[0]), int(c[1]), int(c[2])))
            for lo, hi, c in zip(bounds[:-1], bounds[1:], pal)]


def write_regions(outdir: Path, regions: list[Region], epsg: int) -> None:
    """``changes.geojson`` (EPSG:4326, 7 decimals) and ``changes.csv`` of the changed regions."""
    from pyproj import Transformer

    names = RunFolder(outdir)
    tr = Transformer.from_crs(epsg, 4326, always_xy=True)

    def to_wgs84(xy: np.ndarray) -> np.ndarray:
        # Every vertex of a polygon at once, rounded to 7 decimals (about 1 cm).
        return np.round(np.column_stack(tr.transform(xy[:, 0], xy[:, 1])), 7)

    feats = []
    for r in regions:
        # Not dataclasses.asdict: it deep-copies every polygon's coordinates (4 s for 264 regions).
        props = {f.name: getattr(r, f.name) for f in fields(r) if f.name != "geometry"}
        props["bbox"] = list(r.bbox)
        geom = mapping(shapely.transform(shape(r.geometry), to_wgs84)) if r.geometry else None
        feats.append({"type": "Feature", "properties": props, "geometry": geom})
    write_text_atomic(names.changes_geojson, json.dumps({"type": "FeatureCollection", "features": feats}))
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(REGION_COLUMNS)
    for r in regions:
        w.writerow([r.id, f"{r.significance:.1f}", f"{r.area_m2:.2f}", f"{r.perimeter_m:.2f}", f"{r.centroid_e:.2f}",
                    f"{r.centroid_n:.2f}", f"{r.lat:.8f}", f"{r.lon:.8f}", f"{r.mean_d:.2f}",
                    f"{r.max_d:.2f}"] + [f"{v:.2f}" for v in r.bbox])
    write_text_atomic(names.changes_csv, buf.getvalue())


def write_legend(outdir: Path, bounds: list[float], unit: str, method: str) -> None:
    """``change_legend.json``: class bounds of D, their colours, D's unit and the method."""
    doc = {"bounds": bounds, "colours": palette(len(bounds) - 1).tolist(), "unit": unit, "method": method}
    write_text_atomic(RunFolder(outdir).change_legend, json.dumps(doc, indent=1))
