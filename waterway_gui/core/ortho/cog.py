"""Cloud-Optimized GeoTIFFs: every raster a run delivers, laid out as GDAL's ``COG`` driver
lays it out (lossless RGB DOMs are written straight into that layout by :mod:`.cogwriter`; the
rest are GDAL's copies made here).

A COG keeps its header and the overviews (smallest first) ahead of the full-resolution tiles, so
QGIS, ArcGIS or a map server read a screenful from a shared drive or over HTTP without reading
the whole file. The copy is made in a child process (the driver builds overviews while holding
Python's interpreter lock, see :mod:`.overviews`), into a temporary name beside the target that is
renamed when complete, with the permissions the umask gives.

Each raster carries band descriptions and units, the software that wrote it and, when known, the
acquisition time of the survey(s); the change step's own specs (D, mask, classes) and the mask's
attribute table are :mod:`..change.rasters`'.
"""

from __future__ import annotations

import contextlib
import datetime as dt
import json
import os
import tempfile
from contextlib import AbstractContextManager
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import BinaryIO
from xml.sax.saxutils import escape

import numpy as np
import rasterio
import rasterio.shutil
from affine import Affine
from rasterio.crs import CRS
from rasterio.enums import Resampling

from ..atomic import atomic_path, temp_file, write_text_atomic
from ..compute import cache_env
from ..errors import MosaicError
from . import overviews

COMPRESSIONS = ("deflate", "jpeg", "lerc")
RESAMPLINGS = ("average", "nearest")
BLOCK = 512
# DEFLATE level of a DOM and of the co-registered after DOM (GDAL's default is 6), lossless at
# every level. Written by :mod:`.cogwriter` with ISA-L at this level (GDAL's copies, JPEG aside,
# no longer make DOMs). Measured through GDAL's copy, one core, the full resolution of a 5 MP
# bench DOM (128 Mpx): level 1 6.8-7.1 CPU-s and 132.9 MB, level 2 9.3-9.5 CPU-s and 128.1 MB,
# level 3 9.9-10.9 CPU-s and 125.6 MB; ISA-L level 1 writes the whole COG (overviews too) in
# 3.4-4.1 CPU-s, 4.6 % larger than GDAL's level 1.
DOM_LEVEL = 1
# Scratch rasters (never delivered; read back once or a few times): Zstandard at level 1 writes
# about 4x and reads 2x faster than DEFLATE level 1, at the same size for D.
SCRATCH = {"compress": "zstd", "zstd_level": 1}
# GDAL's block cache in a COG copy's process, in MB (through compute.cache_env): the copy reads
# its source once, in order; a child copying beside the step's workers adds this much to the
# run's memory.
COPY_CACHE_MB = 64


@dataclass(frozen=True)
class CogSpec:
    """How one raster is written as a COG, and the metadata it is given."""

    resampling: str = "average"        # overviews: "average" continuous values, "nearest" classes
    compress: str = "deflate"          # "deflate" (lossless), "jpeg" (lossy, YCbCr for RGB) or "lerc"
    quality: int = 90                  # JPEG quality
    predictor: bool = True             # horizontal / floating-point predictor for DEFLATE
    level: int = 6                     # DEFLATE level (1 fastest .. 9 smallest)
    max_error: float = 0.0             # LERC: the largest change of a value (0 lossless)
    overview_count: int | None = None  # None: down to one block; 0: none
    statistics: bool = False           # store band statistics (QGIS stretches floats with them)
    descriptions: tuple[str, ...] = ()
    units: tuple[str, ...] = ()
    tags: dict[str, str] = field(default_factory=dict)
    colormap: dict[int, tuple[int, int, int, int]] | None = None

    def __post_init__(self) -> None:
        if self.compress not in COMPRESSIONS:
            raise MosaicError(f"unknown compression {self.compress!r} (one of: {', '.join(COMPRESSIONS)})")
        if self.resampling not in RESAMPLINGS:
            raise MosaicError(f"unknown overview resampling {self.resampling!r}")
        if not 1 <= int(self.quality) <= 100:
            raise MosaicError(f"JPEG quality {self.quality} is not within 1..100")
        if not 1 <= int(self.level) <= 9:
            raise MosaicError(f"DEFLATE level {self.level} is not within 1..9")
        if not self.max_error >= 0:
            raise MosaicError(f"LERC maximum error {self.max_error} is negative")

    def to_json(self) -> str:
        return json.dumps(asdict(self))

    @classmethod
    def from_json(cls, text: str) -> CogSpec:
        d = json.loads(text)
        d["descriptions"], d["units"] = tuple(d["descriptions"]), tuple(d["units"])
        if d["colormap"] is not None:
            d["colormap"] = {int(k): tuple(v) for k, v in d["colormap"].items()}
        return cls(**d)

    @property
    def has_metadata(self) -> bool:
        return bool(self.descriptions or self.units or self.tags or self.colormap)


