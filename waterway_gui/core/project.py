"""Project file (``.wwi``, JSON): the inputs, parameters, run folder and view state of an
inspection, saved atomically. Relative paths are stored relative to the project file."""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from pathlib import Path

from .atomic import write_text_atomic
from .config import RunConfig, build_config, check_subset, defaults
from .errors import InputError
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
from .settings import SettingError, drop_dotted, get_dotted, merge, set_dotted

PROJECT_SUFFIX = ".wwi"
# 2: the run's settings as a subtree of the configuration (``settings``); 1: flat fields, read
# and migrated (:func:`_migrate_v1`).
FORMAT_VERSION = 2
_DEFAULTS = defaults()


class ProjectError(InputError):
    """A project file cannot be read."""


@dataclass
class Project:
    """What an inspector saves and reopens: its own inputs (paths relative to the project file)
    and the settings of its run, any subset of the configuration tree (:class:`RunConfig`)."""

    name: str = "Untitled inspection"
    before: str | None = None
    after: str | None = None
    run_dir: str | None = None
    dem: str | None = None
    aoi: str | None = None                  # GeoJSON polygon(s) the change analysis keeps
    water_mask: str | None = None           # GeoJSON polygon(s) or raster it drops
    # The run's settings that differ from the defaults, nested as the tree is
    # ({"refine": "ba", "change": {"threshold": 12.0}}).
    settings: dict = field(default_factory=dict)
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

    def get(self, key: str):
        """A setting of the project's run by its dotted name (``change.threshold``): the
        project's own value, else the default."""
        value = get_dotted(self.settings, key, _DEFAULTS[key])
        return tuple(value) if isinstance(value, list) else value

    def set(self, key: str, value) -> None:
        """Set a setting by its dotted name (checked; a value equal to the default is dropped:
        the project then follows the default)."""
        if key not in _DEFAULTS:
            raise SettingError("unknown setting", key)
        trial = merge(self.settings)
        set_dotted(trial, key, list(value) if isinstance(value, tuple) else value)
        check_subset(trial)
        if value == _DEFAULTS[key]:
            drop_dotted(trial, key)
        self.settings = trial

    def layers(self) -> list[tuple[str, dict]]:
        """The project's layers of the configuration (:func:`~.config.build_config`): its
        settings, then its own inputs (paths resolved; those it leaves unset left out)."""
        inputs = {"before": str(self.resolve(self.before) or ""), "after": path_or_none(self.resolve(self.after)),
                  "out": str(self.resolve(self.run_dir) or ""), "dem": path_or_none(self.resolve(self.dem)),
                  "title": self.name if self.name != Project.name else None,
                  "change": {"aoi": path_or_none(self.resolve(self.aoi)),
                             "water_mask": path_or_none(self.resolve(self.water_mask))}}
        inputs = {k: v for k, v in inputs.items() if v is not None or k == "after"}   # after: required
        inputs["change"] = {k: v for k, v in inputs["change"].items() if v is not None}
        return [("project", self.settings), ("project", inputs)]

    def run_config(self) -> tuple[RunConfig, dict[str, str]]:
        """The run this project asks for and where each setting came from ("project" or
        "default"); the run folder as the project has it."""
        return build_config(self.layers())

    def change_options(self):
        """The detect step's options this project asks for (ChangeOptions)."""
        return self.run_config()[0].change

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


# The kind of every field of a version 1 project file (null is allowed where the field may be unset).
_V1_FIELDS = {
    "name": is_text, "before": is_text, "after": is_text, "run_dir": is_text, "refine": is_text, "datum": is_text,
    "gsd": lambda v: is_finite(v) and v > 0, "dom_compression": is_text, "dem": is_text,
    "ground_elevation": is_finite, "aoi": is_text, "water_mask": is_text, "camera": is_text,
    "change_method": is_text, "threshold": _threshold, "weights": _weights,
    "min_area_m2": lambda v: is_finite(v) and v >= 0, "normalize": is_bool,
    "hysteresis": lambda v: is_finite(v) and 0 < v <= 1, "ignore_shadows": is_bool, "ignore_vegetation": is_bool,
    "auto_water": is_bool, "crs_epsg": is_epsg, "view": is_object, "view.mode": is_text,
    "view.threshold": is_finite, "view.auto": is_bool,
}
_V1_EXPECTED = {"gsd": "a number > 0 (metres)", "threshold": "a value of D >= 0 or a method name",
                "weights": "three weights >= 0, not all zero", "min_area_m2": "a number >= 0 (m²)",
                "hysteresis": "a number in (0, 1]"}
