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


def _link(src: Path, dst: Path) -> None:
    """``src`` seen at ``dst`` without copying its bytes: a hard link, else a symbolic link,
    else (a disk with neither) a copy."""
    try:
        os.link(src, dst)
    except OSError:
        try:
            os.symlink(src.resolve(), dst)
        except OSError:
            shutil.copy2(src, dst)


def _show_inputs(folder: RunFolder, stage: RunFolder) -> None:
    """What the detect step's writers read beside their outputs, seen in the staging folder too:
    the DOMs (their acquisition times tag the change rasters) linked, the review file (the
    review fields' source) copied. None of them is committed back."""
    for epoch in ("before", "after"):
        src, dst = folder.dom(epoch), stage.dom(epoch)
        if not src.exists():
            continue
        _link(src, dst)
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
    folder = RunFolder(run_dir)
    # A writer of the run folder like a run: one at a time, and a killed one's scratch cleaned.
    # Its files are written beside a mirror of the run folder in a staging folder and made
    # current in one switch, as detect's: a kill leaves the old mask, regions and figures or
    # the new ones, never the new mask with the old region list.
    with folder.lock(), naming(run_dir), folder.staging("threshold") as stage:
        before = _mirror(folder, stage.run)
        res = apply_threshold(stage.root, threshold, options, progress, compute, index)
        refresh_change_outputs(stage.root, progress)
        progress.check()
        stage.commit(_written(folder, stage.run, before))
    progress.update(1.0, regions_message(len(res.regions)))
    return res


# Read-only inputs of a re-threshold, or rewritten under a new name when they change: linked
# into its staging folder, not copied (D and the DOMs are the bulk of a run folder).
_LINKED = (".tif", ".tiff", ".npz")


def _mirror(folder: RunFolder, stage: RunFolder) -> dict[str, tuple[int, int]]:
    """The run folder's files (not the hidden ones) in the staging folder: rasters and the
    threshold index hard-linked (a symbolic link, else a copy, where the disk has no hard
    links), the rest copied (a writer that rewrites a file in place, as GDAL does its .aux.xml
    sidecars, must not touch the current set). Returns each file's (size, mtime) as mirrored."""
    seen = {}
    for src in folder.root.iterdir():
        if src.name.startswith(".") or not src.is_file():
            continue
        dst = stage.root / src.name
        if src.suffix.lower() in _LINKED:
            _link(src, dst)
        else:
            shutil.copy2(src, dst)
        st = dst.stat()
        seen[src.name] = (st.st_size, st.st_mtime_ns)
    return seen


def _written(folder: RunFolder, stage: RunFolder, mirrored: dict[str, tuple[int, int]]) -> list[str]:
    """The names a re-threshold wrote, replaced or removed in its staging folder: new files,
    files that are no longer the mirrored ones, and mirrored files that are gone."""
    out, present = [], set()
    for p in stage.root.iterdir():
        if p.name.startswith(".") or not p.is_file():
            continue
        present.add(p.name)
        if p.name not in mirrored:
            out.append(p.name)
            continue
        old = folder.root / p.name
        st = p.stat()
        replaced = (p.suffix.lower() in _LINKED and not p.is_symlink() and old.exists()
                    and not os.path.samefile(p, old))
        if replaced or (st.st_size, st.st_mtime_ns) != mirrored[p.name]:
            out.append(p.name)
    return out + [n for n in mirrored if n not in present]
