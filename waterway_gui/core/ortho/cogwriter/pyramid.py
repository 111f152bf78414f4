"""The overview pyramid of a COG made as its blocks arrive: averaged from the valid pixels (a
DOM), picked by nearest (classes), or averaged around a nodata value (D), each level kept in a
scratch file beside the raster until it is encoded."""

from __future__ import annotations

import contextlib
from pathlib import Path
from typing import Self

import cv2
import numpy as np
import rasterio
from affine import Affine
from rasterio.crs import CRS
from rasterio.windows import Window

from ...atomic import temp_file
from ...errors import MosaicError
from ..cog import BLOCK
from .layout import Check, ceil_div


def _pad_even(a: np.ndarray, value: float | bool) -> np.ndarray:
    """``a`` padded with ``value`` to an even number of rows and columns."""
    h, w = a.shape[:2]
    if not (h % 2 or w % 2):
        return a
    return np.pad(a, ((0, h % 2), (0, w % 2)) + ((0, 0),) * (a.ndim - 2), constant_values=value)


def pick(data: np.ndarray, valid: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The next overview of a block of classes: every other pixel of every other row, from the
    first (what GDAL's COG driver picks with nearest resampling)."""
    return np.ascontiguousarray(data[0::2, 0::2]), np.ascontiguousarray(valid[0::2, 0::2])


def halve(rgb: np.ndarray, valid: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The next overview of a block: each 2 x 2 cell the rounded mean of its valid pixels,
    valid where any of them is (an odd last row or column is averaged alone). OpenCV's area
    resampling at exactly half is that rounded mean (checked bit for bit, 45x faster than
    numpy's); only the cells of the coverage's edge are averaged here."""
    h, w, c = rgb.shape
    h2, w2 = ceil_div(h, 2), ceil_div(w, 2)
    rgb, valid = _pad_even(rgb, 0), _pad_even(valid, False)
    out = cv2.resize(rgb, (w2, h2), interpolation=cv2.INTER_AREA).reshape(h2, w2, c)
    if valid.all():
        return out, np.ones((h2, w2), np.bool_)
    v = valid.view(np.uint8)
    n = v[0::2, 0::2] + v[1::2, 0::2] + v[0::2, 1::2] + v[1::2, 1::2]
    out[n == 0] = 0
    ys, xs = np.nonzero((n > 0) & (n < 4))
    if len(ys):
        s = np.zeros((len(ys), c), np.uint16)
        for dy in (0, 1):
            for dx in (0, 1):
                y, x = 2 * ys + dy, 2 * xs + dx
                s += rgb[y, x].astype(np.uint16) * v[y, x][:, None]
        k = n[ys, xs].astype(np.uint16)[:, None]
        out[ys, xs] = ((s + k // 2) // k).astype(np.uint8)
    return out, n > 0


def halve_nodata(d: np.ndarray, nodata: float) -> np.ndarray:
    """The next average overview of a one-band float block: each 2 x 2 cell the mean of its
    values other than ``nodata``, ``nodata`` where it has none."""
    h2, w2 = ceil_div(d.shape[0], 2), ceil_div(d.shape[1], 2)
    d = _pad_even(d, nodata)
    valid = d != nodata
    s = cv2.resize(np.where(valid, d, 0).astype(np.float32), (w2, h2), interpolation=cv2.INTER_AREA)
    n = cv2.resize(valid.astype(np.float32), (w2, h2), interpolation=cv2.INTER_AREA)
    out = np.full((h2, w2), nodata, np.float32)
    np.divide(s, n, out=out, where=n > 0)
    return out


class ScratchOwner:
    """What owns scratch files in ``_stack``: a context manager that removes them on exit."""

    _stack: contextlib.ExitStack

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        """Remove the scratch files (what was finished stays)."""
        self._stack.close()


class Plane:
    """One overview level's pixels and validity in a scratch file (the pixels, then the validity,
    row-major). Only the rows of the blocks being written are mapped, until a block of other rows
    comes: the written pages stay in the system's file cache, not in this process's resident
    memory (the whole file mapped, a 400 Mpx after DOM's first level held 400 MB of resident
    memory until it was encoded, which took a 20000 x 20000 detection past 2 GB). :meth:`close`
    drops the mapping (Windows refuses to delete a mapped file)."""

    def __init__(self, path: Path, height: int, width: int, count: int) -> None:
        self.path, self.height, self.width, self.count = path, height, width, count
        self._band: tuple[int, int, np.memmap, np.memmap] | None = None
        with open(path, "r+b") as f:
            f.truncate(height * width * (count + 1))

    def write(self, rgb: np.ndarray, valid: np.ndarray, row: int, col: int) -> None:
        """Pixels ``rgb`` and their ``valid`` flags at (``col``, ``row``)."""
        h, w = valid.shape
        if self._band is None or self._band[:2] != (row, h):
            self.close()
            self._band = (row, h, np.memmap(self.path, np.uint8, "r+", offset=row * self.width * self.count,
                                            shape=(h, self.width, self.count)),
                          np.memmap(self.path, np.bool_, "r+", shape=(h, self.width),
                                    offset=self.height * self.width * self.count + row * self.width))
        self._band[2][:, col:col + w] = rgb
        self._band[3][:, col:col + w] = valid

    def rows(self, r0: int, r1: int) -> tuple[np.ndarray, np.ndarray]:
        """Rows ``r0`` to ``r1`` (excluded): their pixels and validity, read back."""
        self.close()
        n = (r1 - r0) * self.width
        with open(self.path, "rb") as f:
            f.seek(r0 * self.width * self.count)
            rgb = np.fromfile(f, np.uint8, n * self.count).reshape(r1 - r0, self.width, self.count)
            f.seek(self.height * self.width * self.count + r0 * self.width)
            valid = np.fromfile(f, np.bool_, n).reshape(r1 - r0, self.width)
        return rgb, valid

    def close(self) -> None:
        """Drop the mapping of the rows last written (their pages are the file's)."""
        self._band = None


# The columns of the level below that :meth:`NodataOverviews.finish` halves at once (a multiple
# of BLOCK, so even): 4096 x 512 px of float32, 8 MB, with halve_nodata's temporaries about 40 MB.
FINISH_COLS = 8 * BLOCK


class NodataOverviews(ScratchOwner):
    """The average overviews of a one-band float raster with a ``nodata`` value (D), made from
    its windows as they arrive and the rest from the level below, into plain tiled GeoTIFFs
    beside ``beside`` that GDAL's COG copy takes as they are (:func:`.cog.convert`'s
    ``overview_files``): GDAL's own average pass over a 285 Mpx D took 9.5 CPU-s on one core, this
    one about a tenth. The files go with :meth:`close`."""

    def __init__(self, beside: str | Path, width: int, height: int, crs: CRS | str, transform: Affine,
                 nodata: float, factors: list[int]) -> None:
        self.nodata, self.factors = float(nodata), list(factors)
        self._stack = contextlib.ExitStack()
        self.paths: list[Path] = []
        self._profiles = []
        self._first = None
        try:
            for f in self.factors:
                self.paths.append(self._stack.enter_context(temp_file(beside, f".ovr{f}.tif")))
                self._profiles.append(dict(driver="GTiff", width=ceil_div(width, f), height=ceil_div(height, f),
                                           count=1, dtype="float32", nodata=self.nodata, crs=crs,
                                           transform=transform * Affine.scale(f), tiled=True,
                                           blockxsize=BLOCK, blockysize=BLOCK, BIGTIFF="IF_SAFER"))
            if self.factors:
                self._stack.callback(self._close_first)
                self._first = rasterio.open(self.paths[0], "w", **self._profiles[0])
        except BaseException:
            self._stack.close()
            raise

    def _close_first(self) -> None:
        if self._first is not None:
            self._first.close()
            self._first = None

    def add(self, d: np.ndarray, col_off: int, row_off: int) -> None:
        """One window of the raster at even offsets."""
        if self._first is None:
            return
        if col_off % 2 or row_off % 2:
            raise MosaicError(f"an overview window at odd offsets ({col_off}, {row_off})")
        small = halve_nodata(d, self.nodata)
        self._first.write(small, 1, window=Window(col_off // 2, row_off // 2, small.shape[1], small.shape[0]))

    def finish(self, check: Check = None) -> list[Path]:
        """The remaining levels from the first; the files, largest first. The level below is read
        a row of tiles at a time, in chunks of at most :data:`FINISH_COLS` columns (even
        offsets: each chunk halves the same 2 x 2 cells, the same pixels as the whole row),
        each through a dataset of its own, closed once read: GDAL's block cache then lets those
        blocks go (each is read once) instead of filling up to its size (the 5 MP bench pair's
        detect held 210 MB more here for 0.3 s, its workers still there), and what a chunk
        holds does not grow with the raster's width (a whole row of tiles of the 2 x 70 x 20 MP
        pair's first level, 24177 px, held 183-242 MB here with halve_nodata's temporaries)."""
        self._close_first()
        for k in range(1, len(self.factors)):
            height, width = self._profiles[k - 1]["height"], self._profiles[k - 1]["width"]
            with rasterio.open(self.paths[k], "w", **self._profiles[k]) as dst:
                for r in range(0, height, BLOCK):
                    for c in range(0, width, FINISH_COLS):
                        if check is not None:
                            check()
                        with rasterio.open(self.paths[k - 1]) as src:
                            band = src.read(1, window=Window(c, r, min(FINISH_COLS, width - c), min(BLOCK, height - r)))
                        small = halve_nodata(band, self.nodata)
                        del band
                        dst.write(small, 1, window=Window(c // 2, r // 2, small.shape[1], small.shape[0]))
        return list(self.paths)
