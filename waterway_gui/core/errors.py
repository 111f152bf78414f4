"""Exception hierarchy of the core.

Every error carries the file it concerns (if any) and a short reason, so the CLI and the GUI can
show one clear line instead of a traceback.
"""

from __future__ import annotations

import contextlib
import errno
import re
from collections.abc import Iterable, Iterator
from pathlib import Path


class WaterwayWarning(UserWarning):
    """A recoverable problem in the input (e.g. an image without GPS that is skipped)."""


class WaterwayError(Exception):
    """Base class of all domain errors raised by the core.

    ``exit_code`` is what the CLI exits with: 2 for bad input, 3 for the environment.
    """

    exit_code = 2

    def __init__(self, reason: str, path: str | Path | None = None) -> None:
        self.reason = reason
        self.path = Path(path) if path is not None else None
        super().__init__(self.one_line())

    def one_line(self) -> str:
        """The message shown to the user: ``file: reason`` or just ``reason``."""
        return f"{self.path}: {self.reason}" if self.path is not None else self.reason


class InputError(WaterwayError):
    """An input or output path or a file's content is unusable (wrong kind, wrong shape)."""


class EnvironmentProblem(WaterwayError):
    """The machine, not the input, stops the work: permissions, a full disk, memory."""

    exit_code = 3


class SurveyError(WaterwayError):
    """An image folder or image cannot be read as a survey."""


class PosError(WaterwayError):
    """A POS table or the POS of an image is missing or malformed."""


class CameraError(WaterwayError):
    """Camera intrinsics cannot be determined or are invalid."""


class MosaicError(WaterwayError):
    """Orthorectification or mosaicking failed (no coverage, bad DEM, ...)."""


class RefinementError(WaterwayError):
    """POS refinement failed."""


class ChangeDetectionError(WaterwayError):
    """Two DOMs cannot be compared (no overlap, wrong CRS, bad weights, ...)."""


class Cancelled(Exception):
    """Raised inside a step when its cancellation token was set."""


GDAL_GENERIC = ("Read failed. See previous exception for details.",
                "Write failed. See previous exception for details.")


def gdal_reason(exc: BaseException) -> str:
    """The reason GDAL gave for a rasterio error: rasterio's own line ("Read failed. See
    previous exception for details.") names neither the file nor the cause, which GDAL's error
    chained to it holds."""
    seen = exc
    while str(seen) in GDAL_GENERIC and seen.__cause__ is not None:
        seen = seen.__cause__
    return str(seen).strip() or type(exc).__name__


# errno values that say the machine, not the input, stopped the work.
ENVIRONMENT_ERRNOS = {errno.EACCES, errno.EPERM, errno.ENOSPC, errno.EROFS, errno.EDQUOT, errno.ENOMEM,
                      errno.EMFILE, errno.ENFILE, errno.EIO, errno.EFBIG}
_FULL_DISK = ("No space left on device", "Disk quota exceeded", "Free disk space available is")


def named(exc: BaseException, output: str | Path | None, inputs: Iterable[str | Path | None] = ()) -> WaterwayError:
    """A GDAL or OS error that names no file as a :class:`WaterwayError` naming the one it
    concerns: the input whose name GDAL's reason holds, else ``output`` (what was being written).
    A full disk or a denied write is an :class:`EnvironmentProblem`, the rest an :class:`InputError`."""
    reason = gdal_reason(exc) if type(exc).__module__.startswith("rasterio") else (
        getattr(exc, "strerror", None) or str(exc) or type(exc).__name__)
    code = getattr(exc, "errno", None)
    environment = code in ENVIRONMENT_ERRNOS or any(t in reason for t in _FULL_DISK)
    path = next((Path(p) for p in inputs if p and _mentions(reason, Path(p).name)), None)
    cls = EnvironmentProblem if environment else InputError
    return cls(reason, output if environment or path is None else path)


def _mentions(text: str, name: str) -> bool:
    """Whether ``text`` names the file ``name`` as a whole (``before`` is not in ``before_dom.tif``)."""
    return bool(name) and re.search(rf"(?:^|[\s/\\'\"(]){re.escape(name)}(?:$|[\s,:;'\")])", text) is not None


@contextlib.contextmanager
def naming(output: str | Path | None, *inputs: str | Path | None) -> Iterator[None]:
    """Inside, an OS error without a file name, or a GDAL error (rasterio's "Read failed. See
    previous exception for details." names none), is raised as :func:`named` makes it."""
    try:
        yield
    except (WaterwayError, BrokenPipeError):   # a closed output pipe is no file's fault
        raise
    except OSError as exc:   # rasterio's I/O errors are OSErrors too
        if exc.filename and not type(exc).__module__.startswith("rasterio"):
            raise
        raise named(exc, output, inputs) from exc
    except Exception as exc:
        if not type(exc).__module__.startswith("rasterio"):
            raise
        raise named(exc, output, inputs) from exc
