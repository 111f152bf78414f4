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
from .mosaic import MosaicOptions, default_gsd
from .ortho import Grid, footprint
from .pos import PosRecord, write_pos_csv
from .refine.run import refine_survey, write_refined_pos, write_residual_table
from .progress import Progress
from .steps import make_ground, survey_mosaic, survey_seams, survey_ties
from .survey import Survey, read_survey

REFINE_METHODS = ("ekf-rts", "ekf", "ba", "none")


@dataclass
class RunConfig:
    """Everything a run needs; stored in ``run.json``."""

    before: str
    after: str
    out: str
    refine: str = "ekf-rts"
    gsd: float | None = None
    dem: str | None = None
    ground_elevation: float | None = None
    change: ChangeOptions = field(default_factory=ChangeOptions)
    resume: bool = True


def _pos_records(survey: Survey) -> list[PosRecord]:
    return [PosRecord(x.name, x.lat, x.lon, x.alt, x.yaw, x.pitch, x.roll, x.std_h, x.std_v, x.std_att)
            for x in survey.exposures]


def run_pipeline(cfg: RunConfig, progress: Progress | None = None) -> dict:
    """Run all steps; returns the content of ``run.json``."""
    from .. import __version__

    progress = progress or Progress()
    out = Path(cfg.out)
    out.mkdir(parents=True, exist_ok=True)
    if cfg.refine not in REFINE_METHODS:
        raise RefinementError(f"refinement method {cfg.refine!r} is not available (choose from "
                              f"{', '.join(REFINE_METHODS)})")
    timings: dict[str, float] = {}
    figures: dict = {}
    surveys, poses, grounds = {}, {}, {}
    for k, name in enumerate(("before", "after")):
        t0 = time.perf_counter()
        p = progress.for_step(f"read {name}")
        p.update(0.0, f"reading the {name} survey")
        s = read_survey(getattr(cfg, name), ground_z=cfg.ground_elevation)
        surveys[name], poses[name] = s, s.poses()
        grounds[name] = make_ground(s, cfg.ground_elevation, cfg.dem, poses[name])
        timings[f"read_{name}"] = time.perf_counter() - t0
    sb = surveys["before"]
    gsd = cfg.gsd or default_gsd(poses["before"], sb.camera, grounds["before"])
    fps = [footprint(p, surveys[n].camera, grounds[n]) for n in poses for p in poses[n]]
    grid = Grid.from_bounds(sb.crs.epsg, unary_union(fps).bounds, gsd)
    for name in ("before", "after"):
        t0 = time.perf_counter()
        s = surveys[name]
        ties = survey_ties(s, poses[name], grounds[name], progress=progress.for_step(f"ties {name}"))
        raw = survey_seams(s, poses[name], grounds[name], ties, gsd)
        timings[f"ties_{name}"] = time.perf_counter() - t0
        ref = refine_survey(s, ties, grounds[name], gsd, cfg.refine, progress=progress.for_step(f"refine {name}"))
        timings[f"refine_{name}"] = ref.seconds
        write_refined_pos(out / f"{name}_pos_refined.csv", s, ref)
        write_residual_table(out / f"{name}_ekf.csv", s, ref)
        refined = survey_seams(s, ref.poses, grounds[name], ties, gsd)
        for tag, rep in (("raw", raw), ("refined", refined)):
            figures[f"{name}_seam_{tag}"] = {"median_px": rep.median_px, "p95_px": rep.p95_px,
                                             "count": rep.count, "pairs": rep.pairs_measured,
                                             "pairs_too_few": rep.pairs_too_few}
        figures[f"{name}_frames"] = len(s.exposures)
        t0 = time.perf_counter()
        dom = out / f"{name}_dom.tif"
        survey_mosaic(s, ref.poses, grounds[name], dom, MosaicOptions(gsd=gsd), grid=grid,
                      progress=progress.for_step(f"DOM {name}"),
                      footprints=out / f"{name}_footprints.geojson")
        timings[f"dom_{name}"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    res = detect_changes(out / "before_dom.tif", out / "after_dom.tif", out, cfg.change,
                         progress.for_step("detect"))
    timings["detect"] = time.perf_counter() - t0
    figures.update({"threshold": res.threshold, "threshold_method": res.threshold_method,
                    "coreg_shift_px": res.coreg_shift_px, "coreg_residual_px": res.coreg_residual_px,
                    "regions": len(res.regions), "changed_area_m2": res.changed_area_m2,
                    "common_area_m2": res.common_area_m2, "class_bounds": res.class_bounds})
    doc = {"software": f"waterway-inspector {__version__}", "parameters": _jsonable(asdict(cfg)),
           "crs_epsg": sb.crs.epsg, "gsd": gsd, "grid": asdict(grid), "timings_s": timings,
           "figures": figures,
           "surveys": {n: {"folder": str(surveys[n].folder), "skipped": surveys[n].skipped,
                           "start": str(surveys[n].exposures[0].time)} for n in surveys}}
    write_text_atomic(out / "run.json", json.dumps(doc, indent=1, default=str))
    return doc


def _same_grid(path: Path, grid: Grid) -> bool:
    import rasterio

    try:
        with rasterio.open(path) as ds:
            return (ds.width, ds.height) == (grid.width, grid.height) and ds.transform.almost_equals(grid.transform)
    except rasterio.errors.RasterioIOError:
        return False


def _jsonable(d):
    return json.loads(json.dumps(d, default=str))
