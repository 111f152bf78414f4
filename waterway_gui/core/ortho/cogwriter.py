"""A lossless Cloud-Optimized GeoTIFF written as its blocks arrive, compressed once.

GDAL's COG driver only copies: a DOM went to a scratch GeoTIFF, and the copy decoded it and
encoded every tile again with zlib, on about as much CPU as composing the DOM had taken. Here
each 512 px tile is predicted (horizontal differencing) and DEFLATE-compressed once, with
ISA-L (``isal``: 271 MB/s against zlib's 57 MB/s at level 1 on DOM tiles, and 4 % smaller),
the overviews are averaged from the valid pixels as the blocks arrive, and the file is laid out
at the end exactly as GDAL's COG driver lays it out (IFDs first, the smallest overview's tiles
first, each tile with its size before it and its last 4 bytes repeated after it, each mask tile
right after its image tile), so GDAL reports ``LAYOUT=COG`` and its validator passes it. The
GeoTIFF keys and GDAL's metadata tags come from a one-pixel GeoTIFF that GDAL writes with the
same CRS, transform and metadata: this module never encodes a CRS itself.
"""

from __future__ import annotations

import contextlib
import shutil
import struct
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path

import cv2
import numpy as np
import rasterio
from isal import isal_zlib
from rasterio.io import MemoryFile
from rasterio.windows import Window

from ..atomic import atomic_path, temp_file
from ..compute import cache_env
from ..errors import MosaicError
from .cog import BLOCK, SCRATCH, CogSpec, apply_metadata, convert, scratch_path

# The ghost area GDAL's COG driver writes after the header; GDAL reads LAYOUT=COG from it.
_GHOST_BODY = ("LAYOUT=IFDS_BEFORE_DATA\nBLOCK_ORDER=ROW_MAJOR\nBLOCK_LEADER=SIZE_AS_UINT4\n"
               "BLOCK_TRAILER=LAST_4_BYTES_REPEATED\nKNOWN_INCOMPATIBLE_EDITION=NO\n"
               " MASK_INTERLEAVED_WITH_IMAGERY=YES\n")
# Tags taken as they are from GDAL's one-pixel template: Software, DateTime, the GeoTIFF keys
# and tie points, GDAL_METADATA and GDAL_NODATA.
_TEMPLATE_TAGS = (305, 306, 33550, 33922, 34264, 34735, 34736, 34737, 42112, 42113)
_SIZES = {1: 1, 2: 1, 3: 2, 4: 4, 5: 8, 6: 1, 7: 1, 8: 2, 9: 4, 10: 8, 11: 4, 12: 8, 16: 8, 17: 8, 18: 8}
SHORT, LONG, LONG8 = 3, 4, 16
# A classic TIFF addresses 4 GiB; past this many bytes the file is a BigTIFF.
_CLASSIC_LIMIT = 2 ** 32 - 2 ** 20


