"""Argument checking for ``waterway-inspect``: option types with domains, input and output paths,
all checked before any work starts; and the crash log of a bug. The run-folder and survey checks
are in ``cli_checks``, the one-line terminal output (``say``, the progress bar) in ``cli_output``."""

from __future__ import annotations

import argparse
import math
import os
import platform
import re
import sys
import tempfile
import time
import traceback
from pathlib import Path
from typing import NoReturn

from . import __version__
from .cli_checks import check_run_folder
from .cli_output import say
from .core.errors import EnvironmentProblem, InputError
from .core.runfolder import RunFolder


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


NEGATIVE_VALUE = re.compile(r"^-\.?\d[\d.,eE+-]*$")


class OneLineParser(argparse.ArgumentParser):
    """An argument parser whose errors are one line on stderr (no usage block), exit 2.

    A value that begins with a minus and a digit is a value, not an option, also as a list
    (``--weights -1,1,1`` reaches the option's check, which says what is wrong with it, instead
    of argparse's "expected one argument"): no option of this program looks like a number."""

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = NEGATIVE_VALUE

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


_INPUT_FILES = ("pos", "before_pos", "after_pos", "dem", "aoi", "water_mask", "review", "config", "project")
_INPUT_FILE_ARGS = {"detect": ("before", "after"), "campaign": ("campaign",)}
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
