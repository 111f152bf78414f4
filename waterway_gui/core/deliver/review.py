"""Inspector review of detected changes: class, severity and comment per region, kept in a JSON
file beside the run and re-attached to the regions of a new detection by polygon overlap.

The inspector can also edit the region list: draw a region the detector missed (``manual``),
merge several regions into one (``merged``) or cut one in parts (``split``). Such a review
carries its own geometry and replaces the detected regions it covers, also after a rerun of
detection; :func:`reviewed_regions` gives the resulting list."""

from __future__ import annotations

import csv
import datetime as dt
import io
import json
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
import shapely
from shapely.geometry import LineString, Polygon, mapping, shape
from shapely.ops import split as shp_split
from shapely.ops import unary_union

from ..atomic import write_text_atomic
from ..change.options import significance_of
from ..errors import InputError, WaterwayError
from ..runfiles import read_region_collection, read_region_features, read_review_doc
from ..runfolder import RunFolder

CLASSES = ("erosion", "scour", "deposition", "rockfall / collapse", "revetment or dike damage",
           "new construction", "encroachment", "vegetation", "water-level effect", "false alarm", "other")
FALSE_ALARM = "false alarm"
EDIT_SOURCES = ("manual", "merged", "split")
COVERED = 0.5  # a detected region more than half covered by inspector-made regions is replaced
# A part of a split smaller than this (m², or this share of the region) is a sliver the cut line
# left at a corner of the pixel outline: it joins the neighbouring part instead of standing alone.
SLIVER_M2 = 0.25
SLIVER_SHARE = 0.005
# Decimals of the reviewed deliverables' figures: areas to 0.1 m², coordinates to 0.01 m.
DECIMALS = {"significance": 1, "area_m2": 1, "perimeter_m": 1, "centroid_e": 2, "centroid_n": 2, "lat": 8,
            "lon": 8, "mean_d": 2, "max_d": 2, "bbox_xmin": 2, "bbox_ymin": 2, "bbox_xmax": 2, "bbox_ymax": 2}
# What every feature of changes.geojson and row of changes.csv says of the inspector's review.
REVIEW_FIELDS = ("class", "severity", "comment", "reviewer", "reviewed_at", "source")


class ReviewError(InputError):
    """A review file cannot be read."""


@dataclass
class Review:
    """The inspector's decision on one region (geometry in the run's working CRS)."""

    geometry: dict
    change_class: str = ""
    severity: int = 0
    comment: str = ""
    reviewer: str = ""
    time: str = ""
    source: str = "detected"

    @property
    def reviewed(self) -> bool:
        return bool(self.change_class)


