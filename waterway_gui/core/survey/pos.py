"""POS tables: import of CSV files with columns found by header name, and the refined POS CSV."""

from __future__ import annotations

import csv
import io
import re
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..atomic import write_text_atomic
from ..errors import PosError, WaterwayWarning

MAX_POS_BYTES = 200 * 1024 * 1024

_ALIASES = {
    "image": ("image", "name", "file", "filename", "image_name", "imagename", "photo", "sourcefile"),
    "lat": ("lat", "latitude", "gpslatitude", "gps_latitude"),
    "lon": ("lon", "long", "longitude", "gpslongitude", "gps_longitude", "lng"),
    "alt": ("alt", "altitude", "absolutealtitude", "gpsaltitude", "height", "z"),
    "yaw": ("yaw", "gimbalyawdegree", "gimbal_yaw", "heading", "flightyawdegree"),
    "pitch": ("pitch", "gimbalpitchdegree", "gimbal_pitch"),
    "roll": ("roll", "gimbalrolldegree", "gimbal_roll"),
    "omega": ("omega",),
    "phi": ("phi",),
    "kappa": ("kappa",),
    "std_h": ("std_h", "accuracy_h", "horizontal_accuracy", "std_xy", "accuracy_xy"),
    "std_e": ("std_e", "std_x", "std_lon", "rtkstdlon"),
    "std_n": ("std_n", "std_y", "std_lat", "rtkstdlat"),
    "std_v": ("std_v", "std_z", "accuracy_v", "vertical_accuracy", "std_alt", "rtkstdhgt"),
    "std_att": ("std_att", "std_yaw", "accuracy_att"),
    "ground_z": ("ground_z", "ground_elevation"),
}

# Seconds take the letter ``s`` as their mark only after minutes marked ``m`` (``8d 17m 39.3s``):
# elsewhere (``8 deg 17' 39.30 s``) a bare ``s`` may be South, and the angle is refused.
_DMS = re.compile(
    r"^\s*([-+]?\d+(?:\.\d+)?)\s*(?:deg|°|d)?\s*(?:(\d+(?:\.\d+)?)\s*(?:'|′|(m))\s*)?"
    r"(?:(\d+(?:\.\d+)?)\s*(?:\"|″|''|(?(3)s|(?!)))\s*)?([NSEWnsew])?\s*$")


@dataclass
class PosRecord:
    """One row of a POS table: geographic position, DJI angles, optional accuracies."""

    image: str
    lat: float
    lon: float
    alt: float | None
    yaw: float | None = None
    pitch: float | None = None
    roll: float | None = None
    std_h: float | None = None
    std_v: float | None = None
    std_att: float | None = None
    ground_z: float | None = None   # ground elevation the table's altitudes refer to (refined POS)


def parse_angle(text: str) -> float:
    """Decimal degrees or a DMS string (``8 deg 17' 39.30" S``) to signed decimal degrees."""
    s = str(text).strip()
    if not s:
        raise ValueError("empty")
    try:
        v = float(s)
    except ValueError:
        m = _DMS.match(s)
        if not m:
            raise ValueError(f"not an angle: {s!r}") from None
        deg, mins, _, secs, hemi = m.groups()
        if float(mins or 0) >= 60 or float(secs or 0) >= 60:
            raise ValueError(f"minutes and seconds must be below 60: {s!r}") from None
        v = abs(float(deg)) + float(mins or 0) / 60 + float(secs or 0) / 3600
        if deg.startswith("-") or (hemi and hemi.upper() in "SW"):
            v = -v
    if not np.isfinite(v):
        raise ValueError(f"not finite: {s!r}")
    return v


def _columns(header: list[str]) -> dict[str, int]:
    norm = [h.strip().lower().replace(" ", "") for h in header]
    found: dict[str, int] = {}
    for key, names in _ALIASES.items():
        for name in names:
            if name in norm:
                found[key] = norm.index(name)
                break
    return found


# Domain of each numeric column: (low, high, low end open).
_DOMAIN = {"lat": (-90.0, 90.0, False), "lon": (-180.0, 180.0, False),
           "alt": (-1000.0, 100_000.0, False), "ground_z": (-1000.0, 100_000.0, False),
           **{k: (-360.0, 360.0, False) for k in ("yaw", "pitch", "roll", "omega", "phi", "kappa")},
           **{k: (0.0, 10_000.0, True) for k in ("std_h", "std_e", "std_n", "std_v", "std_att")}}


def _opt(row: list[str], cols: dict[str, int], key: str, header: list[str] | None = None) -> float | None:
    """The value of column ``key`` in ``row`` (None if empty), checked against its domain."""
    i = cols.get(key)
    if i is None or i >= len(row) or not row[i].strip():
        return None
    name = header[i].strip() if header and i < len(header) else key
    try:
        v = parse_angle(row[i]) if key in ("lat", "lon") else float(row[i])
    except ValueError as exc:
        raise ValueError(f"column {name}: {exc}") from None
    lo, hi, open_low = _DOMAIN.get(key, (-np.inf, np.inf, False))
    if not np.isfinite(v):
        raise ValueError(f"column {name}: {row[i].strip()!r} is not a finite number")
    if open_low and v <= lo:
        raise ValueError(f"column {name}: {v:g} is not positive")
    if not lo <= v <= hi:
        raise ValueError(f"column {name}: {v:g} is outside {lo:g}..{hi:g}")
    return v


