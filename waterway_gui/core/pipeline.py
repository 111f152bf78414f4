"""The whole job as a list of steps over one run folder: refine POS, build DOMs on one grid,
measure seams, detect changes. Each step reads from and writes to the run folder, so it can be
rerun alone; a step whose outputs exist is skipped on resume."""

from __future__ import annotations

import datetime as dt
import json
import logging
import os
import tempfile
import time
from dataclasses import asdict, replace
from pathlib import Path

from shapely.ops import unary_union

from .actions import detect
from .atomic import write_text_atomic
from .config import RunConfig
from .errors import InputError, naming
from .georef.blocks import make_ground
from .georef.crosscheck import check_epochs
from .georef.footprint import default_gsd, footprint
from .georef.intake import default_run_folder
from .memory import PeakSampler, release_heap
from .memory import supported as memory_supported
from .ortho.mosaic import require_dom_space, survey_mosaics
from .ortho.rectify import Grid
from .progress import Progress
from .project import Project
from .refine.epoch import refine_epoch, write_epoch
from .runfolder import STAGING_PREFIX, RunFolder
from .survey.geodesy import GEOGRAPHIC_OUTPUTS
from .survey.reader import list_images, matches_camera, read_survey

log = logging.getLogger(__name__)

STEPS = ("refine", "dom", "detect", "report")
RUN_SCHEMA_VERSION = 3   # 2: check figures, absolute and relative survey paths; 3: the whole settings tree
EPOCHS = ("before", "after")
# Bumped when a step's code changes what it computes (within one package version, whose change
# reruns every step anyway): a run folder's steps done by the older code are then redone.
STEP_CODE_VERSIONS = {"refine": 1, "dom": 1, "detect": 1}


def run_config_for(project: Project) -> RunConfig:
    """The run a project asks for (a single flight when it has no after survey); its run folder
    is the project's, else the default one beside the before flight (and stored in the project)."""
    p = project
    if not p.before:
        raise InputError("the project has no before survey: start a new inspection or add it first")
    run_dir = p.resolve(p.run_dir) if p.run_dir else default_run_folder(p.resolve(p.before), p.path)
    p.run_dir = str(run_dir)
    return p.run_config()[0]


def epochs_of(cfg: RunConfig) -> tuple[str, ...]:
    """The epochs a run has: both, or the before flight alone."""
    return EPOCHS if cfg.after else EPOCHS[:1]


def _file_key(path: str | None) -> list | None:
    """A file (POS table, DEM, mask) by path, size and modification time: an edited file reruns
    the steps that read it."""
    if not path:
        return None
    try:
        st = os.stat(path)
    except OSError:
        return [path]
    return [path, st.st_size, st.st_mtime_ns]


def _survey_key(folder: str | None, camera: str | None) -> list | None:
    """A survey folder by the name, size and modification time of each image the reader lists
    (a frame deleted, added or replaced reruns the steps; the pixels are not read)."""
    if not folder:
        return None
    try:
        files = list_images(Path(folder))
    except OSError:
        return [folder]
    if camera:
        files = [f for f in files if matches_camera(f.name, camera)]
    out: list = [folder]
    for f in files:
        try:
            st = f.stat()
        except OSError:   # gone since it was listed: the reader will not see it either
            continue
        out.append([f.name, st.st_size, st.st_mtime_ns])
    return out


def step_inputs(cfg: RunConfig, step: str) -> dict:
    """What a step's outputs depend on, part by part: the content it reads, the settings it
    uses, the code that computes it, and (``upstream``) the key of the step whose outputs it
    reads."""
    from .. import __version__

    d: dict = {"code": [__version__, STEP_CODE_VERSIONS[step]]}
    if step == "refine":
        epochs = epochs_of(cfg)
        d.update(surveys={e: _survey_key(getattr(cfg, e), cfg.camera) for e in epochs},
                 pos={e: _file_key(getattr(cfg, f"{e}_pos")) for e in epochs}, dem=_file_key(cfg.dem),
                 ground=cfg.ground_elevation, crs=cfg.crs_epsg, camera=cfg.camera,
                 method=cfg.refine, datum=cfg.datum, gsd=cfg.gsd, ekf=asdict(cfg.ekf), robust=asdict(cfg.robust),
                 match=asdict(cfg.match))
    elif step == "dom":
        d.update(upstream=_step_key(cfg, "refine"), mosaic=asdict(cfg.mosaic))
    elif step == "detect":
        d.update(upstream=_step_key(cfg, "dom"), change=asdict(cfg.change),
                 aoi=_file_key(cfg.change.aoi), water_mask=_file_key(cfg.change.water_mask))
    return d