def creation_options(spec: CogSpec, existing_overviews: bool = False) -> dict[str, str]:
    """GDAL COG creation options for ``spec`` (``existing_overviews``: the source's overviews,
    made for this spec, are copied and compressed like the full resolution)."""
    # IGNORE_EXISTING: overviews a source may have are rebuilt with this spec's resampling.
    opts = {"BLOCKSIZE": str(BLOCK), "BIGTIFF": "IF_SAFER", "NUM_THREADS": "ALL_CPUS",
            "OVERVIEWS": "IGNORE_EXISTING", "OVERVIEW_RESAMPLING": spec.resampling.upper(), "COMPRESS": spec.compress.upper()}
    if spec.compress == "jpeg":
        opts["QUALITY"] = str(int(spec.quality))
    elif spec.compress == "lerc":
        opts["MAX_Z_ERROR"] = repr(float(spec.max_error))
    else:
        opts["LEVEL"] = str(int(spec.level))
        if spec.predictor:
            opts["PREDICTOR"] = "YES"  # 2 for integers, 3 for floats
    if spec.overview_count == 0:
        opts["OVERVIEWS"] = "NONE"
    elif existing_overviews:
        # Without OVERVIEW_* the driver would keep the source overviews' own (no) compression.
        opts["OVERVIEWS"] = "FORCE_USE_EXISTING"
        opts["OVERVIEW_COMPRESS"] = opts["COMPRESS"]
        for key in ("QUALITY", "PREDICTOR"):
            if key in opts:
                opts[f"OVERVIEW_{key}"] = opts[key]
    elif spec.overview_count is not None:
        opts["OVERVIEW_COUNT"] = str(int(spec.overview_count))
    if spec.statistics:
        opts["STATISTICS"] = "YES"
    return opts


def software_tags() -> dict[str, str]:
    """The TIFF Software and DateTime tags: this program and version, now."""
    from ... import __version__

    return {"TIFFTAG_SOFTWARE": f"waterway-inspector {__version__}",
            "TIFFTAG_DATETIME": dt.datetime.now().strftime("%Y:%m:%d %H:%M:%S")}


def acquisition_text(start: dt.datetime | None, end: dt.datetime | None) -> str | None:
    """ISO 8601 instant or interval ``start/end`` of a survey, None when unknown."""
    if start is None and end is None:
        return None
    a, b = (start or end).isoformat(timespec="seconds"), (end or start).isoformat(timespec="seconds")
    return a if a == b else f"{a}/{b}"


def apply_metadata(ds, spec: CogSpec) -> None:
    """Set ``spec``'s descriptions, units, tags and colour table on a dataset open for writing."""
    for i, text in enumerate(spec.descriptions, start=1):
        ds.set_band_description(i, text)
    for i, unit in enumerate(spec.units, start=1):
        ds.set_band_unit(i, unit)
    if spec.tags:
        ds.update_tags(**spec.tags)
    if spec.colormap:
        ds.write_colormap(1, spec.colormap)


