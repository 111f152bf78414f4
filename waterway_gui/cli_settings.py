"""The settings flags of ``waterway-inspect``: the flags that set the configuration tree, ``--config
FILE`` and ``--set KEY=VALUE``, where the tasks run (``--workers``, ``--scheduler``, ``--memory``),
and the one place a command's configuration is built from them (:func:`_run_config`, through
``core.config.build_config``)."""

from __future__ import annotations

import argparse

from .cli_args import (
    THRESHOLD_METHODS,
    epsg_arg,
    fraction_arg,
    nonnegative_float,
    positive_float,
    positive_int,
    probability_arg,
    threshold_arg,
    weights_arg,
)
from .core.memory import DEFAULT_BUDGET_MB
from .core.ortho.mosaic import DOM_COMPRESSIONS
from .core.refine import DATUM_HELP, DATUMS
from .core.refine import METHODS as REFINE_METHODS

CAMERA_HELP = ("the camera to map in a multi-sensor folder, as a file name pattern (*_W.JPG) or part "
               "(_W); default: the DJI wide camera (_W), else the camera with the most frames")
DOM_COMPRESSION_HELP = ("how the DOMs are stored: deflate (lossless, the default) or jpeg (YCbCr, "
                        "lossy, about a sixth of the size; for sending and viewing)")
CRS_HELP = ("output CRS: projected, e.g. EPSG:4547 (CGCS2000 GK CM 114E), or geographic EPSG:4490 "
            "(CGCS2000) / EPSG:4326, computed in the matching GK / UTM zone and reprojected (default: UTM zone)")


def _epsg(text: str | None) -> int | None:
    if not text:
        return None
    t = text.upper().removeprefix("EPSG:")
    if not t.isdigit():
        raise SystemExit(f"error: --crs must look like EPSG:4547, not {text!r}")
    return int(t)


def _number_or_text(text: str) -> float | str:
    try:
        return float(text)
    except ValueError:
        return text


def _weights(text: str) -> list[float]:
    try:
        return [float(w) for w in text.split(",")]
    except ValueError:
        raise SystemExit(f"error: --weights must be comma-separated numbers, not {text!r}") from None


def _same(value):
    return value


def _negated(value: bool) -> bool:
    return not value


# The flags that set a setting of the configuration tree (argparse dest -> dotted name, and how
# the flag's value becomes the setting's). A flag left out leaves the setting to the settings
# file or the default; any other setting is reached with --set KEY=VALUE.
FLAG_SETTINGS: dict = {
    "refine": ("refine", _same), "datum": ("datum", _same), "gsd": ("gsd", _same),
    "dom_compression": ("dom_compression", _same), "dem": ("dem", _same),
    "ground_elevation": ("ground_elevation", _same), "before_pos": ("before_pos", _same),
    "after_pos": ("after_pos", _same), "camera": ("camera", _same), "title": ("title", _same),
    "crs": ("crs_epsg", lambda text: _epsg(text)), "scheduler": ("scheduler", _same), "workers": ("workers", _same),
    "memory": ("memory_mb", float), "force": ("resume", _negated),
    "method": ("refine", _same), "no_balance": ("mosaic.balance", _negated),
    "change_method": ("change.method", _same), "threshold": ("change.threshold", _number_or_text),
    "probability": ("change.probability", _same), "hysteresis": ("change.hysteresis", _same),
    "weights": ("change.weights", _weights), "min_area": ("change.min_area_m2", _same),
    "aoi": ("change.aoi", _same), "water_mask": ("change.water_mask", _same),
    "ignore_shadows": ("change.ignore_shadows", _same), "ignore_vegetation": ("change.ignore_vegetation", _same),
    "no_auto_water": ("change.auto_water", _negated), "no_normalize": ("change.normalize", _negated),
    "no_coregister": ("change.coregister", _negated),
}


def flag_settings(args: argparse.Namespace) -> dict:
    """The subset of the configuration tree the command's flags set (``--set`` last)."""
    from .core.settings import set_dotted

    out: dict = {}
    for dest, (key, convert) in FLAG_SETTINGS.items():
        value = getattr(args, dest, None)
        if value is not None and value is not False:
            set_dotted(out, key, convert(value))
    for key, value in getattr(args, "set", None) or []:
        set_dotted(out, key, value)
    return out


def setting_layers(args: argparse.Namespace, inputs: dict | None = None) -> list:
    """The layers of the configuration a command's arguments make: the settings file
    (``--config``), then the flags, then ``inputs`` (the command's own positional inputs)."""
    from .core.config import load_config_file

    layers: list = []
    if getattr(args, "config", None):
        layers.append(("file", load_config_file(args.config)))
    layers.append(("flag", {**flag_settings(args), **(inputs or {})}))
    return layers


def set_arg(text: str) -> tuple[str, object]:
    """argparse type: ``KEY=VALUE``, a dotted setting of the tree and a TOML value (text
    without quotes is taken as text)."""
    import tomllib

    key, sep, value = text.partition("=")
    if not sep or not key.strip():
        raise argparse.ArgumentTypeError(f"must look like KEY=VALUE (ekf.sweeps=4), not {text!r}")
    try:
        parsed = tomllib.loads(f"v = {value.strip()}")["v"]
    except tomllib.TOMLDecodeError:
        parsed = value.strip()
    return key.strip(), parsed