@dataclass
class ReviewSet:
    """All reviews of a run."""

    reviews: list[Review] = field(default_factory=list)
    # Shapely geometry per review, rebuilt only when a review's geometry is replaced: matching
    # many regions against many reviews would otherwise rebuild every polygon on every test.
    _shapes: dict = field(default_factory=dict, repr=False, compare=False)

    def shape_of(self, r: Review):
        """``r``'s polygon as a shapely geometry (cached)."""
        cached = self._shapes.get(id(r))
        if cached is None or cached[0] is not r.geometry:
            cached = self._shapes[id(r)] = (r.geometry, shape(r.geometry))
        return cached[1]

    def save(self, path: str | Path) -> None:
        """Write atomically as JSON."""
        write_text_atomic(path, json.dumps({"format": 1, "reviews": [asdict(r) for r in self.reviews]}, indent=1))

    def set(self, geometry: dict, change_class: str, severity: int, comment: str, reviewer: str = "",
            source: str = "detected") -> Review:
        """Record (or update) the review of the region with this geometry; ``source`` says whether
        it is a detected region or one the inspector made (manual, merged, split)."""
        if change_class and change_class not in CLASSES:
            raise ReviewError(f"unknown class {change_class!r} (one of: {', '.join(CLASSES)})")
        edit = source in EDIT_SOURCES
        r = self.match(geometry, sources=EDIT_SOURCES if edit else ("detected",))
        if r is None:
            r = Review(geometry, source=source)
            self.reviews.append(r)
        r.geometry, r.change_class, r.severity, r.comment = geometry, change_class, int(severity), comment
        r.reviewer, r.time = reviewer, _now()
        return r

    def match(self, geometry: dict, min_overlap: float = 0.3,
              sources: tuple[str, ...] | None = None) -> Review | None:
        """The review whose region overlaps ``geometry`` most (intersection over the smaller area),
        among reviews of the given sources (all by default)."""
        g = shape(geometry)
        best, score = None, min_overlap
        for r in self.reviews:
            if sources is not None and r.source not in sources:
                continue
            h = self.shape_of(r)
            if not g.intersects(h):
                continue
            inter = g.intersection(h).area / max(min(g.area, h.area), 1e-9)
            if inter > score:
                best, score = r, inter
        return best

    def edits(self) -> list[Review]:
        """The regions the inspector drew, merged or split, in the order they were made."""
        return [r for r in self.reviews if r.source in EDIT_SOURCES]

    def add_manual(self, ring: list[tuple[float, float]], reviewer: str = "") -> Review:
        """A region the detector missed, drawn by hand as a polygon ring in the working CRS."""
        poly = Polygon(ring)
        if len(ring) < 3 or not poly.is_valid or poly.area <= 0:
            poly = poly.buffer(0)
            if poly.is_empty or poly.area <= 0:
                raise ReviewError("a hand-drawn region needs at least three points enclosing an area")
        r = Review(mapping(poly), source="manual", reviewer=reviewer, time=_now())
        self.reviews.append(r)
        return r

    def merge(self, geometries: list[dict], reviewer: str = "") -> Review:
        """One region made of several (their union); the first reviewed member's class,
        severity and comment carry over, the members' own reviews are replaced."""
        if len(geometries) < 2:
            raise ReviewError("select at least two regions to merge")
        members = [self._own_review(g) for g in geometries]
        carried = next((m for m in members if m is not None and m.reviewed), None)
        for m in members:
            if m is not None and m in self.reviews:
                self.reviews.remove(m)
        union = unary_union([shape(g) for g in geometries])
        r = Review(mapping(union), source="merged", reviewer=reviewer, time=_now())
        if carried is not None:
            r.change_class, r.severity, r.comment = carried.change_class, carried.severity, carried.comment
        self.reviews.append(r)
        return r

    def split(self, geometry: dict, line: list[tuple[float, float]], reviewer: str = "") -> list[Review]:
        """Cut a region along a polyline drawn across it; each part keeps the region's review.
        Slivers the line cuts off the outline's corners join their neighbour (:data:`SLIVER_M2`)."""
        if len(line) < 2:
            raise ReviewError("a cut line needs at least two points")
        whole = shape(geometry)
        pieces = [p for p in shp_split(whole, LineString(line)).geoms if p.area > 0]
        parts = absorb_slivers(pieces, max(SLIVER_M2, SLIVER_SHARE * whole.area))
        if len(parts) < 2:
            raise ReviewError("the cut line must cross the region from one side to the other")
        own = self._own_review(geometry)
        if own is not None:
            self.reviews.remove(own)
        out = []
        for p in parts:
            r = Review(mapping(p), source="split", reviewer=reviewer, time=_now())
            if own is not None:
                r.change_class, r.severity, r.comment = own.change_class, own.severity, own.comment
            self.reviews.append(r)
            out.append(r)
        return out

    def remove_edit(self, geometry: dict) -> bool:
        """Delete an inspector-made region (e.g. a hand-drawn one drawn by mistake)."""
        r = self._own_review(geometry)
        if r is None or r.source not in EDIT_SOURCES:
            return False
        self.reviews.remove(r)
        return True

    def _own_review(self, geometry: dict) -> Review | None:
        """The review that belongs to this region: an edit with (almost) this very geometry, else
        the detected-region review that overlaps it."""
        g = shape(geometry)
        for r in self.edits():
            h = self.shape_of(r)
            if g.symmetric_difference(h).area <= 1e-6 * max(g.area, 1e-9):
                return r
        return self.match(geometry, sources=("detected",))


def absorb_slivers(pieces: list, min_area: float) -> list:
    """The pieces of at least ``min_area``, each sliver (a smaller piece) joined to the large piece
    it shares the longest edge with (else the nearest); every part valid. No large piece: []."""
    big = [p for p in pieces if p.area >= min_area]
    if not big:
        return []
    for s in (p for p in pieces if p.area < min_area):
        shared = [s.boundary.intersection(b.boundary).length for b in big]
        k = int(np.argmax(shared)) if max(shared) > 0 else int(np.argmin([s.distance(b) for b in big]))
        big[k] = unary_union([big[k], s])
    return [p if p.is_valid else p.buffer(0) for p in big]