# Fields that are never null in a version 1 project.
_V1_NOT_NULL = ("name", "refine", "datum", "dom_compression", "change_method", "threshold", "weights", "min_area_m2",
                "normalize", "hysteresis", "ignore_shadows", "ignore_vegetation", "auto_water", "view")
# Version 1's flat fields and the settings of the tree they are.
_V1_SETTINGS = {"refine": "refine", "datum": "datum", "gsd": "gsd", "dom_compression": "dom_compression",
                "ground_elevation": "ground_elevation", "camera": "camera", "crs_epsg": "crs_epsg",
                "change_method": "change.method", "threshold": "change.threshold", "weights": "change.weights",
                "min_area_m2": "change.min_area_m2", "normalize": "change.normalize",
                "hysteresis": "change.hysteresis", "ignore_shadows": "change.ignore_shadows",
                "ignore_vegetation": "change.ignore_vegetation", "auto_water": "change.auto_water"}
_INPUTS = ("name", "before", "after", "run_dir", "dem", "aoi", "water_mask", "view")
_FIELDS = {"name": is_text, "before": is_text, "after": is_text, "run_dir": is_text, "dem": is_text,
           "aoi": is_text, "water_mask": is_text, "settings": is_object, "view": is_object, "view.mode": is_text,
           "view.threshold": is_finite, "view.auto": is_bool}


def load_project(path: str | Path) -> Project:
    """Read a project file (a version 1 file migrated), every field checked for its kind and
    every setting for its domain; raise :class:`ProjectError` naming the file and the field."""
    path = Path(path)
    try:
        doc = read_json(path)
    except InputError as exc:
        raise ProjectError(f"not a readable project file ({exc.reason})", path) from None
    version = doc.get("format") if isinstance(doc, dict) else None
    if isinstance(version, bool) or version not in (1, FORMAT_VERSION):
        raise ProjectError("not a Waterway Inspector project (format missing or newer)", path)
    if version == 1:
        doc, names = _migrate_v1(doc, path)
    else:
        names = {}
        for key in ("name", "settings", "view"):
            if key in doc and doc[key] is None:
                raise ProjectError(f"field {key!r} is null", path)
        _check(doc, _FIELDS, path)
    proj = Project(**{k: doc[k] for k in (*_INPUTS, "settings") if k in doc})
    try:
        check_subset(proj.settings)
    except SettingError as exc:
        key = names.get(exc.key, f"settings.{exc.key}")
        raise ProjectError(f"field {key!r}: {exc.detail}", path) from None
    proj.path = str(path)
    return proj


def _check(doc: dict, fields: dict, path: Path, expected: dict | None = None) -> None:
    try:
        check_fields(doc, fields, path, expected=expected)
    except InputError as exc:
        raise ProjectError(exc.reason, path) from None


def _migrate_v1(doc: dict, path: Path) -> tuple[dict, dict[str, str]]:
    """A version 1 project (flat fields) as version 2 (its settings a subtree), and the names
    the version 1 file gave the settings (for messages naming the file's own field)."""
    known = {k: v for k, v in doc.items() if k in _V1_FIELDS}
    for key in _V1_NOT_NULL:
        if key in known and known[key] is None:
            raise ProjectError(f"field {key!r} is null", path)
    _check(known, _V1_FIELDS, path, _V1_EXPECTED)
    settings: dict = {}
    for old, key in _V1_SETTINGS.items():
        value = known.get(old)
        if value is not None and value != _DEFAULTS[key] and not (isinstance(value, list) and
                                                                     tuple(value) == _DEFAULTS[key]):
            set_dotted(settings, key, value)
    new = {k: known[k] for k in _INPUTS if k in known}
    return {**new, "settings": settings}, {key: old for old, key in _V1_SETTINGS.items()}
