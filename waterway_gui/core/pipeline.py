"""The whole job as a list of steps over one run folder: refine POS, build DOMs on one grid,
measure seams, detect changes. Each step reads from and writes to the run folder, so it can be
rerun alone; a step whose outputs exist is skipped on resume."""

from __future__ import annotations

import json
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

from shapely.ops import unary_union

from .atomic import write_text_atomic
from .change import ChangeOptions, detect_changes
from .errors import RefinementError
from .geodesy import GEOGRAPHIC_OUTPUTS
from .matching import save_ties
from .mosaic import MosaicOptions, default_gsd
from .ortho import Grid, footprint
from .progress import Progress
from .refine.robust import check_and_repair
from .refine.run import refine_survey, write_refined_pos, write_residual_table
from .steps import image_loader, make_ground, survey_mosaic, survey_seams, survey_ties
from .survey import read_survey

REFINE_METHODS = ("ekf-rts", "ekf", "ba", "none")


@dataclass
class RunConfig:
    """Everything a run needs; stored in ``run.json``."""

    before: str
    after: str
    out: str
    refine: str = "ekf-rts"
    datum: str = "gnss"         # block rotation/scale after refinement (refine.DATUMS)
    gsd: float | None = None
    dem: str | None = None
    ground_elevation: float | None = None
    change: ChangeOptions = field(default_factory=ChangeOptions)
    resume: bool = True
    title: str | None = None
    crs_epsg: int | None = None


STEPS = ("refine", "dom", "detect", "report")
EPOCHS = ("before", "after")


def _step_key(cfg: RunConfig, step: str) -> str:
    """Fingerprint of the parameters a step depends on (a changed parameter reruns it)."""
    import hashlib

    d = {"before": cfg.before, "after": cfg.after, "ground": cfg.ground_elevation, "dem": cfg.dem,
         "crs": cfg.crs_epsg}
    if step in ("refine", "dom"):
        d["refine"] = cfg.refine
        d["datum"] = cfg.datum
    if step in ("dom", "detect"):
        d["gsd"] = cfg.gsd
    if step == "detect":
        d["change"] = asdict(cfg.change)
    return hashlib.sha256(json.dumps(d, sort_keys=True, default=str).encode()).hexdigest()[:16]


def _done(out: Path, cfg: RunConfig, step: str) -> dict | None:
    path = out / f"step_{step}.json"
    if not (cfg.resume and path.exists()):
        return None
    try:
        doc = json.loads(path.read_text())
    except ValueError:
        return None
    return doc if doc.get("key") == _step_key(cfg, step) else None


def _finish(out: Path, cfg: RunConfig, step: str, doc: dict) -> dict:
    doc["key"] = _step_key(cfg, step)
    write_text_atomic(out / f"step_{step}.json", json.dumps(doc, indent=1, default=str))
    return doc


def _read(cfg: RunConfig, name: str, pos_csv: Path | None = None):
    s = read_survey(getattr(cfg, name), pos_csv=pos_csv, ground_z=cfg.ground_elevation, crs_epsg=cfg.crs_epsg)
    poses = s.poses()
    return s, poses, make_ground(s, cfg.ground_elevation, cfg.dem, poses)


def step_refine(cfg: RunConfig, progress: Progress) -> dict:
    """Ties and POS refinement of both epochs: refined POS CSV, residual table, seam figures."""
    out = Path(cfg.out)
    figures: dict = {}
    timings: dict = {}
    for name in EPOCHS:
        t0 = time.perf_counter()
        progress.for_step(f"read {name}").update(0.0, f"reading the {name} survey", force=True)
        s, poses, ground = _read(cfg, name)
        s, repairs, excluded = check_and_repair(s, image_loader(s), ground, progress=progress.for_step(f"check {name}"))
        poses = s.poses()
        gsd = cfg.gsd or default_gsd(poses, s.camera, ground)
        ties = survey_ties(s, poses, ground, progress=progress.for_step(f"ties {name}"))
        save_ties(out / f"{name}_ties.npz", ties)
        raw = survey_seams(s, poses, ground, ties, gsd)
        timings[f"ties_{name}"] = time.perf_counter() - t0
        ref = refine_survey(s, ties, ground, gsd, cfg.refine, progress=progress.for_step(f"refine {name}"),
                            datum=cfg.datum)
        timings[f"refine_{name}"] = ref.seconds
        write_refined_pos(out / f"{name}_pos_refined.csv", s, ref)
        write_residual_table(out / f"{name}_ekf.csv", s, ref, repairs)
        figures[f"{name}_repairs"] = [r.to_dict() for r in repairs]
        figures[f"{name}_excluded"] = [s.exposures[k].name for k in excluded]
        refined = survey_seams(s, ref.poses, ground, ties, gsd)
        for tag, rep in (("raw", raw), ("refined", refined)):
            figures[f"{name}_seam_{tag}"] = {"median_px": rep.median_px, "p95_px": rep.p95_px,
                                             "count": rep.count, "pairs": rep.pairs_measured,
                                             "pairs_too_few": rep.pairs_too_few}
        figures[f"{name}_frames"] = len(s.exposures)
        figures[f"{name}_skipped"] = s.skipped
        figures[f"{name}_start"] = str(s.exposures[0].time)
        figures[f"{name}_crs_epsg"] = s.crs.epsg
    return _finish(out, cfg, "refine", {"figures": figures, "timings_s": timings})