def _digest(value) -> str:
    """A short hash of a JSON-like value (keys sorted; inf as JSON's Infinity)."""
    import hashlib

    return hashlib.sha256(json.dumps(value, sort_keys=True, default=str).encode()).hexdigest()[:16]


def _step_key(cfg: RunConfig, step: str) -> str:
    """Fingerprint of everything a step depends on (:func:`step_inputs`): a change reruns it."""
    return _digest(step_inputs(cfg, step))


def _part_keys(cfg: RunConfig, step: str) -> dict[str, str]:
    """The fingerprint of each part of a step's inputs, kept in its record to say what changed."""
    return {part: _digest(value) for part, value in step_inputs(cfg, step).items()}


def _step_doc(out: Path, step: str) -> dict | None:
    """The record of a finished step, or None if absent or not a well-formed record."""
    path = RunFolder(out).step_doc(step)
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if not isinstance(doc, dict) or not all(isinstance(doc.get(k, {}), dict) for k in ("figures", "timings_s")):
        return None
    return doc


def _done(out: Path, cfg: RunConfig, step: str) -> dict | None:
    """The record of ``step`` if it finished with the same inputs (a malformed one: rerun)."""
    if not cfg.resume:
        return None
    doc = _step_doc(out, step)
    if doc is None:
        return None
    if doc.get("key") == _step_key(cfg, step):
        return doc
    old = doc.get("inputs")
    if isinstance(old, dict):
        changed = [k for k, v in _part_keys(cfg, step).items() if old.get(k) != v]
        log.info("rerunning step %s: its %s changed", step, ", ".join(changed) or "inputs")
    return None


def _finish(out: Path, cfg: RunConfig, step: str, doc: dict) -> dict:
    """Record ``step`` as done; written last, after all the step's outputs."""
    doc["key"] = _step_key(cfg, step)
    doc["inputs"] = _part_keys(cfg, step)
    doc["finished"] = dt.datetime.now().astimezone().isoformat(timespec="seconds")
    log.info("step %s finished", step)
    write_text_atomic(RunFolder(out).step_doc(step), json.dumps(doc, indent=1, default=str))
    return doc


def _read(cfg: RunConfig, name: str, pos_csv: Path | None = None):
    """A survey with ``pos_csv`` (e.g. the refined POS), else the epoch's own POS table if the
    run was given one, else the images' metadata."""
    pos_csv = pos_csv or getattr(cfg, f"{name}_pos")
    s = read_survey(getattr(cfg, name), pos_csv=pos_csv, ground_z=cfg.ground_elevation, crs_epsg=cfg.crs_epsg,
                    camera=cfg.camera)
    poses = s.poses()
    return s, poses, make_ground(s, cfg.ground_elevation, cfg.dem, poses)


def step_refine(cfg: RunConfig, progress: Progress) -> dict:
    """Gross-error check, ties, refinement and check figure of both epochs: refined POS CSV,
    residual table, seam and check figures."""
    out = Path(cfg.out)
    run = RunFolder(out)
    figures: dict = {}
    timings: dict = {}
    epochs = {}
    for name in epochs_of(cfg):
        progress.for_step(f"read {name}").update(0.0, f"reading the {name} survey", force=True)
        epochs[name] = _read(cfg, name)
    # The epochs checked against each other (and their frames decoded) before any tie is matched.
    check_epochs(epochs, cfg.gsd)
    # The frames' features wait on the run folder's disk between passes (a laptop's /tmp is often
    # memory), in a staging folder: what a killed run leaves there the next command removes.
    with tempfile.TemporaryDirectory(prefix=f"{STAGING_PREFIX}refine.", dir=out) as work:
        for name, (s, _, ground) in epochs.items():
            t0 = time.perf_counter()
            res = refine_epoch(s, ground, cfg.refine, cfg.datum, cfg.gsd, progress, label=name, settings=cfg.ekf,
                               robust=cfg.robust, match=cfg.match, work_dir=work)
            timings[f"refine_{name}"] = res.refinement.seconds
            timings[f"ties_{name}"] = time.perf_counter() - t0 - res.refinement.seconds
            write_epoch(res, run.pos_refined(name), run.residuals(name), run.ties(name))
            figures.update(res.figures(name))
    return _finish(out, cfg, "refine", {"figures": figures, "timings_s": timings})


