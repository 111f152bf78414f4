"""One GeoPackage with every vector layer of a run: the changed regions (with the inspector's
review), each flight's frame footprints, exposure points and flight path, in EPSG:4326. Written
by pyogrio (GDAL's OGR), atomically; read by QGIS, ArcGIS and any OGR client."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import shapely
from shapely.geometry import LineString, Point, shape

from ..atomic import atomic_path
from ..runfolder import EPOCHS, RunFolder


def _columns(rows: list[dict]) -> tuple[list[str], list[np.ndarray]]:
    """Attribute columns: numbers as float64 (missing = NaN, written as null), the rest as text."""
    names = list(dict.fromkeys(k for r in rows for k in r))
    data = []
    for k in names:
        vals = [r.get(k) for r in rows]
        if all(v is None or (isinstance(v, (int, float)) and not isinstance(v, bool)) for v in vals):
            data.append(np.array([np.nan if v is None else float(v) for v in vals], dtype=np.float64))
        else:
            data.append(np.array([None if v is None else (json.dumps(v) if isinstance(v, (list, dict)) else str(v))
                                  for v in vals], dtype=object))
    return names, data


def _geojson_layer(path: Path) -> tuple[list, list[dict]]:
    doc = json.loads(path.read_text(encoding="utf-8"))
    feats = [f for f in doc.get("features", []) if f.get("geometry")]
    return [shape(f["geometry"]) for f in feats], [dict(f.get("properties") or {}) for f in feats]


def _exposures(path: Path) -> tuple[list, list[dict]]:
    with open(path, newline="", encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    geoms = [Point(float(r["lon"]), float(r["lat"])) for r in rows]
    props = [{"image": r["image"], "alt": float(r["alt"]), "yaw": float(r["yaw"])} for r in rows]
    return geoms, props


def vector_layers(run_dir: str | Path, regions: str | Path | None = None) -> dict[str, tuple[list, list[dict], str]]:
    """The layers a run has: name -> (geometries, attributes, geometry type). ``regions``: the
    region GeoJSON to use (default: the run's reviewed export if present, else changes.geojson)."""
    run = RunFolder(run_dir)
    out: dict[str, tuple[list, list[dict], str]] = {}
    if regions is None:
        regions = run.changes_reviewed_geojson if run.changes_reviewed_geojson.exists() else run.changes_geojson
    regions = Path(regions)
    if regions.exists():
        g, p = _geojson_layer(regions)
        out["changes"] = (g, p, "Polygon")
    for e in EPOCHS:
        if run.footprints(e).exists():
            g, p = _geojson_layer(run.footprints(e))
            out[f"{e}_footprints"] = (g, p, "Polygon")
        if run.pos_refined(e).exists():
            g, p = _exposures(run.pos_refined(e))
            out[f"{e}_exposures"] = (g, p, "Point")
            if len(g) > 1:
                out[f"{e}_flight_path"] = ([LineString([(pt.x, pt.y) for pt in g])], [{"frames": len(g)}],
                                           "LineString")
    return out


def write_geopackage(run_dir: str | Path, target: str | Path, regions: str | Path | None = None) -> Path | None:
    """Write every vector layer of the run into the GeoPackage ``target`` (None: no layer)."""
    from pyogrio.raw import write

    layers = vector_layers(run_dir, regions)
    if not layers:
        return None
    target = Path(target)
    with atomic_path(target, suffix=".partial.gpkg") as tmp:   # OGR wants the .gpkg extension
        tmp.unlink()     # OGR creates the file; an empty one is not a GeoPackage
        for k, (name, (geoms, props, kind)) in enumerate(layers.items()):
            fields, data = _columns(props)
            wkb = np.array(shapely.to_wkb(np.array(geoms, dtype=object)), dtype=object)
            write(str(tmp), wkb, data, fields, layer=name, driver="GPKG", geometry_type=kind,
                  crs="EPSG:4326", append=k > 0)
    return target
