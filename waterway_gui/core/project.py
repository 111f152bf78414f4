"""Project file (``.wwi``, JSON): the inputs, parameters, run folder and view state of an
inspection, saved atomically. Relative paths are stored relative to the project file."""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from pathlib import Path

from .atomic import write_text_atomic
from .change import METHODS as CHANGE_METHODS
from .change import ChangeOptions
from .errors import InputError
from .ortho.mosaic import DOM_COMPRESSIONS
from .refine import DATUMS, METHODS
from .runfiles import (
    check_fields,
    is_bool,
    is_epsg,
    is_finite,
    is_object,
    is_text,
    list_of,
    read_json,
)

PROJECT_SUFFIX = ".wwi"
FORMAT_VERSION = 1


class ProjectError(InputError):
    """A project file cannot be read."""


@dataclass
class Project:
    """What an inspector saves and reopens."""

    name: str = "Untitled inspection"
    before: str | None = None
    after: str | None = None
    run_dir: str | None = None
    refine: str = METHODS[0]
    datum: str = DATUMS[0]                  # block rotation/scale after refinement (refine.DATUMS)
    gsd: float | None = None
    dom_compression: str = DOM_COMPRESSIONS[0]   # "deflate" (lossless) or "jpeg" (lossy, ~6x smaller)
    dem: str | None = None
    ground_elevation: float | None = None   # where there is no DEM; None: from the images
    aoi: str | None = None                  # GeoJSON polygon(s) the change analysis keeps
    water_mask: str | None = None           # GeoJSON polygon(s) or raster it drops
    camera: str | None = None               # file name pattern of the camera to map (multi-sensor)
    # The detect step's options the inspector can change, defaults from ChangeOptions.
    change_method: str = ChangeOptions.method
    threshold: float | str = ChangeOptions.threshold
    weights: tuple[float, ...] = (1.0, 1.0, 1.0)
    min_area_m2: float = ChangeOptions.min_area_m2
    normalize: bool = ChangeOptions.normalize
    hysteresis: float = ChangeOptions.hysteresis
    ignore_shadows: bool = ChangeOptions.ignore_shadows
    ignore_vegetation: bool = ChangeOptions.ignore_vegetation
    auto_water: bool = ChangeOptions.auto_water
    crs_epsg: int | None = None
    view: dict = field(default_factory=dict)
    path: str | None = None

    def resolve(self, value: str | None) -> Path | None:
        """An input path, relative paths taken from the project file's folder."""
        if value is None:
            return None
        p = Path(value)
        if not p.is_absolute() and self.path:
            p = Path(self.path).parent / p
        return p

    def change_options(self) -> ChangeOptions:
        """The detect step's options this project asks for (the rest at their defaults)."""
        return ChangeOptions(method=self.change_method, threshold=self.threshold, weights=tuple(self.weights),
                             min_area_m2=self.min_area_m2, normalize=self.normalize, hysteresis=self.hysteresis,
                             ignore_shadows=self.ignore_shadows, ignore_vegetation=self.ignore_vegetation, auto_water=self.auto_water,
                             aoi=path_or_none(self.resolve(self.aoi)), water_mask=path_or_none(self.resolve(self.water_mask)))

    def save(self, path: str | Path | None = None) -> Path:
        """Write the project atomically; returns its path."""
        target = Path(path or self.path or "inspection.wwi")
        if target.suffix != PROJECT_SUFFIX:
            target = target.with_suffix(PROJECT_SUFFIX)
        self.path = str(target)
        doc = asdict(self)
        doc.pop("path")
        doc["format"] = FORMAT_VERSION
        write_text_atomic(target, json.dumps(doc, indent=1))
        return target


def path_or_none(p: Path | None) -> str | None:
    """A path as text for JSON and configurations, None kept as None."""
    return None if p is None else str(p)


def _threshold(v) -> bool:
    return (is_finite(v) and v >= 0) or isinstance(v, str)


def _weights(v) -> bool:
    return list_of(is_finite)(v) and len(v) == 3 and all(w >= 0 for w in v) and any(w > 0 for w in v)


# The kind of every field of a project file (null is allowed where the field may be unset).
_PROJECT_FIELDS = {
    "name": is_text, "before": is_text, "after": is_text, "run_dir": is_text, "refine": is_text, "datum": is_text,
    "gsd": lambda v: is_finite(v) and v > 0, "dom_compression": is_text, "dem": is_text,
    "ground_elevation": is_finite, "aoi": is_text, "water_mask": is_text, "camera": is_text,
    "change_method": is_text, "threshold": _threshold, "weights": _weights,
    "min_area_m2": lambda v: is_finite(v) and v >= 0, "normalize": is_bool,
    "hysteresis": lambda v: is_finite(v) and 0 < v <= 1, "ignore_shadows": is_bool, "ignore_vegetation": is_bool,
    "auto_water": is_bool, "crs_epsg": is_epsg, "view": is_object, "view.mode": is_text,
    "view.threshold": is_finite, "view.auto": is_bool,
}
_PROJECT_EXPECTED = {"gsd": "a number > 0 (metres)", "threshold": "a value of D >= 0 or a method name",
                     "weights": "three weights >= 0, not all zero", "min_area_m2": "a number >= 0 (m²)",
                     "hysteresis": "a number in (0, 1]"}
# Fields that are never null in a project (the dataclass has a value for them, not None).
_NOT_NULL = ("name", "refine", "datum", "dom_compression", "change_method", "threshold", "weights", "min_area_m2",
             "normalize", "hysteresis", "ignore_shadows", "ignore_vegetation", "auto_water", "view")


def load_project(path: str | Path) -> Project:
    """Read a project file, every field checked for its kind; raise :class:`ProjectError` naming
    the file and the field on any problem."""
    path = Path(path)
    try:
        doc = read_json(path)
    except InputError as exc:
        raise ProjectError(f"not a readable project file ({exc.reason})", path) from None
    if not isinstance(doc, dict) or doc.get("format") != FORMAT_VERSION or isinstance(doc.get("format"), bool):
        raise ProjectError("not a Waterway Inspector project (format missing or newer)", path)
    known = {k: v for k, v in doc.items() if k in Project.__dataclass_fields__ and k != "path"}
    for key in _NOT_NULL:
        if key in known and known[key] is None:
            raise ProjectError(f"field {key!r} is null", path)
    try:
        check_fields(known, _PROJECT_FIELDS, path, expected=_PROJECT_EXPECTED)
    except InputError as exc:
        raise ProjectError(exc.reason, path) from None
    proj = Project(**known)
    proj.weights = tuple(proj.weights)
    _validate(proj, path)
    proj.path = str(path)
    return proj


def _validate(proj: Project, path: Path) -> None:
    """The choices a project makes must be ones the core offers (tables checked up front, so a
    hand-edited file fails on open, naming itself, not in the middle of a run)."""
    for key, value, allowed in (("refine", proj.refine, METHODS), ("datum", proj.datum, DATUMS),
                                ("dom_compression", proj.dom_compression, DOM_COMPRESSIONS),
                                ("change_method", proj.change_method, tuple(CHANGE_METHODS))):
        if value not in allowed:
            raise ProjectError(f"{key} {value!r} is not one of {', '.join(allowed)}", path)
