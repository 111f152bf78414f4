"""The change actions that the CLI, the GUI and the pipeline call: the change package computes,
the deliver package turns what it wrote into deliverables (COGs, review fields, geographic
copies). Kept here so that neither package imports the other's layer above it."""

from __future__ import annotations

import os
import shutil
from pathlib import Path

from .change import ChangeOptions, ChangeResult, apply_threshold, detect_changes
from .change.detect import regions_message
from .change.levels import ThresholdIndex
from .compute import Compute
from .deliver.exports import finalize_change_outputs, refresh_change_outputs
from .errors import naming
from .progress import Progress
from .runfolder import RunFolder


def detect(before_path: str | Path, after_path: str | Path, outdir: str | Path,
           options: ChangeOptions | None = None, progress: Progress | None = None,
           compute: Compute | None = None) -> ChangeResult:
    """Change detection of two DOMs into ``outdir`` (its window tasks where ``compute`` says), its
    rasters as COGs and the review fields of the region list written. The whole set is written in
    a staging folder and made current at once: an interruption at any point leaves the previous
    set or the new one (completed by the next command's start), never a mix of the two. The
    caller holds ``outdir``'s lock."""
    progress = progress or Progress()
    folder = RunFolder(outdir)
    folder.root.mkdir(parents=True, exist_ok=True)
    with naming(outdir, before_path, after_path), folder.staging("detect") as stage:
        _show_inputs(folder, stage.run)
        res = detect_changes(before_path, after_path, stage.root, options, progress, compute)
        finalize_change_outputs(stage.root, progress)
        progress.check()
        stage.commit(p.name for p in folder.change_outputs())
    progress.update(1.0, regions_message(len(res.regions)))
    return res


def _show_inputs(folder: RunFolder, stage: RunFolder) -> None:
    """What the detect step's writers read beside their outputs, seen in the staging folder too:
    the DOMs (their acquisition times tag the change rasters) linked, the review file (the
    review fields' source) copied. None of them is committed back."""
    for epoch in ("before", "after"):
        src, dst = folder.dom(epoch), stage.dom(epoch)
        if not src.exists():
            continue
        try:
            os.link(src, dst)
        except OSError:
            try:
                os.symlink(src.resolve(), dst)
            except OSError:
                shutil.copy2(src, dst)
    if folder.review_json.exists():
        shutil.copy2(folder.review_json, stage.review_json)


def rethreshold(run_dir: str | Path, threshold: float | str, options: ChangeOptions | None = None,
                progress: Progress | None = None, compute: Compute | None = None,
                index: ThresholdIndex | None = None) -> ChangeResult:
    """A new threshold on an existing detection (the inspector's slider): new mask, regions and
    figures (read from the run's threshold index, ``index`` if given, where it answers the
    threshold, else by row blocks where ``compute`` says), and every deliverable derived from them
    brought up to date."""
    progress = progress or Progress()
    # A writer of the run folder like a run: one at a time, and a killed one's scratch cleaned.
    with RunFolder(run_dir).lock(), naming(run_dir):
        res = apply_threshold(run_dir, threshold, options, progress, compute, index)
        refresh_change_outputs(run_dir, progress)
    progress.update(1.0, regions_message(len(res.regions)))
    return res