def _now() -> str:
    return dt.datetime.now().isoformat(timespec="seconds")


def load_reviews(path: str | Path) -> ReviewSet:
    """Read a review file (an empty set if it does not exist), checked by
    :func:`~..runfiles.read_review_doc`; a :class:`ReviewError` names the file and the field."""
    path = Path(path)
    if not path.exists():
        return ReviewSet()
    try:
        reviews = read_review_doc(path)
    except InputError as exc:
        raise ReviewError(exc.reason, path) from None
    return ReviewSet([Review(**{k: v for k, v in r.items() if k in Review.__dataclass_fields__})
                      for r in reviews])


def region_geometries(run_dir: Path) -> dict[int, dict]:
    """Region id -> polygon in the working CRS, from ``changes.geojson`` (stored in EPSG:4326)."""
    from pyproj import Transformer

    folder = RunFolder(run_dir)
    run = folder.load_run()
    tr = Transformer.from_crs(4326, int(run.get("crs_epsg") or 4326), always_xy=True)
    return {int(f["properties"]["id"]): mapping(_reproject(shape(f["geometry"]), tr))
            for f in read_region_features(folder.changes_geojson) if f.get("geometry")}


def _reproject(geom, transformer):
    """``geom`` with its coordinates passed through a pyproj transformer (always_xy)."""
    return shapely.transform(geom, lambda xy: np.column_stack(transformer.transform(xy[:, 0], xy[:, 1])))


def attach(run_dir: Path, reviews: ReviewSet) -> dict[int, Review]:
    """Region id -> its review, for the list :func:`reviewed_regions` gives (matched by overlap,
    so it survives a rerun of detection)."""
    return reviewed_regions(run_dir, reviews)[1]


def load_region_rows(run_dir: Path) -> list[dict]:
    """Rows of ``changes.csv`` (numbers as floats, id as int), without the review fields (the
    review file is their source: :func:`reviewed_regions` attaches it)."""
    return [{k: _region_value(k, v) for k, v in r.items() if k not in REVIEW_FIELDS}
            for r in RunFolder(run_dir).region_rows()]


def _region_value(column: str, text: str) -> int | float | str:
    """A ``changes.csv`` value as the review uses it: the id whole, numbers as floats (empty: NaN),
    a column of another version's text kept as text."""
    if column == "id":
        return int(float(text))
    try:
        return float(text) if text.strip() else float("nan")
    except ValueError:
        return text


def region_row(geometry: dict, rid: int, run_dir: Path) -> dict:
    """A ``changes.csv``-style row for a region the inspector made: area, perimeter, centroid
    E/N and lat/lon, mean/max D inside it (from ``change_magnitude.tif``) and bounding box."""
    import rasterio
    from pyproj import Transformer
    from rasterio.features import geometry_mask
    from rasterio.windows import Window, from_bounds

    g = shape(geometry)
    run = RunFolder(run_dir).load_run()
    to_ll = Transformer.from_crs(int(run.get("crs_epsg") or 4326), 4326, always_xy=True)
    c = g.centroid
    lon, lat = to_ll.transform(c.x, c.y)
    mean_d = max_d = float("nan")
    mag = RunFolder(run_dir).change_magnitude
    if mag.exists():
        with rasterio.open(mag) as ds:
            win = from_bounds(*g.bounds, transform=ds.transform).round_offsets().round_lengths()
            # A region narrower than a pixel still reads the pixel it lies in.
            win = Window(win.col_off, win.row_off, max(win.width, 1), max(win.height, 1))
            win = win.intersection(Window(0, 0, ds.width, ds.height)) if _overlaps(win, ds) else None
            if win is not None and win.width > 0 and win.height > 0:
                d = ds.read(1, window=win, masked=True).astype(np.float64).filled(np.nan)
                inside = geometry_mask([g], out_shape=d.shape, transform=ds.window_transform(win), invert=True,
                                       all_touched=True)
                vals = d[inside & np.isfinite(d)]
                if vals.size:
                    mean_d, max_d = float(vals.mean()), float(vals.max())
    x0, y0, x1, y1 = g.bounds
    return {"id": rid, "area_m2": float(g.area), "perimeter_m": float(g.length), "centroid_e": float(c.x),
            "centroid_n": float(c.y), "lat": float(lat), "lon": float(lon), "mean_d": mean_d, "max_d": max_d,
            "bbox_xmin": x0, "bbox_ymin": y0, "bbox_xmax": x1, "bbox_ymax": y1}


