"""``waterway-inspect``: the command-line face of the processing core.

Each sub-command is a thin layer: parse arguments, call one core function, print a summary.
Arguments and paths are validated before any work. Every failure is one line on stderr naming
the file or option and what is wrong: exit 2 for bad input, 3 for the environment (permissions,
disk full, memory), 130 when interrupted, 143 when terminated (SIGTERM is handled like Ctrl+C: the
same cleanup runs), and 1 only for a bug, whose traceback goes to a log file
(``$XDG_CACHE_HOME/waterway-inspector/``) that the line names. Warnings about the input
are ``warning:`` lines; other libraries' warnings are shown only with ``-W`` / ``PYTHONWARNINGS``.
"""

from __future__ import annotations

import argparse
import contextlib
import errno
import json
import os
import signal
import sys
import threading
import warnings

from . import __version__
from .cli_args import (
    OneLineParser,
    check_paths,
    image_scale,
    overlap_fraction,
    positive_float,
    positive_int,
    write_crash_log,
)
from .cli_output import _progress, configure_output, say
from .core.compute import bound_gdal_cache
from .core.errors import Cancelled, WaterwayError, WaterwayWarning, naming
from .core.memory import bound_heap


def cmd_simulate(args: argparse.Namespace) -> int:
    from .core.sim.simulate import PosErrorModel, SimConfig, simulate

    cfg = SimConfig(seed=args.seed, overlap_forward=args.overlap, overlap_side=args.overlap,
                    altitude=args.altitude, scale=args.scale, n_strips=args.strips,
                    frames_per_strip=args.frames, terrain=args.terrain)
    if args.no_errors:
        cfg.errors = PosErrorModel.zero()
    summary = simulate(args.outdir, cfg, _progress())
    print(f"simulated {summary['epochs']['before']['frames']} + {summary['epochs']['after']['frames']}"
          f" frames in EPSG:{summary['crs_epsg']} -> {args.outdir}/before, after, truth")
    return 0


def cmd_info(args: argparse.Namespace) -> int:
    from .core.georef.intake import image_rows
    from .core.survey.reader import read_survey

    survey = read_survey(args.survey, pos_csv=args.pos, camera=args.camera)
    rows = image_rows(survey)
    if args.json:
        print(json.dumps({"survey": str(survey.folder), "crs_epsg": survey.crs.epsg,
                          "ground_z": survey.ground_z, "camera": survey.camera.__dict__,
                          "skipped": survey.skipped, "images": rows}, indent=1, default=str))
        return 0
    cam = survey.camera
    print(f"{survey.folder}: {len(rows)} images, {len(survey.skipped)} skipped, EPSG:{survey.crs.epsg},"
          f" ground {survey.ground_z:.2f} m")
    print(f"camera {cam.name} {cam.width}x{cam.height}: fx {cam.fx:.1f} px, principal point "
          f"({cam.cx:.1f}, {cam.cy:.1f}), from {cam.source or 'unknown'}")
    print(f"{'image':<34} {'time':<23} {'lat':>12} {'lon':>13} {'AGL':>7} {'yaw':>8} {'pitch':>7}"
          f" {'roll':>6} {'strip':>5}  warnings")
    for r in rows:
        print(f"{r['image']:<34} {str(r['time'])[:23]:<23} {r['lat']:12.7f} {r['lon']:13.7f} "
              f"{r['height_above_ground']:7.1f} {r['yaw']:8.2f} {r['pitch']:7.2f} {r['roll']:6.2f}"
              f" {r['strip']:5d}  {'; '.join(r['warnings'])}")
    return 0


def cmd_config(args: argparse.Namespace) -> int:
    """Print the effective settings tree (a run folder's, else the defaults; then a project's,
    the settings file and the flags over it), each value with where it came from."""
    from .cli_settings import setting_layers
    from .core.config import DERIVED, RunConfig, build_config
    from .core.runfolder import RunFolder
    from .core.settings import drop_dotted, known_part, leaves

    layers: list = [("default", {"before": "", "after": None, "out": ""})]
    recorded_sources: dict = {}
    if args.run_dir:
        doc = RunFolder(args.run_dir).load_run()
        recorded = known_part(RunConfig, doc.get("parameters") or {})
        for key in DERIVED:   # recorded, and always the run's own gsd and dom_compression
            drop_dotted(recorded, key)
        layers.append(("run folder", recorded))
        recorded_sources = doc.get("parameter_sources") or {}
    if args.project:
        from .core.project import load_project

        layers += load_project(args.project).layers()
    layers += setting_layers(args)
    cfg, sources = build_config(layers)
    rows = []
    for key, value in leaves(cfg):
        source = sources[key]
        if source == "run folder" and isinstance(recorded_sources.get(key), str):
            source = f"run folder ({recorded_sources[key]})"
        rows.append((key, value, source))
    if args.json:
        for key, value, source in rows:
            print(json.dumps({"key": key, "value": value, "source": source}, default=str))
        return 0
    width = max(len(f"{k} = {_toml_value(v)}") for k, v, _ in rows)
    for key, value, source in rows:
        print(f"{f'{key} = {_toml_value(value)}':<{width}}  # {source}")
    return 0


