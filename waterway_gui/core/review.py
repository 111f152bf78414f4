"""Inspector review of detected changes: class, severity and comment per region, kept in a JSON
file beside the run and re-attached to the regions of a new detection by polygon overlap."""

from __future__ import annotations

import csv
import datetime as dt
import io
import json
from dataclasses import asdict, dataclass, field
from pathlib import Path

from shapely.geometry import mapping, shape

from .atomic import write_text_atomic
from .errors import WaterwayError

CLASSES = ("erosion", "scour", "deposition", "rockfall / collapse", "revetment or dike damage",
           "vegetation", "water-level effect", "false alarm", "other")
FALSE_ALARM = "false alarm"


class ReviewError(WaterwayError):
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

    def save(self, path: str | Path) -> None:
        """Write atomically as JSON."""
        write_text_atomic(path, json.dumps({"format": 1, "reviews": [asdict(r) for r in self.reviews]}, indent=1))

    def set(self, geometry: dict, change_class: str, severity: int, comment: str, reviewer: str = "") -> Review:
        """Record (or update) the review of the region with this geometry."""
        if change_class and change_class not in CLASSES:
            raise ReviewError(f"unknown class {change_class!r} (one of: {', '.join(CLASSES)})")
        r = self.match(geometry)
        if r is None:
            r = Review(geometry)
            self.reviews.append(r)
        r.geometry, r.change_class, r.severity, r.comment = geometry, change_class, int(severity), comment
        r.reviewer, r.time = reviewer, dt.datetime.now().isoformat(timespec="seconds")
        return r

    def match(self, geometry: dict, min_overlap: float = 0.3) -> Review | None:
        """The review whose region overlaps ``geometry`` most (intersection over the smaller area)."""
        g = shape(geometry)
        best, score = None, min_overlap
        for r in self.reviews:
            h = shape(r.geometry)
            if not g.intersects(h):
                continue
            inter = g.intersection(h).area / max(min(g.area, h.area), 1e-9)
            if inter > score:
                best, score = r, inter
        return best


def load_reviews(path: str | Path) -> ReviewSet:
    """Read a review file (an empty set if it does not exist)."""
    path = Path(path)
    if not path.exists():
        return ReviewSet()
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
        return ReviewSet([Review(**{k: v for k, v in r.items() if k in Review.__dataclass_fields__})
                          for r in doc.get("reviews", [])])
    except (OSError, ValueError, TypeError) as exc:
        raise ReviewError(f"not a readable review file ({exc})", path) from exc


def region_geometries(run_dir: Path) -> dict[int, dict]:
    """Region id -> polygon in the working CRS, from ``changes.geojson`` (stored in EPSG:4326)."""
    from pyproj import Transformer
    from shapely.ops import transform as shp_transform

    run = json.loads((run_dir / "run.json").read_text())
    tr = Transformer.from_crs(4326, int(run.get("crs_epsg") or 4326), always_xy=True)
    doc = json.loads((run_dir / "changes.geojson").read_text())
    return {int(f["properties"]["id"]): mapping(shp_transform(tr.transform, shape(f["geometry"])))
            for f in doc["features"] if f.get("geometry")}


def attach(run_dir: Path, reviews: ReviewSet) -> dict[int, Review]:
    """Region id -> its review, matched by overlap (survives a rerun of detection)."""
    out = {}
    for rid, geom in region_geometries(run_dir).items():
        r = reviews.match(geom)
        if r is not None:
            out[rid] = r
    return out


def export_reviewed(run_dir: Path, reviews: ReviewSet, out_dir: Path) -> tuple[Path, Path]:
    """``changes_reviewed.geojson`` / ``.csv``: the regions with class, severity, comment,
    reviewer and time as properties."""
    attached = attach(run_dir, reviews)
    doc = json.loads((run_dir / "changes.geojson").read_text())
    for f in doc["features"]:
        r = attached.get(int(f["properties"]["id"]))
        f["properties"].update({"class": r.change_class if r else "", "severity": r.severity if r else 0,
                                "comment": r.comment if r else "", "reviewer": r.reviewer if r else "",
                                "reviewed_at": r.time if r else "", "reviewed": bool(r and r.reviewed)})
    gj = out_dir / "changes_reviewed.geojson"
    write_text_atomic(gj, json.dumps(doc))
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    keys = ["id", "area_m2", "centroid_e", "centroid_n", "lat", "lon", "mean_d", "max_d", "class", "severity",
            "comment", "reviewer", "reviewed_at"]
    w.writerow(keys)
    for f in doc["features"]:
        w.writerow([f["properties"].get(k, "") for k in keys])
    cp = out_dir / "changes_reviewed.csv"
    write_text_atomic(cp, buf.getvalue())
    return gj, cp
