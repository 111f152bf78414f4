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
    from ..core.change import ChangeOptions
    from ..core.pipeline import RunConfig, run_pipeline
    from ..core.project import Project
    from ..core.simulate import SimConfig, simulate

    proj = folder / "demo.wwi"
    if proj.exists() and (folder / "run" / "run.json").exists():
        return proj
    if not (folder / "survey" / "truth" / "scene.json").exists():
        simulate(folder / "survey", SimConfig(), progress.for_step("simulate"))
    run_pipeline(RunConfig(before=str(folder / "survey" / "before"), after=str(folder / "survey" / "after"),
                           out=str(folder / "run"), change=ChangeOptions(),
                           title="Jiayu reach, Yangtze (simulated demo)"), progress)
    Project(name="Demo reach (simulated)", before="survey/before", after="survey/after", run_dir="run").save(proj)
    return proj


def main(argv: list[str] | None = None) -> int:
    """Entry point of the GUI."""
    p = argparse.ArgumentParser(prog="waterway-gui", description="Waterway Inspector desktop application")
    p.add_argument("path", nargs="?", help="project file (.wwi) or run folder to open")
    p.add_argument("--demo", action="store_true", help="create (once) and open the demo project")
    p.add_argument("--screenshot", help="save a PNG of the window after loading, then exit")
    p.add_argument("--size", default="1600x960", help="window size, e.g. 1366x768")
    p.add_argument("--mode", choices=["before", "swipe", "after", "difference"],
                   help="change view to show after loading")
    p.add_argument("--lang", help="interface language, e.g. zh_CN (default: setting or system locale)")
    p.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    args = p.parse_args(argv)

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
    w, h = (int(v) for v in args.size.lower().split("x"))
    win.resize(w, h)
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
        win.start("demo", lambda progress: ensure_demo(progress, folder), win.open_path)
    elif args.path:
        win.open_path(args.path)
    elif args.screenshot:
        shoot()
    return app.exec()


if __name__ == "__main__":
    sys.exit(main())
