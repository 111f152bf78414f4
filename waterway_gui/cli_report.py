"""The sub-commands of ``waterway-inspect`` that read a finished run folder: ``report`` and
``export``."""

from __future__ import annotations

import argparse
from pathlib import Path

from .cli_args import nonnegative_int
from .cli_output import _progress
from .cli_settings import add_config_options, step_config
from .cli_steps import clean_before_writing
from .core.runfolder import RunFolder


def cmd_report(args: argparse.Namespace) -> int:
    from .core.deliver.report import build_report

    RunFolder(args.run_dir).clean_stale()   # a killed step's switch completed before reading
    clean_before_writing(args.out or RunFolder(args.run_dir).report_pdf)
    path = build_report(args.run_dir, args.out, title=step_config(args)[0].title, operator=args.operator,
                        max_regions=args.max_regions, progress=_progress(), lang=args.lang,
                        review=args.review, include_false_alarms=args.include_false_alarms)
    print(f"report written: {path}")
    return 0


def cmd_export(args: argparse.Namespace) -> int:
    from .core.deliver.exports import export_deliverables

    run = RunFolder(args.run_dir)
    run.clean_stale()   # a killed step's switch completed before reading
    to = Path(args.to) if args.to else run.export_dir
    # The export folder's lock, with the scratch of the files an export writes removed.
    with RunFolder(to).lock(outputs=export_names(run)):
        written = export_deliverables(args.run_dir, to, _progress())
    print(f"{len(written)} file(s) exported to {to}: {' '.join(p.name for p in written)}")
    return 0


def export_names(run: RunFolder) -> list[str]:
    """The names of the files an export of ``run`` may write (those of the run's own files,
    the reviewed region list, the GeoPackage and the QGIS project)."""
    names = {p.name for p in run.root.iterdir() if not p.name.startswith(".")}
    return sorted(names | {p.name for p in (run.changes_reviewed_geojson, run.changes_reviewed_csv, run.geopackage,
                                            run.qgis_project, run.changes_reviewed_geojson.with_suffix(".qml"))})


def add_report_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``report`` and ``export``."""
    s = sub.add_parser("report", help="PDF change report of a run folder")
    s.add_argument("run_dir")
    s.add_argument("--out", help="PDF path (default RUN_DIR/report.pdf)")
    s.add_argument("--title", help="waterway / reach name")
    s.add_argument("--operator")
    s.add_argument("--max-regions", type=nonnegative_int, default=6, help="atlas pages for the largest N regions")
    s.add_argument("--lang", default="en", choices=["en", "zh"], help="report language")
    s.add_argument("--review", help="inspector review JSON (default: RUN_DIR/review.json if present)")
    s.add_argument("--include-false-alarms", action="store_true", help="list regions reviewed as false alarms")
    add_config_options(s)
    s.set_defaults(func=cmd_report)
    s = sub.add_parser("export", help="the reviewed deliverables of a run folder (region list with the "
                                      "inspector's review, Cloud-Optimized GeoTIFFs, report)")
    s.add_argument("run_dir")
    s.add_argument("--to", help="output folder (default RUN_DIR/export)")
    s.set_defaults(func=cmd_export)
