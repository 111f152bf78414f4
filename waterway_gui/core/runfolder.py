"""The run folder: the one place that spells the name of every file a run reads or writes.

Like OpenSfM's ``DataSet``: steps, the CLI, the report and the GUI ask a :class:`RunFolder` for
paths and for run.json instead of joining strings, so a renamed output changes in one line.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import sys
import tempfile
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path

from .atomic import write_text_atomic
from .errors import InputError
from .runfiles import read_region_rows, read_run_doc, read_step_doc

# What an interrupted write leaves in the folder: atomic.temp_file's names (".OUTPUT.RANDOM"
# and a suffix: partial outputs, the COG writers' tile spills and overview planes, detect's raw
# scratch rasters and their VRTs) and GDAL's sidecars of them. No output's name starts with ".".
TEMP_PATTERNS = (".*.partial", ".*.partial.*", ".*.tiles", ".*.tiles.tif", ".*.ovr*", ".*.raw", ".*.raw.vrt",
                 ".*.aux.xml")

EPOCHS = ("before", "after")
# The bases of the detect step's raw scratch rasters (``.change_state.RANDOM.raw``).
CHANGE_SCRATCH = ("change_state", "analysed")
# A step's staging folder inside the run folder (``.staging-detect.RANDOM``) and the journal of
# its switch (``.detect.commit.json``): written at once, it makes the staged set the current one.
STAGING_PREFIX = ".staging-"
COMMIT_SUFFIX = ".commit.json"
# The run folders' locks this process holds now (a lock file with this process's own id is a
# live job of it when listed here, else what a killed run left: its id reused, in a container).
_HELD_LOCKS: set[Path] = set()


@dataclass(frozen=True)
class RunFolder:
    """Paths and documents of one run folder."""

    root: Path

    def __init__(self, root: str | Path) -> None:
        object.__setattr__(self, "root", Path(root))

    # Per-epoch files: the refined POS, the residual table, ties, DOM and footprints.
    def pos_refined(self, epoch: str) -> Path:
        return self.root / f"{epoch}_pos_refined.csv"

    def residuals(self, epoch: str) -> Path:
        return self.root / f"{epoch}_ekf.csv"

    def ties(self, epoch: str) -> Path:
        return self.root / f"{epoch}_ties.npz"

    def dom(self, epoch: str) -> Path:
        return self.root / f"{epoch}_dom.tif"

    @property
    def after_dom_coreg(self) -> Path:
        """The after DOM co-registered onto the before DOM's grid by the detect step."""
        return self.root / "after_dom_coreg.tif"

    def display_dom(self, epoch: str) -> Path:
        """The DOM to show and deliver for ``epoch``: the after DOM co-registered onto the before
        DOM where the detect step made it, so a swipe shows no offset."""
        if epoch == "after" and self.after_dom_coreg.exists():
            return self.after_dom_coreg
        return self.dom(epoch)

    def footprints(self, epoch: str) -> Path:
        return self.root / f"{epoch}_footprints.geojson"

    def step_doc(self, step: str) -> Path:
        """What a pipeline step recorded (its parameters' key, figures, timings)."""
        return self.root / f"step_{step}.json"

    @property
    def run_json(self) -> Path:
        return self.root / "run.json"

    @property
    def report_pdf(self) -> Path:
        return self.root / "report.pdf"

    @property
    def review_json(self) -> Path:
        return self.root / "review.json"

    @property
    def change_magnitude(self) -> Path:
        return self.root / "change_magnitude.tif"

    @property
    def change_mask(self) -> Path:
        return self.root / "change_mask.tif"

    @property
    def change_color(self) -> Path:
        return self.root / "change_color.tif"

    @property
    def change_legend(self) -> Path:
        return self.root / "change_legend.json"

    @property
    def change_levels(self) -> Path:
        """The threshold index of the detection (:mod:`.change.levels`): the slider's exact figures."""
        return self.root / "change_levels.npz"

    @property
    def changes_geojson(self) -> Path:
        return self.root / "changes.geojson"

    @property
    def changes_csv(self) -> Path:
        return self.root / "changes.csv"

    @property
    def changes_reviewed_geojson(self) -> Path:
        return self.root / "changes_reviewed.geojson"

    @property
    def changes_reviewed_csv(self) -> Path:
        return self.root / "changes_reviewed.csv"

    @property
    def export_dir(self) -> Path:
        """Where ``waterway-inspect export`` writes the deliverables by default."""
        return self.root / "export"

    def raster_attributes(self, raster: Path) -> Path:
        """The GDAL PAM file beside a raster (``change_mask.tif.aux.xml``: its attribute table)."""
        return raster.with_name(f"{raster.name}.aux.xml")

    def in_crs(self, path: Path, epsg: int) -> Path:
        """The copy of a deliverable reprojected into EPSG:``epsg`` (``name_epsg4490.tif``)."""
        return path.with_name(f"{path.stem}_epsg{epsg}{path.suffix}")

    def rasters(self) -> list[Path]:
        """The rasters a finished run delivers, in the order a user reads them (a single-flight
        run: its DOM alone)."""
        if not self.dom("after").exists() and self.dom("before").exists():
            return [self.dom("before")]
        out = [self.dom("before"), self.dom("after")]
        if self.after_dom_coreg.exists():
            out.append(self.after_dom_coreg)
        return out + [self.change_magnitude, self.change_mask, self.change_color]

    def epoch_outputs(self, epoch: str) -> list[Path]:
        """Every file the refine and DOM steps write for ``epoch``."""
        return [self.pos_refined(epoch), self.residuals(epoch), self.ties(epoch), self.dom(epoch),
                self.footprints(epoch)]

    def change_outputs(self) -> list[Path]:
        """Every file the detect step writes (rasters, their attribute tables, regions)."""
        rasters = [self.after_dom_coreg, self.change_magnitude, self.change_mask, self.change_color]
        return rasters + [self.raster_attributes(r) for r in rasters] + [
            self.change_legend, self.changes_geojson, self.changes_csv, self.change_levels]

    def change_names(self) -> list[str]:
        """The names of the files the detect step writes here and of its scratch rasters' bases
        (``change_state``, ``analysed``: detect's and a re-threshold's): what a killed detect's
        leftovers are named after."""
        return [p.name for p in self.change_outputs()] + list(CHANGE_SCRATCH) + [
            self.run_json.name, self.region_style.name, self.qgis_project.name]

    @property
    def geopackage(self) -> Path:
        """Every vector layer of the run (regions, footprints, exposures, flight paths)."""
        return self.root / "inspection.gpkg"

    @property
    def qgis_project(self) -> Path:
        """The QGIS project of the run (relative paths: moves with the folder)."""
        return self.root / "inspection.qgs"

    @property
    def region_style(self) -> Path:
        """The QGIS style QGIS loads with ``changes.geojson`` (same base name)."""
        return self.root / "changes.qml"

    @property
    def lock_file(self) -> Path:
        """Held by the process that is running steps in this folder (its PID inside)."""
        return self.root / ".run.lock"

    def stale_temporaries(self, outputs: Iterable[str] | None = None) -> list[Path]:
        """Temporary files a killed command left behind (never the outputs themselves): all of
        the folder's, or only those of the files named ``outputs`` (in a folder that is not a run
        folder, another program's hidden files are left alone)."""
        found: set[Path] = set()
        for pattern in TEMP_PATTERNS:
            found.update(p for p in self.root.glob(pattern) if p.is_file())
        if outputs is not None:
            prefixes = tuple(f".{name}." for name in outputs)
            found = {p for p in found if p.name.startswith(prefixes)}
        return sorted(found)

    def held_by_a_live_job(self) -> bool:
        """Whether the folder's lock is held now: by another live process, or by a job of this
        one (a lock file whose id cannot be read yet, being written, counts as held)."""
        if not self.lock_file.exists():
            return False
        pid = _lock_pid(self.lock_file)
        if pid is None or pid != os.getpid():
            return pid is None or _alive(pid)
        return self.lock_file.absolute() in _HELD_LOCKS

    def clean_stale(self, outputs: Iterable[str] | None = None) -> list[Path]:
        """Remove the staging and scratch files an earlier, killed command left here (all of
        them, or those of ``outputs``: :meth:`stale_temporaries`), unless a live job holds the
        folder's lock (its files are not stale). What every command does at its start; returns
        the files removed."""
        if not self.root.is_dir() or self.held_by_a_live_job():
            return []
        self.recover()
        return _remove(self.stale_temporaries(outputs))

    @contextlib.contextmanager
    def staging(self, step: str) -> Iterator[Staging]:
        """A staging folder inside this folder for ``step`` to write all its outputs into; its
        :meth:`Staging.commit` makes them current at once. On exit what was not committed is
        dropped (the previous outputs stand); a switch that was begun is completed."""
        stage = Staging(self, step)
        try:
            yield stage
        finally:
            if stage.journal.exists():
                with contextlib.suppress(OSError):
                    self.recover()
            else:
                shutil.rmtree(stage.root, ignore_errors=True)

    def recover(self) -> list[str]:
        """After an interruption: a switch whose journal was written is completed (its new set
        becomes current), staging folders no journal names are removed (the previous set
        stands). Returns the names moved into place. Only for the holder of the lock, or when
        no live job holds it. A switch that fails again (the disk) is left for the next time."""
        moved: list[str] = []
        pending: set[str] = set()
        for journal in sorted(self.root.glob(f".*{COMMIT_SUFFIX}")):
            try:
                doc = _journal(json.loads(journal.read_text(encoding="utf-8")))
            except (OSError, ValueError):
                doc = None
            if doc is not None:
                try:
                    moved += _switch(self.root, doc)
                except OSError:
                    pending.add(doc["staging"])
                    continue
            journal.unlink(missing_ok=True)
        for d in self.root.glob(f"{STAGING_PREFIX}*"):
            if d.is_dir() and d.name not in pending:
                shutil.rmtree(d, ignore_errors=True)
        return moved

    @contextlib.contextmanager
    def lock(self, outputs: Iterable[str] | None = None) -> Iterator[None]:
        """One writer at a time: a second job writing this folder while the first is alive is
        refused; the lock of a killed one is taken over. Once the lock is held, the staging and
        scratch files earlier commands left are removed (all of them, or those of ``outputs``)."""
        self.root.mkdir(parents=True, exist_ok=True)
        for _attempt in range(2):
            try:
                fd = os.open(self.lock_file, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
            except FileExistsError:
                pid = _lock_pid(self.lock_file)
                if pid == os.getpid() and self.lock_file.absolute() in _HELD_LOCKS:
                    raise InputError("another job of this program is writing this run folder; wait for it to "
                                     "end", self.root) from None
                if pid is not None and pid != os.getpid() and _alive(pid):
                    raise InputError(f"another run (process {pid}) is writing this run folder; wait for it "
                                     f"to end, or delete {self.lock_file.name} if that process is gone",
                                     self.root) from None
                self.lock_file.unlink(missing_ok=True)
                continue
            with os.fdopen(fd, "w") as fh:
                fh.write(str(os.getpid()))
            break
        held = self.lock_file.absolute()
        _HELD_LOCKS.add(held)
        try:
            self.recover()
            _remove(self.stale_temporaries(outputs))
            yield
        finally:
            _HELD_LOCKS.discard(held)
            self.lock_file.unlink(missing_ok=True)

    def load_run(self) -> dict:
        """run.json as a dict, checked field by field (:func:`.runfiles.read_run_doc`); an error
        naming the file and the field when it is missing, unreadable or of another shape."""
        if not self.run_json.exists() and not self.root.is_dir():
            raise InputError("not a run folder (no such folder)", self.root)
        return read_run_doc(self.run_json)

    def figures(self) -> dict:
        """The figures of run.json (empty when the run has none)."""
        return self.load_run()["figures"]

    def load_step(self, step: str) -> dict:
        """What a finished step recorded (:func:`.runfiles.read_step_doc`)."""
        return read_step_doc(self.step_doc(step))

    def save_run(self, doc: dict) -> None:
        """Write run.json atomically."""
        write_text_atomic(self.run_json, json.dumps(doc, indent=1, default=str))

    def region_rows(self) -> list[dict[str, str]]:
        """The rows of ``changes.csv`` as written (text values), checked; empty when there is
        none. The one reader of the region list: the report sorts it, the review converts its
        numbers. Missing beside the detection's other outputs it is an error: a report or a
        review of such a folder would state the detection's figures over no region."""
        if not self.changes_csv.exists():
            others = [p.name for p in (self.change_mask, self.change_color, self.changes_geojson) if p.exists()]
            if others:
                raise InputError(f"missing, while the change detection's {', '.join(others)} are here: "
                                 "rerun the detection (waterway-inspect detect, or Run all)", self.changes_csv)
            return []
        return read_region_rows(self.changes_csv)


class Staging:
    """Where a step writes its whole output set before the switch (:meth:`RunFolder.staging`):
    ``run`` names its files as the run folder does; :meth:`commit` makes the set current."""

    def __init__(self, folder: RunFolder, step: str) -> None:
        self.folder = folder
        self.step = step
        self.root = Path(tempfile.mkdtemp(prefix=f"{STAGING_PREFIX}{step}.", dir=folder.root))
        self.run = RunFolder(self.root)

    @property
    def journal(self) -> Path:
        return self.folder.root / f".{self.step}{COMMIT_SUFFIX}"

    def commit(self, outputs: Iterable[str]) -> list[str]:
        """Make the staged files among ``outputs`` (names) current, and remove those of the
        previous set the step did not write this time: one switch, recorded in the journal before
        any file moves, so that an interruption is completed by the next :meth:`RunFolder.recover`.
        Returns the names moved into place."""
        names = list(dict.fromkeys(outputs))
        moves = [n for n in names if (self.root / n).is_file()]
        drops = [n for n in names if n not in moves and (self.folder.root / n).exists()]
        doc = {"staging": self.root.name, "moves": moves, "drops": drops}
        write_text_atomic(self.journal, json.dumps(doc))
        moved = _switch(self.folder.root, doc)
        self.journal.unlink(missing_ok=True)
        shutil.rmtree(self.root, ignore_errors=True)
        return moved


def _journal(doc) -> dict | None:
    """A commit journal if it is one (plain file names only), else None."""
    def plain(v) -> bool:
        return isinstance(v, str) and v not in ("", ".", "..") and "/" not in v and "\\" not in v

    if not (isinstance(doc, dict) and plain(doc.get("staging")) and str(doc["staging"]).startswith(STAGING_PREFIX)):
        return None
    if not all(isinstance(doc.get(k), list) and all(plain(n) for n in doc[k]) for k in ("moves", "drops")):
        return None
    return doc


def _switch(root: Path, doc: dict) -> list[str]:
    """Move a journal's staged files into place and remove the dropped ones (again after an
    interruption: what was moved already is not there to move twice)."""
    stage = root / doc["staging"]
    moved = []
    for name in doc["moves"]:
        src = stage / name
        if src.is_file():
            os.replace(src, root / name)
            moved.append(name)
    for name in doc["drops"]:
        (root / name).unlink(missing_ok=True)
    return moved


def _remove(paths: list[Path]) -> list[Path]:
    """Delete ``paths`` (those already gone, or that cannot be deleted now, are left out)."""
    removed = []
    for p in paths:
        try:
            p.unlink()
        except OSError:
            continue
        removed.append(p)
    return removed


def _lock_pid(path: Path) -> int | None:
    try:
        return int(path.read_text().strip())
    except (OSError, ValueError):
        return None


def _alive(pid: int) -> bool:
    """Whether process ``pid`` exists (Windows: OpenProcess; elsewhere: signal 0)."""
    if sys.platform == "win32":
        import ctypes

        handle = ctypes.windll.kernel32.OpenProcess(0x1000, False, pid)  # PROCESS_QUERY_LIMITED_INFORMATION
        if handle:
            ctypes.windll.kernel32.CloseHandle(handle)
        return bool(handle)
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True
