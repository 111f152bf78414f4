"""A lossless Cloud-Optimized GeoTIFF written as its blocks arrive, compressed once: the DOMs,
the co-registered after DOM, and (one band of classes with nodata, no mask, overviews picked by
nearest) the change mask and colour classes.

GDAL's COG driver only copies: a DOM went to a scratch GeoTIFF, and the copy decoded it and
encoded every tile again, on about as much CPU as composing the DOM had taken. Here each 512 px
tile of a DOM is predicted (horizontal differencing) and DEFLATE-compressed once, with ISA-L (``isal``:
271 MB/s against Python's zlib's 57 MB/s and libdeflate's 170 MB/s at level 1 on DOM tiles;
its files 4 % smaller than zlib's, 4.6 % larger than GDAL's libdeflate level 1),
the overviews are averaged from the valid pixels as the blocks arrive, and the file is laid out
at the end exactly as GDAL's COG driver lays it out (IFDs first, the smallest overview's tiles
first, each tile with its size before it and its last 4 bytes repeated after it, each mask tile
right after its image tile), so GDAL reports ``LAYOUT=COG`` and its validator passes it. The
GeoTIFF keys and GDAL's metadata tags come from a one-pixel GeoTIFF that GDAL writes with the
same CRS, transform and metadata: this module never encodes a CRS itself.
"""

from __future__ import annotations

import contextlib
import struct
import traceback
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import BinaryIO, Self

import cv2
import numpy as np
import rasterio
from affine import Affine
from isal import isal_zlib
from rasterio.crs import CRS
from rasterio.io import MemoryFile
from rasterio.windows import Window

from ..atomic import atomic_path, temp_file
from ..compute import cache_env
from ..errors import MosaicError
from .cog import BLOCK, SCRATCH, CogSpec, apply_metadata, convert, overview_factors, scratch_path

# The ghost area GDAL's COG driver writes after the header (GDAL reads LAYOUT=COG from it),
# with an internal mask and without one.
_GHOST_BODY = ("LAYOUT=IFDS_BEFORE_DATA\nBLOCK_ORDER=ROW_MAJOR\nBLOCK_LEADER=SIZE_AS_UINT4\n"
               "BLOCK_TRAILER=LAST_4_BYTES_REPEATED\nKNOWN_INCOMPATIBLE_EDITION=NO\n"
               " MASK_INTERLEAVED_WITH_IMAGERY=YES\n")
_GHOST_BODY_UNMASKED = _GHOST_BODY.removesuffix("MASK_INTERLEAVED_WITH_IMAGERY=YES\n")
# Tags taken as they are from GDAL's one-pixel template: Software, DateTime, the colour table,
# the GeoTIFF keys and tie points, GDAL_METADATA and GDAL_NODATA; those every overview repeats.
_TEMPLATE_TAGS = (305, 306, 320, 33550, 33922, 34264, 34735, 34736, 34737, 42112, 42113)
_OVERVIEW_TAGS = (320, 42113)
_SIZES = {1: 1, 2: 1, 3: 2, 4: 4, 5: 8, 6: 1, 7: 1, 8: 2, 9: 4, 10: 8, 11: 4, 12: 8, 16: 8, 17: 8, 18: 8}
SHORT, LONG, LONG8 = 3, 4, 16
# A classic TIFF addresses 4 GiB; past this many bytes the file is a BigTIFF.
_CLASSIC_LIMIT = 2 ** 32 - 2 ** 20
Check = Callable[[], None] | None


def isal_level(level: int) -> int:
    """ISA-L's level (1..3) for a DEFLATE level 1..9: 1 and 2 as they are, 3 for the rest."""
    return min(int(level), 3)


