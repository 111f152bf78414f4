"""Where a raster's blocks go on their way to a Cloud-Optimized GeoTIFF: straight into its
layout (:class:`DirectCog`, lossless uint8 bands, each tile compressed once, here) or through a
scratch GeoTIFF that GDAL's COG driver copies (:class:`CogSink` picks); :class:`TileRows` hands
row blocks of any height to a :class:`DirectCog` as whole rows of tiles."""

from __future__ import annotations

import contextlib
import traceback
from dataclasses import replace
from pathlib import Path
from typing import BinaryIO

import numpy as np
import rasterio
from affine import Affine
from isal import isal_zlib
from rasterio.crs import CRS
from rasterio.windows import Window

from ...atomic import temp_file
from ...compute import cache_env
from ...errors import MosaicError
from ..cog import BLOCK, SCRATCH, CogSpec, apply_metadata, convert, overview_factors, scratch_path
from .layout import Check, Level, TiffLayout, ceil_div, template_tags
from .pyramid import Plane, ScratchOwner, halve, pick


def isal_level(level: int) -> int:
    """ISA-L's level (1..3) for a DEFLATE level 1..9: 1 and 2 as they are, 3 for the rest."""
    return min(int(level), 3)


def writes_direct(spec: CogSpec, dtype, count: int) -> bool:
    """Whether a raster of ``count`` bands of ``dtype`` with ``spec`` is written by
    :class:`DirectCog` (lossless RGB bytes, averaged overviews, predictor, no statistics); the
    rest go through a scratch GeoTIFF and GDAL's copy."""
    return (spec.compress == "deflate" and spec.resampling == "average" and spec.predictor
            and not spec.statistics and not spec.colormap and np.dtype(dtype) == np.uint8 and count == 3)


