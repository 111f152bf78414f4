"""Entry point of ``waterway-gui``: the desktop application is an optional part of the package
(``pip install 'waterway-gui[gui]'``), so that the command-line core installs on a server
without Qt; without Qt this says so in one line instead of a traceback."""

from __future__ import annotations

import sys


def main() -> int:
    """Start the desktop application, or explain how to install it."""
    try:
        import pyqtgraph  # noqa: F401
        import PySide6  # noqa: F401
    except ImportError as exc:
        print(f"waterway-gui: the desktop application needs {exc.name}, which is not installed: "
              "pip install 'waterway-gui[gui]' (the command line, waterway-inspect, works without it)",
              file=sys.stderr)
        return 2
    from .gui.app import main as app_main

    return app_main()


if __name__ == "__main__":
    sys.exit(main())
