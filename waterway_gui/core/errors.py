"""Exception hierarchy of the core.

Every error carries the file it concerns (if any) and a short reason, so the CLI and the GUI can
show one clear line instead of a traceback.
"""

from __future__ import annotations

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