def _toml_value(value) -> str:
    """A value as a TOML-like line shows it (inf as TOML writes it; null where unset)."""
    if isinstance(value, float) and value in (float("inf"), float("-inf")):
        return "inf" if value > 0 else "-inf"
    return json.dumps(list(value) if isinstance(value, tuple) else value, default=str)


# --- argument types: a value outside its domain is an argparse error (one line, exit 2) ---

def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``waterway-inspect`` (one sub-command per pipeline step)."""
    p = OneLineParser(prog="waterway-inspect", description=__doc__.splitlines()[0])
    p.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = p.add_subparsers(dest="command", required=True)

    s = sub.add_parser("simulate", help="write a simulated before/after survey pair with truth")
    s.add_argument("outdir")
    s.add_argument("--seed", type=int, default=7)
    s.add_argument("--overlap", type=overlap_fraction, default=0.10, help="forward and side overlap (0..1)")
    s.add_argument("--altitude", type=positive_float, default=100.0, help="flying height above water (m)")
    s.add_argument("--scale", type=image_scale, default=0.2, help="image size relative to 5280x3956 (0..1)")
    s.add_argument("--strips", type=positive_int, default=3)
    s.add_argument("--frames", type=positive_int, default=10, help="frames per strip")
    s.add_argument("--terrain", action="store_true", help="banks and dikes rise above the water")
    s.add_argument("--no-errors", action="store_true", help="record the true POS (zero error)")
    s.set_defaults(func=cmd_simulate)

    s = sub.add_parser("info", help="table of the images of a survey folder")
    s.add_argument("survey")
    s.add_argument("--pos", help="POS CSV overriding the image metadata")
    s.add_argument("--camera", help="the camera of a multi-sensor folder, as a file name pattern (*_W.JPG)")
    s.add_argument("--json", action="store_true")
    s.set_defaults(func=cmd_info)

    from .cli_report import add_report_parser
    from .cli_run import add_run_parsers
    from .cli_settings import add_setting_flags
    from .cli_steps import add_step_parsers

    s = sub.add_parser("config", help="the effective settings of a run folder (or the defaults), with a "
                                      "settings file and flags over them, each with where it came from")
    s.add_argument("run_dir", nargs="?", help="a run folder (default: show the defaults)")
    s.add_argument("--project", metavar="FILE.wwi", help="a project file: its settings and inputs over the run folder's")
    s.add_argument("--json", action="store_true", help="one JSON object per line: key, value, source")
    add_setting_flags(s)
    s.set_defaults(func=cmd_config)

    add_step_parsers(sub)
    add_run_parsers(sub)
    add_report_parser(sub)
    for parser, default in ((p, None), *((s, argparse.SUPPRESS) for s in sub.choices.values())):
        # Before or after the command's name; a command's own default never overrides the main one.
        parser.add_argument("-q", "--quiet", action="store_true", default=default or False,
                            help="no progress lines (warnings and errors still)")
        parser.add_argument("-v", "--verbose", action="count", default=default or 0,
                            help="say which steps are reused and finished (-vv: more)")
    return p


# --- failures: one line, and an exit code saying whose fault it is ---

_ENVIRONMENT_ERRNOS = {errno.EACCES, errno.EPERM, errno.ENOSPC, errno.EROFS, errno.EDQUOT, errno.ENOMEM,
                       errno.EMFILE, errno.ENFILE, errno.EIO, errno.EFBIG}


def describe_failure(exc: BaseException) -> tuple[int, str]:
    """Exit code and message of a failure: 2 bad input, 3 environment, 1 a bug."""
    if isinstance(exc, WaterwayError):
        return exc.exit_code, exc.one_line()
    if isinstance(exc, MemoryError):
        return 3, f"out of memory{f' ({exc})' if str(exc) else ''}: process a smaller survey or free memory"
    if isinstance(exc, OSError):
        where = f"{exc.filename}: " if exc.filename else ""
        return (3 if exc.errno in _ENVIRONMENT_ERRNOS else 2), f"{where}{exc.strerror or exc}"
    if type(exc).__module__ == "cv2" and "Insufficient memory" in str(exc):
        return 3, "out of memory (OpenCV could not allocate): process a smaller survey or free memory"
    return 1, f"{type(exc).__name__}: {exc}"


def _show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    say(f"warning: {message}")


# The arguments naming the files a command reads, and those naming what it writes.
INPUT_ARGS = ("pos", "before_pos", "after_pos", "dem", "aoi", "water_mask", "review", "campaign", "before",
              "after", "survey", "run_dir")
OUTPUT_ARGS = ("out", "to", "outdir", "run_dir")


def _run(args: argparse.Namespace) -> int:
    configure_output(args.quiet, args.verbose)
    check_paths(args)
    output = next((getattr(args, k) for k in OUTPUT_ARGS if getattr(args, k, None)), None)
    # A GDAL or OS error naming no file names the one it concerns.
    with naming(output, *(getattr(args, k, None) for k in INPUT_ARGS)):
        return int(args.func(args) or 0)


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised in the main thread where Ctrl+C raises KeyboardInterrupt: every cleanup
    that an interruption runs (the run folder's lock, temporary files, worker pools) runs too."""


