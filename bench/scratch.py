"""A bench's scratch folder: its outputs (DOMs of several GB at 20 MP) are removed when the
process exits, so that repeated benches do not fill the disk (they once filled it and a later
test run failed with ENOSPC). Set ``WATERWAY_BENCH_KEEP=1`` to keep the folder for inspection."""

from __future__ import annotations

import atexit
import os
import shutil
import tempfile
from pathlib import Path


def scratch_dir(parent: str | Path | None = None) -> Path:
    """A new empty folder under ``parent`` (the system's temp folder by default), removed at
    exit (also after an exception) unless ``WATERWAY_BENCH_KEEP`` is set; its path is printed
    when kept."""
    d = Path(tempfile.mkdtemp(prefix="waterway_bench_", dir=parent))
    if os.environ.get("WATERWAY_BENCH_KEEP"):
        print(f"bench outputs kept in {d}")
    else:
        atexit.register(shutil.rmtree, d, True)
    return d
