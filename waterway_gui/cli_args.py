"""Argument checking for ``waterway-inspect``: option types with domains, input and output paths,
run-folder shapes and survey geometry, all checked before any work starts; and the one-line
terminal output (``say``, the progress bar)."""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import sys
import tempfile
import time
import traceback
import warnings
from pathlib import Path
from typing import Any, NoReturn

from . import __version__
from .core.errors import EnvironmentProblem, InputError, WaterwayError, WaterwayWarning
from .core.progress import Progress
from .core.runfolder import RunFolder

_bar_open = False


def say(line: str) -> None:
    """Write one line on stderr (after ending a progress bar that is still open)."""
    global _bar_open
    if _bar_open:
        sys.stderr.write("\n")
        _bar_open = False
    text = " ".join(part.strip() for part in str(line).splitlines() if part.strip())
    print(text if len(text) <= 2000 else text[:2000] + " ...", file=sys.stderr, flush=True)


def _eta(seconds: float | None) -> str:
    if seconds is None or not math.isfinite(seconds):
        return ""
    m, s = divmod(int(round(seconds)), 60)
    return f"ETA {m // 60:d}:{m % 60:02d}:{s:02d}" if m >= 60 else f"ETA {m:d}:{s:02d}"


class ProgressPrinter:
    """Progress on stderr: a bar with the step's ETA on a terminal; elsewhere (a log file, CI,
    nohup) plain time-stamped lines, at most every ``interval_s`` and when a step ends, for the
    steps that last more than ``quiet_start_s``; nothing when quiet."""

    def __init__(self, quiet: bool = False, interval_s: float = 10.0, tty: bool | None = None,
                 quiet_start_s: float = 1.0) -> None:
        self.quiet = quiet
        self.interval_s = interval_s
        self.quiet_start_s = quiet_start_s
        self.tty = tty
        self._step = None
        self._t0 = 0.0
        self._last_line = 0.0

    def _eta_s(self, now: float, fraction: float) -> float | None:
        elapsed = now - self._t0
        return elapsed * (1 - fraction) / fraction if fraction > 0.02 and elapsed > 1.0 else None

    def __call__(self, step: str, fraction: float, message: str) -> None:
        global _bar_open
        if self.quiet:
            return
        now = time.monotonic()
        started = step != self._step
        if started:
            self._step, self._t0 = step, now
        eta = _eta(self._eta_s(now, fraction)) if fraction < 1.0 else ""
        tty = sys.stderr.isatty() if self.tty is None else self.tty
        if tty:
            bar = "#" * int(30 * fraction)
            sys.stderr.write(f"\r{step[:14]:<14} [{bar:<30}] {100 * fraction:5.1f}% {eta:<12} {message[:34]:<34}")
            if fraction >= 1.0:
                sys.stderr.write("\n")
            _bar_open = fraction < 1.0
            sys.stderr.flush()
        elif now - self._t0 >= self.quiet_start_s and (
                fraction >= 1.0 or now - self._last_line >= self.interval_s):
            # A step shorter than quiet_start_s prints nothing: a log shows the work that takes time.
            self._last_line = now
            stamp = time.strftime("%H:%M:%S")
            where = f"{step}: " if step else ""
            print(f"{stamp} {where}{100 * fraction:3.0f}% {message}" + (f" ({eta})" if eta else ""),
                  file=sys.stderr, flush=True)


PRINTER = ProgressPrinter()


def configure_output(quiet: bool = False, verbose: int = 0) -> None:
    """-q: no progress and no information lines (warnings and errors still); -v: the core's
    information (steps reused, finished); -vv: debugging detail."""
    import logging

    PRINTER.quiet = quiet
    level = logging.WARNING if quiet else (logging.DEBUG if verbose > 1 else logging.INFO)
    root = logging.getLogger("waterway_gui")
    root.setLevel(level)
    if not any(getattr(h, "waterway_cli", False) for h in root.handlers):
        handler = logging.StreamHandler(_SayStream())
        handler.setFormatter(logging.Formatter("%(message)s"))
        handler.waterway_cli = True
        root.addHandler(handler)
        root.propagate = False


class _SayStream:
    """A stream for logging that writes through :func:`say` (a progress bar is ended first)."""

    def write(self, text: str) -> None:
        if text.strip():
            say(text)

    def flush(self) -> None:
        return None


def _progress() -> Progress:
    return Progress(PRINTER)


def _number(text: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None


def positive_float(text: str) -> float:
    """argparse type: a finite number above 0."""
    v = _number(text)
    if not (math.isfinite(v) and v > 0):
        raise argparse.ArgumentTypeError(f"must be a positive finite number, not {text!r}")
    return v


def nonnegative_float(text: str) -> float:
    """argparse type: a finite number, 0 or more."""
    v = _number(text)
    if not (math.isfinite(v) and v >= 0):
        raise argparse.ArgumentTypeError(f"must be a finite number >= 0, not {text!r}")
    return v


def finite_float(text: str) -> float:
    """argparse type: any finite number."""
    v = _number(text)
    if not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"must be a finite number, not {text!r}")
    return v


