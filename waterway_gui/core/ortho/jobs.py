"""The entry of the GDAL child processes (:mod:`.overviews`): the jobs a child can be asked for.

Run as ``python -m waterway_gui.core.ortho.jobs JOB ARG...``, or in a frozen executable as
``EXE CHILD_FLAG JOB ARG...`` (its entry points call :func:`run_child_if_requested` first).
"""

from __future__ import annotations

import os
import sys
from collections.abc import Callable

from ..compute import die_with_parent_from_env
from .cog import convert_here_argv
from .overviews import CHILD_FLAG, NICE_ENV, overviews_job

# The jobs a child can be asked for (the first argument after the module or the flag).
JOBS: dict[str, Callable[[list[str]], None]] = {"overviews": overviews_job, "cog": convert_here_argv}


def run_job(argv: list[str]) -> None:
    """Do the job ``argv[0]`` with arguments ``argv[1:]`` in this process."""
    if not argv or argv[0] not in JOBS:
        raise SystemExit(f"unknown job {argv[:1]} (one of: {', '.join(JOBS)})")
    die_with_parent_from_env()
    nice = os.environ.pop(NICE_ENV, "")
    if nice.isdigit() and hasattr(os, "nice"):
        os.nice(int(nice))
    JOBS[argv[0]](argv[1:])


def run_child_if_requested(argv: list[str]) -> bool:
    """In a frozen executable: if started as a GDAL child (``CHILD_FLAG JOB ARG...``), do that
    job and return True."""
    if len(argv) > 2 and argv[1] == CHILD_FLAG:
        run_job(argv[2:])
        return True
    return False


if __name__ == "__main__":
    run_job(sys.argv[1:])
