"""Sub-commands of ``waterway-inspect`` for the processing steps (ortho, seams, detect, run, demo)."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from .cli_args import (
    THRESHOLD_METHODS,
    epsg_arg,
    finite_float,
    fraction_arg,
    nonnegative_float,
    nonnegative_int,
    positive_float,
    positive_int,
    probability_arg,
    threshold_arg,
    weights_arg,
)
from .cli_checks import check_survey_folder
from .cli_output import say
from .core.errors import InputError
from .core.georef.crosscheck import check_epochs
from .core.georef.intake import check_geometry
from .core.memory import DEFAULT_BUDGET_MB, release_heap
from .core.ortho.mosaic import DOM_COMPRESSIONS
from .core.refine import DATUM_HELP, DATUMS
from .core.refine import METHODS as REFINE_METHODS
from .core.runfolder import RunFolder


def _progress():
    from .cli_output import _progress as p

    return p()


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


def _survey_and_ground(args):
    from .core.georef.blocks import make_ground
    from .core.survey.reader import read_survey

    survey = read_survey(args.survey, pos_csv=args.pos, ground_z=getattr(args, "ground_elevation", None),
                         camera=getattr(args, "camera", None),
                         crs_epsg=_epsg(getattr(args, "crs", None)))
    poses = survey.poses()
    ground = make_ground(survey, getattr(args, "ground_elevation", None), getattr(args, "dem", None), poses)
    check_geometry(survey, poses, ground)
    check_epochs({"survey": (survey, poses, ground)}, getattr(args, "gsd", None))
    return survey, poses, ground


def cmd_ortho(args: argparse.Namespace) -> int:
    from .core.ortho.mosaic import MosaicOptions, survey_mosaic

    survey, poses, ground = _survey_and_ground(args)
    out = Path(args.out)
    out_epsg = _epsg(args.crs)
    clean_before_writing(out, out.with_suffix(".footprints.geojson"), _in_crs_name(out, out_epsg))
    res = survey_mosaic(survey, poses, ground, out, MosaicOptions(gsd=args.gsd, balance=not args.no_balance,
                                                                     compression=args.dom_compression),
                        progress=_progress(), footprints=out.with_suffix(".footprints.geojson"),
                        compute=_compute(args))
    g = res.grid
    print(f"{out}: {g.width}x{g.height} px, GSD {g.gsd:.3f} m, EPSG:{g.epsg}, {len(res.frames_used)} frames, "
          f"{res.timings['total']:.1f} s")
    if out_epsg is not None and out_epsg != g.epsg:
        from rasterio.enums import Resampling

        from .core.deliver.exports import reproject_raster

        geo = _in_crs_name(out, out_epsg)
        reproject_raster(out, geo, out_epsg, Resampling.bilinear)
        print(f"{geo}: the DOM in the output CRS EPSG:{out_epsg}")
    return 0


def _in_crs_name(out: Path, epsg: int | None) -> Path | None:
    """Where ``ortho --crs`` writes its copy of the DOM in another CRS."""
    if epsg is None:
        return None
    from .core.deliver.exports import output_name

    return out.with_name(output_name(out.name, epsg))


def cmd_seams(args: argparse.Namespace) -> int:
    from .core.georef.blocks import survey_seams

    survey, poses, ground = _survey_and_ground(args)
    rep = survey_seams(survey, poses, ground, progress=_progress())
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


def _change_options(args):
    from .core.change import ChangeOptions
    from .core.settings import from_dict

    return from_dict(ChangeOptions, flag_settings(args).get("change", {}), strict=True, where="change.")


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


def cmd_detect(args: argparse.Namespace) -> int:
    from .core.actions import detect

    # The detect folder's lock, with the scratch of a killed detect removed: one writer at a time.
    folder = RunFolder(args.out)
    with folder.lock(outputs=folder.change_names()):
        res = detect(args.before, args.after, args.out, _change_options(args), _progress(), _compute(args))
    print(f"threshold {res.threshold:.2f} ({res.threshold_method}), {len(res.regions)} regions, "
          f"{res.changed_area_m2:.1f} m2 changed of {res.common_area_m2:.0f} m2, co-registration shift "
          f"{res.coreg_shift_px[0]:+.2f},{res.coreg_shift_px[1]:+.2f} px (residual {res.coreg_residual_px}) -> {args.out}")
    return 0


def _run_config(args, before, after, defaults: dict | None = None):
    """The run's configuration and where each setting came from: ``defaults`` (the command's
    own), the settings file, the flags, the surveys and run folder given."""
    from .core.config import build_config

    inputs = {"before": str(before), "after": str(after) if after is not None else None, "out": str(args.out)}
    return build_config([("default", defaults or {}), *setting_layers(args, inputs)])


def _print_run(doc: dict, out) -> None:
    from .core.georef.check import check_line

    f = doc["figures"]
    for name in ("before", "after"):
        if f"{name}_seam_raw" not in f:
            continue
        s = f[f"{name}_seam_raw"]
        med = "n/a" if s["median_px"] is None else f"{s['median_px']:.2f}"
        p95 = "n/a" if s["p95_px"] is None else f"{s['p95_px']:.2f}"
        r = f.get(f"{name}_seam_refined", s)
        rmed = "n/a" if r["median_px"] is None else f"{r['median_px']:.2f}"
        rp95 = "n/a" if r["p95_px"] is None else f"{r['p95_px']:.2f}"
        print(f"{name}: {f[f'{name}_frames']} frames, seam error raw median {med} px / p95 {p95} px,"
              f" refined median {rmed} px / p95 {rp95} px")
        if f.get(f"{name}_seam_check"):
            print(check_line(name, f[f"{name}_seam_check"]))
        _print_model(name, f)
        reps = f.get(f"{name}_repairs", [])
        print(f"{name}: {len(reps)} POS repair(s)" + ("" if reps else " (no gross error found)"))
        for r in reps[:20]:
            print(f"  {r['image']}: {r['problem']} -> {r['action']}")
    if "coreg_shift_px" in f:
        _print_detection(f)
    run = RunFolder(out)
    names = [p.name for p in run.rasters() + [run.changes_geojson, run.changes_csv, run.report_pdf, run.run_json]
             if p.exists()]
    print(f"outputs in {out} (EPSG:{doc['crs_epsg']}): {' '.join(names)}")
    if doc.get("deliverables"):
        print(f"in the output CRS EPSG:{doc['output_crs_epsg']}: {' '.join(doc['deliverables'])}")


def _print_model(name: str, f: dict) -> None:
    """The estimated error model and the map's verdict (a ``warning:`` line unless fit)."""
    from .core.georef.verdict import verdict_line

    key = f"{name}_" if name else "_"
    em = f.get(f"{key}error_model")
    if em:
        e = em["estimated"]
        chi = em.get("chi2", {})
        print(f"{name + ': ' if name else ''}error model from the ties ({em['rounds']} rounds): yaw "
              f"{e['noise_yaw_deg']:.2f}°, tilt {e['noise_tilt_deg']:.2f}°, height {e['noise_v_m']:.2f} m "
              f"per exposure, ties {e['tie_px']:.2f} px; ground {em['ground_offset_m']:+.2f} m against the "
              f"take-off point" + (f"; chi2/dof {chi['ratio']:.2f}" if chi else ""))
    v = f.get(f"{key}verdict")
    line = verdict_line(name, v) if v else None
    if line:
        say(f"warning: {line}")
    elif v:
        print(f"{name + ': ' if name else ''}map {v['text']}: {v['reason']}")