def _ceil(n: int, d: int) -> int:
    return -(-n // d)


def writes_direct(spec: CogSpec, dtype, count: int) -> bool:
    """Whether a raster of ``count`` bands of ``dtype`` with ``spec`` is written by
    :class:`DirectCog` (lossless RGB bytes, averaged overviews, predictor, no statistics); the
    rest go through a scratch GeoTIFF and GDAL's copy."""
    return (spec.compress == "deflate" and spec.resampling == "average" and spec.predictor
            and not spec.statistics and not spec.colormap and np.dtype(dtype) == np.uint8 and count == 3)


@dataclass
class _Level:
    """One resolution of the raster: its size, tile grid and where each tile's bytes are."""

    width: int
    height: int
    offsets: np.ndarray = field(init=False)       # image tiles, relative to the level's segment
    counts: np.ndarray = field(init=False)
    mask_offsets: np.ndarray = field(init=False)
    mask_counts: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        n = self.tiles_x * self.tiles_y
        self.offsets, self.counts = np.zeros(n, np.int64), np.zeros(n, np.int64)
        self.mask_offsets, self.mask_counts = np.zeros(n, np.int64), np.zeros(n, np.int64)

    @property
    def tiles_x(self) -> int:
        return _ceil(self.width, BLOCK)

    @property
    def tiles_y(self) -> int:
        return _ceil(self.height, BLOCK)


def _template_tags(count: int, crs: CRS | str, transform: Affine, spec: CogSpec,
                   nodata: float | None) -> dict[int, tuple[int, int, bytes]]:
    """The tags GDAL itself writes for this CRS, transform and metadata, from a one-pixel
    uncompressed GeoTIFF (``(type, count, value bytes)`` per tag)."""
    with MemoryFile() as mem:
        with mem.open(driver="GTiff", width=1, height=1, count=count, dtype="uint8", crs=crs,
                      transform=transform, nodata=nodata, photometric="RGB" if count == 3 else None) as ds:
            apply_metadata(ds, spec)
        raw = mem.read()
    return {t: v for t, v in _read_first_ifd(raw).items() if t in _TEMPLATE_TAGS}


def _read_first_ifd(raw: bytes) -> dict[int, tuple[int, int, bytes]]:
    """The entries of a little-endian classic TIFF's first IFD, values resolved."""
    if raw[:4] != b"II*\x00":
        raise MosaicError("GDAL's template GeoTIFF is not a little-endian classic TIFF")
    off = struct.unpack_from("<I", raw, 4)[0]
    n = struct.unpack_from("<H", raw, off)[0]
    out = {}
    for i in range(n):
        tag, typ, cnt, val = struct.unpack_from("<HHI4s", raw, off + 2 + 12 * i)
        size = _SIZES.get(typ, 1) * cnt
        if size > 4:
            at = struct.unpack("<I", val)[0]
            val = raw[at:at + size]
        out[tag] = (typ, cnt, bytes(val[:size]))
    return out


def _pack(typ: int, values: list[int] | np.ndarray) -> tuple[int, int, bytes]:
    fmt = {SHORT: "H", LONG: "I", LONG8: "Q"}[typ]
    values = [int(v) for v in values]
    return typ, len(values), struct.pack(f"<{len(values)}{fmt}", *values)


def _pad_even(a: np.ndarray, value) -> np.ndarray:
    """``a`` padded with ``value`` to an even number of rows and columns."""
    h, w = a.shape[:2]
    if not (h % 2 or w % 2):
        return a
    return np.pad(a, ((0, h % 2), (0, w % 2)) + ((0, 0),) * (a.ndim - 2), constant_values=value)


def _pick(data: np.ndarray, valid: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The next overview of a block of classes: every other pixel of every other row, from the
    first (what GDAL's COG driver picks with nearest resampling)."""
    return np.ascontiguousarray(data[0::2, 0::2]), np.ascontiguousarray(valid[0::2, 0::2])


def _halve(rgb: np.ndarray, valid: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The next overview of a block: each 2 x 2 cell the rounded mean of its valid pixels,
    valid where any of them is (an odd last row or column is averaged alone). OpenCV's area
    resampling at exactly half is that rounded mean (checked bit for bit, 45x faster than
    numpy's); only the cells of the coverage's edge are averaged here."""
    h, w, c = rgb.shape
    h2, w2 = _ceil(h, 2), _ceil(w, 2)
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


class _ScratchOwner:
    """What owns scratch files in ``_stack``: a context manager that removes them on exit."""

    _stack: contextlib.ExitStack

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        """Remove the scratch files (what was finished stays)."""
        self._stack.close()


class _Plane:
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


class DirectCog(_ScratchOwner):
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
        self._reduce = _halve if self.masked else _pick
        self._tags = _template_tags(count, crs, transform, spec, nodata)
        self.levels = [_Level(self.width, self.height)] + [
            _Level(_ceil(self.width, f), _ceil(self.height, f))
            for f in overview_factors(self.width, self.height, spec.overview_count)]
        self._pending: dict[tuple[int, int], tuple[bytes, bytes]] = {}
        self._next_row = 0
        self._planes: dict[int, _Plane] = {}
        self._stack = contextlib.ExitStack()
        try:
            self._spill_path = self._stack.enter_context(temp_file(self.path, ".tiles"))
            self._spill = self._stack.enter_context(open(self._spill_path, "wb"))
            if len(self.levels) > 1:
                self._plane(1)
        except BaseException:
            self._stack.close()
            raise

    def _plane(self, k: int) -> _Plane:
        """Overview level ``k``'s scratch plane, made on first use."""
        if k not in self._planes:
            lev = self.levels[k]
            path = self._stack.enter_context(temp_file(self.path, f".ovr{k}"))
            self._planes[k] = _Plane(path, lev.height, lev.width, self.count)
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
                _put(self._spill, main, self._next_row * main.tiles_x + tx, img, msk)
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
                self._assemble(ovr_path, segments, check)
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
                    _put(out, lev, ty * lev.tiles_x + tx, self._encode(band[:, cols]),
                         self._encode_mask(band_valid[:, cols]), base=start)
                if nxt is not None:
                    small, small_valid = self._reduce(band, band_valid)
                    nxt.write(small, small_valid, ty * BLOCK // 2, 0)
            segments.append((start, out.tell()))
            self._drop_plane(k)
        return segments

    def _ifds(self, big: bool, data_start: int, seg_starts: list[int]) -> bytes:
        """The header, ghost area, IFDs and tile arrays, for the data starting at ``data_start``
        with level ``k``'s tiles at ``seg_starts[k]`` from there."""
        body = _GHOST_BODY if self.masked else _GHOST_BODY_UNMASKED
        ghost = f"GDAL_STRUCTURAL_METADATA_SIZE={len(body):06d} bytes\n{body}".encode("ascii")
        head = (b"II+\x00" + struct.pack("<HHQ", 8, 0, 0)) if big else (b"II*\x00" + struct.pack("<I", 0))
        buf = bytearray(head + ghost)
        if len(buf) % 2:
            buf += b"\x00"
        ifds = [(0, False)] + [(0, True)] * self.masked   # (level, mask)
        ifds += [(k, False) for k in range(1, len(self.levels))]
        ifds += [(k, True) for k in range(1, len(self.levels)) if self.masked]
        entry, nfmt, ofmt = (20, "<Q", "<Q") if big else (12, "<H", "<I")
        inline = 8 if big else 4
        arrays: list[tuple[int, bytes]] = []   # (where the offset goes in buf, array bytes)
        next_links: list[int] = []
        first_ifd = len(buf)
        for level, mask in ifds:
            lev = self.levels[level]
            tags = self._level_tags(level, mask)
            offs = (lev.mask_offsets if mask else lev.offsets) + data_start + seg_starts[level]
            counts = lev.mask_counts if mask else lev.counts
            arr_type = LONG8 if big else LONG
            tags[324] = _pack(arr_type, offs)
            tags[325] = _pack(arr_type, counts)
            ifd_at = len(buf)
            if next_links:
                struct.pack_into(ofmt, buf, next_links[-1], ifd_at)
            n = len(tags)
            body_len = struct.calcsize(nfmt) + n * entry + struct.calcsize(ofmt)
            values_at = ifd_at + body_len
            ifd = bytearray(struct.pack(nfmt, n))
            extra = bytearray()
            for tag in sorted(tags):
                typ, cnt, val = tags[tag]
                head_ = struct.pack("<HHQ" if big else "<HHI", tag, typ, cnt)
                if len(val) <= inline:
                    ifd += head_ + val.ljust(inline, b"\x00")
                elif tag in (324, 325):
                    arrays.append((ifd_at + len(ifd) + len(head_), val))
                    ifd += head_ + b"\x00" * inline
                else:
                    ifd += head_ + struct.pack(ofmt, values_at + len(extra))
                    extra += val
                    if len(extra) % 2:
                        extra += b"\x00"
            next_links.append(ifd_at + len(ifd))
            ifd += b"\x00" * struct.calcsize(ofmt)
            buf += ifd + extra
        for where, val in arrays:
            struct.pack_into(ofmt, buf, where, len(buf))
            buf += val
        struct.pack_into("<Q" if big else "<I", buf, 8 if big else 4, first_ifd)
        return bytes(buf)

    def _level_tags(self, level: int, mask: bool) -> dict[int, tuple[int, int, bytes]]:
        lev = self.levels[level]
        dim = SHORT if max(lev.width, lev.height) < 65536 else LONG
        bands = 1 if mask else self.count
        tags = {256: _pack(dim, [lev.width]), 257: _pack(dim, [lev.height]),
                258: _pack(SHORT, [1 if mask else 8] * bands), 259: _pack(SHORT, [8]),
                262: _pack(SHORT, [4 if mask else (2 if self.count == 3 else (3 if self.palette else 1))]),
                277: _pack(SHORT, [bands]), 284: _pack(SHORT, [1]),
                317: _pack(SHORT, [2 if self.predict and not mask else 1]), 322: _pack(SHORT, [BLOCK]),
                323: _pack(SHORT, [BLOCK]), 339: _pack(SHORT, [1] * bands)}
        subfile = (4 if mask else 0) | (1 if level else 0)
        if subfile:
            tags[254] = _pack(LONG, [subfile])
        if level == 0 and not mask:
            tags.update(self._tags)
        elif not mask:
            tags.update({t: v for t, v in self._tags.items() if t in _OVERVIEW_TAGS})
        return tags

    def _assemble(self, ovr_path: Path, segments: list[tuple[int, int]], check: Check) -> None:
        """Header and IFDs, then the overviews smallest first, then the full resolution."""
        main_bytes = self._spill_path.stat().st_size
        ovr_bytes = sum(b - a for a, b in segments)
        # Where each level's segment starts, counted from the start of the data.
        seg_starts = [0] * len(self.levels)
        at = 0
        for k in range(len(self.levels) - 1, 0, -1):
            seg_starts[k] = at
            at += segments[k - 1][1] - segments[k - 1][0]
        seg_starts[0] = at
        # A BigTIFF's header is the longer one: the file fits a classic TIFF when it does.
        fits_classic = len(self._ifds(True, 0, seg_starts)) + ovr_bytes + main_bytes <= _CLASSIC_LIMIT
        big = not fits_classic if self.bigtiff is None else self.bigtiff
        if not big and not fits_classic:
            raise MosaicError("the COG is too large for a classic TIFF (over 4 GiB)", self.path)
        header = len(self._ifds(big, 0, seg_starts))
        head = self._ifds(big, header, seg_starts)
        with atomic_path(self.path) as tmp:
            with open(tmp, "wb") as out, open(ovr_path, "rb") as ovr, open(self._spill_path, "rb") as main:
                out.write(head)
                for a, b in reversed(segments):
                    ovr.seek(a)
                    _copy(ovr, out, b - a, check)
                _copy(main, out, main_bytes, check)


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


def _put(out: BinaryIO, lev: _Level, k: int, img: bytes, msk: bytes | None, base: int = 0) -> None:
    """Append image tile ``k`` of ``lev`` and its mask tile (if any) to ``out`` with their size
    before and their last 4 bytes after them, and record where they are (from ``base``)."""
    at = out.tell() - base
    out.write(struct.pack("<I", len(img)) + img + img[-4:])
    lev.offsets[k], lev.counts[k] = at + 4, len(img)
    if msk is None:
        return
    out.write(struct.pack("<I", len(msk)) + msk + msk[-4:])
    lev.mask_offsets[k], lev.mask_counts[k] = at + 4 + len(img) + 8, len(msk)


def _copy(src: BinaryIO, dst: BinaryIO, n: int, check: Check = None) -> None:
    """``n`` bytes from ``src`` to ``dst`` in 16 MB chunks, ``check`` polled between them."""
    while n > 0:
        if check is not None:
            check()
        chunk = src.read(min(n, 16 << 20))
        if not chunk:
            raise MosaicError("a scratch file of the COG ended early")
        dst.write(chunk)
        n -= len(chunk)


def write_cog(path: str | Path, rgb: np.ndarray, valid: np.ndarray, crs: CRS | str, transform: Affine, spec: CogSpec,
              bigtiff: bool | None = None) -> Path:
    """Write a whole in-memory raster (rows x columns x bands) as a direct COG (tests, small
    rasters)."""
    h, w, c = rgb.shape
    with DirectCog(path, w, h, c, crs, transform, spec, bigtiff=bigtiff) as cog_:
        cog_.write(rgb, valid, 0, 0)
        return cog_.finish()


def halve_nodata(d: np.ndarray, nodata: float) -> np.ndarray:
    """The next average overview of a one-band float block: each 2 x 2 cell the mean of its
    values other than ``nodata``, ``nodata`` where it has none."""
    h2, w2 = _ceil(d.shape[0], 2), _ceil(d.shape[1], 2)
    d = _pad_even(d, nodata)
    valid = d != nodata
    s = cv2.resize(np.where(valid, d, 0).astype(np.float32), (w2, h2), interpolation=cv2.INTER_AREA)
    n = cv2.resize(valid.astype(np.float32), (w2, h2), interpolation=cv2.INTER_AREA)
    out = np.full((h2, w2), nodata, np.float32)
    np.divide(s, n, out=out, where=n > 0)
    return out


class NodataOverviews(_ScratchOwner):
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
                self._profiles.append(dict(driver="GTiff", width=_ceil(width, f), height=_ceil(height, f), count=1,
                                           dtype="float32", nodata=self.nodata, crs=crs,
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
        """The remaining levels from the first; the files, largest first."""
        self._close_first()
        rows = 2 * BLOCK
        for k in range(1, len(self.factors)):
            with rasterio.open(self.paths[k - 1]) as src, rasterio.open(self.paths[k], "w", **self._profiles[k]) as dst:
                for r in range(0, src.height, rows):
                    if check is not None:
                        check()
                    band = src.read(1, window=Window(0, r, src.width, min(rows, src.height - r)))
                    small = halve_nodata(band, self.nodata)
                    dst.write(small, 1, window=Window(0, r // 2, small.shape[1], small.shape[0]))
        return list(self.paths)
