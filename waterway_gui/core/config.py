"""The run's configuration: one tree of typed dataclasses (:class:`RunConfig` and the library
settings nested in it), each validated in its own ``__post_init__``, built in one place
(:func:`build_config`) from layers (defaults, run folder, project, file, flags) with where each
value came from. A new parameter is one field of one of these dataclasses: the TOML file, the
project, run.json, the fingerprints, ``waterway-inspect config`` and the GUI's Advanced page all
follow the tree."""

from __future__ import annotations

import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from .change import ChangeOptions
from .compute import Compute
from .errors import InputError
from .georef.matching import MatchOptions
from .memory import DEFAULT_BUDGET_MB
from .ortho.mosaic import DOM_COMPRESSIONS, MosaicOptions
from .refine import DATUMS, METHODS
from .refine.ekf import EkfSettings
from .refine.robust import RobustSettings
from .settings import (
    SettingError,
    check_choices,
    choice,
    from_dict,
    holds,
    is_finite,
    leaves,
    merge,
    require,
)

# Where a value of the tree can come from, lowest first (a later source overrides an earlier).
SOURCES = ("default", "run folder", "project", "file", "flag")
# Settings naming files: a file's or a project's relative paths are taken from its own folder.
PATH_KEYS = ("before", "after", "dem", "before_pos", "after_pos", "change.aoi", "change.water_mask")
# The mosaic's gsd and compression are always the run's gsd and dom_compression.
DERIVED = {"mosaic.gsd": "gsd", "mosaic.compression": "dom_compression"}
# What a project's Advanced settings do not offer: its own inputs (paths, title), the run's
# resume and scheduler (the GUI's own), the derived settings.
ADVANCED_HIDDEN = (*PATH_KEYS, "out", "title", "resume", "scheduler", *DERIVED)


@dataclass
class RunConfig:
    """Everything a run needs; stored whole in ``run.json``."""

    before: str
    after: str | None   # None: a single flight (its DOM, seams and survey report; no detection)
    out: str
    refine: str = choice(METHODS[0], METHODS, "refinement method")
    # block rotation/scale after refinement (refine.DATUMS)
    datum: str = choice(DATUMS[0], DATUMS, "datum")
    gsd: float | None = None
    # "deflate" (lossless) or "jpeg" (YCbCr, ~6x smaller)
    dom_compression: str = choice(DOM_COMPRESSIONS[0], DOM_COMPRESSIONS, "DOM compression")
    dem: str | None = None
    ground_elevation: float | None = None
    before_pos: str | None = None   # POS table (CSV) instead of the before images' metadata
    after_pos: str | None = None    # POS table (CSV) instead of the after images' metadata
    camera: str | None = None       # file name pattern of the camera to map (multi-sensor folders)
    ekf: EkfSettings = field(default_factory=EkfSettings)    # the refinement's noise model and iteration
    robust: RobustSettings = field(default_factory=RobustSettings)   # the gross-error check of the POS
    match: MatchOptions = field(default_factory=MatchOptions)        # the tie points' matching
    # The DOMs' mosaicking; its gsd and compression are always this configuration's gsd and
    # dom_compression (the flags and project fields users set).
    mosaic: MosaicOptions = field(default_factory=MosaicOptions)
    change: ChangeOptions = field(default_factory=ChangeOptions)
    resume: bool = True
    title: str | None = None
    crs_epsg: int | None = None
    scheduler: str | None = None    # Dask scheduler address for the per-tile tasks (compute.Compute)
    workers: int | None = None      # local worker processes (None: one per core, as the memory budget allows)
    memory_mb: float = DEFAULT_BUDGET_MB   # memory budget of the run's whole process tree, workers included

    def __post_init__(self) -> None:
        check_choices(self)
        require(self.gsd is None or (is_finite(self.gsd) and self.gsd > 0), "gsd", "a number > 0 (metres)", self.gsd)
        require(self.ground_elevation is None or is_finite(self.ground_elevation), "ground_elevation",
                "a finite number (m)", self.ground_elevation)
        require(self.crs_epsg is None or 0 < self.crs_epsg < 1_000_000, "crs_epsg", "an EPSG code", self.crs_epsg)
        require(self.workers is None or self.workers >= 1, "workers", "a whole number >= 1", self.workers)
        require(is_finite(self.memory_mb) and self.memory_mb > 0, "memory_mb", "a number > 0 (MB)", self.memory_mb)
        self.mosaic = replace(self.mosaic, gsd=self.gsd, compression=self.dom_compression)

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], strict: bool = False) -> RunConfig:
        """The configuration a run.json's "parameters" (or a file of the same shape) records;
        settings it lacks (an older run folder) take their defaults."""
        return from_dict(cls, data, strict=strict)

    @property
    def compute(self) -> Compute:
        """Where the run's per-frame and per-tile tasks run (not part of any step's inputs: a
        step done on a cluster is reused by a local run and the other way round)."""
        return Compute(self.scheduler, self.workers, self.memory_mb)