def isal_level(level: int) -> int:
    """ISA-L's level (0..3) for a DEFLATE level 1..9: 1 and 2 as they are, 3 for the rest."""
    return max(0, min(int(level), 3))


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
        return -(-self.width // BLOCK)

    @property
    def tiles_y(self) -> int:
        return -(-self.height // BLOCK)


def _template_tags(width: int, height: int, count: int, crs, transform, spec: CogSpec,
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


def _pack(typ: int, values) -> tuple[int, int, bytes]:
    fmt = {SHORT: "H", LONG: "I", LONG8: "Q"}[typ]
    values = [int(v) for v in values]
    return typ, len(values), struct.pack(f"<{len(values)}{fmt}", *values)


def _halve(rgb: np.ndarray, valid: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The next overview of a block: each 2 x 2 cell the rounded mean of its valid pixels,
    valid where any of them is (an odd last row or column is averaged alone). OpenCV's area
    resampling at exactly half is that rounded mean (checked bit for bit, 45x faster than
    numpy's); only the cells of the coverage's edge are averaged here."""
    h, w, c = rgb.shape
    h2, w2 = -(-h // 2), -(-w // 2)
    if h % 2 or w % 2:
        rgb = np.pad(rgb, ((0, 2 * h2 - h), (0, 2 * w2 - w), (0, 0)))
        valid = np.pad(valid, ((0, 2 * h2 - h), (0, 2 * w2 - w)))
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


class DirectCog:
    """A lossless (predictor 2, DEFLATE) COG of ``count`` uint8 bands with an internal mask,
    given in blocks of whole 512 px tiles (any order; the row-major order keeps the least in
    memory) and laid out by :meth:`finish`. Scratch files live beside ``path`` and go with
    :meth:`close`; ``path`` appears only when complete."""

    def __init__(self, path: str | Path, width: int, height: int, count: int, crs, transform,
                 spec: CogSpec, overview_count: int | None = None, bigtiff: bool | None = None) -> None:
        if spec.compress != "deflate":
            raise MosaicError(f"the direct COG writer writes DEFLATE, not {spec.compress}")
        self.path = Path(path)
        self.width, self.height, self.count = int(width), int(height), int(count)
        self.spec, self.bigtiff = spec, bigtiff
        self.level_isal = isal_level(spec.level)
        self._tags = _template_tags(width, height, count, crs, transform, spec, None)
        n_ovr = overview_count if overview_count is not None else spec.overview_count
        factors = _factors(self.width, self.height, n_ovr)
        self.levels = [_Level(self.width, self.height)] + [
            _Level(-(-self.width // f), -(-self.height // f)) for f in factors]
        self._stack = contextlib.ExitStack()
        self._spill_path = self._stack.enter_context(temp_file(self.path, ".tiles"))
        self._spill = open(self._spill_path, "wb")
        self._stack.callback(self._spill.close)
        self._pending: dict[tuple[int, int], tuple[bytes, bytes]] = {}
        self._next_row = 0
        self._pyramid: list[tuple[np.memmap, np.memmap]] = []
        if len(self.levels) > 1:
            first = self.levels[1]
            rgb_path = self._stack.enter_context(temp_file(self.path, ".ovr1"))
            valid_path = self._stack.enter_context(temp_file(self.path, ".ovr1m"))
            self._pyramid.append((np.memmap(rgb_path, np.uint8, "w+", shape=(first.height, first.width, count)),
                                  np.memmap(valid_path, np.bool_, "w+", shape=(first.height, first.width))))

    def __enter__(self) -> DirectCog:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        """Remove the scratch files (the COG, once finished, stays)."""
        self._pyramid.clear()
        self._stack.close()

    # -- blocks --------------------------------------------------------------------------------
    def write(self, rgb: np.ndarray, valid: np.ndarray, col_off: int, row_off: int) -> None:
        """Add the block ``rgb`` (rows x columns x bands, uint8) with its ``valid`` pixels at
        (``col_off``, ``row_off``), both multiples of 512; its size is whole tiles except at
        the raster's right and bottom edges."""
        rgb, valid = np.ascontiguousarray(rgb), np.asarray(valid, np.bool_)
        h, w = valid.shape
        if col_off % BLOCK or row_off % BLOCK or rgb.shape != (h, w, self.count):
            raise MosaicError(f"a block at ({col_off}, {row_off}) of {rgb.shape} is not on the COG's tiles")
        if (w % BLOCK and col_off + w != self.width) or (h % BLOCK and row_off + h != self.height):
            raise MosaicError(f"a block at ({col_off}, {row_off}) of {w} x {h} px does not end on a tile")
        for y in range(0, h, BLOCK):
            for x in range(0, w, BLOCK):
                key = ((row_off + y) // BLOCK, (col_off + x) // BLOCK)
                self._pending[key] = (self._encode(rgb[y:y + BLOCK, x:x + BLOCK]),
                                      self._encode_mask(valid[y:y + BLOCK, x:x + BLOCK]))
        if self._pyramid:
            small, small_valid = _halve(rgb, valid)
            prgb, pvalid = self._pyramid[0]
            r, c = row_off // 2, col_off // 2
            prgb[r:r + small.shape[0], c:c + small.shape[1]] = small
            pvalid[r:r + small.shape[0], c:c + small.shape[1]] = small_valid
        self._flush_rows()

    def _encode(self, tile: np.ndarray) -> bytes:
        """One image tile padded to 512 x 512, predicted and compressed."""
        th, tw = tile.shape[:2]
        d = np.zeros((BLOCK, BLOCK, self.count), np.uint8)
        d[:th, 0] = tile[:, 0]
        np.subtract(tile[:, 1:], tile[:, :-1], out=d[:th, 1:tw])
        return isal_zlib.compress(d.data, self.level_isal)

    def _encode_mask(self, valid: np.ndarray) -> bytes:
        """One mask tile: 1 bit a pixel, rows of 64 bytes, most significant bit first."""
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
    def finish(self, check: Callable[[], None] | None = None) -> Path:
        """Make the overviews, lay the COG out and rename it into place (``check``, a
        cancellation check, is polled between tile rows); the scratch files then go."""
        try:
            main = self.levels[0]
            if self._next_row != main.tiles_y:
                raise MosaicError(f"the COG has {self._next_row} of {main.tiles_y} rows of tiles", self.path)
            self._spill.close()
            with temp_file(self.path, ".ovrtiles") as ovr_path:
                with open(ovr_path, "wb") as ovr:
                    segments = self._overviews(ovr, check)
                self._assemble(ovr_path, segments, check)
        finally:
            self.close()
        return self.path

    def _overviews(self, out, check) -> list[tuple[int, int]]:
        """Encode every overview level into ``out``; each level's (start, end) there."""
        segments = []
        for k in range(1, len(self.levels)):
            lev = self.levels[k]
            rgb, valid = self._pyramid[k - 1]
            if k + 1 < len(self.levels):
                nxt = self.levels[k + 1]
                rgb_path = self._stack.enter_context(temp_file(self.path, f".ovr{k + 1}"))
                valid_path = self._stack.enter_context(temp_file(self.path, f".ovr{k + 1}m"))
                self._pyramid.append((np.memmap(rgb_path, np.uint8, "w+", shape=(nxt.height, nxt.width, self.count)),
                                      np.memmap(valid_path, np.bool_, "w+", shape=(nxt.height, nxt.width))))
            start = out.tell()
            for ty in range(lev.tiles_y):
                if check is not None:
                    check()
                rows = slice(ty * BLOCK, (ty + 1) * BLOCK)
                band, band_valid = np.asarray(rgb[rows]), np.asarray(valid[rows])
                for tx in range(lev.tiles_x):
                    cols = slice(tx * BLOCK, (tx + 1) * BLOCK)
                    _put(out, lev, ty * lev.tiles_x + tx, self._encode(band[:, cols]),
                         self._encode_mask(band_valid[:, cols]), base=start)
                if k + 1 < len(self.levels):
                    small, small_valid = _halve(band, band_valid)
                    nrgb, nvalid = self._pyramid[k]
                    r = ty * BLOCK // 2
                    nrgb[r:r + small.shape[0]] = small
                    nvalid[r:r + small.shape[0]] = small_valid
            segments.append((start, out.tell()))
        return segments

    def _ifds(self, big: bool, data_start: int, seg_starts: list[int]) -> bytes:
        """The header, ghost area, IFDs and tile arrays, for the data starting at ``data_start``
        with level ``k``'s tiles at ``seg_starts[k]`` from there."""
        ghost = f"GDAL_STRUCTURAL_METADATA_SIZE={len(_GHOST_BODY):06d} bytes\n{_GHOST_BODY}".encode("ascii")
        head = (b"II+\x00" + struct.pack("<HHQ", 8, 0, 0)) if big else (b"II*\x00" + struct.pack("<I", 0))
        buf = bytearray(head + ghost)
        if len(buf) % 2:
            buf += b"\x00"
        ifds = []   # (level, mask)
        ifds += [(0, False), (0, True)]
        ifds += [(k, False) for k in range(1, len(self.levels))]
        ifds += [(k, True) for k in range(1, len(self.levels))]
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
                262: _pack(SHORT, [4 if mask else (2 if self.count == 3 else 1)]), 277: _pack(SHORT, [bands]),
                284: _pack(SHORT, [1]), 317: _pack(SHORT, [1 if mask else 2]), 322: _pack(SHORT, [BLOCK]),
                323: _pack(SHORT, [BLOCK]), 339: _pack(SHORT, [1] * bands)}
        subfile = (4 if mask else 0) | (1 if level else 0)
        if subfile:
            tags[254] = _pack(LONG, [subfile])
        if level == 0 and not mask:
            tags.update(self._tags)
        return tags

    def _assemble(self, ovr_path: Path, segments: list[tuple[int, int]], check) -> None:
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
        big = self.bigtiff
        if big is None:
            header = len(self._ifds(False, 0, seg_starts))
            big = header + ovr_bytes + main_bytes > _CLASSIC_LIMIT
        header = len(self._ifds(big, 0, seg_starts))
        head = self._ifds(big, header, seg_starts)
        with atomic_path(self.path) as tmp:
            with open(tmp, "wb") as out, open(ovr_path, "rb") as ovr, open(self._spill_path, "rb") as main:
                out.write(head)
                for a, b in reversed(segments):
                    if check is not None:
                        check()
                    ovr.seek(a)
                    _copy(ovr, out, b - a)
                if check is not None:
                    check()
                shutil.copyfileobj(main, out, 16 << 20)


class CogSink:
    """Where an image raster's blocks go (a DOM, the co-registered after DOM). Lossless RGB
    bytes: straight into its COG (:class:`DirectCog`, each tile compressed once, here). JPEG
    or other samples: a tiled scratch GeoTIFF (Zstandard when ``compressed``) that GDAL's COG
    driver copies. ``finish`` makes the COG at ``out_path``; leaving the context removes every
    scratch file."""

    def __init__(self, out_path: Path, width: int, height: int, count: int, dtype: str, crs, transform,
                 spec: CogSpec, overview_count: int | None = None, compressed: bool = True) -> None:
        self.out_path, self.spec = Path(out_path), spec
        self._stack = contextlib.ExitStack()
        self._direct: DirectCog | None = None
        self._dst = None
        if spec.compress == "deflate" and np.dtype(dtype) == np.uint8 and count == 3:
            self._direct = self._stack.enter_context(
                DirectCog(out_path, width, height, count, crs, transform, spec, overview_count))
            return
        self._tmp = self._stack.enter_context(scratch_path(self.out_path))
        profile = dict(driver="GTiff", width=width, height=height, count=count, dtype=dtype, crs=crs,
                       transform=transform, tiled=True, blockxsize=BLOCK, blockysize=BLOCK, BIGTIFF="IF_SAFER",
                       **(SCRATCH if compressed else {}), **({"photometric": "RGB"} if count == 3 else {}))
        if overview_count is not None:
            spec = replace(spec, overview_count=overview_count)
            self.spec = spec
        self._env = rasterio.Env(GDAL_TIFF_INTERNAL_MASK=True, **cache_env())
        self._env.__enter__()
        try:
            self._dst = rasterio.open(self._tmp, "w", **profile)
        except BaseException:
            self._env.__exit__(None, None, None)
            raise
        apply_metadata(self._dst, spec)

    def __enter__(self) -> CogSink:
        return self

    def __exit__(self, *exc) -> None:
        self.close_blocks()
        self._stack.close()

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
        if self._dst is not None:
            self._dst.close()
            self._dst = None
            self._env.__exit__(None, None, None)

    def finish(self, check, background: bool) -> None:
        """Make the COG at ``out_path``: the direct COG's overviews and layout, or GDAL's copy
        of the scratch (in a child process, at a low priority when ``background``)."""
        if self._direct is not None:
            self._direct.finish(check)
        else:
            convert(self._tmp, self.out_path, replace(self.spec, tags={}, descriptions=()), check=check,
                    background=background, scratch=True)


def _factors(width: int, height: int, count: int | None) -> list[int]:
    from .cog import overview_factors

    return overview_factors(width, height, count)


def _put(out, lev: _Level, k: int, img: bytes, msk: bytes, base: int = 0) -> None:
    """Append image tile ``k`` of ``lev`` and its mask tile to ``out`` with their size before
    and their last 4 bytes after them, and record where they are (from ``base``)."""
    at = out.tell() - base
    out.write(struct.pack("<I", len(img)) + img + img[-4:])
    lev.offsets[k], lev.counts[k] = at + 4, len(img)
    out.write(struct.pack("<I", len(msk)) + msk + msk[-4:])
    lev.mask_offsets[k], lev.mask_counts[k] = at + 4 + len(img) + 8, len(msk)


def _copy(src, dst, n: int) -> None:
    while n > 0:
        chunk = src.read(min(n, 16 << 20))
        if not chunk:
            raise MosaicError("the overview scratch file ended early")
        dst.write(chunk)
        n -= len(chunk)


def write_cog(path: str | Path, rgb: np.ndarray, valid: np.ndarray, crs, transform, spec: CogSpec,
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
    h, w = d.shape
    h2, w2 = -(-h // 2), -(-w // 2)
    if h % 2 or w % 2:
        d = np.pad(d, ((0, 2 * h2 - h), (0, 2 * w2 - w)), constant_values=nodata)
    valid = d != nodata
    s = cv2.resize(np.where(valid, d, 0).astype(np.float32), (w2, h2), interpolation=cv2.INTER_AREA)
    n = cv2.resize(valid.astype(np.float32), (w2, h2), interpolation=cv2.INTER_AREA)
    out = np.full((h2, w2), nodata, np.float32)
    np.divide(s, n, out=out, where=n > 0)
    return out


class NodataOverviews:
    """The average overviews of a one-band float raster with a ``nodata`` value (D), made from
    its windows as they arrive and the rest from the level below, into plain tiled GeoTIFFs
    beside ``beside`` that GDAL's COG copy takes as they are (:func:`.cog.convert`'s
    ``overviews``): GDAL's own average pass over a 285 Mpx D took 9.5 CPU-s on one core, this
    one about a tenth. The files go with :meth:`close`."""

    def __init__(self, beside: str | Path, width: int, height: int, crs, transform, nodata: float,
                 factors: list[int]) -> None:
        self.nodata, self.factors = float(nodata), list(factors)
        self._stack = contextlib.ExitStack()
        self.paths: list[Path] = []
        self._profiles = []
        for f in self.factors:
            self.paths.append(self._stack.enter_context(temp_file(beside, f".ovr{f}.tif")))
            self._profiles.append(dict(driver="GTiff", width=-(-width // f), height=-(-height // f), count=1,
                                       dtype="float32", nodata=self.nodata, crs=crs,
                                       transform=transform * rasterio.Affine.scale(f), tiled=True,
                                       blockxsize=BLOCK, blockysize=BLOCK, BIGTIFF="IF_SAFER"))
        self._first = None
        if self.factors:
            self._first = rasterio.open(self.paths[0], "w", **self._profiles[0])
            self._stack.callback(self._close_first)

    def _close_first(self) -> None:
        if self._first is not None:
            self._first.close()
            self._first = None

    def __enter__(self) -> NodataOverviews:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        """Remove the overview files."""
        self._stack.close()

    def add(self, d: np.ndarray, col_off: int, row_off: int) -> None:
        """One window of the raster at even offsets."""
        if self._first is None:
            return
        if col_off % 2 or row_off % 2:
            raise MosaicError(f"an overview window at odd offsets ({col_off}, {row_off})")
        small = halve_nodata(d, self.nodata)
        self._first.write(small, 1, window=Window(col_off // 2, row_off // 2, small.shape[1], small.shape[0]))

    def finish(self, check: Callable[[], None] | None = None) -> list[Path]:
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
