"""The run as the window shows it, in plain Python (no Qt): what is shown (the run folder's data,
the project and whether it has unsaved changes, the map's mode), the threshold in force, what the
inspector selected and reviewed (the region table's filters, the current region, whether an edit
can be undone), the project files opened before.

The controllers (:mod:`.threshold`, :mod:`.review_controller`, :mod:`.project_files`,
:mod:`.exports`) read and change it; the window observes it: every change that has something to
show is told to the observers as an event name and its values (``"threshold"``, ``t=…``), and
the window draws it in its widgets. Nothing here needs a QApplication, so it is tested alone.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

from ..core.project import Project

Observer = Callable[..., None]   # observer(event, **values)

# The region table's filters as the window starts: every region, any class and size, no
# reporting minimum.
NO_FILTERS = {"status": "all", "class": "", "min_area_m2": 0.0, "report_min_m2": 0.0}


class RunView:
    """What the window shows of the run and what the inspector chose in it.

    State (read and set by the controllers and the window): ``project``, ``data`` (the run
    folder's :class:`~.rundata.RunData`, None before one is opened), ``dirty`` (the project has
    changes not saved), ``mode`` (before | swipe | after | difference), ``threshold`` and
    ``threshold_auto`` (the value shown and whether it is the method's own), ``filters`` (the
    region table's), ``can_undo`` / ``can_redo``, ``recent`` (project files opened before).
    """

    def __init__(self, app_name: str = "Waterway Inspector") -> None:
        self.app_name = app_name
        self.project = Project()
        self.data: Any = None
        self.dirty = False
        self.mode = "before"
        self.threshold = 30.0
        self.threshold_auto = True
        self.filters: dict = dict(NO_FILTERS)
        self.can_undo = False
        self.can_redo = False
        self.recent: list[str] = []
        self._observers: list[Observer] = []

    # -- observing ------------------------------------------------------------------------------
    def observe(self, observer: Observer) -> None:
        """Call ``observer(event, **values)`` on every change that has something to show."""
        self._observers.append(observer)

    def notify(self, event: str, **values) -> None:
        """Tell the observers of ``event`` (what changed, or what is to be shown or done)."""
        for observer in list(self._observers):
            observer(event, **values)

    # -- what is shown ----------------------------------------------------------------------------
    @property
    def run_dir(self) -> Path | None:
        """The run folder shown (None before one is opened)."""
        return Path(self.data.run_dir) if self.data is not None else None

    @property
    def figures(self) -> dict:
        """The figures of the run shown (run.json's), empty before one is opened."""
        return self.data.run.get("figures", {}) if self.data is not None else {}

    def open_project(self, project: Project) -> None:
        """``project`` is the window's now, with no unsaved change."""
        self.project = project
        self.dirty = False
        self.notify("title", name=project.name)

    def set_setting(self, key: str, value) -> None:
        """One setting of the project (a dotted name of the tree) changed by the inspector: an
        unsaved change when it differs."""
        if self.project.get(key) != value:
            self.project.set(key, value)
            self.dirty = True

    def view_state(self) -> dict:
        """What the project file keeps of the view: the map's mode, the threshold shown and
        whether it is the automatic one, the reporting minimum."""
        return {"mode": self.mode, "threshold": self.threshold, "auto": self.threshold_auto,
                "report_min_m2": self.filters["report_min_m2"]}

    def set_report_minimum(self, m2: float) -> None:
        """The reporting minimum area changed: the project's (an unsaved change when it differs)."""
        self.filters = dict(self.filters, report_min_m2=m2)
        view = self.project.view or {}
        if m2 != float(view.get("report_min_m2", 0.0)):
            self.project.view = dict(view, report_min_m2=m2)
            self.dirty = True

    # -- the threshold ------------------------------------------------------------------------------
    def set_threshold(self, t: float, auto: bool | None = None) -> None:
        """Show threshold ``t`` (and whether it is the automatic one)."""
        self.threshold = float(t)
        if auto is not None:
            self.threshold_auto = auto
        self.notify("threshold", t=self.threshold, auto=auto)

    def colour(self, t: float, bounds: list[float], legend: bool = True) -> None:
        """Colour the change map for threshold ``t`` with the classes ``bounds`` (and the legend)."""
        self.notify("colours", t=t, bounds=bounds, legend=legend)

    def show_figures(self, area_m2: float, common_m2: float | None, regions: int, exact: bool = True) -> None:
        """The changed area, the common coverage and the region count."""
        self.notify("figures", area_m2=area_m2, common_m2=common_m2, regions=regions, exact=exact)

    # -- the review ---------------------------------------------------------------------------------
    def show_regions(self, rows: list[dict], classes: dict[int, str] | None = None) -> None:
        """The region table's rows and the class reviewed of each."""
        self.notify("regions", rows=rows, classes=classes or {})

    def show_current(self, label: str, review=None, row: int | None = None, zoom: tuple | None = None,
                     outline=None, table: bool = True) -> None:
        """The current region: the form's ``label`` and ``review`` (None: an empty form), its
        ``row`` in the table (None: no current region; ``table`` False: the table chose it, keep
        its selection), the box to ``zoom`` the map to, its ``outline``."""
        self.notify("current", label=label, review=review, row=row, zoom=zoom, outline=outline, table=table)

    def set_undo(self, can_undo: bool, can_redo: bool) -> None:
        self.can_undo, self.can_redo = can_undo, can_redo
        self.notify("undo", can_undo=can_undo, can_redo=can_redo)

    # -- messages and requests ----------------------------------------------------------------------
    def log(self, line: str) -> None:
        self.notify("log", line=line)

    def error(self, line: str) -> None:
        """A one-line error to show the inspector."""
        self.notify("error", line=line)

    def set_recent(self, paths: list[str]) -> None:
        self.recent = list(paths)
        self.notify("recent", paths=self.recent)

    def request(self, what: str, **values) -> None:
        """Ask the window to do ``what`` (``"load_run"``, ``"new_inspection"``, ``"sketch"``, …)."""
        self.notify(what, **values)
