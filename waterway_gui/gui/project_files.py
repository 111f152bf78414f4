"""Project files and run folders: opening (dialogs, drops, recent projects), saving, adding
a survey, the question before closing with unsaved changes. The window shows what is opened
(it observes the :class:`~.viewmodel.RunView` this changes)."""

from __future__ import annotations

from pathlib import Path

from PySide6.QtCore import QObject
from PySide6.QtWidgets import QFileDialog, QMessageBox

from ..core.project import Project, load_project
from ..core.runfolder import RunFolder
from .viewmodel import RunView


class ProjectFiles(QObject):
    """The project ``view`` shows: where it comes from and where it is saved (``settings`` keep
    the recent projects; ``parent``, the window, is the dialogs' parent)."""

    def __init__(self, view: RunView, settings, parent=None) -> None:
        super().__init__(parent)
        self.view = view
        self.settings = settings

    def open_dropped(self, paths: list[Path]) -> None:
        """A project file or run folder dropped on the window opens; one or two image folders
        start a New inspection with them as the before (and after) flight."""
        first = paths[0]
        if first.suffix == ".wwi" or RunFolder(first).run_json.exists():
            self.open_path(first)
            return
        folders = [p for p in paths if p.is_dir()][:2]
        if not folders:
            self.view.error(self.tr("Drop a project file, a run folder or the image folders of a flight."))
            return
        self.view.request("new_inspection", folders=dict(zip(("before", "after"), folders)))

    def open_dialog(self) -> None:
        path, _ = QFileDialog.getOpenFileName(self.parent(), self.tr("Open project"), "", self.tr("Projects (*.wwi)"))
        if path:
            self.open_path(path)

    def open_run_dialog(self) -> None:
        path = QFileDialog.getExistingDirectory(self.parent(), self.tr("Open run folder"))
        if path:
            self.open_path(path)

    def open_path(self, path: str | Path) -> bool:
        """Open a project file or a run folder (errors become a dialog, never a crash); True when
        a run is being loaded (``run_loaded`` or a failed ``task_done`` follows)."""
        path = Path(path)
        try:
            return self._open(path)
        except Exception as exc:  # noqa: BLE001 - shown to the user, the window stays as it was
            from ..core.errors import WaterwayError

            self.view.error(exc.one_line() if isinstance(exc, WaterwayError) else
                         self.tr("{0} could not be opened: {1}: {2}").format(path, type(exc).__name__, exc))
            return False

    def _open(self, path: Path) -> bool:
        if path.is_dir() and not RunFolder(path).run_json.exists():
            self.view.error(self.tr("{0} is not a run folder (it has no run.json): open a run folder or a "
                               "project file, or start File → New inspection").format(path))
            return False
        project = Project(name=path.name, run_dir=str(path)) if path.is_dir() else load_project(path)
        self.view.project = project
        if not path.is_dir():
            self.remember(path)
        self.view.open_project(project)
        run_dir = project.resolve(project.run_dir)
        if run_dir is not None and RunFolder(run_dir).run_json.exists():
            self.view.request("load_run", run_dir=run_dir)
            return True
        return False

    def save(self) -> None:
        project = self.view.project
        if not project.path:
            path, _ = QFileDialog.getSaveFileName(self.parent(), self.tr("Save project"), "inspection.wwi",
                                                  self.tr("Projects (*.wwi)"))
            if not path:
                return
            project.path = path
        project.view = self.view.view_state()
        try:
            self.remember(project.save())
            self.view.dirty = False
        except OSError as exc:
            self.view.error(self.tr("cannot save the project: {0}").format(exc))

    def remember(self, path: Path) -> None:
        recent = [str(path)] + [p for p in (self.settings.value("recent") or []) if p != str(path)]
        self.settings.setValue("recent", recent[:8])
        self.refresh_recent()

    def refresh_recent(self) -> None:
        """The recent projects (File → Recent projects), as the settings keep them."""
        self.view.set_recent(list(self.settings.value("recent") or []))

    def add_survey(self, epoch: str) -> None:
        path = QFileDialog.getExistingDirectory(self.parent(), self.tr("Image folder of the {0} survey").format(epoch))
        if path:
            setattr(self.view.project, epoch, path)
            self.view.dirty = True
            self.view.log(f"{epoch} survey: {path}")

    def ask_to_save(self) -> bool:
        """Before closing with unsaved project changes: Save, Discard or Cancel. False: stay open.
        Nobody can answer on an offscreen display (batch, tests): the question is not asked."""
        from PySide6.QtWidgets import QApplication

        if not self.view.dirty or QApplication.platformName() in ("offscreen", "minimal"):
            return True
        answer = QMessageBox.question(
            self.parent(), self.view.app_name,
            self.tr("The project {0} has unsaved changes. Save them?").format(self.view.project.name),
            QMessageBox.Save | QMessageBox.Discard | QMessageBox.Cancel, QMessageBox.Save)
        if answer == QMessageBox.Cancel:
            return False
        if answer == QMessageBox.Save:
            self.save()
            return not self.view.dirty
        return True
