"""Validating readers of the files a run folder holds, one per file type, shared by the CLI, the
report and the GUI: run.json, the step files, review.json, changes.csv and changes.geojson, the
residual tables, the refined POS tables and the footprints.

Each reader returns the file's content in the shape its users read it, or raises
:class:`~.errors.InputError` naming the file and the field that is wrong, so a hand-edited or
truncated file gives one clear line and never a TypeError, a KeyError or a hang somewhere later.
"""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

from .errors import InputError

EPOCH_NAMES = ("before", "after")
# The review fields changes.csv carries beside the detector's columns (text, possibly empty).
REVIEW_COLUMNS = ("class", "severity", "comment", "reviewer", "reviewed_at", "source")
# The columns of changes.csv every reader needs, each a number on every row.
REGION_COLUMNS = ("id", "area_m2", "centroid_e", "centroid_n", "lat", "lon", "mean_d", "max_d",
                  "bbox_xmin", "bbox_ymin", "bbox_xmax", "bbox_ymax")
# Columns of the residual table (``<epoch>_ekf.csv``): always there, and numbers where present.
RESIDUAL_COLUMNS = ("image", "strip", "innovation_px")
RESIDUAL_NUMBERS = ("innovation_px", "nis", "nis_bound", "ties_used", "ties_rejected", "d_e", "d_n", "d_u",
                    "d_yaw", "d_pitch", "d_roll", "check_px")


# --- value kinds ---------------------------------------------------------------------------------

Kind = Callable[[Any], bool]


def is_number(v: Any) -> bool:
    """A JSON number (not a boolean)."""
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def is_finite(v: Any) -> bool:
    return is_number(v) and math.isfinite(v)