def step_dom(cfg: RunConfig, progress: Progress) -> dict:
    """Both DOMs on one grid from the refined POS."""
    out = Path(cfg.out)
    data = {}
    for name in EPOCHS:
        pos = out / f"{name}_pos_refined.csv"
        data[name] = _read(cfg, name, pos if pos.exists() else None)
    sb, pb, gb = data["before"]
    gsd = cfg.gsd or default_gsd(pb, sb.camera, gb)
    fps = [footprint(p, s.camera, g) for s, poses, g in data.values() for p in poses]
    grid = Grid.from_bounds(sb.crs.epsg, unary_union(fps).bounds, gsd)
    timings, vig = {}, {}
    refine_doc = json.loads((out / "step_refine.json").read_text()) if (out / "step_refine.json").exists() else {}
    for name, (s, poses, ground) in data.items():
        t0 = time.perf_counter()
        left_out = set(refine_doc.get("figures", {}).get(f"{name}_excluded", []))
        include = [k for k, x in enumerate(s.exposures) if x.name not in left_out]
        res = survey_mosaic(s, poses, ground, out / f"{name}_dom.tif", MosaicOptions(gsd=gsd), grid=grid,
                            include=include,
                            progress=progress.for_step(f"DOM {name}"),
                            footprints=out / f"{name}_footprints.geojson")
        timings[f"dom_{name}"] = time.perf_counter() - t0
        vig[name] = res.vignetting
    return _finish(out, cfg, "dom", {"gsd": gsd, "grid": asdict(grid), "crs_epsg": sb.crs.epsg,
                                     "timings_s": timings, "figures": {"vignetting": vig}})


def step_detect(cfg: RunConfig, progress: Progress) -> dict:
    """Change detection between the two DOMs."""
    out = Path(cfg.out)
    t0 = time.perf_counter()
    res = detect_changes(out / "before_dom.tif", out / "after_dom.tif", out, cfg.change,
                         progress.for_step("detect"))
    figures = {"threshold": res.threshold, "threshold_method": res.threshold_method,
               "coreg_shift_px": res.coreg_shift_px, "coreg_residual_px": res.coreg_residual_px,
               "regions": len(res.regions), "changed_area_m2": res.changed_area_m2,
               "common_area_m2": res.common_area_m2, "class_bounds": res.class_bounds,
               "radiometric_gains": res.gains}
    return _finish(out, cfg, "detect", {"figures": figures, "timings_s": {"detect": time.perf_counter() - t0}})


STEP_FUNCS = {"refine": step_refine, "dom": step_dom, "detect": step_detect}


def run_pipeline(cfg: RunConfig, progress: Progress | None = None,
                 steps: tuple[str, ...] = STEPS) -> dict:
    """Run the steps (skipping those already done with the same parameters); returns run.json."""
    from .. import __version__

    progress = progress or Progress()
    out = Path(cfg.out)
    out.mkdir(parents=True, exist_ok=True)
    if cfg.refine not in REFINE_METHODS:
        raise RefinementError(f"refinement method {cfg.refine!r} is not available (choose from "
                              f"{', '.join(REFINE_METHODS)})")
    docs = {}
    for step in STEPS[:3]:
        if step in steps:
            docs[step] = _done(out, cfg, step) or STEP_FUNCS[step](cfg, progress)
        elif (out / f"step_{step}.json").exists():
            docs[step] = json.loads((out / f"step_{step}.json").read_text())
    figures, timings = {}, {}
    for d in docs.values():
        figures.update(d.get("figures", {}))
        timings.update(d.get("timings_s", {}))
    dom = docs.get("dom", {})
    work_epsg = dom.get("crs_epsg", figures.get("before_crs_epsg"))
    doc = {"software": f"waterway-inspector {__version__}", "parameters": _jsonable(asdict(cfg)),
           "crs_epsg": work_epsg, "output_crs_epsg": cfg.crs_epsg or work_epsg, "gsd": dom.get("gsd"),
           "grid": dom.get("grid"), "timings_s": timings, "figures": figures}
    if cfg.crs_epsg in GEOGRAPHIC_OUTPUTS and ({"dom", "detect"} & set(steps)):
        from .deliver import export_output_crs

        t0 = time.perf_counter()
        written = export_output_crs(out, int(cfg.crs_epsg), progress=progress.for_step("export"))
        doc["deliverables"] = [p.name for p in written]
        doc["timings_s"]["export"] = time.perf_counter() - t0
    write_text_atomic(out / "run.json", json.dumps(doc, indent=1, default=str))
    if "report" in steps and (out / "change_color.tif").exists():
        from .report import build_report

        t0 = time.perf_counter()
        build_report(out, out / "report.pdf", title=cfg.title, progress=progress.for_step("report"))
        doc["timings_s"]["report"] = time.perf_counter() - t0
        write_text_atomic(out / "run.json", json.dumps(doc, indent=1, default=str))
    progress.for_step("done").update(1.0, "run complete", force=True)
    return doc


def _jsonable(d):
    return json.loads(json.dumps(d, default=str))
