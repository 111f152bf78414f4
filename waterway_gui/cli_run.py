"""The whole-pipeline sub-commands of ``waterway-inspect``: ``run``, ``demo`` and ``campaign``."""

from __future__ import annotations

import argparse
from pathlib import Path

from .cli_args import finite_float
from .cli_checks import check_survey_folder
from .cli_output import _progress
from .cli_settings import (
    CAMERA_HELP,
    _run_config,
    add_compute_options,
    add_setting_flags,
    flag_settings,
)
from .cli_summary import _print_run
from .core.errors import InputError
from .core.memory import release_heap
from .core.runfolder import RunFolder


def cmd_run(args: argparse.Namespace) -> int:
    from .core.pipeline import run_pipeline

    cfg, sources = _run_config(args, args.before, args.after)   # the settings file checked first
    crs = f"EPSG:{cfg.crs_epsg}" if cfg.crs_epsg else None
    for folder, pos in ((cfg.before, cfg.before_pos), (cfg.after, cfg.after_pos)):
        if folder is not None:
            check_survey_folder(folder, crs, pos, cfg.ground_elevation, cfg.camera)
    if cfg.after is None and cfg.after_pos:
        raise InputError("--after-pos given without an after survey", cfg.after_pos)
    doc = run_pipeline(cfg, _progress(), sources=sources)
    _print_run(doc, args.out)
    return 0


def cmd_demo(args: argparse.Namespace) -> int:
    from .core.pipeline import run_pipeline
    from .core.sim.evaluate import evaluate_against_truth
    from .core.sim.simulate import SimConfig, simulate

    out = Path(args.out)
    data = out / "survey"
    if not (data / "truth" / "scene.json").exists():
        print(f"simulating the demo survey pair into {data} ...")
        simulate(data, SimConfig(seed=args.seed), _progress())
        release_heap()
    args.dem = None
    cfg, sources = _run_config(args, data / "before", data / "after",
                               {"title": "Jiayu reach, Yangtze (simulated demo)"})
    doc = run_pipeline(cfg, _progress(), sources=sources)
    _print_run(doc, out)
    ev = evaluate_against_truth(RunFolder(out).change_mask, data / "truth" / "change_mask.tif")
    print(f"against the simulator's truth: F1 {ev['f1']:.3f}, precision {ev['precision']:.3f}, "
          f"recall {ev['recall']:.3f}, IoU {ev['iou']:.3f}")
    return 0


def cmd_campaign(args: argparse.Namespace) -> int:
    from .core.campaign import SUMMARY, load_campaign, run_campaign, summary_rows
    from .core.config import load_config_file

    overrides = flag_settings(args)
    overrides.pop("resume", None)   # --force: run_campaign's own
    campaign = load_campaign(args.campaign, load_config_file(args.config) if args.config else None, overrides)
    print(f"{campaign.title or campaign.path.name}: {len(campaign.reaches)} reach(es) into {campaign.out}, "
          f"on {campaign.compute.describe()}")
    results = run_campaign(campaign, _progress(), force=args.force)
    print(f"{'reach':<24} {'status':<7} {'frames':>9} {'check p95 px':>13} {'regions':>8} {'changed m2':>11} "
          f"{'time s':>7}")
    for row in summary_rows(results):
        frames = f"{row['before_frames']}/{row['after_frames']}"
        check = f"{row['before_check_p95_px']}/{row['after_check_p95_px']}"
        print(f"{row['reach']:<24} {row['status']:<7} {frames:>9} {check:>13} {row['regions']!s:>8} "
              f"{row['changed_area_m2']!s:>11} {row['seconds']:>7}" + (f"  {row['error']}" if row["error"] else ""))
    print(f"summary: {campaign.out / SUMMARY}")
    return 0 if all(r.status != "failed" for r in results) else 1


def add_run_parsers(sub: argparse._SubParsersAction) -> None:
    """Register ``run``, ``demo`` and ``campaign``."""
    for name, func, hlp in (("run", cmd_run, "the whole pipeline on two surveys"),
                            ("demo", cmd_demo, "simulate the built-in survey pair and run the pipeline")):
        s = sub.add_parser(name, help=hlp)
        if name == "run":
            s.add_argument("before")
            s.add_argument("after", nargs="?", help="the later flight (without it: the before flight's DOM, "
                                                    "seams and survey report, no change detection)")
            s.add_argument("--out", required=True)
            s.add_argument("--dem", help="DEM GeoTIFF in any CRS")
            s.add_argument("--ground-elevation", type=finite_float,
                           help="ground/water elevation (m) where there is no DEM")
            s.add_argument("--camera", help=CAMERA_HELP)
            s.add_argument("--before-pos", help="POS CSV of the before flight instead of its image metadata")
            s.add_argument("--after-pos", help="POS CSV of the after flight instead of its image metadata")
        else:
            s.add_argument("out")
            s.add_argument("--seed", type=int, default=7)
        add_setting_flags(s)
        s.set_defaults(func=func)
    s = sub.add_parser("campaign", help="several before/after reaches from a TOML file, each its own run "
                                        "folder, resumable, with one summary table")
    s.add_argument("campaign", help="campaign file (TOML: out, [[reach]] name/before/after, ...)")
    s.add_argument("--force", action="store_true", help="rerun every step of every reach")
    add_compute_options(s)
    s.add_argument("--config", metavar="FILE",
                   help="settings file (TOML) of any part of the configuration tree, for every reach; the "
                        "campaign's [defaults] and reaches override it, the flags override them all")
    s.set_defaults(func=cmd_campaign)