def _read_rows(text: str, path: Path) -> list[tuple[int, list[str]]]:
    """CSV rows with their line numbers; malformed CSV raises :class:`PosError`."""
    try:
        dialect = csv.Sniffer().sniff(text[:4096], delimiters=",;\t")
    except csv.Error:
        dialect = csv.excel
    reader = csv.reader(io.StringIO(text, newline=""), dialect)
    rows = []
    try:
        for row in reader:
            rows.append((reader.line_num, row))
    except csv.Error as exc:
        raise PosError(f"malformed CSV at line {reader.line_num} ({exc})", path) from None
    return rows


def read_pos_csv(path: str | Path) -> dict[str, PosRecord]:
    """Read a POS CSV keyed by image file name; broken rows are skipped with a warning.

    Every cell is checked against its column's domain (latitude and longitude ranges, DMS
    minutes and seconds below 60, finite angles and altitudes, accuracies positive and finite);
    a row that fails is broken, and the warning names its line and column. Raises
    :class:`PosError` if the file is unreadable or not CSV, lacks the required columns, lists
    an image twice (naming both lines) or has no usable row.
    """
    path = Path(path)
    try:
        if path.stat().st_size > MAX_POS_BYTES:
            raise PosError(f"file too large ({path.stat().st_size} bytes)", path)
        text = path.read_text(encoding="utf-8-sig", errors="strict")
    except UnicodeDecodeError as exc:
        raise PosError("not a text CSV file", path) from exc
    except OSError as exc:
        raise PosError(f"cannot read ({exc.strerror or exc})", path) from exc
    if "\x00" in text:
        raise PosError("not a text CSV file (NUL bytes)", path)
    rows = _read_rows(text, path)
    if not rows:
        raise PosError("empty file", path)
    header = rows[0][1]
    cols = _columns(header)
    missing = [k for k in ("image", "lat", "lon") if k not in cols]
    if missing:
        shown = str(header) if len(str(header)) <= 200 else str(header)[:200] + "..."
        raise PosError(f"missing column(s) {', '.join(missing)} in header {shown}", path)
    table: dict[str, PosRecord] = {}
    line_of: dict[str, int] = {}
    bad: list[str] = []
    for lineno, row in rows[1:]:
        if not any(c.strip() for c in row):
            continue
        try:
            name = Path(row[cols["image"]].strip().replace("\\", "/")).name
            lat, lon = _opt(row, cols, "lat", header), _opt(row, cols, "lon", header)
            if lat is None or lon is None or not name:
                raise ValueError("missing image name or coordinates")
            alt = _opt(row, cols, "alt", header)
            yaw, pitch, roll = (_opt(row, cols, k, header) for k in ("yaw", "pitch", "roll"))
            if yaw is None and "kappa" in cols:
                yaw, pitch, roll = _from_opk(*(_opt(row, cols, k, header) or 0.0
                                               for k in ("omega", "phi", "kappa")))
            std_h = _opt(row, cols, "std_h", header)
            se, sn = _opt(row, cols, "std_e", header), _opt(row, cols, "std_n", header)
            if std_h is None and se is not None and sn is not None:
                std_h = float(np.hypot(se, sn) / np.sqrt(2))
            ground_z = _opt(row, cols, "ground_z", header)
            std_v, std_att = _opt(row, cols, "std_v", header), _opt(row, cols, "std_att", header)
        except (ValueError, IndexError) as exc:
            bad.append(f"line {lineno}: {exc}")
            continue
        if name in line_of:
            raise PosError(f"image {name} is listed twice (lines {line_of[name]} and {lineno})", path)
        line_of[name] = lineno
        table[name] = PosRecord(name, lat, lon, alt, yaw, pitch, roll, std_h, std_v, std_att, ground_z)
    if not table:
        raise PosError("no usable row" + (f" ({len(bad)} broken: {'; '.join(bad[:3])})" if bad else ""), path)
    if bad:
        warnings.warn(f"{path}: {len(bad)} broken row(s) skipped ({'; '.join(bad[:3])})",
                      WaterwayWarning, stacklevel=2)
    return table


def _from_opk(omega: float, phi: float, kappa: float) -> tuple[float, float, float]:
    """Photogrammetric omega/phi/kappa (grid frame) to DJI yaw/pitch/roll (convergence ignored)."""
    from .pose import _rx, _ry, _rz, dji_from_rotation

    r = _rx(np.radians(omega)) @ _ry(np.radians(phi)) @ _rz(np.radians(kappa))
    return dji_from_rotation(r @ np.diag([1.0, -1.0, -1.0]))


POS_COLUMNS = ["image", "lat", "lon", "alt", "yaw", "pitch", "roll", "std_h", "std_v", "std_att", "ground_z"]


def write_pos_csv(path: str | Path, records: list[PosRecord]) -> None:
    """Write a POS table in the project's columns (readable back by :func:`read_pos_csv`)."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(POS_COLUMNS)
    for r in records:
        w.writerow([r.image, f"{r.lat:.10f}", f"{r.lon:.10f}", f"{r.alt:.4f}", f"{r.yaw:.5f}",
                    f"{r.pitch:.5f}", f"{r.roll:.5f}"] +
                   ["" if v is None else f"{v:.5f}" for v in (r.std_h, r.std_v, r.std_att)] +
                   ["" if r.ground_z is None else f"{r.ground_z:.4f}"])
    write_text_atomic(path, buf.getvalue())