def _print_detection(f: dict) -> None:
    print(f"co-registration shift {f['coreg_shift_px'][0]:+.2f},{f['coreg_shift_px'][1]:+.2f} px, residual "
          f"{'n/a' if f['coreg_residual_px'] is None else format(f['coreg_residual_px'], '.2f')} px; threshold {f['threshold']:.2f} ({f['threshold_method']}); "
          f"{f['regions']} changed regions, {f['changed_area_m2']:.1f} m2")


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


def cmd_refine(args: argparse.Namespace) -> int:
    from .core.georef.check import check_line
    from .core.refine.epoch import refine_epoch, write_epoch

    survey, _, ground = _survey_and_ground(args)
    clean_before_writing(args.out, args.residuals)
    res = refine_epoch(survey, ground, args.method, args.datum, progress=_progress())
    for r in res.repairs:
        print(f"repair: {r.image}: {r.problem} -> {r.action}")
    if not res.repairs:
        print("POS check: no gross error found")
    write_epoch(res, args.out, args.residuals)

    def fmt(v):
        return "n/a" if v is None else f"{v:.2f}"

    raw, new, chk = res.raw, res.refined, res.check
    print(f"{args.method}: {len(res.survey.exposures)} exposures, {sum(t.count for t in res.ties)} ties, "
          f"{res.refinement.seconds:.1f} s; seam error median {fmt(raw.median_px)} -> {fmt(new.median_px)} px, "
          f"p95 {fmt(raw.p95_px)} -> {fmt(new.p95_px)} px -> {args.out}")
    print(check_line("", chk.summary()))
    _print_model("", res.figures(""))
    return 0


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


