"""Campaigns: several before/after reaches, each its own run folder, through the same executor
(local workers or a Dask cluster), resumable, with one summary table.

A campaign file is TOML::

    title = "Middle Yangtze, 2026 flood season"   # optional
    out = "campaign-2026"          # run folders go here (relative to this file), one per reach
    scheduler = "tcp://10.0.0.5:8786"   # optional: a Dask cluster for every reach
    workers = 2                     # optional: local worker processes (without a scheduler)

    [defaults]                      # optional: options for every reach (a reach may override)
    refine = "ekf-rts"
    gsd = 0.05
    dom_compression = "jpeg"        # "deflate" (lossless, the default) or "jpeg" (~6x smaller)

    [[reach]]
    name = "Jiayu"                  # the run folder's name (letters, digits, - _ . and spaces)
    before = "jiayu/2026-05"        # survey folders, relative to this file
    after = "jiayu/2026-09"
    dem = "dem/jiayu.tif"           # optional, as every key below
    ground_elevation = 22.0
    before_pos = "jiayu/before_pos.csv"
    after_pos = "jiayu/after_pos.csv"
    camera = "*_W.JPG"
    crs_epsg = 4547                 # (``crs``, ``threshold`` and ``min_area_m2``: older names, still read)
    title = "Jiayu reach"
    [reach.change]                  # any setting of the configuration tree (config.RunConfig),
    threshold = 12.0                # in [defaults] too; ``waterway-inspect config`` lists them all

Rerunning a campaign reuses every step a reach already finished with the same inputs (the run
folder's own resume), so an interrupted campaign continues where it stopped. A reach that fails
is reported in the table with its error and the others still run.
"""

from __future__ import annotations

import csv
import io
import logging
import re
import time
from dataclasses import dataclass, field, replace
from pathlib import Path

from .atomic import write_text_atomic
from .compute import Compute
from .config import RunConfig, build_config, check_subset, read_toml, resolve_paths
from .errors import Cancelled, InputError, WaterwayError
from .pipeline import run_pipeline
from .progress import Progress
from .settings import SettingError, merge, set_dotted

log = logging.getLogger(__name__)

SUMMARY = "campaign_summary.csv"
# A reach (and [defaults]) holds any subset of the configuration tree (config.RunConfig); these
# shorter names of the first campaign files are still read.
_LEGACY_KEYS = {"crs": "crs_epsg", "threshold": "change.threshold", "min_area_m2": "change.min_area_m2"}
_TOP_KEYS = {"title", "out", "scheduler", "workers", "defaults", "reach"}
_NAME = re.compile(r"^[\w][\w .\-]*$")


@dataclass
class Reach:
    """One before/after pair of a campaign and its run."""

    name: str
    config: RunConfig


@dataclass
class Campaign:
    """A campaign file, read and checked."""

    path: Path
    title: str | None
    out: Path
    reaches: list[Reach]
    compute: Compute = field(default_factory=Compute)


@dataclass
class ReachResult:
    """How one reach went: its status, figures and time."""

    name: str
    status: str                  # "done", "reused" (nothing left to do) or "failed"
    run_dir: Path
    seconds: float = 0.0
    error: str | None = None
    figures: dict = field(default_factory=dict)


def load_campaign(path: str | Path, settings: dict | None = None, overrides: dict | None = None) -> Campaign:
    """Read a campaign TOML file; a clear error names the file and the key at fault.
    ``settings``: a subset of the configuration tree every reach starts from (``--config``),
    which the campaign's ``[defaults]`` and each reach override; ``overrides`` (the command's
    flags) override them all."""
    path = Path(path)
    doc = read_toml(path, "campaign file")
    unknown = set(doc) - _TOP_KEYS
    if unknown:
        raise InputError(f"unknown key(s) {', '.join(sorted(unknown))} (known: {', '.join(sorted(_TOP_KEYS))})", path)
    base = path.parent
    reaches_doc = doc.get("reach")
    if not isinstance(reaches_doc, list) or not reaches_doc:
        raise InputError("no [[reach]] table: a campaign needs at least one before/after reach", path)
    defaults = doc.get("defaults", {})
    if not isinstance(defaults, dict):
        raise InputError("[defaults] must be a table", path)
    out = base / str(doc.get("out", path.stem))
    try:
        compute = Compute(doc.get("scheduler"), doc.get("workers"))
    except WaterwayError as e:
        raise InputError(e.reason, path) from e
    reaches, names = [], set()
    for k, r in enumerate(reaches_doc, start=1):
        if not isinstance(r, dict):
            raise InputError(f"reach {k} is not a table", path)
        item = merge(defaults, r)
        reach = _reach(item, k, base, out, compute, path, settings or {}, overrides or {})
        if reach.name.lower() in names:
            raise InputError(f"reach {k}: the name {reach.name!r} is used twice (each reach has its own run "
                             "folder)", path)
        names.add(reach.name.lower())
        reaches.append(reach)
    if overrides:
        compute = reaches[0].config.compute
    return Campaign(path, doc.get("title"), out, reaches, compute)


