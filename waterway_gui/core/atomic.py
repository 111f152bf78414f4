"""Atomic output: write to a temporary name beside the target, rename when complete."""

from __future__ import annotations

import contextlib
import os
import stat
import tempfile
from collections.abc import Iterator
from pathlib import Path


def current_umask() -> int:
    """The process umask, read without changing it where the system allows (Linux)."""
    with contextlib.suppress(OSError, ValueError):
        with open("/proc/self/status", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def _final_mode(target: Path) -> int:
    """The mode of the file being replaced, else what a plain ``open`` would create."""
    try:
        return stat.S_IMODE(target.stat().st_mode)
    except OSError:
        return 0o666 & ~current_umask()


@contextlib.contextmanager
def temp_file(beside: str | Path, suffix: str = ".partial") -> Iterator[Path]:
    """A temporary file in ``beside``'s folder, removed on exit with the sidecars GDAL may
    have written next to it."""
    beside = Path(beside)
    beside.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{beside.name}.", suffix=suffix, dir=beside.parent)
    os.close(fd)
    tmp_path = Path(tmp)
    try:
        yield tmp_path
    finally:
        for side in ("", ".aux.xml", ".ovr", ".msk"):
            with contextlib.suppress(FileNotFoundError):
                Path(str(tmp_path) + side).unlink()


@contextlib.contextmanager
def atomic_path(target: str | Path, suffix: str = ".partial") -> Iterator[Path]:
    """Yield a temporary path in the target's folder; rename it onto ``target`` on success.

    On any exception (including cancellation) the temporary file is removed and the previous
    ``target``, if any, is left untouched. The file gets the mode of the file it replaces, or the
    one the umask gives a new file (``mkstemp`` alone would leave every output at 0600).
    """
    target = Path(target)
    with temp_file(target, suffix) as tmp_path:
        yield tmp_path
        os.chmod(tmp_path, _final_mode(target))
        os.replace(tmp_path, target)


def write_text_atomic(target: str | Path, text: str) -> None:
    """Write a text file atomically (UTF-8)."""
    with atomic_path(target) as tmp:
        tmp.write_text(text, encoding="utf-8")