def _overlaps(win, ds) -> bool:
    return (win.col_off < ds.width and win.row_off < ds.height and win.col_off + win.width > 0
            and win.row_off + win.height > 0)


def reviewed_regions(run_dir: Path, reviews: ReviewSet) -> tuple[list[dict], dict[int, Review]]:
    """The region list after the inspector's edits, most significant first (area × mean D /
    threshold, as the detector ranks its regions), and region id -> review.

    Detected regions come from ``changes.csv`` (``source`` "detected") unless more than half of
    one is covered by regions the inspector made; those follow (``source`` manual / merged /
    split) with ids after the largest detected id, their figures computed from their geometry.
    Every row carries its polygon in the working CRS under ``geometry``.
    """
    run_dir = Path(run_dir)
    rows = load_region_rows(run_dir)
    geoms = region_geometries(run_dir) if rows else {}
    edits = reviews.edits()
    cover = unary_union([reviews.shape_of(e) for e in edits]) if edits else None
    out, attached = [], {}
    for row in rows:
        geom = geoms.get(int(row["id"]))
        if geom is None:
            continue
        g = shape(geom)
        if cover is not None and g.area > 0 and g.intersection(cover).area / g.area > COVERED:
            continue
        out.append(dict(row, source="detected", geometry=geom))
        rev = reviews.match(geom, sources=("detected",))
        if rev is not None:
            attached[int(row["id"])] = rev
    next_id = max((int(r["id"]) for r in rows), default=0) + 1
    for k, e in enumerate(edits):
        out.append(dict(region_row(e.geometry, next_id + k, run_dir), source=e.source, geometry=e.geometry))
        attached[next_id + k] = e
    try:
        thr = float(RunFolder(run_dir).figures().get("threshold") or 1.0)
    except (WaterwayError, TypeError, ValueError):
        thr = 1.0

    def significance(r: dict) -> float:
        if r.get("significance") not in (None, ""):
            return float(r["significance"])
        return significance_of(float(r["area_m2"]), float(r.get("mean_d") or 0.0), thr)

    out.sort(key=lambda r: -significance(r))
    return out, attached


def export_reviewed(run_dir: Path, reviews: ReviewSet, out_dir: Path) -> tuple[Path, Path]:
    """``changes_reviewed.geojson`` / ``.csv``: the reviewed region list (detected regions and the
    inspector's own) with class, severity, comment, reviewer, time and source as properties."""
    from pyproj import Transformer

    run = RunFolder(run_dir).load_run()
    to_ll = Transformer.from_crs(int(run.get("crs_epsg") or 4326), 4326, always_xy=True)
    rows, attached = reviewed_regions(run_dir, reviews)
    features = []
    for row in rows:
        rid = int(row["id"])
        r = attached.get(rid)
        props = {k: rounded(k, v) for k, v in row.items() if k != "geometry" and not (isinstance(v, float) and v != v)}
        done = r is not None and r.reviewed
        props.update({"class": r.change_class if r else "", "severity": r.severity if done else None,
                      "comment": r.comment if r else "", "reviewer": r.reviewer if r else "",
                      "reviewed_at": r.time if r else "", "reviewed": bool(r and r.reviewed)})
        geom = mapping(_reproject(shape(row["geometry"]), to_ll))
        features.append({"type": "Feature", "geometry": geom, "properties": props})
    doc = {"type": "FeatureCollection", "features": features}
    names = RunFolder(out_dir)
    gj = names.changes_reviewed_geojson
    write_text_atomic(gj, json.dumps(doc))
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    keys = ["id", "source", "area_m2", "centroid_e", "centroid_n", "lat", "lon", "mean_d", "max_d", "class",
            "severity", "comment", "reviewer", "reviewed_at"]
    w.writerow(keys)
    for f in features:
        w.writerow([f["properties"].get(k, "") for k in keys])
    cp = names.changes_reviewed_csv
    write_text_atomic(cp, buf.getvalue())
    return gj, cp


