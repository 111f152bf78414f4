"""``waterway-gui``: start the desktop application."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from .. import __version__

ICON = Path(__file__).resolve().parents[1] / "resources" / "icons" / "waterway-inspector.svg"


def demo_dir() -> Path:
    """Where the demo project lives (created once)."""
    base = os.environ.get("WATERWAY_DEMO_DIR")
    if base:
        return Path(base)
    return Path(os.environ.get("XDG_DATA_HOME", Path.home() / ".local" / "share")) / "waterway-inspector" / "demo"


def ensure_demo(progress, folder: Path) -> Path:
    """Simulate the demo pair and run the pipeline once; return the project file."""
    from dataclasses import replace

    from ..core.pipeline import run_pipeline
    from ..core.project import Project
    from ..core.runfolder import RunFolder
    from ..core.sim.simulate import SimConfig, simulate

    proj = folder / "demo.wwi"
    if proj.exists() and RunFolder(folder / "run").run_json.exists():
        return proj
    if not (folder / "survey" / "truth" / "scene.json").exists():
        simulate(folder / "survey", SimConfig(), progress.for_step("simulate"))
    project = Project(name="Demo reach (simulated)", before="survey/before", after="survey/after", run_dir="run",
                      path=str(proj))
    cfg, sources = project.run_config()
    run_pipeline(replace(cfg, title="Jiayu reach, Yangtze (simulated demo)"), progress, sources=sources)
    project.save(proj)
    return proj


def window_size(text: str) -> tuple[int, int]:
    """argparse type: ``WIDTHxHEIGHT`` in pixels, each from 200 to 16384."""
    parts = text.lower().split("x")
    try:
        w, h = (int(v) for v in parts)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must look like 1366x768, not {text!r}") from None
    if not (200 <= w <= 16384 and 200 <= h <= 16384):
        raise argparse.ArgumentTypeError(f"width and height must be 200..16384 pixels, not {text!r}")
    return w, h


def _excepthook(kind, exc, tb) -> None:
    """An exception no handler caught (e.g. in a Qt slot): one line, the traceback in a log."""
    from ..cli_args import write_crash_log
    from ..cli_output import say

    if issubclass(kind, KeyboardInterrupt):
        say("interrupted")
        return
    log = write_crash_log(exc.with_traceback(tb))
    say(f"error: internal error, please report it: {kind.__name__}: {exc}; "
         + (f"traceback in {log}" if log else "no log could be written"))


def _check_arguments(args: argparse.Namespace) -> None:
    """The path to open exists and the screenshot can be written (before any window opens)."""
    from ..cli_args import check_output_file
    from ..core.errors import InputError

    if args.path and not Path(args.path).exists():
        raise InputError("no such project file or run folder", args.path)
    if args.screenshot:
        check_output_file(args.screenshot)


def main(argv: list[str] | None = None) -> int:
    """Entry point of the GUI."""
    from ..cli_args import OneLineParser
    from ..cli_output import say
    from ..core.compute import bound_gdal_cache
    from ..core.errors import WaterwayError
    from ..core.memory import bound_heap

    bound_heap()
    bound_gdal_cache()
    p = OneLineParser(prog="waterway-gui", description="Waterway Inspector desktop application")
    p.add_argument("path", nargs="?", help="project file (.wwi) or run folder to open")
    p.add_argument("--demo", action="store_true", help="create (once) and open the demo project")
    p.add_argument("--screenshot", help="save a PNG of the window after loading, then exit")
    p.add_argument("--size", type=window_size, default="1600x960", help="window size, e.g. 1366x768")
    p.add_argument("--mode", choices=["before", "swipe", "after", "difference"],
                   help="change view to show after loading")
    p.add_argument("--lang", help="interface language, e.g. zh_CN (default: setting or system locale)")
    p.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    try:
        args = p.parse_args(argv)
        _check_arguments(args)
    except SystemExit as exc:
        return 0 if exc.code is None else int(exc.code)
    except WaterwayError as exc:
        say(f"error: {exc.one_line()}")
        return exc.exit_code
    sys.excepthook = _excepthook

    from PySide6.QtCore import QTimer
    from PySide6.QtGui import QIcon
    from PySide6.QtWidgets import QApplication

    from .i18n import install_translator
    from .main_window import MainWindow

    # Workers run Python too: hand the interpreter back to the GUI thread often.
    sys.setswitchinterval(0.002)
    app = QApplication.instance() or QApplication(sys.argv[:1])
    app.setApplicationName("Waterway Inspector")
    app.setDesktopFileName("waterway-inspector")
    app.setWindowIcon(QIcon(str(ICON)))
    install_translator(app, args.lang)
    settings = None
    if args.screenshot:
        # A screenshot shows the default layout, not whatever the user last arranged.
        import tempfile

        from PySide6.QtCore import QSettings

        settings = QSettings(str(Path(tempfile.mkdtemp()) / "screenshot.ini"), QSettings.IniFormat)
    win = MainWindow(settings)
    win.resize(*args.size)
    win.show()

    def shoot() -> None:
        if args.screenshot:
            QTimer.singleShot(400, lambda: (win.grab().save(args.screenshot), app.quit()))

    if args.mode:
        win.run_loaded.connect(lambda: win.change.set_mode(args.mode))
    if args.screenshot:
        win.run_loaded.connect(shoot)
        win.task_done.connect(lambda name, ok: None if ok else shoot())
    if args.demo:
        folder = demo_dir()
        win.tasks.start("demo", lambda progress: ensure_demo(progress, folder), win.files.open_path)
    elif args.path:
        if not win.files.open_path(args.path):
            shoot()
    elif args.screenshot:
        shoot()
    code = app.exec()
    # In batch use an error shown in the window is the run's outcome too.
    return code or (2 if args.screenshot and win.errors_shown else 0)


if __name__ == "__main__":
    sys.exit(main())
