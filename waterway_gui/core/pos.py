"""POS tables: import of CSV files with columns found by header name, and the refined POS CSV."""

from __future__ import annotations

import csv
import io
import re
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .atomic import write_text_atomic
from .errors import PosError, WaterwayWarning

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

_DMS = re.compile(
    r"^\s*([-+]?\d+(?:\.\d+)?)\s*(?:deg|°|d)?\s*(?:(\d+(?:\.\d+)?)\s*(?:'|′|m)\s*)?"
    r"(?:(\d+(?:\.\d+)?)\s*(?:\"|″|''|s)\s*)?([NSEWnsew])?\s*$")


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
        deg, mins, secs, hemi = m.groups()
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


def _opt(row: list[str], cols: dict[str, int], key: str) -> float | None:
    i = cols.get(key)
    if i is None or i >= len(row) or not row[i].strip():
        return None
    return parse_angle(row[i]) if key in ("lat", "lon") else float(row[i])


def read_pos_csv(path: str | Path) -> dict[str, PosRecord]:
    """Read a POS CSV keyed by image file name; broken rows are skipped with a warning.

    Raises :class:`PosError` if the file is unreadable, lacks the required columns or has no
    usable row.
    """
    path = Path(path)
    try:
        if path.stat().st_size > MAX_POS_BYTES:
            raise PosError(f"file too large ({path.stat().st_size} bytes)", path)
        text = path.read_text(encoding="utf-8-sig", errors="strict")
    except UnicodeDecodeError as exc:
        raise PosError("not a text CSV file", path) from exc
    except OSError as exc:
        raise PosError(f"cannot read ({exc.strerror})", path) from exc
    try:
        dialect = csv.Sniffer().sniff(text[:4096], delimiters=",;\t")
    except csv.Error:
        dialect = csv.excel
    rows = list(csv.reader(io.StringIO(text), dialect))
    if not rows:
        raise PosError("empty file", path)
    cols = _columns(rows[0])
    missing = [k for k in ("image", "lat", "lon") if k not in cols]
    if missing:
        raise PosError(f"missing column(s) {', '.join(missing)} in header {rows[0]}", path)
    table: dict[str, PosRecord] = {}
    bad: list[str] = []
    for lineno, row in enumerate(rows[1:], start=2):
        if not any(c.strip() for c in row):
            continue
        try:
            name = Path(row[cols["image"]].strip().replace("\\", "/")).name
            lat, lon = _opt(row, cols, "lat"), _opt(row, cols, "lon")
            if lat is None or lon is None or not name:
                raise ValueError("missing image name or coordinates")
            if not (-90 <= lat <= 90 and -180 <= lon <= 180):
                raise ValueError(f"coordinates out of range ({lat}, {lon})")
            alt = _opt(row, cols, "alt")
            yaw, pitch, roll = (_opt(row, cols, k) for k in ("yaw", "pitch", "roll"))
            if yaw is None and "kappa" in cols:
                yaw, pitch, roll = _from_opk(*(_opt(row, cols, k) or 0.0 for k in ("omega", "phi", "kappa")))
            std_h = _opt(row, cols, "std_h")
            se, sn = _opt(row, cols, "std_e"), _opt(row, cols, "std_n")
            if std_h is None and se is not None and sn is not None:
                std_h = float(np.hypot(se, sn) / np.sqrt(2))
            ground_z = _opt(row, cols, "ground_z")
            vals = [v for v in (alt, yaw, pitch, roll, std_h, ground_z) if v is not None]
            if not all(np.isfinite(vals)):
                raise ValueError("NaN or infinite value")
        except (ValueError, IndexError) as exc:
            bad.append(f"line {lineno}: {exc}")
            continue
        table[name] = PosRecord(name, lat, lon, alt, yaw, pitch, roll, std_h,
                                _opt(row, cols, "std_v"), _opt(row, cols, "std_att"), ground_z)
    if bad:
        warnings.warn(f"{path}: {len(bad)} broken row(s) skipped ({'; '.join(bad[:3])})",
                      WaterwayWarning, stacklevel=2)
    if not table:
        raise PosError("no usable row", path)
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