Layer = tuple[str, Mapping[str, Any]]
_PLACEHOLDER = {"before": "", "after": None, "out": ""}


def check_subset(data: Mapping[str, Any], where: str | Path | None = None) -> None:
    """A subset of the tree (a file, a project's settings): every key known, every value of its
    kind and domain; :class:`SettingError` names ``where`` and the key."""
    for key in DERIVED:
        if holds(data, key):
            raise SettingError(f"set by {DERIVED[key]} (set that instead)", key, where)
    try:
        from_dict(RunConfig, {**_PLACEHOLDER, **data}, strict=True)
    except SettingError as exc:
        raise SettingError(exc.detail, exc.key, where) from None


def build_config(layers: Sequence[Layer]) -> tuple[RunConfig, dict[str, str]]:
    """The configuration the layers make, each a (source, nested dict) of any subset of the
    tree, a later layer overriding an earlier one key by key; every key and value checked; and
    where each setting came from (its dotted name -> the last source holding it, "default")."""
    for source, data in layers:
        key = next((k for k in DERIVED if holds(data, k)), None)
        if key is not None:
            raise SettingError(f"set by {DERIVED[key]} (set that instead; the {source} sets {key})", key)
    cfg = from_dict(RunConfig, merge(*(data for _, data in layers)), strict=True)
    return cfg, sources_of(cfg, layers)


def defaults() -> dict[str, Any]:
    """Every setting of the tree at its default, by dotted name."""
    return dict(leaves(RunConfig(**_PLACEHOLDER)))


def run_config(settings: Mapping[str, Any]) -> RunConfig:
    """The configuration of one nested dict of any subset of the tree (``before``, ``after``
    and ``out`` included), checked key by key: what a bench or a script asks for."""
    return build_config([("flag", settings)])[0]


def sources_of(cfg: RunConfig, layers: Sequence[Layer]) -> dict[str, str]:
    """Where each setting of ``cfg`` came from: the last layer holding it, else "default"."""
    out = {}
    for key, _ in leaves(cfg):
        src = next((s for s, data in reversed(layers) if holds(data, DERIVED.get(key, key))), "default")
        out[key] = src
    return out


def resolve_paths(data: Mapping[str, Any], base: Path) -> dict[str, Any]:
    """A copy of the subset ``data`` with its relative file paths (:data:`PATH_KEYS`) taken from
    ``base``."""
    out = merge(data)
    for key in PATH_KEYS:
        head, _, rest = key.partition(".")
        table = out.get(head) if rest else out
        name = rest or head
        if isinstance(table, dict) and isinstance(table.get(name), str) and table[name]:
            table[name] = str(base / table[name])
    return out


def read_toml(path: Path, kind: str) -> dict[str, Any]:
    """The table of a TOML file; an unreadable or malformed one raises :class:`InputError`
    naming the file and what ``kind`` of file it should be (``"settings file"``)."""
    try:
        return tomllib.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise InputError(f"cannot read the {kind} ({exc.strerror or exc})", path) from exc
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise InputError(f"not a valid TOML {kind} ({exc})", path) from exc


def load_config_file(path: str | Path) -> dict[str, Any]:
    """A TOML file of any subset of the tree (``gsd = 0.05``, ``[ekf]`` ``sweeps = 4`` …), read
    with the standard library and checked key by key: an unknown key or a bad value raises
    :class:`InputError` naming the file and the key. Relative paths are the file's folder's."""
    path = Path(path)
    data = read_toml(path, "settings file")
    check_subset(data, path)
    return resolve_paths(data, path.parent)
