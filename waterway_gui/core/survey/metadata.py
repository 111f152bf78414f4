"""Reading EXIF and XMP (DJI ``drone-dji:``, senseFly ``Camera:``) from drone images.

XMP is untrusted input: it is parsed with defusedxml, which rejects DTDs and entity expansion.
"""

from __future__ import annotations

import math
import os
import re
from dataclasses import dataclass, field
from datetime import datetime
from pathlib import Path
from typing import Any

import defusedxml.ElementTree as SafeET
from defusedxml import DefusedXmlException
from PIL import ExifTags, Image, UnidentifiedImageError

from ..errors import SurveyError

_XMP_NAMESPACES = {
    "http://www.dji.com/drone-dji/1.0/": "dji",
    "http://ns.sensefly.com/Camera/1.0/": "camera",
    "http://pix4d.com/camera/1.0/": "camera",
}
MAX_IMAGE_PIXELS = 250_000_000


@dataclass
class ImageMeta:
    """Everything read from one image file, before any interpretation."""

    path: Path
    width: int
    height: int
    exif: dict[str, Any] = field(default_factory=dict)
    gps: dict[str, Any] = field(default_factory=dict)
    xmp: dict[str, str] = field(default_factory=dict)


def _find_xmp_packet(data: bytes) -> bytes | None:
    end = data.find(b"</x:xmpmeta>")
    if end < 0:
        return None
    start_meta = data.rfind(b"<x:xmpmeta", 0, end)
    if start_meta < 0:
        return None
    # Keep any DOCTYPE/entity declarations in front of the packet so defusedxml can reject them.
    starts = [i for i in (data.rfind(b"<!DOCTYPE", 0, start_meta),) if i >= 0 and start_meta - i < 65536]
    start = min(starts) if starts else start_meta
    return data[start:end + len(b"</x:xmpmeta>")]


def parse_xmp(packet: bytes | str, path: Path | None = None) -> dict[str, str]:
    """Attributes and simple elements of the DJI/senseFly namespaces, keyed by local name."""
    if isinstance(packet, str):
        packet = packet.encode("utf-8")
    try:
        root = SafeET.fromstring(packet)
    except DefusedXmlException as exc:
        raise SurveyError(f"XMP rejected as unsafe ({type(exc).__name__})", path) from exc
    except (SafeET.ParseError, ValueError, LookupError) as exc:
        # ValueError: a multi-byte encoding declared; LookupError: an unknown one.
        raise SurveyError(f"malformed XMP ({exc})", path) from exc
    values: dict[str, str] = {}
    for elem in root.iter():
        for key, value in elem.attrib.items():
            ns, _, local = key[1:].partition("}") if key.startswith("{") else ("", "", key)
            if ns in _XMP_NAMESPACES:
                values[local] = value.strip()
        tag = elem.tag
        if isinstance(tag, str) and tag.startswith("{"):
            ns, _, local = tag[1:].partition("}")
            text = (elem.text or "").strip()
            if ns in _XMP_NAMESPACES and text and local not in values:
                values[local] = text
    return values


def _exif_value(value: Any) -> Any:
    if isinstance(value, bytes):
        return value
    if isinstance(value, str):
        return value.replace("\x00", "").strip()
    if isinstance(value, tuple):
        return tuple(_exif_value(v) for v in value)
    try:
        return float(value) if not isinstance(value, int) else value
    except (TypeError, ValueError):
        return value


_GDAL_NUM = re.compile(r"\(([-+0-9.eE]+)\)")


def _gdal_exif(xml_text: str, path: Path) -> tuple[dict[str, Any], dict[str, Any]]:
    """EXIF items from a GDALMetadata TIFF tag (how GDAL-written TIFFs carry EXIF)."""
    try:
        root = SafeET.fromstring(xml_text)
    except (DefusedXmlException, SafeET.ParseError, ValueError, LookupError):
        return {}, {}
    exif: dict[str, Any] = {}
    gps: dict[str, Any] = {}
    for item in root.iter("Item"):
        name = item.get("name", "")
        if not name.startswith("EXIF_"):
            continue
        key, text = name[5:], (item.text or "").strip()
        nums = [float(x) for x in _GDAL_NUM.findall(text)]
        value: Any = (nums[0] if len(nums) == 1 else tuple(nums)) if nums else text
        (gps if key.startswith("GPS") else exif)[key] = value
    return exif, gps


_TAIL_BYTES = 1 << 16


def _jpeg_complete(path: Path) -> bool:
    """True if a JPEG ends with its end-of-image marker, or, when other data follows the image
    (some cameras append some), if it decodes without running out of data."""
    with open(path, "rb") as fh:
        fh.seek(0, os.SEEK_END)
        fh.seek(max(0, fh.tell() - _TAIL_BYTES))
        tail = fh.read()
    if tail.rstrip(b"\x00").endswith(b"\xff\xd9"):
        return True
    try:
        with Image.open(path) as im:
            im.load()
    except (OSError, SyntaxError, ValueError, Image.DecompressionBombError):
        return False
    return True


def _tiff_complete(im: Image.Image, size: int) -> bool:
    """True if every strip or tile of the first TIFF image lies inside the file."""
    tags = getattr(im, "tag_v2", {})
    for offsets_tag, counts_tag in ((273, 279), (324, 325)):
        offsets, counts = tags.get(offsets_tag), tags.get(counts_tag)
        if offsets is None or counts is None:
            continue
        offsets = offsets if isinstance(offsets, tuple) else (offsets,)
        counts = counts if isinstance(counts, tuple) else (counts,)
        return all(int(o) + int(c) <= size for o, c in zip(offsets, counts))
    return True