def overview_factors(width: int, height: int, count: int | None = None) -> list[int]:
    """The overview factors the COG driver would make: ``count`` halvings, or (None) halvings
    until the raster fits one block."""
    if count is not None:
        return [2 ** k for k in range(1, int(count) + 1)]
    out, f = [], 1
    while max(-(-width // f), -(-height // f)) > BLOCK:
        f *= 2
        out.append(f)
    return out


def build_scratch_overviews(path: str | Path, spec: CogSpec, threads: bool = False) -> bool:
    """Build ``spec``'s overviews inside the scratch raster ``path``, uncompressed (the COG copy
    compresses them on every core; the driver's own overview pass compresses on one and took
    16 of the 21 s of a 128 Mpx RGB DOM's copy). Internal masks get their overviews too.
    ``threads``: GDAL computes them on every core (a 128 Mpx DOM's 4.8 s -> 3.9 s for 45 % more
    CPU: for a copy on the critical path, not one beside other work)."""
    with rasterio.open(path) as ds:
        factors = overview_factors(ds.width, ds.height, spec.overview_count)
    if not factors:
        return False
    with rasterio.Env(COMPRESS_OVERVIEW="NONE", GDAL_TIFF_INTERNAL_MASK=True,
                      GDAL_NUM_THREADS="ALL_CPUS" if threads else "1"), rasterio.open(path, "r+") as ds:
        ds.build_overviews(factors, Resampling[spec.resampling])
    return True


def convert_here(src: str | Path, dst: str | Path, spec: CogSpec, scratch: bool = False, threads: bool = False,
                 overview_files: list[str] | None = None) -> None:
    """Copy ``src`` to ``dst`` as a COG in this process. ``spec``'s metadata is set on a virtual
    copy (a VRT beside ``dst``) that the driver reads, so ``src`` is never modified, unless it is
    a ``scratch`` raster, which gets its overviews built in it first (on every core if
    ``threads``). ``overview_files``: files holding them already, largest first, which the VRT names
    as its overviews. Nodata and an internal mask are kept."""
    vrt = Path(f"{dst}.vrt")
    with rasterio.Env(GDAL_TIFF_INTERNAL_MASK=True, **cache_env(COPY_CACHE_MB)):
        try:
            existing = bool(overview_files) or (scratch and build_scratch_overviews(src, spec, threads))
            source = str(src)
            if spec.has_metadata or overview_files:
                rasterio.shutil.copy(source, str(vrt), driver="VRT")
                if overview_files:
                    _name_overviews(vrt, overview_files)
                with rasterio.open(vrt, "r+") as ds:
                    apply_metadata(ds, spec)
                source = str(vrt)
            rasterio.shutil.copy(source, str(dst), driver="COG", **creation_options(spec, existing))
        finally:
            vrt.unlink(missing_ok=True)


def _name_overviews(vrt: Path, overview_files: list[str]) -> None:
    """Give every band of ``vrt`` (GDAL's own VRT of a scratch raster) the same band of each of
    ``overview_files`` as an overview; a band's mask keeps none of them."""
    from xml.etree.ElementTree import SubElement

    from defusedxml.ElementTree import parse

    tree = parse(vrt)
    for band in tree.getroot().findall("./VRTRasterBand[@band]"):
        for path in overview_files:
            ov = SubElement(band, "Overview")
            SubElement(ov, "SourceFilename", relativeToVRT="0").text = str(Path(path).absolute())
            SubElement(ov, "SourceBand").text = band.get("band")
    tree.write(vrt, encoding="utf-8")


def convert_here_argv(argv: list[str]) -> None:
    """The child's side: ``SRC DST SPEC_JSON [scratch] [threads] [overview=PATH ...]``."""
    flags = argv[3:]
    given = [f.split("=", 1)[1] for f in flags if f.startswith("overview=")]
    convert_here(argv[0], argv[1], CogSpec.from_json(argv[2]), "scratch" in flags, "threads" in flags, given or None)


def convert(src: str | Path, dst: str | Path, spec: CogSpec, check=None, background: bool = False,
            scratch: bool = False, overview_files: list[Path] | None = None) -> Path:
    """Write ``src`` as a COG at ``dst`` (may be ``src`` itself) atomically, in a child process
    unless it is small (``background``: at a lower priority, for a copy that overlaps other
    work, else a scratch raster's overviews are computed on every core; ``scratch``: ``src`` is
    a scratch raster of this run, which may get its overviews built in it; ``overview_files``:
    files that hold them already, largest first); ``check`` (a cancellation check) is polled
    meanwhile."""
    dst = Path(dst)
    if Path(src) == dst and is_finished(dst, spec):
        return dst
    scratch = scratch and Path(src) != dst
    with atomic_path(dst) as tmp:
        try:
            flags = (["scratch"] if scratch else []) + ([] if background else ["threads"])
            flags += [f"overview={p}" for p in overview_files or []]
            overviews.run_job_for("cog", convert_here_argv, [str(src), str(tmp), spec.to_json()] + flags, src, dst,
                                  "writing the Cloud-Optimized GeoTIFF", check, background)
        finally:
            # What a killed (cancelled) child leaves: its VRT and the driver's overview files.
            for suffix in (".vrt", ".ovr.tmp", ".msk.ovr.tmp"):
                Path(f"{tmp}{suffix}").unlink(missing_ok=True)
    return dst


def compression_of(path: str | Path) -> str:
    """How ``path`` is compressed, as GDAL names it in lower case ("jpeg", "deflate", ...; ""
    when it is not): the one place that tells a JPEG DOM from a lossless one."""
    with rasterio.open(path) as ds:
        return ds.compression.value.lower() if ds.compression else ""


def is_cog(path: str | Path) -> bool:
    """Whether GDAL's COG driver wrote ``path`` (GDAL reads that from the file's header)."""
    with rasterio.open(path) as ds:
        return ds.tags(ns="IMAGE_STRUCTURE").get("LAYOUT") == "COG"


def is_finished(path: str | Path, spec: CogSpec) -> bool:
    """Whether ``path`` is already a COG with ``spec``'s compression, descriptions, units and
    colour table (a re-threshold leaves the magnitude raster so: it is not copied again)."""
    with rasterio.open(path) as ds:
        if ds.tags(ns="IMAGE_STRUCTURE").get("LAYOUT") != "COG":
            return False
        if (ds.compression.value.lower() if ds.compression else "") != spec.compress:
            return False
        if spec.descriptions and tuple(ds.descriptions) != spec.descriptions:
            return False
        if spec.units and tuple(ds.units) != spec.units:
            return False
        if spec.colormap:
            try:
                cmap = ds.colormap(1)
            except ValueError:
                return False
            return all(tuple(cmap.get(k, ()))[:3] == tuple(v)[:3] for k, v in spec.colormap.items())
        return True


def scratch_path(beside: str | Path) -> AbstractContextManager[Path]:
    """A temporary ``.tif`` name in ``beside``'s folder, removed on exit (for the plain tiled
    GeoTIFF a COG is copied from)."""
    return temp_file(beside, ".tiles.tif")


class RawScratch:
    """A scratch raster kept as raw pixels, row after row (``NAME.raw``), described by a VRT
    (``NAME.raw.vrt``, what readers open) holding the CRS as WKT, the transform and the nodata:
    written window by window with plain writes (or whole rows from a worker, :meth:`write_rows`)
    and read back by rasterio without decoding. For rasters a step reads back whole rows at a time,
    several times (detect's D and state bits, a re-threshold's analysed pixels and D's copy):
    on the 5 MP bench pair (128 Mpx of float32 D) writing D took 0.75 s against 2.6 s as a
    Zstandard tiled GeoTIFF on the step's main thread, and one pass reading it back 0.6-0.7 s
    against about 1.3 s, for 4 bytes a pixel on disk where Zstandard kept about 1.2. Removed on
    exit."""

    _GDAL_TYPES = {"uint8": "Byte", "uint16": "UInt16", "int16": "Int16", "uint32": "UInt32", "int32": "Int32",
                   "float32": "Float32", "float64": "Float64"}

    def __init__(self, beside: str | Path, width: int, height: int, dtype: str, crs: CRS | str | None,
                 transform: Affine, nodata: float | None = None) -> None:
        beside = Path(beside)
        self.width, self.height, self.dtype = width, height, np.dtype(dtype).newbyteorder("<")
        fd, name = tempfile.mkstemp(prefix=f".{beside.name}.", suffix=".raw", dir=beside.parent)
        os.close(fd)
        self._raw = Path(name)
        self.path = Path(f"{name}.vrt")
        self._file: BinaryIO | None = None
        self._crs, self._transform, self._nodata = crs, transform, nodata
        try:
            self._write_vrt({})
            # Unbuffered: a row is one seek and one write of its bytes (Windows has no pwrite).
            self._file = open(self._raw, "r+b", buffering=0)
            self._file.truncate(self.dtype.itemsize * width * height)
        except BaseException:
            self.remove()
            raise

    def _write_vrt(self, metadata: dict[str, str]) -> None:
        size, t, nodata = self.dtype.itemsize, self._transform, self._nodata
        nd = f"    <NoDataValue>{nodata!r}</NoDataValue>\n" if nodata is not None else ""
        srs = (f'  <SRS dataAxisToSRSAxisMapping="1,2">{escape(CRS.from_user_input(self._crs).to_wkt())}</SRS>\n'
               if self._crs is not None else "")
        md = "".join(f'      <MDI key="{escape(k)}">{escape(v)}</MDI>\n' for k, v in metadata.items())
        md = f"    <Metadata>\n{md}    </Metadata>\n" if md else ""
        write_text_atomic(self.path, (
            f'<VRTDataset rasterXSize="{self.width}" rasterYSize="{self.height}">\n{srs}'
            f"  <GeoTransform>{t.c!r}, {t.a!r}, {t.b!r}, {t.f!r}, {t.d!r}, {t.e!r}</GeoTransform>\n"
            f'  <VRTRasterBand dataType="{self._GDAL_TYPES[self.dtype.name]}" band="1" '
            f'subClass="VRTRawRasterBand">\n{nd}{md}'
            f'    <SourceFilename relativeToVRT="1">{escape(self._raw.name)}</SourceFilename>\n'
            f"    <ImageOffset>0</ImageOffset>\n    <PixelOffset>{size}</PixelOffset>\n"
            f"    <LineOffset>{size * self.width}</LineOffset>\n    <ByteOrder>LSB</ByteOrder>\n"
            "  </VRTRasterBand>\n</VRTDataset>\n"))

    def set_statistics(self, count: int, total: float, total_sq: float, low: float, high: float) -> None:
        """Store the band's statistics (GDAL's STATISTICS_* items) from the valid pixels'
        ``count``, sum, sum of squares, minimum and maximum, as a COG copy then keeps them. GDAL's
        COG driver cannot compute them itself from a raw band of this size ("Image file is too
        small"), and the step has every value in hand anyway. Nothing is stored without a valid
        pixel (the step then fails on its own)."""
        if count <= 0:
            return
        n = int(count)
        mean = total / n
        std = float(np.sqrt(max(total_sq / n - mean * mean, 0.0)))
        self._write_vrt({"STATISTICS_MINIMUM": repr(float(low)), "STATISTICS_MAXIMUM": repr(float(high)),
                         "STATISTICS_MEAN": repr(float(mean)), "STATISTICS_STDDEV": repr(std),
                         "STATISTICS_VALID_PERCENT": repr(100.0 * count / (self.width * self.height))})

    def write(self, a: np.ndarray, col_off: int, row_off: int) -> None:
        """Pixels ``a`` (rows x cols, this raster's dtype) at (``col_off``, ``row_off``)."""
        a = np.ascontiguousarray(a, self.dtype)
        h, w = a.shape
        if col_off < 0 or row_off < 0 or col_off + w > self.width or row_off + h > self.height:
            raise ValueError(f"window {w} x {h} at ({col_off}, {row_off}) outside {self.width} x {self.height}")
        f, size = self._file, self.dtype.itemsize
        if w == self.width:
            f.seek(row_off * self.width * size)
            f.write(a.data)
            return
        for i in range(h):
            f.seek(((row_off + i) * self.width + col_off) * size)
            f.write(a[i].data)

    @staticmethod
    def write_rows(path: str | Path, rows: np.ndarray, row_off: int, width: int, dtype: str) -> None:
        """Whole rows ``rows`` at ``row_off`` of the raw scratch of ``width`` px and ``dtype``
        whose VRT is ``path``, from any process that sees the file (a worker writing the rows of
        its own block: one positioned write)."""
        dtype_ = np.dtype(dtype)
        if rows.ndim != 2 or rows.shape[1] != width or rows.dtype != dtype_:
            raise ValueError(f"rows of {rows.shape} {rows.dtype} for a raster {width} px wide of {dtype_}")
        raw = str(path).removesuffix(".vrt")
        start = row_off * width * dtype_.itemsize
        if row_off < 0 or start + rows.nbytes > os.path.getsize(raw):
            raise ValueError(f"rows {row_off}..{row_off + rows.shape[0]} beyond the raster {raw}")
        with open(raw, "r+b", buffering=0) as f:
            f.seek(start)
            f.write(np.ascontiguousarray(rows, dtype_.newbyteorder("<")).data)

    def close(self) -> None:
        """Close for writing (readers open ``path`` with rasterio)."""
        if self._file is not None:
            self._file.close()
            self._file = None

    def remove(self) -> None:
        """Close and delete the pixels, their VRT and what GDAL wrote beside it. A file another
        process still holds open (Windows refuses to delete it; a worker's task outliving a
        cancelled step) is left for the next run into the folder to remove (its name is one of
        runfolder.TEMP_PATTERNS'), so that the step's own error is the one reported."""
        self.close()
        for p in (self.path, self._raw, Path(f"{self.path}.aux.xml")):
            with contextlib.suppress(OSError):
                p.unlink(missing_ok=True)

    def __enter__(self) -> RawScratch:
        return self

    def __exit__(self, *exc) -> None:
        self.remove()


def dom_spec(compress: str = "deflate", quality: int = 90, overview_count: int | None = None,
             acquisition: str | None = None, level: int = DOM_LEVEL) -> CogSpec:
    """An RGB DOM: average overviews, lossless DEFLATE (at ``level``) or JPEG (YCbCr)."""
    tags = software_tags()
    if acquisition:
        tags["ACQUISITION_TIME"] = acquisition
    return CogSpec("average", compress, quality, level=level, overview_count=overview_count,
                   descriptions=("red", "green", "blue"), tags=tags)
