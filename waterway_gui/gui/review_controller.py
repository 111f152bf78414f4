"""The inspector's review of a run's regions: walking through them by significance, classing,
drawing, splitting, merging and deleting, undo/redo; every edit saved atomically to the run
folder's review file by the core's :mod:`~waterway_gui.core.deliver.review`."""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
from PySide6.QtCore import QObject

from ..core.deliver.review import (
    Review,
    ReviewError,
    ReviewSet,
    load_reviews,
    reviewed_regions,
    save_review,
)
from ..core.errors import WaterwayError
from ..core.runfolder import RunFolder
from .viewmodel import RunView


def shape_area(geometry: dict) -> float:
    """Area of a GeoJSON geometry in its CRS units (m² in the working CRS)."""
    from shapely.geometry import shape

    return float(shape(geometry).area)


def outline(geometry: dict) -> np.ndarray:
    """Exterior rings of a polygon or multipolygon as one NaN-separated (N, 2) array."""
    from shapely.geometry import shape

    g = shape(geometry)
    parts = list(g.geoms) if hasattr(g, "geoms") else [g]
    rings = [np.vstack([np.asarray(p.exterior.coords), [[np.nan, np.nan]]]) for p in parts if not p.is_empty]
    return np.vstack(rings) if rings else np.zeros((0, 2))