def _terminate(signum: int, frame) -> None:
    signal.signal(signal.SIGTERM, signal.SIG_IGN)   # once: the cleanup is not interrupted again
    raise Terminated()


def main(argv: list[str] | None = None) -> int:
    """Entry point; returns the process exit code. An argument error is one line on stderr and
    ``SystemExit(2)``, as argparse does (``--help`` and ``--version``: ``SystemExit(0)``).
    SIGTERM is handled like SIGINT while it runs (exit 143)."""
    with _logging_restored():
        if threading.current_thread() is not threading.main_thread():
            return _main(argv)
        previous = signal.signal(signal.SIGTERM, _terminate)
        try:
            return _main(argv)
        finally:
            signal.signal(signal.SIGTERM, previous)


@contextlib.contextmanager
def _logging_restored():
    """The package logger as it was before a command (its level, handlers and propagation): the
    command's terminal handler and level are its own, and a program calling :func:`main` more
    than once (the tests) keeps its own logging after it."""
    import logging

    logger = logging.getLogger("waterway_gui")
    saved = (logger.level, list(logger.handlers), logger.propagate)
    try:
        yield
    finally:
        logger.setLevel(saved[0])
        logger.handlers[:] = saved[1]
        logger.propagate = saved[2]


def _main(argv: list[str] | None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    bound_heap()
    bound_gdal_cache()
    try:
        args = build_parser().parse_args(argv)
    except Terminated:
        say("terminated")
        return 143
    except KeyboardInterrupt:
        say("interrupted")
        return 130
    try:
        with warnings.catch_warnings():
            warnings.showwarning = _show_warning
            if not sys.warnoptions:
                # Libraries' warnings speak of their internals; -W or PYTHONWARNINGS shows them.
                warnings.simplefilter("ignore")
            warnings.simplefilter("always", WaterwayWarning)
            return _run(args)
    except SystemExit as exc:
        if isinstance(exc.code, str):
            say(exc.code if exc.code.startswith("error: ") else f"error: {exc.code}")
            return 2
        return 0 if exc.code is None else int(exc.code)
    except Cancelled:
        say("cancelled")
        return 130
    except Terminated:
        say("terminated")
        return 143
    except KeyboardInterrupt:
        say("interrupted")
        return 130
    except BrokenPipeError:
        # The reader of the output went away (``| head``): not a failure; stop quietly as a
        # process killed by SIGPIPE would.
        with contextlib.suppress(OSError, ValueError):
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141
    except Exception as exc:  # every failure becomes one line; a bug's traceback goes to a log
        code, message = describe_failure(exc)
        if code == 1:
            log = write_crash_log(exc, argv)
            where = f"traceback in {log}" if log else "no log could be written"
            message = f"internal error, please report it: {message}; {where}"
        say(f"error: {message}")
        return code


if __name__ == "__main__":
    sys.exit(main())
