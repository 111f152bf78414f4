"""The bytes of a Cloud-Optimized GeoTIFF as GDAL's COG driver lays them out: header and ghost
area, IFDs first, the smallest overview's tiles first, each tile with its size before it and its
last 4 bytes repeated after it, each mask tile right after its image tile. The GeoTIFF keys and
GDAL's metadata tags come from a one-pixel GeoTIFF that GDAL writes with the same CRS, transform
and metadata: this module never encodes a CRS itself."""

from __future__ import annotations

import struct
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import BinaryIO

import numpy as np
from affine import Affine
from rasterio.crs import CRS
from rasterio.io import MemoryFile

from ...atomic import atomic_path
from ...errors import MosaicError
from ..cog import BLOCK, CogSpec, apply_metadata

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
Tags = dict[int, tuple[int, int, bytes]]


def ceil_div(n: int, d: int) -> int:
    """``n / d`` rounded up."""
    return -(-n // d)


@dataclass
class Level:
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
        return ceil_div(self.width, BLOCK)

    @property
    def tiles_y(self) -> int:
        return ceil_div(self.height, BLOCK)

    def put(self, out: BinaryIO, k: int, img: bytes, msk: bytes | None, base: int = 0) -> None:
        """Append image tile ``k`` and its mask tile (if any) to ``out`` with their size before
        and their last 4 bytes after them, and record where they are (from ``base``)."""
        at = out.tell() - base
        out.write(struct.pack("<I", len(img)) + img + img[-4:])
        self.offsets[k], self.counts[k] = at + 4, len(img)
        if msk is None:
            return
        out.write(struct.pack("<I", len(msk)) + msk + msk[-4:])
        self.mask_offsets[k], self.mask_counts[k] = at + 4 + len(img) + 8, len(msk)


def template_tags(count: int, crs: CRS | str, transform: Affine, spec: CogSpec, nodata: float | None) -> Tags:
    """The tags GDAL itself writes for this CRS, transform and metadata, from a one-pixel
    uncompressed GeoTIFF (``(type, count, value bytes)`` per tag)."""
    with MemoryFile() as mem:
        with mem.open(driver="GTiff", width=1, height=1, count=count, dtype="uint8", crs=crs,
                      transform=transform, nodata=nodata, photometric="RGB" if count == 3 else None) as ds:
            apply_metadata(ds, spec)
        raw = mem.read()
    return {t: v for t, v in _read_first_ifd(raw).items() if t in _TEMPLATE_TAGS}


def _read_first_ifd(raw: bytes) -> Tags:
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


def copy_bytes(src: BinaryIO, dst: BinaryIO, n: int, check: Check = None) -> None:
    """``n`` bytes from ``src`` to ``dst`` in 16 MB chunks, ``check`` polled between them."""
    while n > 0:
        if check is not None:
            check()
        chunk = src.read(min(n, 16 << 20))
        if not chunk:
            raise MosaicError("a scratch file of the COG ended early")
        dst.write(chunk)
        n -= len(chunk)


@dataclass
class TiffLayout:
    """The IFDs of a COG of ``count`` uint8 bands at ``levels`` (full resolution first), with
    an internal mask when ``masked``, predicted tiles when ``predict``, a colour table when
    ``palette``; ``tags``: GDAL's template tags (:func:`template_tags`)."""

    levels: list[Level]
    count: int
    tags: Tags
    masked: bool
    predict: bool
    palette: bool

    def ifds(self, big: bool, data_start: int, seg_starts: list[int]) -> bytes:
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
        ofmt = "<Q" if big else "<I"
        arrays: list[tuple[int, bytes]] = []   # (where the offset goes in buf, array bytes)
        next_links: list[int] = []
        first_ifd = len(buf)
        for level, mask in ifds:
            lev = self.levels[level]
            tags = self.level_tags(level, mask)
            offs = (lev.mask_offsets if mask else lev.offsets) + data_start + seg_starts[level]
            arr_type = LONG8 if big else LONG
            tags[324] = _pack(arr_type, offs)
            tags[325] = _pack(arr_type, lev.mask_counts if mask else lev.counts)
            if next_links:
                struct.pack_into(ofmt, buf, next_links[-1], len(buf))
            next_links.append(self._append_ifd(buf, tags, big, arrays))
        for where, val in arrays:
            struct.pack_into(ofmt, buf, where, len(buf))
            buf += val
        struct.pack_into("<Q" if big else "<I", buf, 8 if big else 4, first_ifd)
        return bytes(buf)

    @staticmethod
    def _append_ifd(buf: bytearray, tags: Tags, big: bool, arrays: list[tuple[int, bytes]]) -> int:
        """Append one IFD of ``tags`` and its out-of-line values to ``buf``; the tile offset and
        count arrays go to ``arrays``, written after every IFD. Where its next-IFD link is."""
        entry, nfmt, ofmt = (20, "<Q", "<Q") if big else (12, "<H", "<I")
        inline = 8 if big else 4
        ifd_at = len(buf)
        values_at = ifd_at + struct.calcsize(nfmt) + len(tags) * entry + struct.calcsize(ofmt)
        ifd = bytearray(struct.pack(nfmt, len(tags)))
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
        link = ifd_at + len(ifd)
        ifd += b"\x00" * struct.calcsize(ofmt)
        buf += ifd + extra
        return link

    def level_tags(self, level: int, mask: bool) -> Tags:
        """The tags of level ``level``'s image (or ``mask``) IFD, tile arrays aside."""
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
            tags.update(self.tags)
        elif not mask:
            tags.update({t: v for t, v in self.tags.items() if t in _OVERVIEW_TAGS})
        return tags

    def assemble(self, path: Path, main_path: Path, ovr_path: Path, segments: list[tuple[int, int]],
                 bigtiff: bool | None, check: Check) -> None:
        """Write the COG at ``path`` atomically: header and IFDs, then the overviews' tiles
        (``segments`` of ``ovr_path``, level 1 first) smallest first, then the full resolution's
        (``main_path``). ``bigtiff`` None: a BigTIFF only when a classic TIFF cannot hold it."""
        main_bytes = main_path.stat().st_size
        ovr_bytes = sum(b - a for a, b in segments)
        # Where each level's segment starts, counted from the start of the data.
        seg_starts = [0] * len(self.levels)
        at = 0
        for k in range(len(self.levels) - 1, 0, -1):
            seg_starts[k] = at
            at += segments[k - 1][1] - segments[k - 1][0]
        seg_starts[0] = at
        # A BigTIFF's header is the longer one: the file fits a classic TIFF when it does.
        fits_classic = len(self.ifds(True, 0, seg_starts)) + ovr_bytes + main_bytes <= _CLASSIC_LIMIT
        big = not fits_classic if bigtiff is None else bigtiff
        if not big and not fits_classic:
            raise MosaicError("the COG is too large for a classic TIFF (over 4 GiB)", path)
        header = len(self.ifds(big, 0, seg_starts))
        head = self.ifds(big, header, seg_starts)
        with atomic_path(path) as tmp:
            with open(tmp, "wb") as out, open(ovr_path, "rb") as ovr, open(main_path, "rb") as main:
                out.write(head)
                for a, b in reversed(segments):
                    ovr.seek(a)
                    copy_bytes(ovr, out, b - a, check)
                copy_bytes(main, out, main_bytes, check)