class ReviewController(QObject):
    """The review of the run ``view`` shows (:class:`~.viewmodel.RunView`): its regions
    (``rows``, most significant first), the current one (``index``), the reviews attached to
    them, the edit history; ``settings`` keep the reviewer's name."""

    def __init__(self, view: RunView, settings, parent=None) -> None:
        super().__init__(parent)
        self.view = view
        self.settings = settings
        self.reviews: ReviewSet | None = None
        self.attached: dict = {}
        self.all_rows: list[dict] = []    # the reviewed region list, unfiltered
        self.rows: list[dict] = []        # those the table shows (filters, reporting minimum)
        self.index = -1
        self._history: list = []         # the review as saved after each edit (undo / redo)
        self._history_pos = 0
        self._unreadable: Path | None = None

    # -- who reviews --------------------------------------------------------------------------
    def reviewer(self) -> str:
        """Who signs review edits: the name set in the settings, else the login name (getpass
        works on Windows too, where $USER is not set)."""
        name = self.settings.value("reviewer") or ""
        if not name:
            import getpass

            try:
                name = getpass.getuser()
            except (OSError, KeyError, ImportError):   # no login name in this environment
                name = ""
        return str(name)

    def set_reviewer(self, _checked: bool = False, name: str | None = None) -> None:
        """Settings → Reviewer name (stored with QSettings)."""
        if name is None:
            from PySide6.QtWidgets import QInputDialog

            name, ok = QInputDialog.getText(self.parent(), self.tr("Reviewer name"),
                                            self.tr("Name recorded with every review edit:"), text=self.reviewer())
            if not ok:
                return
        self.settings.setValue("reviewer", name.strip())

    # -- loading and the region list ------------------------------------------------------------
    def path(self) -> Path | None:
        return RunFolder(self.view.data.run_dir).review_json if self.view.data else None

    def load(self) -> None:
        """Read review.json and attach it to the current regions (by overlap)."""
        self._unreadable = None
        try:
            self.reviews = load_reviews(self.path()) if self.view.data else None
        except WaterwayError as exc:
            # Show the run without its reviews; the file is kept (copied aside before the first
            # save would replace it), so nothing the inspector wrote is lost.
            self._unreadable = self.path()
            self.reviews = ReviewSet()
            self.view.error(self.tr("{0}: the reviews were not loaded; the file is kept and copied aside "
                                 "before the next save").format(exc))
        self.index = -1
        self._history = [copy.deepcopy(self.reviews.reviews)] if self.reviews is not None else []
        self._history_pos = 0
        self.refresh()
        self._update_undo()

    def region_list(self, reviews: ReviewSet | None) -> tuple[list[dict], dict]:
        """The reviewed region list with ``reviews`` (detected regions, minus those the
        inspector's own regions replace, plus those) and region id -> review."""
        data = self.view.data
        if data and reviews is not None and (data.regions or reviews.edits()):
            return reviewed_regions(data.run_dir, reviews)
        return [], {}

    def refresh(self, select: Review | None = None, computed: tuple[list[dict], dict] | None = None) -> None:
        """Recompute the reviewed region list (or take it ``computed``) and show it: the table,
        the region count, and the current region, which is the one of review ``select``, else
        the current one if it is still in the list (the same outline), else none."""
        current = self.current_row()
        self.all_rows, self.attached = computed if computed is not None else self.region_list(self.reviews)
        self.rows, reported = self.filtered(self.all_rows)
        self._show_classes()
        if self.all_rows or (self.view.data is not None and self.view.data.magnitude is not None):
            self.view.notify("region_count", regions=reported)
        target = None
        if select is not None:
            target = next((rid for rid, rev in self.attached.items() if rev is select), None)
        elif current is not None:
            target = next((int(r["id"]) for r in self.rows if r["geometry"] == current["geometry"]), None)
        if target is None:
            self._clear_current()
            return
        self.index = [int(r["id"]) for r in self.rows].index(target)
        self._show_current(zoom=select is not None)

    def filtered(self, rows: list[dict]) -> tuple[list[dict], int]:
        """The rows the table's filters show, and how many are reported: detected regions below
        the reporting minimum area are left out (the inspector's own regions never are)."""
        from ..core.deliver.report import split_by_area

        f = self.view.filters
        # The report's own rule (a region the inspector drew, merged, split or classed is always
        # reported), on the rows with the classes given here.
        classed = [dict(r, **{"class": self._class_of(r)}) for r in rows]
        kept = {int(r["id"]) for r in split_by_area(classed, f["report_min_m2"])[0]}
        reported = [r for r in rows if int(r["id"]) in kept]

        def shown(r: dict) -> bool:
            cls = self._class_of(r)
            if (f["status"] == "unreviewed" and cls) or (f["status"] == "reviewed" and not cls):
                return False
            return (not f["class"] or cls == f["class"]) and float(r["area_m2"]) >= f["min_area_m2"]

        out = [r for r in reported if shown(r)]
        self.view.notify("filtered", shown=len(out), reported=len(reported), below=len(rows) - len(reported))
        return out, len(reported)

    def _class_of(self, row: dict) -> str:
        """The class the inspector gave the region of ``row`` ("" while unreviewed)."""
        rev = self.attached.get(int(row["id"]))
        return rev.change_class if rev is not None else ""

    def refilter(self) -> None:
        """The table's filters or the reporting minimum changed: show the rows they keep (the
        current region stays current if it is still shown); the minimum is the project's."""
        self.view.set_report_minimum(self.view.filters["report_min_m2"])
        self.refresh(computed=(self.all_rows, self.attached))

    def _show_classes(self) -> None:
        self.view.show_regions(self.rows, {k: r.change_class for k, r in self.attached.items()})

    def _clear_current(self) -> None:
        """No current region: the label, the form, the outline and the table say so."""
        self.index = -1
        self.view.show_current(self.tr("No region selected."))

    def step(self, step: int) -> None:
        """Go to the next/previous region (most significant first), show its review and outline it."""
        if not self.rows:
            self._clear_current()
            return
        n = len(self.rows)
        if self.index < 0:
            self.index = 0 if step >= 0 else n - 1
        else:
            self.index = (self.index + step) % n
        self._show_current()

    def _show_current(self, zoom: bool = True, table: bool = True) -> None:
        """Show the current region: its label and review in the form, its outline on the map
        (zoomed to it), and its row highlighted in the table (unless the table chose it)."""
        r = self.rows[self.index]
        label = self.tr("Region {0} of {1} (id {2}, {3:.1f} m²)").format(
            self.index + 1, len(self.rows), r["id"], r["area_m2"])
        box = (r["bbox_xmin"], r["bbox_ymin"], r["bbox_xmax"], r["bbox_ymax"]) if zoom else None
        self.view.show_current(label, self.attached.get(int(r["id"])), self.index, box, outline(r["geometry"]),
                               table)

    def zoom_region(self, rid: int) -> None:
        """A region clicked in the table: zoom the map to it, outline it, make it the current one
        (the table's selection is the inspector's, for a merge)."""
        if self.view.data is None:
            return
        for k, r in enumerate(self.rows):
            if int(r["id"]) == rid:
                self.index = k
                self._show_current(table=False)
                return

    def current_row(self) -> dict | None:
        if not self.view.data or self.reviews is None or not (0 <= self.index < len(self.rows)):
            return None
        return self.rows[self.index]

    # -- saving and undo ------------------------------------------------------------------------
    def _save(self, what: str, record: bool = True) -> bool:
        """Write review.json atomically (and the review fields of the exports); on failure say so
        and keep the window as it was."""
        try:
            self._keep_unreadable()
            save_review(self.view.data.run_dir, self.reviews)
        except Exception as exc:  # noqa: BLE001 - shown to the user
            self.view.error(self.tr("Could not save the review: {0}").format(exc))
            return False
        self.view.log(what)
        if record:
            del self._history[self._history_pos + 1:]
            self._history.append(copy.deepcopy(self.reviews.reviews))
            self._history_pos = len(self._history) - 1
            self._update_undo()
        return True

    def _keep_unreadable(self) -> None:
        """Copy a review file that could not be read to ``review.unreadable-<time>.json`` before
        the first save replaces it."""
        path, self._unreadable = self._unreadable, None
        if path is not None and Path(path).exists():
            import shutil
            import time

            backup = Path(path).with_name(f"review.unreadable-{time.strftime('%Y%m%d-%H%M%S')}.json")
            shutil.copy2(path, backup)
            self.view.log(self.tr("the unreadable review file was kept as {0}").format(backup))

    def _update_undo(self) -> None:
        self.view.set_undo(self._history_pos > 0, self._history_pos < len(self._history) - 1)

    def undo(self, step: int = -1) -> None:
        """Ctrl+Z / Ctrl+Shift+Z: go back to (or forward to) the review as it was saved before
        (after) the last edit; the restored review is saved again, so what is on disk is what
        is shown (a current region the step removed is no longer current)."""
        pos = self._history_pos + step
        if self.reviews is None or not 0 <= pos < len(self._history):
            return
        self.reviews = ReviewSet(reviews=copy.deepcopy(self._history[pos]))
        if self._save("undo" if step < 0 else "redo", record=False):
            self._history_pos = pos
        else:
            self._restore()
        self.refresh()
        self._update_undo()

    def _restore(self) -> None:
        """The review as last saved (an edit that could not be shown or saved is dropped)."""
        saved = self._history[self._history_pos] if self._history else []
        self.reviews = ReviewSet(reviews=copy.deepcopy(saved))

    def _commit(self, what: str, select: Review) -> bool:
        """Show and save an edit of the region list: the new list is computed first; if it
        cannot be, or the save fails, the edit is dropped and the inspector told why."""
        try:
            computed = self.region_list(self.reviews)
        except Exception as exc:  # noqa: BLE001 - shown to the user, nothing saved
            self._restore()
            self.view.error(self.tr("The edit was not made: {0}").format(exc))
            return False
        if not self._save(what):
            self._restore()
            return False
        self.refresh(select, computed)
        return True

    # -- edits ------------------------------------------------------------------------------------
    def save_current(self, change_class: str, severity: int, comment: str) -> None:
        """Store the current region's class/severity/comment (as the form gives them),
        atomically, in review.json."""
        row = self.current_row()
        if row is None:
            return
        try:
            rev = self.reviews.set(row["geometry"], change_class, severity, comment, reviewer=self.reviewer(),
                                   source=row["source"])
        except Exception as exc:  # noqa: BLE001 - shown to the user
            self.view.error(str(exc))
            return
        if self._save(f"review saved: region {row['id']}: {rev.change_class} severity {rev.severity}"):
            self.attached[int(row["id"])] = rev
            self._show_classes()
            self.view.notify("row", row=self.index)
        else:
            self._restore()

    def start_sketch(self, kind: str) -> None:
        """Start drawing a new region (``polygon``) or a cut line through the current one."""
        if not self.view.data:
            return
        if kind == "line" and self.current_row() is None:
            self.view.error(self.tr("Choose the region to split first (Next/Previous or the table)."))
            return
        self.view.request("sketch", kind=kind)

    def sketch_done(self, kind: str, points: list) -> None:
        """A drawn polygon becomes a new region; a cut line splits the current region (or the
        inspector is told why not: nothing is saved then)."""
        if self.reviews is None:
            return
        user = self.reviewer()
        try:
            if kind == "polygon":
                new = [self.reviews.add_manual(points, reviewer=user)]
                what = f"region drawn by hand: {shape_area(new[0].geometry):.1f} m²"
            else:
                row = self.current_row()
                if row is None:
                    return
                new = self.reviews.split(row["geometry"], points, reviewer=user)
                what = f"region {row['id']} split in {len(new)} parts"
        except ReviewError as exc:
            self._restore()
            self.view.error(exc.one_line())
            return
        except Exception as exc:  # noqa: BLE001 - a geometry the cut cannot handle: shown, not saved
            self._restore()
            self.view.error(self.tr("The region could not be cut along this line: {0}").format(exc))
            return
        self._commit(what, new[0])

    def merge(self, ids: list[int]) -> None:
        """Merge the regions ``ids`` (those selected in the table since it last changed) into one."""
        if self.reviews is None:
            return
        rows = {int(r["id"]): r for r in self.rows}
        geoms = [rows[i]["geometry"] for i in ids if i in rows]
        if len(geoms) < 2:
            self.view.error(self.tr("Select the regions to merge in the table first (at least two, Ctrl+click)."))
            return
        try:
            merged = self.reviews.merge(geoms, reviewer=self.reviewer())
        except ReviewError as exc:
            self._restore()
            self.view.error(exc.one_line())
            return
        self._commit(f"regions {', '.join(map(str, ids))} merged", merged)

    def delete(self) -> None:
        """Delete the current region if the inspector made it (drawn, merged or split)."""
        row = self.current_row()
        if row is None or row["source"] == "detected":
            self.view.error(self.tr("Only regions drawn, merged or split by the inspector can be deleted; "
                                 "mark a detected region as a false alarm instead."))
            return
        if self.reviews.remove_edit(row["geometry"]):
            if self._save(f"region {row['id']} deleted"):
                self._clear_current()
                self.refresh()
            else:
                self._restore()
