"""What the inspector sends on, from the window: the reviewed deliverables into a folder and the
PDF report (built in a worker by the core's deliver package); the About and shortcut boxes."""

from __future__ import annotations

from pathlib import Path

from PySide6.QtCore import QObject
from PySide6.QtWidgets import QFileDialog, QMessageBox

from .. import __version__
from ..core.runfolder import RunFolder
from .viewmodel import RunView

REPORT_LANGUAGES = ("en", "zh")     # the languages build_report writes


class Exports(QObject):
    """File → Export PDF report / change polygons of the run ``view`` shows, in ``tasks`` (the
    window's task runner), and Help (``parent``, the window, is the dialogs' parent)."""

    def __init__(self, view: RunView, tasks, parent=None) -> None:
        super().__init__(parent)
        self.view = view
        self.tasks = tasks

    def export_changes(self) -> None:
        if self.view.data is None:
            self.view.error(self.tr("Open a run with a change map first."))
            return
        folder = QFileDialog.getExistingDirectory(self.parent(), self.tr("Export change polygons and rasters to"))
        if folder:
            self.export_changes_to(Path(folder))

    def export_changes_to(self, folder: Path) -> None:
        """The reviewed deliverables (region list with the review, COG rasters, report) into
        ``folder``, in a worker (COG copies of a large DOM take a while); errors become a dialog."""
        from ..core.deliver.exports import export_deliverables

        run_dir = self.view.data.run_dir
        self.tasks.start("export", lambda progress: export_deliverables(run_dir, folder, progress),
                         lambda out: self.view.log(f"exported {len(out)} files to {folder}"))

    def export_report(self) -> None:
        if self.view.data is None:
            self.view.error(self.tr("Open a run with a change map first."))
            return
        path, _ = QFileDialog.getSaveFileName(self.parent(), self.tr("Export PDF report"),
                                              str(RunFolder(self.view.data.run_dir).report_pdf), "PDF (*.pdf)")
        if path:
            self.export_report_to(Path(path))

    def report_language(self) -> str:
        """The PDF report's language: the interface's (its translation names it), else English."""
        code = self.tr("en", "the language code of the PDF report (one of: en, zh)")
        return code if code in REPORT_LANGUAGES else "en"

    def export_report_to(self, path: Path) -> None:
        """The PDF report of the run shown, in the interface's language, written in a worker."""
        from ..core.deliver.report import build_report

        run_dir, lang = self.view.data.run_dir, self.report_language()
        # The reporting minimum the review table applies, so that the PDF lists what it shows.
        minimum = float(self.view.filters["report_min_m2"])
        self.tasks.start("report", lambda progress: build_report(run_dir, path, progress=progress, lang=lang,
                                                                 min_report_area_m2=minimum),
                         lambda p: self.view.log(f"report written: {p}"))

    def about(self) -> None:
        QMessageBox.about(self.parent(), self.view.app_name, self.tr(
            "<b>Waterway Inspector {0}</b><br>EKF POS refinement, orthophoto mosaics and "
            "multi-band difference change detection for low-overlap UAV river surveys.").format(__version__))

    def shortcuts(self) -> None:
        QMessageBox.information(self.parent(), self.view.app_name, self.tr(
            "Ctrl+N new inspection · F5 refine POS · F6 build DOMs · F7 detect changes · F9 run all · Esc cancel<br>"
            "Ctrl+O open · Ctrl+S save · Ctrl+P PDF report · Ctrl+E export changes<br>"
            "Swipe view: drag the divider, ← / → nudge it (Shift: ten times further)"))
