"""``waterway-inspect``: the command-line face of the processing core.

Each sub-command is a thin layer: parse arguments, call one core function, print a summary.
Domain errors become one line on stderr and exit code 2.
"""

from __future__ import annotations

import argparse
import json
import sys
import warnings

from . import __version__
from .core.errors import Cancelled, WaterwayError, WaterwayWarning
from .core.progress import Progress


def _terminal_progress(step: str, fraction: float, message: str) -> None:
    if not sys.stderr.isatty():
        return
    bar = "#" * int(30 * fraction)
    sys.stderr.write(f"\r{step[:14]:<14} [{bar:<30}] {100 * fraction:5.1f}% {message[:40]:<40}")
    if fraction >= 1.0:
        sys.stderr.write("\n")
    sys.stderr.flush()


def _progress() -> Progress:
    return Progress(_terminal_progress)


def cmd_simulate(args: argparse.Namespace) -> int:
    from .core.simulate import PosErrorModel, SimConfig, simulate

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
    from .core.survey import read_survey

    survey = read_survey(args.survey, pos_csv=args.pos)
    rows = []
    for x in survey.exposures:
        rows.append({"image": x.name, "time": x.time.isoformat() if x.time else None,
                     "lat": x.lat, "lon": x.lon, "alt": x.alt,
                     "height_above_ground": x.alt - survey.ground_z, "yaw": x.yaw,
                     "pitch": x.pitch, "roll": x.roll, "camera": f"{x.make} {x.model}".strip(),
                     "strip": x.strip, "std_h": x.std_h, "rtk_flag": x.rtk_flag,
                     "warnings": x.warnings})
    if args.json:
        print(json.dumps({"survey": str(survey.folder), "crs_epsg": survey.crs.epsg,
                          "ground_z": survey.ground_z, "camera": survey.camera.__dict__,
                          "skipped": survey.skipped, "images": rows}, indent=1, default=str))
        return 0
    cam = survey.camera
    print(f"{survey.folder}: {len(rows)} images, {len(survey.skipped)} skipped, EPSG:{survey.crs.epsg},"
          f" ground {survey.ground_z:.2f} m, camera {cam.name} {cam.width}x{cam.height} f={cam.fx:.1f}px")
    print(f"{'image':<34} {'time':<23} {'lat':>12} {'lon':>13} {'AGL':>7} {'yaw':>8} {'pitch':>7}"
          f" {'roll':>6} {'strip':>5}  warnings")
    for r in rows:
        print(f"{r['image']:<34} {str(r['time'])[:23]:<23} {r['lat']:12.7f} {r['lon']:13.7f} "
              f"{r['height_above_ground']:7.1f} {r['yaw']:8.2f} {r['pitch']:7.2f} {r['roll']:6.2f}"
              f" {r['strip']:5d}  {'; '.join(r['warnings'])}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``waterway-inspect`` (one sub-command per pipeline step)."""
    p = argparse.ArgumentParser(prog="waterway-inspect", description=__doc__.splitlines()[0])
    p.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = p.add_subparsers(dest="command", required=True)

    s = sub.add_parser("simulate", help="write a simulated before/after survey pair with truth")
    s.add_argument("outdir")
    s.add_argument("--seed", type=int, default=7)
    s.add_argument("--overlap", type=float, default=0.10, help="forward and side overlap (0..1)")
    s.add_argument("--altitude", type=float, default=100.0, help="flying height above water (m)")
    s.add_argument("--scale", type=float, default=0.2, help="image size relative to 5280x3956")
    s.add_argument("--strips", type=int, default=3)
    s.add_argument("--frames", type=int, default=10, help="frames per strip")
    s.add_argument("--terrain", action="store_true", help="banks and dikes rise above the water")
    s.add_argument("--no-errors", action="store_true", help="record the true POS (zero error)")
    s.set_defaults(func=cmd_simulate)

    s = sub.add_parser("info", help="table of the images of a survey folder")
    s.add_argument("survey")
    s.add_argument("--pos", help="POS CSV overriding the image metadata")
    s.add_argument("--json", action="store_true")
    s.set_defaults(func=cmd_info)

    from .cli_steps import add_report_parser, add_step_parsers

    add_step_parsers(sub)
    add_report_parser(sub)
    return p


def main(argv: list[str] | None = None) -> int:
    """Entry point; returns the process exit code."""
    args = build_parser().parse_args(argv)

    def show(message, category, filename, lineno, file=None, line=None):
        print(f"warning: {message}", file=sys.stderr)

    warnings.showwarning = show
    warnings.simplefilter("always", WaterwayWarning)
    try:
        return int(args.func(args) or 0)
    except WaterwayError as exc:
        print(f"error: {exc.one_line()}", file=sys.stderr)
        return 2
    except Cancelled:
        print("cancelled", file=sys.stderr)
        return 130
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
