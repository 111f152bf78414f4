"""Content checks of ``waterway-inspect``'s inputs, before any work starts: a run folder's JSON
and CSV files have the shape the report and review read, and a survey folder's geometry holds.

Kept apart from the option types and path checks (``cli_args``, which calls these from
``check_paths``); it imports only ``cli_output`` of the CLI modules.
"""

from __future__ import annotations

import json
import warnings
from pathlib import Path
from typing import Any

from .cli_output import say
from .core.errors import InputError, WaterwayError, WaterwayWarning
from .core.runfolder import RunFolder

# --- run folders: JSON and CSV files of the shape the report and review read ---

def _json_object(path: Path) -> dict:
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise InputError("missing: run the pipeline first", path) from None
    except (UnicodeDecodeError, ValueError, RecursionError) as exc:
        raise InputError(f"not valid JSON ({exc})", path) from None
    if not isinstance(doc, dict):
        raise InputError(f"expected a JSON object, found {type(doc).__name__}", path)
    return doc


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _expect(cond: bool, path: Path, what: str) -> None:
    if not cond:
        raise InputError(what, path)


_REGION_COLUMNS = ("id", "area_m2", "centroid_e", "centroid_n", "lat", "lon", "mean_d", "max_d",
                   "bbox_xmin", "bbox_ymin", "bbox_xmax", "bbox_ymax")


def _check_changes_csv(path: Path) -> None:
    import csv

    try:
        with open(path, newline="", encoding="utf-8") as fh:
            reader = csv.DictReader(fh)
            missing = [c for c in _REGION_COLUMNS if c not in (reader.fieldnames or [])]
            _expect(not missing, path, f"missing column(s) {', '.join(missing)}")
            for row in reader:
                for c in _REGION_COLUMNS:
                    try:
                        float(row[c] or "")
                    except (TypeError, ValueError):
                        raise InputError(f"line {reader.line_num}, column {c}: {row[c]!r} is not a number",
                                         path) from None
    except (UnicodeDecodeError, csv.Error) as exc:
        raise InputError(f"not a readable CSV file ({exc})", path) from None


def _check_reviews(path: Path) -> None:
    from shapely.errors import ShapelyError
    from shapely.geometry import shape

    reviews = _json_object(path).get("reviews", [])
    _expect(isinstance(reviews, list), path, "'reviews' is not a list")
    for k, r in enumerate(reviews, start=1):
        _expect(isinstance(r, dict), path, f"review {k} is not an object")
        g = r.get("geometry")
        try:
            ok = isinstance(g, dict) and not shape(g).is_empty
        except (ShapelyError, ValueError, TypeError, KeyError, AttributeError, IndexError):
            ok = False
        _expect(ok, path, f"review {k}: 'geometry' is not a GeoJSON polygon")
        for key, kind in (("change_class", str), ("comment", str), ("reviewer", str), ("source", str)):
            _expect(isinstance(r.get(key, ""), kind), path, f"review {k}: {key!r} is not text")
        _expect(isinstance(r.get("severity", 0), int) and not isinstance(r.get("severity", 0), bool), path,
                f"review {k}: 'severity' is not a whole number")


def _check_region_polygons(path: Path) -> None:
    doc = _json_object(path)
    feats = doc.get("features")
    _expect(isinstance(feats, list), path, "'features' is not a list")
    for k, f in enumerate(feats, start=1):
        ok = isinstance(f, dict) and isinstance(f.get("properties"), dict)
        try:
            ok = ok and int(f["properties"]["id"]) >= 0
        except (KeyError, TypeError, ValueError):
            ok = False
        _expect(ok, path, f"feature {k} has no region id")


def check_run_folder(run_dir: str | Path, review: str | Path | None = None) -> None:
    """A run folder's ``run.json``, ``changes.csv``, ``changes.geojson`` and review file have
    the shape the report reads; raises :class:`InputError` naming the file and the field."""
    d = Path(run_dir)
    folder = RunFolder(d)
    _expect(d.is_dir(), d, "not a run folder (no such folder)")
    path = folder.run_json
    run = _json_object(path)
    for key in ("figures", "parameters", "grid", "timings_s"):
        v = run.get(key)
        _expect(v is None or isinstance(v, dict), path, f"{key!r} is a {type(v).__name__}, expected an object")
    for key in ("crs_epsg", "output_crs_epsg"):
        v = run.get(key)
        _expect(v is None or (isinstance(v, int) and not isinstance(v, bool)), path,
                f"{key!r} is {v!r}, expected an EPSG code")
    _expect(run.get("gsd") is None or _is_number(run["gsd"]), path, "'gsd' is not a number")
    f = run.get("figures") or {}
    for key in ("regions", "changed_area_m2", "common_area_m2", "threshold"):
        _expect(f.get(key) is None or _is_number(f[key]), path, f"figures.{key} is not a number")
    bounds = f.get("class_bounds")
    _expect(bounds is None or (isinstance(bounds, list) and all(_is_number(b) for b in bounds)), path,
            "figures.class_bounds is not a list of numbers")
    change = (run.get("parameters") or {}).get("change", {})
    _expect(isinstance(change, dict), path, "parameters.change is not an object")
    weights = change.get("weights", [])
    _expect(isinstance(weights, list) and all(_is_number(w) for w in weights), path,
            "parameters.change.weights is not a list of numbers")
    if folder.changes_csv.exists():
        _check_changes_csv(folder.changes_csv)
    review_path = Path(review) if review else folder.review_json
    if review_path.exists():
        _check_reviews(review_path)
        _check_region_polygons(folder.changes_geojson)


def check_survey_folder(folder: str | Path, crs: str | None = None, pos: str | None = None,
                        ground: float | None = None, camera: str | None = None) -> None:
    """Read a survey (metadata, or the POS table given) and check its geometry. Its warnings are
    shown only when it fails: otherwise the step that reads it again shows them."""
    from .core.georef.blocks import make_ground
    from .core.georef.intake import check_geometry
    from .core.survey.reader import read_survey

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", WaterwayWarning)
        try:
            survey = read_survey(folder, pos_csv=pos, ground_z=ground, camera=camera,
                                 crs_epsg=int(crs.removeprefix("EPSG:")) if crs else None)
            poses = survey.poses()
            check_geometry(survey, poses, make_ground(survey, ground, None, poses))
            return
        except WaterwayError as exc:
            failure = exc
    for w in caught:
        if issubclass(w.category, WaterwayWarning):
            say(f"warning: {w.message}")
    raise failure
