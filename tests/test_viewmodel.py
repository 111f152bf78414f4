"""The run's view model (issue 39): plain Python, no Qt, tested without a QApplication; the
controllers read and change it, and what they change is told to its observers (the window) as
events, so no controller reaches into a window's widgets."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

from waterway_gui.core.project import Project, load_project
from waterway_gui.gui.viewmodel import NO_FILTERS, RunView


class Recorder:
    """An observer that keeps every event with its values."""

    def __init__(self, view: RunView) -> None:
        self.events: list[tuple[str, dict]] = []
        view.observe(lambda event, **values: self.events.append((event, values)))

    def names(self) -> list[str]:
        return [e for e, _ in self.events]


def test_the_view_model_imports_no_qt():
    code = ("import sys; import waterway_gui.gui.viewmodel; "
            "sys.exit(any(m.split('.')[0] in ('PySide6', 'pyqtgraph', 'shiboken6') for m in sys.modules))")
    assert subprocess.run([sys.executable, "-c", code]).returncode == 0


def test_state_changes_are_told_to_the_observers():
    view = RunView("Inspector")
    seen = Recorder(view)
    assert (view.data, view.run_dir, view.figures, view.dirty, view.filters) == (None, None, {}, False, NO_FILTERS)
    view.open_project(Project(name="Reach 7"))
    view.set_threshold(12.5, auto=False)
    view.colour(12.5, [10.0, 20.0], legend=False)
    view.show_figures(40.0, 1000.0, 3)
    view.show_regions([{"id": 1}], {1: "erosion"})
    view.show_current("Region 1 of 1", row=0, zoom=(0, 0, 1, 1))
    view.set_undo(True, False)
    view.log("a line")
    view.error("a problem")
    view.set_recent(["a.wwi"])
    view.request("load_run", run_dir=Path("run"))
    assert seen.names() == ["title", "threshold", "colours", "figures", "regions", "current", "undo", "log",
                            "error", "recent", "load_run"]
    assert seen.events[0][1] == {"name": "Reach 7"}
    assert seen.events[1][1] == {"t": 12.5, "auto": False}
    assert seen.events[5][1]["row"] == 0 and seen.events[5][1]["review"] is None
    assert (view.threshold, view.threshold_auto, view.can_undo, view.can_redo, view.recent) == \
        (12.5, False, True, False, ["a.wwi"])


def test_a_setting_or_the_reporting_minimum_is_an_unsaved_change_only_when_it_differs():
    view = RunView()
    view.open_project(Project(name="p"))
    view.set_setting("change.threshold", "auto")     # the default: nothing changes
    assert not view.dirty
    view.set_setting("change.threshold", 14.0)
    assert view.dirty and view.project.get("change.threshold") == 14.0
    view.dirty = False
    view.set_report_minimum(0.0)
    assert not view.dirty
    view.set_report_minimum(25.0)
    assert view.dirty and view.project.view["report_min_m2"] == 25.0 and view.filters["report_min_m2"] == 25.0
    view.mode, view.threshold, view.threshold_auto = "swipe", 9.5, False
    assert view.view_state() == {"mode": "swipe", "threshold": 9.5, "auto": False, "report_min_m2": 25.0}


class Settings(dict):
    """QSettings' two calls, on a dict."""

    def value(self, key, default=None):
        return self.get(key, default)

    def setValue(self, key, value):  # noqa: N802 - QSettings' name
        self[key] = value


def test_the_controllers_work_on_the_view_model_alone(tmp_path):
    """No window, no QApplication: the threshold controller shows the run's threshold and
    colours through the view model, the project files save the view model's state and tell the
    recent list, a drop of image folders asks for a New inspection."""
    from waterway_gui.gui.project_files import ProjectFiles
    from waterway_gui.gui.threshold import ThresholdController

    view = RunView()
    seen = Recorder(view)
    view.data = SimpleNamespace(run_dir=tmp_path, run={"figures": {
        "threshold": 20.0, "threshold_method": "otsu", "class_bounds": [16.0, 20.0, 30.0, 40.0],
        "grow_threshold": 16.0}})
    thresholds = ThresholdController(view)
    thresholds.show_run()
    assert seen.events[:2] == [("threshold", {"t": 20.0, "auto": True}),
                               ("colours", {"t": 20.0, "bounds": [16.0, 20.0, 30.0, 40.0], "legend": True})]
    assert thresholds.class_bounds(10.0)[0] == 8.0    # the run's grow fraction at another value

    files = ProjectFiles(view, Settings())
    view.project = Project(name="p", path=str(tmp_path / "p.wwi"))
    view.mode, view.threshold, view.threshold_auto, view.dirty = "difference", 22.5, False, True
    files.save()
    assert not view.dirty and seen.names()[-1] == "recent" and view.recent == [str(tmp_path / "p.wwi")]
    assert load_project(tmp_path / "p.wwi").view == {"mode": "difference", "threshold": 22.5, "auto": False,
                                                     "report_min_m2": 0.0}
    (tmp_path / "flight").mkdir()
    files.open_dropped([tmp_path / "flight"])
    assert seen.events[-1] == ("new_inspection", {"folders": {"before": tmp_path / "flight"}})
    files.open_dropped([tmp_path / "nothing.txt"])
    assert seen.names()[-1] == "error"