class DirectCog(ScratchOwner):
    """A lossless DEFLATE COG of ``count`` uint8 bands, given in blocks of whole 512 px tiles
    (any order; the row-major order keeps the least in memory) and laid out by :meth:`finish`.
    Without ``nodata``: an image with an internal mask and averaged overviews (a DOM). With
    ``nodata``: one band of classes (a change mask, colour classes; ``spec``'s colour table,
    overviews by nearest resampling as GDAL's driver picks them), no mask. ``spec``'s predictor
    says whether tiles are predicted (horizontal differencing). Scratch files live beside
    ``path`` and go with :meth:`close`; ``path`` appears only when complete."""

    def __init__(self, path: str | Path, width: int, height: int, count: int, crs: CRS | str, transform: Affine,
                 spec: CogSpec, bigtiff: bool | None = None, nodata: int | None = None) -> None:
        if spec.compress != "deflate":
            raise MosaicError(f"the direct COG writer writes DEFLATE, not {spec.compress}")
        if count not in (1, 3) or (nodata is not None and count != 1):
            raise MosaicError(f"the direct COG writer writes 3 bands, or 1 with or without nodata, not {count}")
        if (nodata is None) != (spec.resampling == "average"):
            raise MosaicError("the direct COG writer averages a masked image and picks the classes of a nodata band")
        self.path = Path(path)
        self.width, self.height, self.count = int(width), int(height), int(count)
        self.bigtiff = bigtiff
        self.level_isal = isal_level(spec.level)
        self.masked, self.predict, self.palette = nodata is None, spec.predictor, bool(spec.colormap)
        self._reduce = halve if self.masked else pick
        self.levels = [Level(self.width, self.height)] + [
            Level(ceil_div(self.width, f), ceil_div(self.height, f))
            for f in overview_factors(self.width, self.height, spec.overview_count)]
        self.layout = TiffLayout(self.levels, self.count, template_tags(count, crs, transform, spec, nodata),
                                 self.masked, self.predict, self.palette)
        self._pending: dict[tuple[int, int], tuple[bytes, bytes]] = {}
        self._next_row = 0
        self._planes: dict[int, Plane] = {}
        self._stack = contextlib.ExitStack()
        try:
            self._spill_path = self._stack.enter_context(temp_file(self.path, ".tiles"))
            self._spill = self._stack.enter_context(open(self._spill_path, "wb"))
            if len(self.levels) > 1:
                self._plane(1)
        except BaseException:
            self._stack.close()
            raise

    def _plane(self, k: int) -> Plane:
        """Overview level ``k``'s scratch plane, made on first use."""
        if k not in self._planes:
            lev = self.levels[k]
            path = self._stack.enter_context(temp_file(self.path, f".ovr{k}"))
            self._planes[k] = Plane(path, lev.height, lev.width, self.count)
            self._stack.callback(self._planes[k].close)
        return self._planes[k]

    def _drop_plane(self, k: int) -> None:
        """Level ``k``'s plane is encoded and its next level made: its file goes now."""
        plane = self._planes.pop(k, None)
        if plane is not None:
            plane.close()
            plane.path.unlink(missing_ok=True)

    def close(self) -> None:
        """Remove the scratch files (the COG, once finished, stays)."""
        super().close()
        self._planes.clear()

    # -- blocks --------------------------------------------------------------------------------
    def write(self, rgb: np.ndarray, valid: np.ndarray, col_off: int, row_off: int) -> None:
        """Add the block ``rgb`` (rows x columns x bands, uint8) with its ``valid`` pixels (None
        for a nodata band) at (``col_off``, ``row_off``), both multiples of 512; its size is
        whole tiles except at the raster's right and bottom edges, and each tile is given once."""
        if np.asarray(rgb).dtype != np.uint8:
            raise MosaicError(f"the direct COG writer writes bytes, not {np.asarray(rgb).dtype}", self.path)
        rgb = np.ascontiguousarray(rgb)
        valid = np.asarray(valid, np.bool_) if valid is not None else np.ones(rgb.shape[:2], np.bool_)
        h, w = valid.shape
        if col_off % BLOCK or row_off % BLOCK or rgb.shape != (h, w, self.count) \
                or col_off + w > self.width or row_off + h > self.height:
            raise MosaicError(f"a block at ({col_off}, {row_off}) of {rgb.shape} is not on the COG's tiles", self.path)
        if (w % BLOCK and col_off + w != self.width) or (h % BLOCK and row_off + h != self.height):
            raise MosaicError(f"a block at ({col_off}, {row_off}) of {w} x {h} px does not end on a tile", self.path)
        keys = [((row_off + y) // BLOCK, (col_off + x) // BLOCK) for y in range(0, h, BLOCK) for x in range(0, w, BLOCK)]
        if any(ty < self._next_row or (ty, tx) in self._pending for ty, tx in keys):
            raise MosaicError(f"a block at ({col_off}, {row_off}) repeats tiles already given", self.path)
        for ty, tx in keys:
            y, x = ty * BLOCK - row_off, tx * BLOCK - col_off
            self._pending[(ty, tx)] = (self._encode(rgb[y:y + BLOCK, x:x + BLOCK]),
                                       self._encode_mask(valid[y:y + BLOCK, x:x + BLOCK]))
        if len(self.levels) > 1:
            small, small_valid = self._reduce(rgb, valid)
            self._plane(1).write(small, small_valid, row_off // 2, col_off // 2)
        self._flush_rows()

    def _encode(self, tile: np.ndarray) -> bytes:
        """One image tile padded to 512 x 512, predicted (when the spec says) and compressed."""
        th, tw = tile.shape[:2]
        d = np.zeros((BLOCK, BLOCK, self.count), np.uint8)
        if self.predict:
            d[:th, 0] = tile[:, 0]
            np.subtract(tile[:, 1:], tile[:, :-1], out=d[:th, 1:tw])
        else:
            d[:th, :tw] = tile
        return isal_zlib.compress(d.data, self.level_isal)

    def _encode_mask(self, valid: np.ndarray) -> bytes | None:
        """One mask tile: 1 bit a pixel, rows of 64 bytes, most significant bit first (None
        without a mask)."""
        if not self.masked:
            return None
        m = np.zeros((BLOCK, BLOCK), np.bool_)
        m[:valid.shape[0], :valid.shape[1]] = valid
        return isal_zlib.compress(np.packbits(m, axis=1).data, self.level_isal)

    def _flush_rows(self) -> None:
        """Write every complete row of tiles that follows the last one written."""
        main = self.levels[0]
        while self._next_row < main.tiles_y and all(
                (self._next_row, tx) in self._pending for tx in range(main.tiles_x)):
            for tx in range(main.tiles_x):
                img, msk = self._pending.pop((self._next_row, tx))
                main.put(self._spill, self._next_row * main.tiles_x + tx, img, msk)
            self._next_row += 1

    # -- the file ------------------------------------------------------------------------------
    def finish(self, check: Check = None) -> Path:
        """Make the overviews, lay the COG out and rename it into place (``check``, a
        cancellation check, is polled between tile rows and copied chunks); the scratch files
        then go, whatever happens."""
        try:
            main = self.levels[0]
            if self._next_row != main.tiles_y or self._pending:
                raise MosaicError(f"the COG has {self._next_row} of {main.tiles_y} rows of tiles", self.path)
            self._spill.close()
            with temp_file(self.path, ".ovrtiles") as ovr_path:
                with open(ovr_path, "wb") as ovr:
                    segments = self._overviews(ovr, check)
                self.layout.assemble(self.path, self._spill_path, ovr_path, segments, self.bigtiff, check)
        except BaseException as exc:
            # Nothing of this call may keep a scratch file open while it is removed.
            traceback.clear_frames(exc.__traceback__)
            raise
        finally:
            self.close()
        return self.path

    def _overviews(self, out: BinaryIO, check: Check) -> list[tuple[int, int]]:
        """Encode every overview level into ``out``, making the next from it on the way (each
        plane removed once done); each level's (start, end) there."""
        segments = []
        for k in range(1, len(self.levels)):
            lev, plane = self.levels[k], self._plane(k)
            nxt = self._plane(k + 1) if k + 1 < len(self.levels) else None
            start = out.tell()
            for ty in range(lev.tiles_y):
                if check is not None:
                    check()
                band, band_valid = plane.rows(ty * BLOCK, min((ty + 1) * BLOCK, lev.height))
                for tx in range(lev.tiles_x):
                    cols = slice(tx * BLOCK, (tx + 1) * BLOCK)
                    lev.put(out, ty * lev.tiles_x + tx, self._encode(band[:, cols]),
                            self._encode_mask(band_valid[:, cols]), base=start)
                if nxt is not None:
                    small, small_valid = self._reduce(band, band_valid)
                    nxt.write(small, small_valid, ty * BLOCK // 2, 0)
            segments.append((start, out.tell()))
            self._drop_plane(k)
        return segments


class CogSink:
    """Where an image raster's blocks go (a DOM, the co-registered after DOM). Lossless RGB
    bytes (:func:`writes_direct`): straight into its COG (:class:`DirectCog`, each tile
    compressed once, here). JPEG or other samples: a tiled scratch GeoTIFF (Zstandard when
    ``compressed``) that GDAL's COG driver copies. ``finish`` makes the COG at ``out_path``;
    leaving the context removes every scratch file."""

    def __init__(self, out_path: str | Path, width: int, height: int, count: int, dtype: str, crs: CRS | str,
                 transform: Affine, spec: CogSpec, compressed: bool = True) -> None:
        self.out_path, self.spec = Path(out_path), spec
        self._files = contextlib.ExitStack()    # the scratch file or the direct writer
        self._open = contextlib.ExitStack()     # the scratch GeoTIFF open for writing, its Env
        self._direct: DirectCog | None = None
        self._dst = None
        try:
            if writes_direct(spec, dtype, count):
                self._direct = self._files.enter_context(DirectCog(out_path, width, height, count, crs, transform, spec))
                return
            self._tmp = self._files.enter_context(scratch_path(self.out_path))
            profile = dict(driver="GTiff", width=width, height=height, count=count, dtype=dtype, crs=crs,
                           transform=transform, tiled=True, blockxsize=BLOCK, blockysize=BLOCK, BIGTIFF="IF_SAFER",
                           **(SCRATCH if compressed else {}), **({"photometric": "RGB"} if count == 3 else {}))
            self._open.enter_context(rasterio.Env(GDAL_TIFF_INTERNAL_MASK=True, **cache_env()))
            self._dst = self._open.enter_context(rasterio.open(self._tmp, "w", **profile))
            apply_metadata(self._dst, spec)
        except BaseException:
            self._open.close()
            self._files.close()
            raise

    def __enter__(self) -> CogSink:
        return self

    def __exit__(self, *exc) -> None:
        try:
            self.close_blocks()
        finally:
            self._files.close()

    def write(self, rgb: np.ndarray, covered: np.ndarray, col_off: int, row_off: int) -> None:
        """One block (rows x columns x bands) and where it is valid."""
        if self._direct is not None:
            self._direct.write(rgb, covered, col_off, row_off)
            return
        win = Window(col_off, row_off, covered.shape[1], covered.shape[0])
        self._dst.write(np.moveaxis(rgb, 2, 0), window=win)
        self._dst.write_mask((covered * 255).astype(np.uint8), window=win)

    def close_blocks(self) -> None:
        """No more blocks: the scratch GeoTIFF is closed (the direct COG needs nothing)."""
        self._dst = None
        self._open.close()

    def finish(self, check: Check, background: bool) -> None:
        """Make the COG at ``out_path``: the direct COG's overviews and layout (here, where
        this is called), or GDAL's copy of the scratch (in a child process, at a low priority
        when ``background``)."""
        if self._direct is not None:
            self._direct.finish(check)
        else:
            self.close_blocks()
            convert(self._tmp, self.out_path, replace(self.spec, tags={}, descriptions=()), check=check,
                    background=background, scratch=True)


class TileRows:
    """Whole-width row blocks of any height, given top to bottom, handed to a :class:`DirectCog`
    as rows of whole tiles (at most one row of tiles held back)."""

    def __init__(self, cog_: DirectCog) -> None:
        self.cog = cog_
        self._parts: list[tuple[np.ndarray, np.ndarray | None]] = []
        self._held = 0
        self._row = 0

    def add(self, rows: np.ndarray, valid: np.ndarray | None = None) -> None:
        """The next ``rows`` (rows x width x bands, or rows x width for one band); ``valid``
        only for a masked image."""
        rows = rows[..., None] if rows.ndim == 2 else rows
        self._parts.append((rows, valid))
        self._held += rows.shape[0]
        if self._held >= BLOCK:
            self._write((self._held // BLOCK) * BLOCK)

    def _write(self, n: int) -> None:
        data = np.concatenate([p for p, _ in self._parts])
        valid = None if self._parts[0][1] is None else np.concatenate([v for _, v in self._parts])
        self.cog.write(data[:n], None if valid is None else valid[:n], 0, self._row)
        self._row += n
        self._held -= n
        self._parts = [(data[n:], None if valid is None else valid[n:])] if self._held else []

    def finish(self, check: Check = None) -> Path:
        """The last rows, then the COG (:meth:`DirectCog.finish`)."""
        if self._held:
            self._write(self._held)
        return self.cog.finish(check)


def write_cog(path: str | Path, rgb: np.ndarray, valid: np.ndarray, crs: CRS | str, transform: Affine, spec: CogSpec,
              bigtiff: bool | None = None) -> Path:
    """Write a whole in-memory raster (rows x columns x bands) as a direct COG (tests, small
    rasters)."""
    h, w, c = rgb.shape
    with DirectCog(path, w, h, c, crs, transform, spec, bigtiff=bigtiff) as cog_:
        cog_.write(rgb, valid, 0, 0)
        return cog_.finish()