def _memory(args: argparse.Namespace) -> float:
    """The run's memory budget, MB."""
    return float(getattr(args, "memory", None) or DEFAULT_BUDGET_MB)


def _compute(args: argparse.Namespace):
    from .core.compute import Compute

    return Compute(getattr(args, "scheduler", None), getattr(args, "workers", None), _memory(args))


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


def add_step_parsers(sub: argparse._SubParsersAction) -> None:
    """Register the processing-step sub-commands."""
    s = sub.add_parser("refine", help="refine the POS of a survey from tie points (EKF, BA)")
    s.add_argument("survey")
    s.add_argument("--out", required=True, help="refined POS CSV")
    s.add_argument("--residuals", help="per-exposure residual table CSV")
    s.add_argument("--method", default=REFINE_METHODS[0], choices=list(REFINE_METHODS))
    s.add_argument("--pos", help="POS CSV instead of the image metadata")
    s.add_argument("--ground-elevation", type=finite_float)
    s.add_argument("--dem")
    s.add_argument("--crs", type=epsg_arg, help="working CRS, projected (default: UTM zone)")
    s.add_argument("--datum", default=DATUMS[0], choices=list(DATUMS), help=DATUM_HELP)
    s.add_argument("--camera", help=CAMERA_HELP)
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
            s.add_argument("--dom-compression", default=DOM_COMPRESSIONS[0], choices=list(DOM_COMPRESSIONS),
                           help=DOM_COMPRESSION_HELP)
            add_compute_options(s)
        else:
            s.add_argument("--json", action="store_true")
        s.set_defaults(func=func)
    s = sub.add_parser("detect", help="multi-band difference change detection of two DOMs")
    s.add_argument("before")
    s.add_argument("after")
    s.add_argument("--out", required=True)
    _add_detect_options(s)
    add_compute_options(s)
    s.set_defaults(func=cmd_detect)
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


def cmd_report(args: argparse.Namespace) -> int:
    from .core.deliver.report import build_report

    RunFolder(args.run_dir).clean_stale()   # a killed step's switch completed before reading
    clean_before_writing(args.out or RunFolder(args.run_dir).report_pdf)
    path = build_report(args.run_dir, args.out, title=args.title, operator=args.operator,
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
    s.set_defaults(func=cmd_report)
    s = sub.add_parser("export", help="the reviewed deliverables of a run folder (region list with the "
                                      "inspector's review, Cloud-Optimized GeoTIFFs, report)")
    s.add_argument("run_dir")
    s.add_argument("--to", help="output folder (default RUN_DIR/export)")
    s.set_defaults(func=cmd_export)
