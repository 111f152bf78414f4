"""GDAL jobs that hold Python's interpreter lock, run in a child process: internal overviews of a
GeoTIFF, and the Cloud-Optimized GeoTIFF copy (:mod:`.cog`), whose driver builds overviews too.

GDAL's overview builder holds the interpreter lock for its whole run (rasterio does not release
it), which would freeze a GUI for as long; a child process keeps the caller responsive and can be
killed on cancel. The child runs :mod:`.jobs` (``python -m waterway_gui.core.ortho.jobs JOB ARG...``);
a frozen build (PyInstaller) has no ``-m``, so its executables start the child with ``CHILD_FLAG``
instead (see ``jobs.run_child_if_requested``, called first thing by the frozen entry points).
"""

from __future__ import annotations

import os
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import rasterio
import rasterio.errors
from rasterio.enums import Resampling

from ..compute import cache_env, child_env
from ..errors import MosaicError

CHILD_FLAG = "--waterway-build-overviews"
NICE_ENV = "WATERWAY_CHILD_NICE"     # a background child lowers its own priority by this much
BACKGROUND_NICE = 10
# Below this size a job takes a few tens of milliseconds: done in this process, since starting
# a child interpreter (about half a second) would cost far more than the lock is held.
IN_PROCESS_MAX_PX = 4_000_000


def build_here(path: str | Path, levels: list[int]) -> None:
    """Build average-resampled internal overviews in this process."""
    with rasterio.Env(GDAL_TIFF_INTERNAL_MASK=True, **cache_env()):
        with rasterio.open(path, "r+") as ds:
            ds.build_overviews(levels, Resampling.average)
            ds.update_tags(ns="rio_overview", resampling="average")


def overviews_job(args: list[str]) -> None:
    """The child's side of :func:`build`: ``PATH LEVEL...``."""
    build_here(args[0], [int(v) for v in args[1:]])


def _pixels(path: str | Path) -> int | None:
    try:
        with rasterio.open(path) as ds:
            return ds.width * ds.height
    except (rasterio.errors.RasterioError, OSError):
        return None


def run_job_for(job: str, here: Callable[[list[str]], None], args: list[str], source: str | Path,
                path: str | Path, what: str, check=None, background: bool = False) -> None:
    """Run ``job`` on the raster ``source``: in this process (``here(args)``) when it is small,
    else in a child process (:func:`run_child`; ``background``: at a lower priority). A failure
    raises :class:`MosaicError` naming ``path``."""
    px = _pixels(source)
    if px is None or px > IN_PROCESS_MAX_PX:
        run_child(job, args, path, what, check, background)
        return
    if check is not None:
        check()
    try:
        here([str(a) for a in args])
    except (rasterio.errors.RasterioError, OSError, ValueError) as exc:
        raise MosaicError(f"{what} failed ({exc})", path) from exc
    if check is not None:
        check()


def run_child(job: str, args: list[str], path: str | Path, what: str, check=None, background: bool = False) -> None:
    """Run ``job`` in a child process; ``check`` (a cancellation check) is polled meanwhile and
    kills the child when it raises. A failure raises :class:`MosaicError` naming ``path``.
    ``background``: the child runs at a lower priority, so that the work it overlaps (the step's
    own, on the critical path) is not starved of the cores."""
    if getattr(sys, "frozen", False):
        cmd = [sys.executable, CHILD_FLAG, job]
    else:
        cmd = [sys.executable, "-m", "waterway_gui.core.ortho.jobs", job]
    # The child ends with this process however it ends (it asks for that first thing).
    kw: dict = {"env": child_env()}
    if background:
        if os.name == "nt":
            kw["creationflags"] = subprocess.BELOW_NORMAL_PRIORITY_CLASS
        else:
            kw["env"][NICE_ENV] = str(BACKGROUND_NICE)
    proc = subprocess.Popen(cmd + [str(a) for a in args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, **kw)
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
        last = err.strip().splitlines()[-1] if err.strip() else proc.returncode
        raise MosaicError(f"{what} failed ({last})", path)


def build(path: str | Path, levels: list[int], check=None) -> None:
    """Build overviews (in a child process unless the raster is small); ``check`` (a
    cancellation check) is polled meanwhile."""
    if levels:
        run_job_for("overviews", overviews_job, [str(path)] + [str(v) for v in levels], path, path, "building overviews", check)
