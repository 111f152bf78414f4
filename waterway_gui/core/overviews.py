"""Internal overviews of a GeoTIFF, built in a child process.

GDAL's overview builder holds Python's interpreter lock for its whole run (rasterio does not
release it), which would freeze a GUI for as long; a child process keeps the caller responsive.
Run as ``python -m waterway_gui.core.overviews PATH LEVEL...``; a frozen build (PyInstaller)
has no ``-m``, so its executables start the child with ``CHILD_FLAG`` instead (see
``run_child_if_requested``, called first thing by the frozen entry points).
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import rasterio
from rasterio.enums import Resampling

from .errors import MosaicError

CHILD_FLAG = "--waterway-build-overviews"


def build_here(path: str | Path, levels: list[int]) -> None:
    """Build average-resampled internal overviews in this process."""
    with rasterio.Env(GDAL_TIFF_INTERNAL_MASK=True, GDAL_CACHEMAX=256):
        with rasterio.open(path, "r+") as ds:
            ds.build_overviews(levels, Resampling.average)
            ds.update_tags(ns="rio_overview", resampling="average")


def build(path: str | Path, levels: list[int], check=None) -> None:
    """Build overviews in a child process; ``check`` (a cancellation check) is polled meanwhile."""
    if not levels:
        return
    if getattr(sys, "frozen", False):
        cmd = [sys.executable, CHILD_FLAG, str(path)]
    else:
        cmd = [sys.executable, "-m", "waterway_gui.core.overviews", str(path)]
    proc = subprocess.Popen(cmd + [str(v) for v in levels], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    while True:
        try:
            _, err = proc.communicate(timeout=0.2)
            break
        except subprocess.TimeoutExpired:
            if check is not None:
                try:
                    check()
                except BaseException:
                    proc.kill()
                    proc.wait()
                    raise
    if proc.returncode != 0:
        raise MosaicError(f"building overviews failed ({err.strip().splitlines()[-1] if err.strip() else proc.returncode})", path)


def run_child_if_requested(argv: list[str]) -> bool:
    """In a frozen executable: if started as the overview child, do that job and return True."""
    if len(argv) > 2 and argv[1] == CHILD_FLAG:
        build_here(argv[2], [int(v) for v in argv[3:]])
        return True
    return False


if __name__ == "__main__":
    build_here(sys.argv[1], [int(v) for v in sys.argv[2:]])
