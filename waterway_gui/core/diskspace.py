"""Free disk space, checked before the steps that write the most: a DOM step or a detection on
a 20 MP reach writes several gigabytes of scratch rasters and COGs, and one that finds the disk
full only at its end has spent up to half an hour for nothing (and then fails in GDAL's words).

The estimates are the peak a step adds to its folder, per pixel of its grid, measured by
sampling the folder's size during the steps on the 5 MP benchmark pair (2 x 128 Mpx; for the DOM
also at 201 Mpx, where the scratch is compressed) and rounded down: a step is refused only when
it clearly cannot fit, never for a pessimistic guess (one within the rounding may still meet a
full disk, as it would without the check).
"""

from __future__ import annotations

import shutil
from collections.abc import Iterable
from pathlib import Path

from .errors import EnvironmentProblem

# Peak bytes a DOM adds to its folder per pixel of its grid while it is written. "direct" (a
# lossless DOM, :mod:`.ortho.cogwriter`): its compressed tiles, its overview planes (4 B a pixel
# of the first level, each removed once encoded), then the COG beside the tiles. Measured with
# bench/disk_peak.py: a pair of DOMs 2.24 B/px a DOM at 128 Mpx, 2.04 at 201 Mpx (a DOM alone,
# the first one's COG subtracted, 2.96 and 2.70). "raw" and "zstd" (a JPEG DOM: its plain tiled
# scratch, uncompressed up to 170 Mpx, with uncompressed overviews, then GDAL's COG beside it),
# measured before the direct writer: a pair 4.5-5.1 B/px a DOM at 128 Mpx, 3.5 at 201 Mpx.
DOM_PEAK_BYTES_PER_PX = {"direct": 2.0, "raw": 4.5, "zstd": 3.3}
# Peak bytes of a detection per pixel of the before DOM's grid: the co-registered after DOM's
# tiles and overview planes, D (4 B) and the state bits (1 B) as raw scratch rasters, D's
# overviews, then their COGs, the mask and the classes. Measured: 9.69 B/px at 128 Mpx (final
# outputs 3.24; 9.63 in a second run); 6.45 when D and the state were Zstandard scratch GeoTIFFs, which cost the
# step's main thread 2.6 s to write at that size and every region pass about 1.3 s to read.
DETECT_PEAK_BYTES_PER_PX = 9.5
# Peak bytes of a re-threshold (the slider) per pixel, above the detection's outputs: the
# analysed pixels (1 B) and D's copy (4 B) as raw scratch rasters, the new mask and classes
# beside the old ones. Measured: 6.14 B/px at 128 Mpx.
RETHRESHOLD_PEAK_BYTES_PER_PX = 6.0


def _existing(folder: Path) -> Path:
    """``folder`` or its nearest existing parent (the output folder may not exist yet)."""
    folder = Path(folder).absolute()
    while not folder.exists() and folder.parent != folder:
        folder = folder.parent
    return folder


def human_bytes(n: float) -> str:
    """``1.4 GB``, ``350 MB``, ``0.2 MB``: a size as a message says it."""
    if n >= 1e9:
        return f"{n / 1e9:.1f} GB"
    return f"{n / 1e6:.0f} MB" if n >= 1e7 else f"{n / 1e6:.1f} MB"


def require_free_space(folder: str | Path, need_bytes: float, what: str) -> None:
    """Raise :class:`EnvironmentProblem` naming ``folder`` when its file system has less than
    ``need_bytes`` free for ``what`` (e.g. "the before DOM (285 Mpx)")."""
    folder = Path(folder).absolute()
    free = shutil.disk_usage(_existing(folder)).free
    if free < need_bytes:
        raise EnvironmentProblem(
            f"not enough free disk space for {what}: it needs about {human_bytes(need_bytes)} while it is "
            f"written and {human_bytes(free)} is free; free some space or choose an output folder on "
            "another disk", folder)


def dom_peak_bytes(width: int, height: int, writing: str) -> float:
    """The peak bytes a DOM of ``width`` x ``height`` adds to its folder while it is written
    ``writing`` so ("direct", "raw" or "zstd": :func:`.ortho.mosaic.dom_writing`)."""
    return width * height * DOM_PEAK_BYTES_PER_PX[writing]


def detect_peak_bytes(width: int, height: int) -> float:
    """The peak bytes a detection on a ``width`` x ``height`` grid adds to its folder."""
    return width * height * DETECT_PEAK_BYTES_PER_PX


def rethreshold_peak_bytes(width: int, height: int) -> float:
    """The peak bytes a re-threshold of a detection on a ``width`` x ``height`` grid adds."""
    return width * height * RETHRESHOLD_PEAK_BYTES_PER_PX


def replacing_bytes(files: Iterable[tuple[float, float, Path]]) -> float:
    """The peak bytes that writing ``files`` one after another adds to their file system, each
    as (peak bytes while it is written, its final size, the path it replaces): each is written
    beside the file it replaces and renamed over it, so an old file frees its space only once
    its new one is in place, and what the earlier ones freed counts for the later ones."""
    peak = added = 0.0
    for while_written, final, path in files:
        old = path.stat().st_size if path.exists() else 0
        peak = max(peak, added + while_written)
        added += final - old
    return max(peak, added)


def raw_bytes(path: Path) -> float:
    """The uncompressed size of a raster's pixels (what a plain scratch copy of it takes)."""
    import numpy as np
    import rasterio

    with rasterio.open(path) as ds:
        return float(ds.width * ds.height * sum(np.dtype(t).itemsize for t in ds.dtypes))