def step_dom(cfg: RunConfig, progress: Progress) -> dict:
    """The DOMs of the run's epochs on one grid, from the refined POS."""
    out = Path(cfg.out)
    run = RunFolder(out)
    data = {}
    for name in epochs_of(cfg):
        pos = run.pos_refined(name)
        data[name] = _read(cfg, name, pos if pos.exists() else None)
    check_epochs(data, cfg.gsd, decode=False)   # the refined POS checked again, before any DOM
    sb, pb, gb = data["before"]
    gsd = cfg.gsd or default_gsd(pb, sb.camera, gb)
    fps = [footprint(p, s.camera, g) for s, poses, g in data.values() for p in poses]
    grid = Grid.from_bounds(sb.crs.epsg, unary_union(fps).bounds, gsd)
    # All the step's DOMs, before the first is begun (each is checked again when it begins).
    require_dom_space(out, grid, len(data), compression=cfg.dom_compression)
    timings, vig = {}, {}
    refine_doc = _step_doc(out, "refine") or {}
    jobs = {}
    for name, (s, poses, ground) in data.items():
        left_out = set(refine_doc.get("figures", {}).get(f"{name}_excluded", []))
        jobs[name] = dict(survey=s, poses=poses, ground=ground, out=run.dom(name),
                          options=replace(cfg.mosaic, gsd=gsd), grid=grid,
                          include=[k for k, x in enumerate(s.exposures) if x.name not in left_out],
                          progress=progress.for_step(f"DOM {name}"), footprints=run.footprints(name),
                          compute=cfg.compute)
    # Each DOM but the last is copied into its COG beside the next one's composition: the 20 MP
    # whole-run pair's two DOMs in 69.9 and 77.3 s instead of 80.1 and 91.0 s (alternating).
    results = survey_mosaics(jobs)
    for name, res in results.items():
        timings[f"dom_{name}"] = res.timings["seconds"]
        vig[name] = res.vignetting
        if "copy" in res.timings:
            timings[f"dom_{name}_copy"] = res.timings["copy"]
    timings["dom_copy_wait"] = sum(res.timings.get("copy_wait", 0.0) for res in results.values())
    return _finish(out, cfg, "dom", {"gsd": gsd, "grid": asdict(grid), "crs_epsg": sb.crs.epsg,
                                     "timings_s": timings, "figures": {"vignetting": vig}})


def step_detect(cfg: RunConfig, progress: Progress) -> dict:
    """Change detection between the two DOMs."""
    if not cfg.after:
        raise InputError("change detection needs an after survey: add one to the run", cfg.out)
    out = Path(cfg.out)
    t0 = time.perf_counter()
    run = RunFolder(out)
    res = detect(run.dom("before"), run.dom("after"), out, cfg.change, progress.for_step("detect"),
                 cfg.compute)
    figures = {"change_method": res.method, "change_unit": res.unit, "irmad": res.irmad,
               "threshold": res.threshold, "threshold_method": res.threshold_method,
               "grow_threshold": res.grow_threshold,
               "coreg_shift_px": res.coreg_shift_px, "coreg_residual_px": res.coreg_residual_px,
               "regions": len(res.regions), "changed_area_m2": res.changed_area_m2,
               "common_area_m2": res.common_area_m2, "class_bounds": res.class_bounds,
               "radiometric_gains": res.gains}
    return _finish(out, cfg, "detect", {"figures": figures, "timings_s": {"detect": time.perf_counter() - t0}})


STEP_FUNCS = {"refine": step_refine, "dom": step_dom, "detect": step_detect}


def run_pipeline(cfg: RunConfig, progress: Progress | None = None,
                 steps: tuple[str, ...] = STEPS, sources: dict[str, str] | None = None) -> dict:
    """Run the steps (skipping those already done with the same parameters); returns run.json
    (``sources``: where each setting came from, :func:`~.config.build_config`, recorded beside
    the settings)."""
    progress = progress or Progress()
    # Survey paths are stored absolute (a run folder opened from elsewhere still finds them)
    # and relative to the run folder (a project moved as a whole still finds them).
    cfg = replace(cfg, before=str(Path(cfg.before).resolve()),
                  after=str(Path(cfg.after).resolve()) if cfg.after else None,
                  before_pos=str(Path(cfg.before_pos).resolve()) if cfg.before_pos else None,
                  after_pos=str(Path(cfg.after_pos).resolve()) if cfg.after_pos else None)
    out = Path(cfg.out)
    if out.exists() and not out.is_dir():
        raise InputError("exists and is not a folder: give a run folder", out)
    out.mkdir(parents=True, exist_ok=True)
    # A GDAL or OS error naming no file names the input it names, else the run folder.
    with RunFolder(out).lock(), naming(out, cfg.before_pos, cfg.after_pos, cfg.dem, cfg.change.aoi,
                                       cfg.change.water_mask, cfg.before, cfg.after):
        return _run_steps(cfg, out, progress, steps, sources or {})