def overlap_fraction(text: str) -> float:
    """argparse type: an overlap, 0 <= x < 1."""
    v = _number(text)
    if not 0 <= v < 1:
        raise argparse.ArgumentTypeError(f"must be a fraction from 0 to below 1, not {text!r}")
    return v


def image_scale(text: str) -> float:
    """argparse type: a simulated image size relative to the real sensor, 0 < x <= 1."""
    v = _number(text)
    if not 0 < v <= 1:
        raise argparse.ArgumentTypeError(f"must be above 0 and at most 1, not {text!r}")
    return v


def _integer(text: str) -> int:
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a whole number: {text!r}") from None


def positive_int(text: str) -> int:
    """argparse type: a whole number above 0."""
    v = _integer(text)
    if v < 1:
        raise argparse.ArgumentTypeError(f"must be a whole number above 0, not {text!r}")
    return v


def nonnegative_int(text: str) -> int:
    """argparse type: a whole number, 0 or more."""
    v = _integer(text)
    if v < 0:
        raise argparse.ArgumentTypeError(f"must be a whole number >= 0, not {text!r}")
    return v


# The threshold methods of ``core.change`` (``ChangeOptions.threshold``), with their aliases.
def _threshold_methods() -> tuple[str, ...]:
    from .core.change.thresholds import ALIASES, THRESHOLDS

    return ("auto", *THRESHOLDS, *ALIASES)


THRESHOLD_METHODS = _threshold_methods()


def threshold_arg(text: str) -> str:
    """argparse type: a value of D (finite, >= 0) or a threshold method name; returned as given."""
    t = text.strip()
    if t.lower() in THRESHOLD_METHODS:
        return t
    try:
        v = float(t)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"must be a value of D or one of {', '.join(THRESHOLD_METHODS[:7])}; not {text!r}") from None
    if not (math.isfinite(v) and v >= 0):
        raise argparse.ArgumentTypeError(f"must be a finite value of D >= 0, not {text!r}")
    return t


