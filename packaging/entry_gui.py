"""Frozen entry point of ``waterway-gui`` (PyInstaller runs this file, not the console script)."""

import multiprocessing
import sys

from waterway_gui.core.ortho.jobs import run_child_if_requested

if __name__ == "__main__":
    # The worker processes of waterway_gui.core.compute are spawned from this executable.
    multiprocessing.freeze_support()
    if run_child_if_requested(sys.argv):
        sys.exit(0)
    from waterway_gui.gui.app import main

    sys.exit(main())