def _run_steps(cfg: RunConfig, out: Path, progress: Progress, steps: tuple[str, ...],
               sources: dict[str, str]) -> dict:
    """The steps of :func:`run_pipeline`, with the run folder locked."""
    from .. import __version__

    docs = {}
    reused = []
    rerun = False
    if not cfg.after:
        steps = tuple(s for s in steps if s != "detect")
        _refuse_pair_folder(out)
    for step in STEPS[:3]:
        if step in steps:
            # A step after one that was recomputed is recomputed too: its inputs changed.
            done = None if rerun else _done(out, cfg, step)
            rerun = rerun or done is None
            if done is not None:
                log.info("reusing step %s (finished %s with the same inputs and parameters; --force reruns it)",
                         step, _finished(out, step, done))
                reused.append(step)
            docs[step] = done or _run_step(out, cfg, step, progress)
        elif (doc := _step_doc(out, step)) is not None:
            docs[step] = doc
    figures, timings, memory = {}, {}, {}
    for d in docs.values():
        figures.update(d.get("figures", {}))
        timings.update(d.get("timings_s", {}))
        memory.update(d.get("memory_mb", {}))
    dom = docs.get("dom", {})
    work_epsg = dom.get("crs_epsg", figures.get("before_crs_epsg"))
    doc = {"schema_version": RUN_SCHEMA_VERSION, "software": f"waterway-inspector {__version__}",
           "parameters": _jsonable(asdict(cfg)),
           "parameter_sources": {k: v for k, v in sources.items() if v != "default"},
           "surveys_relative": {e: os.path.relpath(getattr(cfg, e), out.resolve()) for e in epochs_of(cfg)},
           "crs_epsg": work_epsg, "output_crs_epsg": cfg.crs_epsg or work_epsg, "gsd": dom.get("gsd"),
           "grid": dom.get("grid"), "timings_s": timings, "memory_mb": memory, "figures": figures,
           "reused_steps": reused}
    if cfg.crs_epsg in GEOGRAPHIC_OUTPUTS and ({"dom", "detect"} & set(steps)):
        from .deliver.exports import export_output_crs

        t0 = time.perf_counter()
        written = export_output_crs(out, int(cfg.crs_epsg), progress=progress.for_step("export"))
        doc["deliverables"] = [p.name for p in written]
        doc["timings_s"]["export"] = time.perf_counter() - t0
    run = RunFolder(out)
    run.save_run(doc)
    if run.dom("before").exists():
        from .deliver.qgis_project import write_qgis_project

        write_qgis_project(out, cfg.title)
    if "report" in steps and (run.change_color.exists() or not cfg.after and run.dom("before").exists()):
        from .deliver.report import build_report

        t0 = time.perf_counter()
        release_heap()
        with PeakSampler() as meter:
            build_report(out, run.report_pdf, title=cfg.title, progress=progress.for_step("report"))
        doc["timings_s"]["report"] = time.perf_counter() - t0
        if memory_supported():
            doc["memory_mb"]["report"] = round(meter.peak)
        run.save_run(doc)
    progress.for_step("done").update(1.0, "run complete", force=True)
    return doc


def _run_step(out: Path, cfg: RunConfig, step: str, progress: Progress) -> dict:
    """Run one step; its record keeps the fingerprint of the inputs it began with, so an input
    changed while it ran (a frame copied in late) reruns it next time."""
    inputs = _part_keys(cfg, step)
    key = _step_key(cfg, step)
    release_heap()
    with PeakSampler() as meter:
        doc = STEP_FUNCS[step](cfg, progress)
    release_heap()
    if doc.get("key") != key:
        log.warning("the inputs of step %s changed while it ran: it will be rerun", step)
        doc.update(key=key, inputs=inputs)
    if memory_supported():
        # The peak resident size of the whole process tree while the step ran, beside its timings.
        doc["memory_mb"] = {step: round(meter.peak)}
        log.info("step %s: peak memory %.0f MB of the process tree (budget %.0f MB)", step, meter.peak,
                 cfg.memory_mb)
    write_text_atomic(RunFolder(out).step_doc(step), json.dumps(doc, indent=1, default=str))
    return doc


def _finished(out: Path, step: str, doc: dict) -> str:
    """When a step finished: its record's time, else (older run folders) the record's mtime."""
    if doc.get("finished"):
        return str(doc["finished"])
    mtime = RunFolder(out).step_doc(step).stat().st_mtime
    return dt.datetime.fromtimestamp(mtime).astimezone().isoformat(timespec="seconds")


def _refuse_pair_folder(out: Path) -> None:
    """A single flight is not run into the folder of a before/after run: its change outputs
    would be shown and reported as this run's, and deleting them would lose a user's work."""
    run = RunFolder(out)
    pair = [p.name for p in (*run.epoch_outputs("after"), *run.change_outputs()) if p.exists()]
    if pair:
        raise InputError(f"holds the outputs of a before/after run ({', '.join(pair[:3])}"
                         f"{' …' if len(pair) > 3 else ''}): give a single flight its own run folder", out)


def _jsonable(d):
    return json.loads(json.dumps(d, default=str))