def add_config_options(s: argparse.ArgumentParser) -> None:
    """``--config FILE`` and ``--set KEY=VALUE``: any setting of the tree, flags overriding."""
    s.add_argument("--config", metavar="FILE",
                   help="settings file (TOML) of any part of the configuration tree (waterway-inspect config "
                        "lists it); the flags override it")
    s.add_argument("--set", type=set_arg, action="append", metavar="KEY=VALUE",
                   help="one setting of the tree, e.g. --set ekf.sweeps=4 (repeatable; overrides the file)")


def _add_detect_options(s):
    from .core.change import METHODS, ChangeOptions

    d = ChangeOptions()   # the defaults are the configuration's own (a flag not given is None)
    s.add_argument("--change-method", choices=list(METHODS),
                   help="difference: the paper's multi-band difference, normalised (default, the best "
                        "measured); irmad: IR-MAD with its chi-square statistic, insensitive to a global "
                        "change of brightness, contrast or colour balance")
    s.add_argument("--threshold", type=threshold_arg,
                   help="a value of D, 'auto' (the method's own: Otsu for difference, the chi-square "
                        "level for irmad), "
                        "or one of " + ", ".join(THRESHOLD_METHODS[1:]))
    s.add_argument("--probability", type=probability_arg,
                   help=f"irmad: change probability of the chi-square level (default {d.probability:g})")
    s.add_argument("--hysteresis", type=fraction_arg,
                   help="regions are seeded above the threshold and grown down to this fraction of it (1 = off; "
                        f"default {d.hysteresis:g})")
    s.add_argument("--weights", type=weights_arg,
                   help=f"band weights, e.g. 1,1,1 (normalised; default {','.join(f'{w:g}' for w in d.weights)})")
    s.add_argument("--min-area", type=nonnegative_float, help=f"minimum region area (m2; default {d.min_area_m2:g})")
    s.add_argument("--aoi", help="GeoJSON polygon(s) of the area of interest")
    s.add_argument("--water-mask", help="GeoJSON polygon(s) or raster of water to leave out")
    s.add_argument("--ignore-shadows", action="store_true", default=None,
                   help="leave out brightness-only differences where one epoch is in shadow")
    s.add_argument("--ignore-vegetation", action="store_true", default=None,
                   help="leave out pixels that are vegetation in both epochs (seasonal colour)")
    s.add_argument("--no-auto-water", action="store_true", default=None,
                   help="analyse calm water too (by default surfaces smooth in both epochs are left out as "
                        "water; a sand bar deposited on calm water is smooth as well and needs this)")
    s.add_argument("--no-normalize", action="store_true", default=None,
                   help="difference method: no radiometric normalisation (the paper's plain variant)")
    s.add_argument("--no-coregister", action="store_true", default=None, help="do not remove the misregistration between epochs")


def step_config(args: argparse.Namespace):
    """The configuration of a single step (``refine``, ``ortho``, ``seams``, ``detect``,
    ``report``) and where each setting came from: the defaults, the settings file, the flags; the
    step reads the settings it uses (its inputs and outputs are its own arguments)."""
    from .core.config import build_config

    return build_config([("default", {"before": "", "after": None, "out": ""}), *setting_layers(args)])


def _run_config(args, before, after, defaults: dict | None = None):
    """The run's configuration and where each setting came from: ``defaults`` (the command's
    own), the settings file, the flags, the surveys and run folder given."""
    from .core.config import build_config

    inputs = {"before": str(before), "after": str(after) if after is not None else None, "out": str(args.out)}
    return build_config([("default", defaults or {}), *setting_layers(args, inputs)])


def add_compute_options(s: argparse.ArgumentParser) -> None:
    """Where the per-frame and per-tile tasks run (local worker processes, or a Dask cluster)."""
    s.add_argument("--workers", type=positive_int,
                   help="local worker processes (default: one per core; 1: all in this process)")
    s.add_argument("--scheduler", metavar="ADDRESS",
                   help="a Dask distributed scheduler (tcp://host:8786) to run the tasks on; its workers "
                        "must see the surveys and the run folder under the same paths")
    s.add_argument("--memory", type=positive_float, metavar="MB",
                   help=f"memory budget of the whole process tree, workers included (default "
                        f"{DEFAULT_BUDGET_MB} MB): fewer workers and smaller blocks where it is short")


def add_setting_flags(s: argparse.ArgumentParser) -> None:
    """The flags of ``run``, ``demo`` and ``config`` that set the configuration tree (each
    left out unless given: the settings file or the default decides), ``--config`` and ``--set``."""
    s.add_argument("--refine", choices=list(REFINE_METHODS), help=f"POS refinement method (default {REFINE_METHODS[0]})")
    s.add_argument("--datum", choices=list(DATUMS), help=DATUM_HELP)
    s.add_argument("--gsd", type=positive_float)
    s.add_argument("--dom-compression", choices=list(DOM_COMPRESSIONS), help=DOM_COMPRESSION_HELP)
    s.add_argument("--title", help="waterway / reach name for the report")
    s.add_argument("--crs", type=epsg_arg, help=CRS_HELP)
    s.add_argument("--force", action="store_true", default=None,
                   help="rerun every step (by default a step already done with the same inputs is reused)")
    _add_detect_options(s)
    add_compute_options(s)
    add_config_options(s)
