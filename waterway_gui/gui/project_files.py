"""Project files and run folders: opening (dialogs, drops, recent projects), saving, adding
a survey, the question before closing with unsaved changes. The window shows what is opened."""

from __future__ import annotations

from pathlib import Path

from PySide6.QtCore import QObject
from PySide6.QtWidgets import QFileDialog, QMessageBox

from ..core.project import Project, load_project
from ..core.runfolder import RunFolder


class ProjectFiles(QObject):
    """The window's project: where it comes from and where it is saved."""

    def __init__(self, window) -> None:
        super().__init__(window)
        self.w = window

    def open_dropped(self, paths: list[Path]) -> None:
        """A project file or run folder dropped on the window opens; one or two image folders
        start a New inspection with them as the before (and after) flight."""
        first = paths[0]
        if first.suffix == ".wwi" or RunFolder(first).run_json.exists():
            self.open_path(first)
            return
        folders = [p for p in paths if p.is_dir()][:2]
        if not folders:
            self.w.error(self.tr("Drop a project file, a run folder or the image folders of a flight."))
            return
        dlg = self.w.new_inspection()
        for epoch, folder in zip(("before", "after"), folders):
            dlg.folders[epoch].edit.setText(str(folder))
            dlg.inspect(epoch)

    def open_dialog(self) -> None:
        path, _ = QFileDialog.getOpenFileName(self.w, self.tr("Open project"), "", self.tr("Projects (*.wwi)"))
        if path:
            self.open_path(path)

    def open_run_dialog(self) -> None:
        path = QFileDialog.getExistingDirectory(self.w, self.tr("Open run folder"))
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

            self.w.error(exc.one_line() if isinstance(exc, WaterwayError) else
                         self.tr("{0} could not be opened: {1}: {2}").format(path, type(exc).__name__, exc))
            return False

    def _open(self, path: Path) -> bool:
        if path.is_dir() and not RunFolder(path).run_json.exists():
            self.w.error(self.tr("{0} is not a run folder (it has no run.json): open a run folder or a "
                               "project file, or start File → New inspection").format(path))
            return False
        project = Project(name=path.name, run_dir=str(path)) if path.is_dir() else load_project(path)
        self.w.project = project
        if not path.is_dir():
            self.remember(path)
        self.w.dirty = False
        self.w.setWindowTitle(f"{project.name} — {self.w.app_name}")
        run_dir = project.resolve(project.run_dir)
        if run_dir is not None and RunFolder(run_dir).run_json.exists():
            self.w.load_run_folder(run_dir)
            return True
        return False

    def save(self) -> None:
        if not self.w.project.path:
            path, _ = QFileDialog.getSaveFileName(self.w, self.tr("Save project"), "inspection.wwi",
                                                  self.tr("Projects (*.wwi)"))
            if not path:
                return
            self.w.project.path = path
        self.w.project.view = {"mode": self.w.map.mode, "threshold": self.w.change.value(),
                               "auto": self.w.change.auto.isChecked(),
                               "report_min_m2": self.w.change.report_min.value()}
        try:
            self.remember(self.w.project.save())
            self.w.dirty = False
        except OSError as exc:
            self.w.error(self.tr("cannot save the project: {0}").format(exc))

    def remember(self, path: Path) -> None:
        recent = [str(path)] + [p for p in (self.w.settings.value("recent") or []) if p != str(path)]
        self.w.settings.setValue("recent", recent[:8])
        self.refresh_recent()

    def refresh_recent(self) -> None:
        self.w.recent_menu.clear()
        for p in self.w.settings.value("recent") or []:
            act = self.w.recent_menu.addAction(p)
            act.triggered.connect(lambda _=False, p=p: self.open_path(p))

    def add_survey(self, epoch: str) -> None:
        path = QFileDialog.getExistingDirectory(self.w, self.tr("Image folder of the {0} survey").format(epoch))
        if path:
            setattr(self.w.project, epoch, path)
            self.w.dirty = True
            self.w.log.log(f"{epoch} survey: {path}")

    def ask_to_save(self) -> bool:
        """Before closing with unsaved project changes: Save, Discard or Cancel. False: stay open.
        Nobody can answer on an offscreen display (batch, tests): the question is not asked."""
        from PySide6.QtWidgets import QApplication

        if not self.w.dirty or QApplication.platformName() in ("offscreen", "minimal"):
            return True
        answer = QMessageBox.question(
            self.w, self.w.app_name, self.tr("The project {0} has unsaved changes. Save them?").format(self.w.project.name),
            QMessageBox.Save | QMessageBox.Discard | QMessageBox.Cancel, QMessageBox.Save)
        if answer == QMessageBox.Cancel:
            return False
        if answer == QMessageBox.Save:
            self.save()
            return not self.w.dirty
        return True