def _float_in(text: str, ok, what: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number, not {text!r}") from None
    if not ok(v):
        raise argparse.ArgumentTypeError(f"must lie {what}, not {text!r}")
    return v


def probability_arg(text: str) -> float:
    """argparse type: a probability strictly between 0.5 and 1."""
    return _float_in(text, lambda v: 0.5 < v < 1.0, "strictly between 0.5 and 1")


def fraction_arg(text: str) -> float:
    """argparse type: a fraction in (0, 1]."""
    return _float_in(text, lambda v: 0.0 < v <= 1.0, "in (0, 1]")


def weights_arg(text: str) -> str:
    """argparse type: comma-separated finite band weights >= 0, not all 0; returned as given."""
    try:
        w = [float(x) for x in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be comma-separated numbers, not {text!r}") from None
    if not all(math.isfinite(x) and x >= 0 for x in w) or not any(x > 0 for x in w):
        raise argparse.ArgumentTypeError(f"must be finite numbers >= 0, not all 0; not {text!r}")
    return text


def epsg_arg(text: str) -> str:
    """argparse type: ``EPSG:n`` (or ``n``) of a projected CRS in metres or a supported
    geographic one (see :func:`core.survey.working_crs`); returned as ``EPSG:n``."""
    t = text.strip().upper().removeprefix("EPSG:")
    if not t.isdigit():
        raise argparse.ArgumentTypeError(f"must look like EPSG:4547, not {text!r}")
    from pyproj import CRS
    from pyproj.exceptions import CRSError

    from .core.survey.geodesy import GEOGRAPHIC_OUTPUTS

    code = int(t)
    try:
        crs = CRS.from_epsg(code)
    except (CRSError, ValueError):
        raise argparse.ArgumentTypeError(f"EPSG:{code} is not a known CRS") from None
    if code not in GEOGRAPHIC_OUTPUTS and not (crs.is_projected and crs.axis_info
                                               and crs.axis_info[0].unit_name in ("metre", "meter")):
        supported = ", ".join(f"EPSG:{c}" for c in sorted(GEOGRAPHIC_OUTPUTS))
        raise argparse.ArgumentTypeError(f"EPSG:{code} ({crs.name}) is neither a projected CRS in metres "
                                         f"nor a supported geographic one ({supported})")
    return f"EPSG:{code}"


class OneLineParser(argparse.ArgumentParser):
    """An argument parser whose errors are one line on stderr (no usage block), exit 2."""

    def error(self, message: str) -> NoReturn:
        say(f"error: {self.prog}: {message}")
        raise SystemExit(2)


# --- paths: checked before any work ---

def check_input_file(path: str | Path) -> None:
    """An input file exists, is a file and is readable."""
    p = Path(path)
    if not p.exists():
        raise InputError("no such file", p)
    if p.is_dir():
        raise InputError("is a folder, expected a file", p)
    if not os.access(p, os.R_OK):
        raise EnvironmentProblem("cannot read the file (permission denied)", p)


def _check_writable_folder(folder: Path, target: Path) -> None:
    """``target`` can be created in ``folder``: it exists, is a folder and takes a new file."""
    where = "" if folder == target else f" {folder}"
    if not folder.exists():
        raise InputError(f"the folder{where} does not exist (create it first)", target)
    if not folder.is_dir():
        raise InputError(f"{folder} is not a folder", target)
    if not os.access(folder, os.W_OK | os.X_OK):
        raise EnvironmentProblem(f"cannot write in the folder{where} (permission denied or read-only)", target)
    try:
        fd, probe = tempfile.mkstemp(prefix=".waterway-write-test.", dir=folder)
    except OSError as exc:
        raise EnvironmentProblem(f"cannot write in the folder{where} ({exc.strerror or exc})", target) from exc
    os.close(fd)
    os.unlink(probe)


def check_output_file(path: str | Path) -> None:
    """An output file can be written: not a folder or special file, in a writable folder."""
    p = Path(path)
    if p.is_dir():
        raise InputError("is a folder, expected a file name", p)
    if p.exists() and not p.is_file():
        raise InputError("exists and is not a regular file", p)
    _check_writable_folder(p.parent, p)


def check_output_folder(path: str | Path) -> None:
    """An output folder is a writable folder, or can be made in a writable folder."""
    p = Path(path)
    if p.exists():
        if not p.is_dir():
            raise InputError("exists and is not a folder", p)
        _check_writable_folder(p, p)
    else:
        _check_writable_folder(p.parent, p)


_INPUT_FILES = ("pos", "before_pos", "after_pos", "dem", "aoi", "water_mask", "review")
_INPUT_FILE_ARGS = {"detect": ("before", "after")}
_OUTPUT_FILES = {"ortho": ("out",), "refine": ("out", "residuals"), "report": ("out",)}
_OUTPUT_FOLDERS = {"detect": ("out",), "run": ("out",), "demo": ("out",), "simulate": ("outdir",)}


def check_paths(args: argparse.Namespace) -> None:
    """Inputs exist and outputs can be written, before any work starts."""
    cmd = args.command
    for name in _INPUT_FILES + _INPUT_FILE_ARGS.get(cmd, ()):
        if getattr(args, name, None):
            check_input_file(getattr(args, name))
    if cmd == "report":
        check_run_folder(args.run_dir, args.review)
        if not args.out:
            check_output_file(RunFolder(args.run_dir).report_pdf)
    if cmd == "export":
        check_run_folder(args.run_dir)
        check_output_folder(args.to or RunFolder(args.run_dir).export_dir)
    for name in _OUTPUT_FILES.get(cmd, ()):
        if getattr(args, name, None):
            check_output_file(getattr(args, name))
    if cmd == "ortho":
        check_output_file(Path(args.out).with_suffix(".footprints.geojson"))
    for name in _OUTPUT_FOLDERS.get(cmd, ()):
        check_output_folder(getattr(args, name))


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


def log_folder() -> Path:
    """Where bug reports (tracebacks) are written: ``$XDG_CACHE_HOME/waterway-inspector``."""
    base = os.environ.get("XDG_CACHE_HOME")
    return Path(base or Path.home() / ".cache") / "waterway-inspector"


def write_crash_log(exc: BaseException, argv: list[str] | None = None) -> Path | None:
    """Write the traceback of ``exc`` to a new log file (per-user cache folder, else the
    temporary folder); returns its path, or None if nothing could be written."""
    text = (f"waterway-inspector {__version__}, Python {platform.python_version()}, {platform.platform()}\n"
            f"arguments: {argv if argv is not None else sys.argv[1:]}\n\n"
            + "".join(traceback.format_exception(type(exc), exc, exc.__traceback__)))
    name = f"crash-{time.strftime('%Y%m%d-%H%M%S')}-{os.getpid()}.log"
    user = str(os.getuid()) if hasattr(os, "getuid") else "user"
    folders = []
    try:
        folders.append(log_folder())
    except (RuntimeError, KeyError):  # no home folder
        pass
    folders.append(Path(tempfile.gettempdir()) / f"waterway-inspector-{user}")
    for folder in folders:
        try:
            folder.mkdir(parents=True, exist_ok=True)
            path = folder / name
            path.write_text(text, encoding="utf-8")
            return path
        except OSError:
            continue
    return None
