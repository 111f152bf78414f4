"""The single-step sub-commands of ``waterway-inspect``: ``refine``, ``ortho``, ``seams`` and
``detect``, each on its own files (the whole pipeline is ``cli_run``, the settings flags
``cli_settings``)."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from .cli_args import epsg_arg, finite_float, positive_float
from .cli_output import _progress
from .cli_settings import (
    CAMERA_HELP,
    CRS_HELP,
    DOM_COMPRESSION_HELP,
    _add_detect_options,
    _run_config,  # noqa: F401 - the configuration of a command's arguments, where tests look for it
    add_compute_options,
    add_config_options,
    step_config,
)
from .cli_summary import _print_model, print_verdict
from .core.config import RunConfig
from .core.georef.crosscheck import check_epochs
from .core.georef.intake import check_geometry
from .core.ortho.mosaic import DOM_COMPRESSIONS
from .core.refine import DATUM_HELP, DATUMS
from .core.refine import METHODS as REFINE_METHODS
from .core.runfolder import RunFolder
from .core.survey.ground import Ground
from .core.survey.pose import Pose
from .core.survey.reader import Survey


def clean_before_writing(*outputs: str | Path | None) -> None:
    """What a command writing single files does at its start: the staging and scratch files a
    killed command left beside each output are removed, those named after the outputs only
    (unless a live job holds the folder's lock: then they are not stale)."""
    by_folder: dict[Path, list[str]] = {}
    for out in outputs:
        if out:
            by_folder.setdefault(Path(out).parent, []).append(Path(out).name)
    for folder, names in by_folder.items():
        RunFolder(folder).clean_stale(names)


def _survey_and_ground(args: argparse.Namespace, cfg: RunConfig) -> tuple[Survey, list[Pose], Ground]:
    """The survey of a single step (``args.survey``, its POS table ``args.pos``), its poses and
    ground, read with the settings of ``cfg`` and checked."""
    from .core.georef.blocks import make_ground
    from .core.survey.reader import read_survey

    survey = read_survey(args.survey, pos_csv=args.pos, ground_z=cfg.ground_elevation, camera=cfg.camera,
                         crs_epsg=cfg.crs_epsg)
    poses = survey.poses()
    ground = make_ground(survey, cfg.ground_elevation, cfg.dem, poses)
    check_geometry(survey, poses, ground)
    check_epochs({"survey": (survey, poses, ground)}, cfg.gsd)
    return survey, poses, ground


def cmd_ortho(args: argparse.Namespace) -> int:
    from .core.ortho.mosaic import survey_mosaic

    cfg, _ = step_config(args)
    survey, poses, ground = _survey_and_ground(args, cfg)
    out = Path(args.out)
    out_epsg = cfg.crs_epsg
    clean_before_writing(out, out.with_suffix(".footprints.geojson"), _in_crs_name(out, out_epsg))
    res = survey_mosaic(survey, poses, ground, out, cfg.mosaic, progress=_progress(),
                        footprints=out.with_suffix(".footprints.geojson"), compute=cfg.compute)
    g = res.grid
    print(f"{out}: {g.width}x{g.height} px, GSD {g.gsd:.3f} m, EPSG:{g.epsg}, {len(res.frames_used)} frames, "
          f"{res.timings['total']:.1f} s")
    print_verdict("", _verdict(survey, poses, ground, cfg))
    if out_epsg is not None and out_epsg != g.epsg:
        from rasterio.enums import Resampling

        from .core.deliver.exports import reproject_raster

        geo = _in_crs_name(out, out_epsg)
        reproject_raster(out, geo, out_epsg, Resampling.bilinear)
        print(f"{geo}: the DOM in the output CRS EPSG:{out_epsg}")
    return 0


def _verdict(survey: Survey, poses: list[Pose], ground: Ground, cfg: RunConfig) -> dict:
    """The map's verdict (``georef.verdict``) on ``poses``, as ``run`` and ``refine`` give it:
    from check points matched afresh under the poses the DOM was built with."""
    from .core.georef.footprint import default_gsd
    from .core.georef.verdict import map_verdict
    from .core.refine.epoch import check_refinement

    gsd = cfg.gsd or default_gsd(poses, survey.camera, ground)
    check = check_refinement(survey, poses, ground, gsd, [], [], _progress().for_step("check points"),
                             match=cfg.match)
    return map_verdict(check)


def _in_crs_name(out: Path, epsg: int | None) -> Path | None:
    """Where ``ortho --crs`` writes its copy of the DOM in another CRS."""
    if epsg is None:
        return None
    from .core.deliver.exports import output_name

    return out.with_name(output_name(out.name, epsg))


def cmd_seams(args: argparse.Namespace) -> int:
    from .core.georef.blocks import survey_seams, survey_ties

    cfg, _ = step_config(args)
    survey, poses, ground = _survey_and_ground(args, cfg)
    ties = survey_ties(survey, poses, ground, cfg.match, progress=_progress())
    rep = survey_seams(survey, poses, ground, ties)
    if args.json:
        print(json.dumps(rep.to_dict(), indent=1))
        return 0
    for p in rep.pairs:
        name_i, name_j = survey.exposures[p.i].name, survey.exposures[p.j].name
        figs = "too few matches" if p.median_px is None else f"median {p.median_px:6.2f} px  p95 {p.p95_px:6.2f} px"
        print(f"{name_i} - {name_j} ({p.kind:7s}) {p.count:5d} ties  {figs}")
    if rep.median_px is None:
        print("seam error: no pair had enough matches")
    else:
        print(f"seam error: median {rep.median_px:.2f} px, p95 {rep.p95_px:.2f} px over {rep.count} ties "
              f"in {rep.pairs_measured} pairs ({rep.pairs_too_few} pairs with too few matches), GSD {rep.gsd:.3f} m")
    return 0


def cmd_detect(args: argparse.Namespace) -> int:
    from .core.actions import detect

    # The detect folder's lock, with the scratch of a killed detect removed: one writer at a time.
    cfg, _ = step_config(args)
    folder = RunFolder(args.out)
    with folder.lock(outputs=folder.change_names()):
        res = detect(args.before, args.after, args.out, cfg.change, _progress(), cfg.compute)
    print(f"threshold {res.threshold:.2f} ({res.threshold_method}), {len(res.regions)} regions, "
          f"{res.changed_area_m2:.1f} m2 changed of {res.common_area_m2:.0f} m2, co-registration shift "
          f"{res.coreg_shift_px[0]:+.2f},{res.coreg_shift_px[1]:+.2f} px (residual {res.coreg_residual_px}) -> {args.out}")
    return 0


def cmd_refine(args: argparse.Namespace) -> int:
    from .core.georef.check import check_line
    from .core.refine.epoch import refine_epoch, write_epoch

    cfg, _ = step_config(args)
    survey, _, ground = _survey_and_ground(args, cfg)
    clean_before_writing(args.out, args.residuals)
    res = refine_epoch(survey, ground, cfg.refine, cfg.datum, cfg.gsd, progress=_progress(), settings=cfg.ekf,
                       robust=cfg.robust, match=cfg.match)
    for r in res.repairs:
        print(f"repair: {r.image}: {r.problem} -> {r.action}")
    if not res.repairs:
        print("POS check: no gross error found")
    write_epoch(res, args.out, args.residuals)

    def fmt(v):
        return "n/a" if v is None else f"{v:.2f}"

    raw, new, chk = res.raw, res.refined, res.check
    print(f"{cfg.refine}: {len(res.survey.exposures)} exposures, {sum(t.count for t in res.ties)} ties, "
          f"{res.refinement.seconds:.1f} s; seam error median {fmt(raw.median_px)} -> {fmt(new.median_px)} px, "
          f"p95 {fmt(raw.p95_px)} -> {fmt(new.p95_px)} px -> {args.out}")
    print(check_line("", chk.summary()))
    _print_model("", res.figures(""))
    return 0


def add_step_parsers(sub: argparse._SubParsersAction) -> None:
    """Register the processing-step sub-commands."""
    s = sub.add_parser("refine", help="refine the POS of a survey from tie points (EKF, BA)")
    s.add_argument("survey")
    s.add_argument("--out", required=True, help="refined POS CSV")
    s.add_argument("--residuals", help="per-exposure residual table CSV")
    s.add_argument("--method", choices=list(REFINE_METHODS), help=f"default {REFINE_METHODS[0]}")
    s.add_argument("--pos", help="POS CSV instead of the image metadata")
    s.add_argument("--ground-elevation", type=finite_float)
    s.add_argument("--dem")
    s.add_argument("--crs", type=epsg_arg, help="working CRS, projected (default: UTM zone)")
    s.add_argument("--datum", choices=list(DATUMS), help=DATUM_HELP)
    s.add_argument("--camera", help=CAMERA_HELP)
    add_config_options(s)
    s.set_defaults(func=cmd_refine)
    for name, func, hlp in (("ortho", cmd_ortho, "orthophoto mosaic (DOM) of a survey"),
                            ("seams", cmd_seams, "seam error between overlapping frames")):
        s = sub.add_parser(name, help=hlp)
        s.add_argument("survey")
        s.add_argument("--pos", help="POS CSV (e.g. refined) instead of the image metadata")
        s.add_argument("--ground-elevation", type=finite_float, help="ground/water elevation (m)")
        s.add_argument("--dem", help="DEM GeoTIFF in any CRS")
        s.add_argument("--crs", type=epsg_arg, help=CRS_HELP)
        s.add_argument("--camera", help=CAMERA_HELP)
        if name == "ortho":
            s.add_argument("--out", required=True)
            s.add_argument("--gsd", type=positive_float, help="output ground sampling distance (m)")
            s.add_argument("--no-balance", action="store_true", help="no exposure balancing")
            s.add_argument("--dom-compression", choices=list(DOM_COMPRESSIONS), help=DOM_COMPRESSION_HELP)
            add_compute_options(s)
        else:
            s.add_argument("--json", action="store_true")
        add_config_options(s)
        s.set_defaults(func=func)
    s = sub.add_parser("detect", help="multi-band difference change detection of two DOMs")
    s.add_argument("before")
    s.add_argument("after")
    s.add_argument("--out", required=True)
    _add_detect_options(s)
    add_compute_options(s)
    add_config_options(s)
    s.set_defaults(func=cmd_detect)