def rounded(key: str, value):
    """A region figure rounded to the decimals of :data:`DECIMALS` (other values as they are)."""
    if key in DECIMALS and isinstance(value, float):
        return round(value, DECIMALS[key])
    return value


def review_properties(review: Review | None, source: str = "detected") -> dict:
    """The review fields of one region: null (None) when it is not reviewed; ``source`` says
    whether the region is as detected or was drawn, merged or split by the inspector."""
    done = review is not None and review.reviewed
    return {"class": review.change_class if done else None, "severity": review.severity if done else None,
            "comment": (review.comment or None) if done else None,
            "reviewer": (review.reviewer or None) if done else None,
            "reviewed_at": (review.time or None) if done else None, "source": source}


def _review_of(geom, reviews: ReviewSet, cover) -> tuple[Review | None, str]:
    """The review that speaks for a detected region: the inspector-made region replacing it (as
    :func:`reviewed_regions` decides), else the detected-region review matching it."""
    if cover is not None and geom.area > 0 and geom.intersection(cover).area / geom.area > COVERED:
        best = max(reviews.edits(), key=lambda e: geom.intersection(reviews.shape_of(e)).area)
        return best, best.source
    return reviews.match(mapping(geom), sources=("detected",)), "detected"


def _working_epsg(folder: RunFolder) -> int:
    """The run's working CRS: run.json's, else the change raster's (a detection not yet recorded)."""
    try:
        epsg = folder.load_run().get("crs_epsg")
    except WaterwayError:
        epsg = None
    if not epsg and folder.change_magnitude.exists():
        import rasterio

        with rasterio.open(folder.change_magnitude) as ds:
            epsg = ds.crs.to_epsg() if ds.crs else None
    return int(epsg or 4326)


def write_review_fields(run_dir: str | Path, reviews: ReviewSet | None = None) -> None:
    """Add the review fields (:data:`REVIEW_FIELDS`) to every feature of ``changes.geojson`` and
    every row of ``changes.csv``, from ``reviews`` (default: the run's review file), and rewrite
    both atomically with all their other properties and columns as they were."""
    folder = RunFolder(run_dir)
    if not folder.changes_geojson.exists():
        return
    reviews = load_reviews(folder.review_json) if reviews is None else reviews
    doc = read_region_collection(folder.changes_geojson)
    by_id = {}
    if reviews.reviews:
        from pyproj import Transformer

        to_work = Transformer.from_crs(4326, _working_epsg(folder), always_xy=True)
        edits = reviews.edits()
        cover = unary_union([reviews.shape_of(e) for e in edits]) if edits else None
    for f in doc.get("features", []):
        review, source = None, "detected"
        if reviews.reviews and f.get("geometry"):
            review, source = _review_of(_reproject(shape(f["geometry"]), to_work), reviews, cover)
        f["properties"].update(review_properties(review, source))
        by_id[str(f["properties"].get("id"))] = f["properties"]
    write_text_atomic(folder.changes_geojson, json.dumps(doc))
    if folder.changes_csv.exists():
        _rewrite_csv(folder.changes_csv, by_id)


def _rewrite_csv(path: Path, props_by_id: dict[str, dict]) -> None:
    """``changes.csv`` with the review fields of each row's region (empty when not reviewed)."""
    with open(path, newline="", encoding="utf-8") as fh:
        reader = csv.DictReader(fh)
        rows = list(reader)
        keys = [k for k in (reader.fieldnames or []) if k not in REVIEW_FIELDS] + list(REVIEW_FIELDS)
    buf = io.StringIO()
    w = csv.DictWriter(buf, keys, lineterminator="\n")
    w.writeheader()
    for row in rows:
        props = props_by_id.get(row.get("id"), review_properties(None))
        w.writerow({**row, **{k: "" if props.get(k) is None else props[k] for k in REVIEW_FIELDS}})
    write_text_atomic(path, buf.getvalue())


def save_review(run_dir: str | Path, reviews: ReviewSet) -> Path:
    """Save the run's review file and bring the review fields of ``changes.geojson`` / ``.csv``
    up to date (what the GUI calls on every decision)."""
    folder = RunFolder(run_dir)
    reviews.save(folder.review_json)
    write_review_fields(run_dir, reviews)
    return folder.review_json