def _reach(item: dict, k: int, base: Path, out: Path, compute: Compute, path: Path,
           settings: dict, overrides: dict) -> Reach:
    where = f"reach {k}"
    name = str(item.get("name", "")).strip()
    if not name or not _NAME.match(name):
        raise InputError(f"{where}: 'name' must be a folder name (letters, digits, - _ . and spaces), "
                         f"not {item.get('name')!r}", path)
    where = f"reach {name!r}"
    for key in ("before", "after"):
        if not isinstance(item.get(key), str) or not item[key].strip():
            raise InputError(f"{where}: '{key}' (the {key} survey folder) is missing", path)
    for key in ("out", "resume"):
        if key in item:
            raise InputError(f"{where}: '{key}' is the campaign's own (each reach runs in its folder under out)", path)
    tree = {k: v for k, v in item.items() if k != "name" and k not in _LEGACY_KEYS}
    for old, key in _LEGACY_KEYS.items():
        if old in item:
            set_dotted(tree, key, item[old])
    try:
        check_subset(tree)
    except SettingError as exc:
        key = next((old for old, new in _LEGACY_KEYS.items() if new == exc.key and old in item), exc.key)
        raise InputError(f"{where}: {key}: {exc.detail}", path) from None
    tree = resolve_paths(tree, base)
    for key in ("before", "after"):
        tree[key] = str(Path(tree[key]).resolve())
        if not Path(tree[key]).is_dir():
            raise InputError(f"{where}: the {key} survey folder does not exist", tree[key])
    own = {"out": str(out / name), "title": name, "scheduler": compute.scheduler, "workers": compute.workers}
    cfg, _ = build_config([("default", own), ("file", settings), ("file", tree), ("flag", overrides)])
    return Reach(name, cfg)


def run_campaign(campaign: Campaign, progress: Progress | None = None, force: bool = False) -> list[ReachResult]:
    """Run every reach (resuming what is done), then write the summary table; returns it.
    Cancellation stops the campaign (the reach being run keeps its finished steps)."""
    progress = progress or Progress()
    results = []
    campaign.out.mkdir(parents=True, exist_ok=True)
    for k, reach in enumerate(campaign.reaches):
        progress.for_step(f"reach {reach.name}").update(k / len(campaign.reaches),
                                                        f"reach {k + 1}/{len(campaign.reaches)}: {reach.name}",
                                                        force=True)
        cfg = replace(reach.config, resume=not force)
        t0 = time.perf_counter()

        def note(name: str, fraction: float, message: str, _reach: str = reach.name) -> None:
            progress.callback(f"{_reach}: {name}", fraction, message)

        try:
            doc = run_pipeline(cfg, Progress(note, progress.token, min_interval_s=progress.min_interval_s))
        except Cancelled:
            raise
        except WaterwayError as e:
            results.append(ReachResult(reach.name, "failed", Path(cfg.out), time.perf_counter() - t0, e.one_line()))
            log.warning("reach %s failed: %s", reach.name, e.one_line())
            continue
        # Reused: the run recomputed nothing (a step's own record says so, not the clock).
        steps = {"refine", "dom", "detect"} if cfg.after else {"refine", "dom"}
        status = "reused" if steps <= set(doc.get("reused_steps", [])) else "done"
        results.append(ReachResult(reach.name, status, Path(cfg.out), time.perf_counter() - t0,
                                   figures=doc.get("figures", {})))
    write_summary(campaign, results)
    return results


SUMMARY_FIELDS = ("reach", "status", "run_folder", "seconds", "before_frames", "after_frames",
                  "before_check_p95_px", "after_check_p95_px", "regions", "changed_area_m2", "error")


def summary_rows(results: list[ReachResult]) -> list[dict]:
    """One row per reach: status, frames, check figures (ties the solver never saw), regions."""
    rows = []
    for r in results:
        f = r.figures
        row = {"reach": r.name, "status": r.status, "run_folder": str(r.run_dir), "seconds": round(r.seconds, 1),
               "error": r.error or ""}
        for e in ("before", "after"):
            row[f"{e}_frames"] = f.get(f"{e}_frames", "")
            p95 = (f.get(f"{e}_seam_check") or {}).get("p95_px")
            row[f"{e}_check_p95_px"] = "" if p95 is None else round(float(p95), 2)
        row["regions"] = f.get("regions", "")
        area = f.get("changed_area_m2")
        row["changed_area_m2"] = "" if area is None else round(float(area), 1)
        rows.append(row)
    return rows


def write_summary(campaign: Campaign, results: list[ReachResult]) -> Path:
    """``campaign_summary.csv`` in the campaign's output folder (written atomically)."""
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=SUMMARY_FIELDS, lineterminator="\n")
    w.writeheader()
    w.writerows(summary_rows(results))
    target = campaign.out / SUMMARY
    write_text_atomic(target, buf.getvalue())
    return target
