"""What the main window runs: the configuration of the next run (the project's, the output CRS,
the processing cluster, the Advanced settings) and the pipeline's steps in a worker (a mixin of
:class:`~.main_window.MainWindow`)."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from ..core.pipeline import RunConfig, run_config_for, run_pipeline
from ..core.runfolder import RunFolder
from ..core.survey.geodesy import OUTPUT_CRS_CHOICES, gk3_central_meridian
from .advanced import AdvancedSettings
from .rundata import load_run


class RunControls:
    """Process menu: the run's settings and its steps, then the run folder loaded."""

    def run_config(self) -> RunConfig:
        """The run the project asks for (a single flight when it has no after survey)."""
        if not self.project.before:
            raise ValueError(self.tr("Start a new inspection or add the before survey first (File menu)."))
        cfg = run_config_for(self.project)
        return replace(cfg, scheduler=self.scheduler())

    def scheduler(self) -> str | None:
        """The Dask scheduler the runs use (Process → Processing cluster), None: this computer."""
        return str(self.settings.value("scheduler") or "").strip() or None

    def choose_scheduler(self, _checked: bool = False, address: str | None = None) -> None:
        """Process → Processing cluster: a Dask scheduler address for the per-tile work of the
        next runs (stored with QSettings); empty runs it on this computer's cores."""
        if address is None:
            from PySide6.QtWidgets import QInputDialog

            address, ok = QInputDialog.getText(
                self, self.tr("Processing cluster"),
                self.tr("Dask scheduler address (tcp://host:8786); its workers must see the surveys and "
                        "the run folder under the same paths. Empty: this computer's cores."),
                text=self.scheduler() or "")
            if not ok:
                return
        self.settings.setValue("scheduler", address.strip())
        where = address.strip() or self.tr("this computer")
        self.log.log(self.tr("Processing on: {0}").format(where))

    def crs_choices(self) -> list[tuple[int | None, str]]:
        """Output CRS offered (the core's list): UTM (automatic), CGCS2000 geographic, the
        CGCS2000 3-degree GK zones, each with its label."""
        def label(code: int | None) -> str:
            if code is None:
                return self.tr("UTM zone of the survey (WGS 84, automatic)")
            if code == 4490:
                return self.tr("CGCS2000 geographic, EPSG:4490 (computed in its Gauss-Krüger zone)")
            return self.tr("EPSG:{0}, CGCS2000 3-degree Gauss-Krüger, central meridian {1}° E").format(
                code, gk3_central_meridian(code))

        return [(code, label(code)) for code in OUTPUT_CRS_CHOICES]

    def choose_crs(self, _checked: bool = False, code: int | None | str = "ask") -> None:
        """Choose the output CRS of the project (used by the next run of the pipeline)."""
        choices = self.crs_choices()
        if code == "ask":
            from PySide6.QtWidgets import QInputDialog

            labels = [t for _, t in choices]
            current = next((k for k, (c, _) in enumerate(choices) if c == self.project.get("crs_epsg")), 0)
            label, ok = QInputDialog.getItem(self, self.tr("Output CRS"),
                                             self.tr("DOMs, change rasters and polygons are written in:"),
                                             labels, current, False)
            if not ok:
                return
            code = choices[labels.index(label)][0]
        self.project.set("crs_epsg", code)
        self.dirty = True
        self.log.log(f"output CRS: {'UTM (automatic)' if code is None else f'EPSG:{code}'}; "
                     "rerun the pipeline to apply it")

    def advanced_settings(self, _checked: bool = False) -> AdvancedSettings:
        """Process → Advanced settings: every setting of the run (the configuration tree), stored
        in the project; returns the dialog (shown, not modal: tests drive it)."""
        dlg = AdvancedSettings(self.project, self)

        def done(result: int) -> None:
            if result and dlg.changed:
                self.dirty = True
                self.log.log(self.tr("advanced settings changed; rerun the pipeline to apply them"))

        dlg.finished.connect(done)
        dlg.show()
        self._advanced = dlg
        return dlg

    def run_steps(self, steps: tuple[str, ...]) -> None:
        """Run pipeline steps in the worker, then (re)load the run folder."""
        try:
            cfg = self.run_config()
        except ValueError as exc:
            self.error(str(exc))
            return
        if steps == ("detect",) and not cfg.after:
            self.error(self.tr("Change detection needs an after survey: add it (File menu), then run again."))
            return
        if steps == ("detect",):
            cfg.resume = False   # asked for again: detect even if nothing changed
        lang = self.exports.report_language()
        sources = self.project.run_config()[1]

        def work(progress):
            doc = run_pipeline(cfg, progress, steps, sources)
            report = RunFolder(cfg.out).report_pdf
            if lang != "en" and "report" in steps and report.exists():
                # The run writes its report in English; the interface's language replaces it.
                from ..core.deliver.report import build_report

                build_report(cfg.out, report, title=cfg.title, lang=lang)
            return doc

        self.tasks.start("run" if len(steps) > 1 else steps[0], work,
                         lambda _doc: self.load_run_folder(Path(cfg.out)))

    def load_run_folder(self, run_dir: Path) -> None:
        self.tasks.start("load", lambda progress: load_run(run_dir, self.display_size), self._show_run)


    # -- the change pane's detect options ------------------------------------------------------------
    def _weights(self, weights: tuple) -> None:
        self.project.set("change.weights", tuple(weights))
        self.dirty = True
        self.run_steps(("detect",))

    def _method(self, options: dict) -> None:
        """Detect again with the method, shadow and vegetation handling chosen in the pane."""
        for key, value in options.items():
            self.project.set(f"change.{key.removeprefix('change_')}", value)
        self.project.set("change.threshold", "auto")
        self.dirty = True
        self.run_steps(("detect",))