def is_int(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def is_epsg(v: Any) -> bool:
    return is_int(v) and 0 < v < 1_000_000


def is_text(v: Any) -> bool:
    return isinstance(v, str)


def is_bool(v: Any) -> bool:
    return isinstance(v, bool)


def is_object(v: Any) -> bool:
    return isinstance(v, dict)


def is_list(v: Any) -> bool:
    return isinstance(v, list)


def list_of(kind: Kind) -> Kind:
    def check(v: Any) -> bool:
        return isinstance(v, list) and all(kind(x) for x in v)
    return check


def either(*kinds: Kind) -> Kind:
    def check(v: Any) -> bool:
        return any(k(v) for k in kinds)
    return check


_KIND_NAMES = {is_number: "a number", is_finite: "a finite number", is_int: "a whole number",
               is_epsg: "an EPSG code", is_text: "text", is_bool: "true or false", is_object: "an object",
               is_list: "a list"}


def _describe(kind: Kind) -> str:
    return _KIND_NAMES.get(kind, "of another kind")


def _shown(v: Any) -> str:
    text = json.dumps(v, default=str) if not isinstance(v, str) else repr(v)
    return text if len(text) <= 40 else text[:37] + "..."


def check_fields(doc: dict, fields: dict[str, Kind], path: Path, prefix: str = "",
                 expected: dict[str, str] | None = None) -> None:
    """Each dotted field of ``fields`` present in ``doc`` (and not null) is of its kind; the
    error names the file, the field and what was found."""
    for dotted, kind in fields.items():
        node: Any = doc
        for part in dotted.split("."):
            node = node.get(part) if isinstance(node, dict) else None
        if node is not None and not kind(node):
            want = (expected or {}).get(dotted) or _describe(kind)
            raise InputError(f"field '{prefix}{dotted}' is {_shown(node)}, expected {want}", path)


# --- JSON files ----------------------------------------------------------------------------------

def read_json(path: str | Path, missing: str = "missing") -> Any:
    """The JSON document of ``path``; an error naming the file when it is missing, unreadable,
    not UTF-8, not JSON or nested too deep."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputError(missing, path) from None
    except IsADirectoryError:
        raise InputError("is a folder, expected a file", path) from None
    except UnicodeDecodeError as exc:
        raise InputError(f"not UTF-8 text ({exc.reason} at byte {exc.start})", path) from None
    except OSError as exc:
        raise InputError(f"cannot be read ({exc.strerror or exc})", path) from None
    try:
        return json.loads(text)
    except ValueError as exc:
        raise InputError(f"not valid JSON ({exc})", path) from None
    except RecursionError:
        raise InputError("not valid JSON (nested too deep)", path) from None


def read_json_object(path: str | Path, missing: str = "missing") -> dict:
    """A JSON file that must hold an object."""
    doc = read_json(path, missing)
    if not isinstance(doc, dict):
        raise InputError(f"expected a JSON object, found {_json_kind(doc)}", path)
    return doc


def _json_kind(v: Any) -> str:
    return {dict: "an object", list: "a list", str: "text", bool: "true or false",
            type(None): "null"}.get(type(v), "a number")


def _objects_or_empty(doc: dict, keys: Iterable[str], path: Path, prefix: str = "") -> None:
    """Containers the readers index into: absent or null become ``{}``, anything else but an
    object is an error naming the field."""
    for key in keys:
        v = doc.get(key)
        if v is None:
            doc[key] = {}
        elif not isinstance(v, dict):
            raise InputError(f"field '{prefix}{key}' is {_shown(v)}, expected an object", path)


_CHECK_SUMMARY = {"median_px": is_number, "p95_px": is_number, "count": is_int, "pairs": is_int,
                  "flagged": list_of(is_text), "unverified": list_of(is_text)}
_REPAIR = {"image": is_text, "problem": is_text, "action": is_text}
_RUN_FIELDS: dict[str, Kind] = {
    "schema_version": is_int, "software": is_text, "crs_epsg": is_epsg, "output_crs_epsg": is_epsg,
    "gsd": is_finite, "grid.epsg": is_epsg, "grid.width": is_int, "grid.height": is_int, "grid.xmin": is_finite,
    "grid.ymax": is_finite, "grid.gsd": is_finite, "reused_steps": list_of(is_text),
    "parameters.before": is_text, "parameters.after": is_text, "parameters.out": is_text,
    "parameters.title": is_text, "parameters.refine": is_text, "surveys_relative.before": is_text,
    "surveys_relative.after": is_text,
}
_CHANGE_FIELDS: dict[str, Kind] = {
    "method": is_text, "weights": list_of(is_finite), "threshold": either(is_number, is_text),
    "min_area_m2": is_number, "normalize": is_bool, "coregister": is_bool, "ignore_shadows": is_bool,
    "ignore_vegetation": is_bool, "auto_water": is_bool,
}


def _figure_fields() -> dict[str, Kind]:
    """The figures of run.json that the CLI, the report and the GUI read, with their kinds."""
    fields: dict[str, Kind] = {
        "regions": is_int, "changed_area_m2": is_number, "common_area_m2": is_number, "threshold": is_number,
        "grow_threshold": is_number, "coreg_residual_px": is_number, "coreg_shift_px": list_of(is_number),
        "class_bounds": list_of(is_number), "change_method": is_text, "threshold_method": is_text,
        "change_unit": is_text, "irmad": is_object,
    }
    for e in EPOCH_NAMES:
        fields.update({f"{e}_frames": is_int, f"{e}_start": is_text, f"{e}_repairs": list_of(is_object),
                       f"{e}_skipped": is_list, f"{e}_excluded": is_list})
        for s in ("seam_check", "check", "seam_raw", "seam_refined"):
            fields[f"{e}_{s}"] = is_object
            fields.update({f"{e}_{s}.{k}": kind for k, kind in _CHECK_SUMMARY.items()})
    return fields


_FIGURE_FIELDS = _figure_fields()
_EXPECTED = {"weights": "a list of finite numbers", "class_bounds": "a list of numbers",
             "coreg_shift_px": "a list of numbers", "reused_steps": "a list of step names"}


def check_run_doc(doc: Any, path: Path) -> dict:
    """``doc`` as run.json must be (the containers absent or null made empty objects)."""
    if not isinstance(doc, dict):
        raise InputError(f"expected a JSON object, found {_json_kind(doc)}", path)
    _objects_or_empty(doc, ("parameters", "figures", "timings_s", "surveys_relative"), path)
    if doc.get("grid") is not None and not isinstance(doc["grid"], dict):
        raise InputError(f"field 'grid' is {_shown(doc['grid'])}, expected an object", path)
    check_fields(doc, _RUN_FIELDS, path)
    _objects_or_empty(doc["parameters"], ("change",), path, "parameters.")
    check_fields(doc["parameters"]["change"], _CHANGE_FIELDS, path, "parameters.change.", _EXPECTED)
    figures = doc["figures"]
    check_fields(figures, _FIGURE_FIELDS, path, "figures.", _EXPECTED)
    for e in EPOCH_NAMES:
        for k, r in enumerate(figures.get(f"{e}_repairs") or [], start=1):
            missing = [key for key in _REPAIR if key not in r]
            if missing:
                raise InputError(f"field 'figures.{e}_repairs[{k}]' has no {', '.join(missing)}", path)
            check_fields(r, _REPAIR, path, f"figures.{e}_repairs[{k}].")
    timings = doc["timings_s"]
    bad = next((k for k, v in timings.items() if v is not None and not is_number(v)), None)
    if bad is not None:
        raise InputError(f"field 'timings_s.{bad}' is {_shown(timings[bad])}, expected a number", path)
    return doc


def read_run_doc(path: str | Path) -> dict:
    """run.json, checked field by field."""
    path = Path(path)
    return check_run_doc(read_json(path, "not a run folder (no run.json)"), path)


def read_step_doc(path: str | Path) -> dict:
    """A step file (``step_<name>.json``): what a finished step recorded."""
    path = Path(path)
    doc = read_json_object(path)
    for key in ("figures", "timings_s", "grid"):
        if doc.get(key) is not None and not isinstance(doc[key], dict):
            raise InputError(f"field {key!r} is {_shown(doc[key])}, expected an object", path)
    check_fields(doc, {"key": is_text, "finished": is_text, "gsd": is_finite, "crs_epsg": is_epsg}, path)
    return doc


# --- reviews -------------------------------------------------------------------------------------

_REVIEW_FIELDS: dict[str, Kind] = {"change_class": is_text, "comment": is_text, "reviewer": is_text,
                                   "time": is_text, "source": is_text, "severity": is_int}


def is_polygon(geometry: Any) -> bool:
    """A non-empty GeoJSON Polygon or MultiPolygon shapely can read."""
    from shapely.errors import ShapelyError
    from shapely.geometry import shape

    if not isinstance(geometry, dict) or geometry.get("type") not in ("Polygon", "MultiPolygon"):
        return False
    try:
        g = shape(geometry)
        return not g.is_empty and all(math.isfinite(v) for v in g.bounds)
    except (ShapelyError, ValueError, TypeError, KeyError, AttributeError, IndexError):
        return False


def read_review_doc(path: str | Path) -> list[dict]:
    """The reviews of a review file (``review.json``), each checked: its geometry a polygon, its
    class, comment, reviewer, time and source text, its severity a whole number."""
    path = Path(path)
    doc = read_json_object(path)
    reviews = doc.get("reviews", [])
    if not isinstance(reviews, list):
        raise InputError(f"field 'reviews' is {_shown(reviews)}, expected a list", path)
    for k, r in enumerate(reviews, start=1):
        if not isinstance(r, dict):
            raise InputError(f"review {k} is {_shown(r)}, expected an object", path)
        if not is_polygon(r.get("geometry")):
            raise InputError(f"review {k}: field 'geometry' is not a GeoJSON polygon", path)
        check_fields(r, _REVIEW_FIELDS, path, f"reviews[{k}].")
    return reviews


# --- CSV tables ------------------------------------------------------------------------------------

def read_csv_rows(path: str | Path, required: Iterable[str] = ()) -> tuple[list[str], list[dict[str, str]]]:
    """Header and rows of a CSV file as text; every row as long as the header and every
    ``required`` column present, else an error naming the file, the line and the column."""
    path = Path(path)
    try:
        with open(path, newline="", encoding="utf-8") as fh:
            reader = csv.DictReader(fh)
            header = list(reader.fieldnames or [])
            missing = [c for c in required if c not in header]
            if missing:
                raise InputError(f"missing column(s) {', '.join(missing)}" if header else "empty: no header line",
                                 path)
            rows = []
            for row in reader:
                if None in row or any(v is None for v in row.values()):
                    raise InputError(f"line {reader.line_num}: {len(header)} columns expected", path)
                rows.append(row)
    except FileNotFoundError:
        raise InputError("missing", path) from None
    except UnicodeDecodeError as exc:
        raise InputError(f"not UTF-8 text ({exc.reason} at byte {exc.start})", path) from None
    except csv.Error as exc:
        raise InputError(f"not a readable CSV file ({exc})", path) from None
    except OSError as exc:
        raise InputError(f"cannot be read ({exc.strerror or exc})", path) from None
    return header, rows


def _number(text: str, path: Path, line: int, column: str, empty_ok: bool = False) -> float | None:
    t = text.strip()
    if not t and empty_ok:
        return None
    try:
        return float(t)
    except ValueError:
        raise InputError(f"line {line}, column {column}: {text!r} is not a number", path) from None


def read_region_rows(path: str | Path) -> list[dict[str, str]]:
    """The rows of ``changes.csv`` as written (text), checked: the region columns present and
    numbers, ids whole and distinct, an optional ``significance`` a number or empty."""
    path = Path(path)
    header, rows = read_csv_rows(path, REGION_COLUMNS)
    seen: dict[int, int] = {}
    for line, row in enumerate(rows, start=2):
        for c in REGION_COLUMNS:
            _number(row[c], path, line, c)
        for c in ("significance", "perimeter_m"):
            if c in row:
                _number(row[c], path, line, c, empty_ok=True)
        rid = float(row["id"])
        if not rid.is_integer() or rid < 0:
            raise InputError(f"line {line}, column id: {row['id']!r} is not a region number", path)
        if int(rid) in seen:
            raise InputError(f"lines {seen[int(rid)]} and {line} have the same id {int(rid)}", path)
        seen[int(rid)] = line
    return rows


def read_residual_rows(path: str | Path) -> list[dict[str, str]]:
    """The rows of a residual table (``<epoch>_ekf.csv``): image names, whole strip numbers, and
    numbers (or empty) in the residual columns present."""
    path = Path(path)
    header, rows = read_csv_rows(path, RESIDUAL_COLUMNS)
    numbers = [c for c in RESIDUAL_NUMBERS if c in header]
    for line, row in enumerate(rows, start=2):
        strip = _number(row["strip"], path, line, "strip")
        if not float(strip).is_integer():
            raise InputError(f"line {line}, column strip: {row['strip']!r} is not a strip number", path)
        for c in numbers:
            _number(row[c], path, line, c, empty_ok=True)
    return rows


def read_refined_pos(path: str | Path) -> dict[str, tuple[float, float]]:
    """Image name -> (latitude, longitude) of a refined POS table (``<epoch>_pos_refined.csv``)."""
    path = Path(path)
    _header, rows = read_csv_rows(path, ("image", "lat", "lon"))
    out: dict[str, tuple[float, float]] = {}
    for line, row in enumerate(rows, start=2):
        lat = _number(row["lat"], path, line, "lat")
        lon = _number(row["lon"], path, line, "lon")
        if not (-90 <= lat <= 90 and -180 <= lon <= 180):
            raise InputError(f"line {line}: latitude {lat} / longitude {lon} out of range", path)
        out[row["image"]] = (lat, lon)
    return out


# --- GeoJSON -------------------------------------------------------------------------------------

def _collection(path: Path) -> dict:
    doc = read_json_object(path)
    feats = doc.get("features")
    if not isinstance(feats, list):
        raise InputError(f"field 'features' is {_shown(feats)}, expected a list", path)
    return doc


def read_region_collection(path: str | Path) -> dict:
    """``changes.geojson`` as a whole, its features checked: each an object with a whole region
    ``id`` among its properties and a polygon geometry (or none)."""
    path = Path(path)
    doc = _collection(path)
    for k, f in enumerate(doc["features"], start=1):
        props = f.get("properties") if isinstance(f, dict) else None
        rid = props.get("id") if isinstance(props, dict) else None
        if isinstance(rid, str) and rid.strip().isdigit():
            rid = int(rid)
        if not (is_int(rid) and rid >= 0):
            raise InputError(f"feature {k} has no region id (properties.id)", path)
        if f.get("geometry") is not None and not is_polygon(f["geometry"]):
            raise InputError(f"feature {k} (region {rid}): field 'geometry' is not a GeoJSON polygon", path)
    return doc


def read_region_features(path: str | Path) -> list[dict]:
    """The checked features of ``changes.geojson`` (:func:`read_region_collection`)."""
    return read_region_collection(path)["features"]


def read_footprint_collection(path: str | Path) -> dict:
    """A footprints file (``<epoch>_footprints.geojson``) as a whole, its features checked: an
    image name and a polygon each (features of other geometry kinds are left to the reader to
    skip)."""
    path = Path(path)
    doc = _collection(path)
    for k, f in enumerate(doc["features"], start=1):
        props = f.get("properties") if isinstance(f, dict) else None
        if not (isinstance(props, dict) and isinstance(props.get("image"), str)):
            raise InputError(f"feature {k} has no image name (properties.image)", path)
        g = f.get("geometry")
        if g is not None and not isinstance(g, dict):
            raise InputError(f"feature {k} ({props['image']}): field 'geometry' is not a GeoJSON geometry", path)
        if isinstance(g, dict) and g.get("type") == "Polygon" and not is_polygon(g):
            raise InputError(f"feature {k} ({props['image']}): field 'geometry' is not a GeoJSON polygon", path)
    return doc