def _check_complete(im: Image.Image, path: Path) -> None:
    if im.format in ("JPEG", "MPO") and not _jpeg_complete(path):
        raise SurveyError("truncated JPEG: the file ends before its image data does (partial copy?)", path)
    if im.format == "TIFF" and not _tiff_complete(im, path.stat().st_size):
        raise SurveyError("truncated TIFF: image data runs past the end of the file (partial copy?)", path)


def check_complete(path: str | Path) -> None:
    """Raise :class:`SurveyError` naming the file if an image is unreadable or cut short.

    OpenCV decodes a truncated JPEG without an error (libjpeg only prints "Premature end of JPEG
    file") and fills the rest of the frame with grey; check a file with this before decoding.
    """
    path = Path(path)
    try:
        with Image.open(path) as im:
            _check_complete(im, path)
    except SurveyError:
        raise
    except Image.DecompressionBombError as exc:
        raise SurveyError(f"image too large, refused as a possible decompression bomb ({exc})", path) from exc
    except (UnidentifiedImageError, OSError, SyntaxError, ValueError) as exc:
        raise SurveyError(f"not a readable image ({exc})", path) from exc


def read_image_meta(path: str | Path) -> ImageMeta:
    """Read size, EXIF, GPS and XMP of an image; raise :class:`SurveyError` if it is unreadable,
    cut short (see :func:`check_complete`) or too large."""
    path = Path(path)
    try:
        with Image.open(path) as im:
            width, height = im.size
            if width * height > MAX_IMAGE_PIXELS:
                raise SurveyError(f"image too large ({width}x{height} px)", path)
            _check_complete(im, path)
            raw = im.getexif()
            exif = {ExifTags.TAGS.get(k, str(k)): _exif_value(v) for k, v in raw.items()
                    if k not in (0x927C, 0x9C9C, 0x9C9E)}
            exif.update({ExifTags.TAGS.get(k, str(k)): _exif_value(v)
                         for k, v in raw.get_ifd(0x8769).items() if k not in (0x927C, 0x9286)})
            gps = {ExifTags.GPSTAGS.get(k, str(k)): _exif_value(v)
                   for k, v in raw.get_ifd(0x8825).items()}
            gdal_xml = raw.get(42112) or getattr(im, "tag_v2", {}).get(42112)
            if gdal_xml:
                g_exif, g_gps = _gdal_exif(str(gdal_xml), path)
                exif = {**g_exif, **exif}
                gps = gps or g_gps
            xmp_raw = im.info.get("xmp") or im.info.get("XML:com.adobe.xmp")
    except SurveyError:
        raise
    except Image.DecompressionBombError as exc:
        raise SurveyError(f"image too large, refused as a possible decompression bomb ({exc})", path) from exc
    except (UnidentifiedImageError, OSError, SyntaxError, ValueError) as exc:
        raise SurveyError(f"not a readable image ({exc})", path) from exc
    packet = None
    if xmp_raw:
        packet = _find_xmp_packet(xmp_raw if isinstance(xmp_raw, bytes) else xmp_raw.encode())
    if packet is None and path.suffix.lower() in (".jpg", ".jpeg"):
        with open(path, "rb") as fh:
            packet = _find_xmp_packet(fh.read(1 << 20))
    xmp = parse_xmp(packet, path) if packet else {}
    return ImageMeta(path, width, height, exif, gps, xmp)


GPS_NUMBERS = ("GPSLatitude", "GPSLongitude", "GPSAltitude")


def check_finite(meta: ImageMeta) -> None:
    """Raise :class:`SurveyError` naming the file and the tag when an XMP or GPS number is not
    finite (``GimbalYawDegree="inf"``): damaged metadata, which read as it is gives a NaN
    attitude listed as ``nan`` and refused later for a reason that is not the cause."""
    numbers = [(f"XMP {k}", v) for k, v in meta.xmp.items()]
    numbers += [(f"EXIF {k}", v) for k, value in meta.gps.items() if k in GPS_NUMBERS
                for v in (value if isinstance(value, tuple) else (value,))]
    for tag, v in numbers:
        if isinstance(v, bytes):
            continue
        try:
            f = float(v)
        except (TypeError, ValueError, OverflowError):
            continue
        if not math.isfinite(f):
            raise SurveyError(f"{tag} is {str(v)!r}, not a finite number (damaged metadata): repair the "
                              "metadata or leave the frame out", meta.path)


def gps_degrees(value: Any, ref: Any) -> float | None:
    """EXIF GPS (deg, min, sec) rationals plus N/S/E/W reference to signed decimal degrees."""
    if value is None:
        return None
    try:
        parts = [float(v) for v in (value if isinstance(value, tuple) else (value,))]
    except (TypeError, ValueError):
        return None
    if any(p != p for p in parts):
        return None
    deg = parts[0] + (parts[1] / 60 if len(parts) > 1 else 0) + (parts[2] / 3600 if len(parts) > 2 else 0)
    if isinstance(ref, bytes):
        ref = ref.decode(errors="ignore")
    if str(ref).strip().upper() in ("S", "W"):
        deg = -deg
    return deg


def exif_datetime(exif: dict[str, Any]) -> datetime | None:
    """DateTimeOriginal with SubSecTimeOriginal, or None."""
    text = exif.get("DateTimeOriginal") or exif.get("DateTime")
    if not text:
        return None
    try:
        dt = datetime.strptime(str(text)[:19], "%Y:%m:%d %H:%M:%S")
    except ValueError:
        return None
    sub = str(exif.get("SubsecTimeOriginal") or exif.get("SubSecTimeOriginal") or "").strip()
    if sub.isdigit():
        dt = dt.replace(microsecond=int(float("0." + sub) * 1e6))
    return dt
