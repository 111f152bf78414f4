"""A survey: the images of one flight, their POS (from metadata or a CSV), camera and strips."""

from __future__ import annotations

import fnmatch
import re
import warnings
from dataclasses import dataclass, field, replace
from datetime import datetime
from pathlib import Path

import numpy as np

from ..errors import CameraError, PosError, SurveyError, WaterwayWarning
from .camera import Camera, focal_from_35mm, load_camera
from .geodesy import WorkingCRS
from .metadata import ImageMeta, check_finite, exif_datetime, gps_degrees, read_image_meta
from .pos import PosRecord, read_pos_csv
from .pose import Pose
from .sensors import assumed_native_frame, fit_to_image, sensor_camera

IMAGE_SUFFIXES = (".jpg", ".jpeg", ".tif", ".tiff")
# Non-RTK defaults (1 sigma) for a consumer DJI POS: GNSS metres, gimbal degrees.
DEFAULT_STD_H = 1.5
DEFAULT_STD_V = 1.0
DEFAULT_STD_ATT = 1.5
ASSUMED_STD_ATT = 6.0   # degrees, when the attitude is assumed (no usable gimbal angles)


def _num(values: dict, *keys: str) -> float | None:
    for k in keys:
        v = values.get(k)
        if v is None or v == "":
            continue
        try:
            f = float(v)
        except (TypeError, ValueError):
            continue
        if f == f:
            return f
    return None


@dataclass
class Exposure:
    """One image with its POS (geographic position, DJI angles) as recorded or refined."""

    name: str
    path: Path
    width: int
    height: int
    lat: float
    lon: float
    alt: float
    yaw: float
    pitch: float
    roll: float
    time: datetime | None = None
    rel_alt: float | None = None
    std_h: float = DEFAULT_STD_H
    std_v: float = DEFAULT_STD_V
    std_att: float = DEFAULT_STD_ATT
    rtk_flag: int | None = None
    make: str = ""
    model: str = ""
    strip: int = 0
    warnings: list[str] = field(default_factory=list)


def camera_from_meta(meta: ImageMeta) -> Camera:
    """Intrinsics of a file, from the first source it has, recorded in ``Camera.source``.

    In order: the XMP calibration (``CalibratedFocalLength``, ``CalibratedOpticalCenterX/Y``,
    ``DewarpData``), the sensor table by EXIF Model (:mod:`.sensors`), the EXIF focal plane
    resolution, and last the 35 mm equivalent on the assumed native frame, a guess that warns.
    """
    x, e, w, h = meta.xmp, meta.exif, meta.width, meta.height
    name = f"{e.get('Make', '')} {e.get('Model', '')}".strip() or "camera"
    cal_f = _num(x, "CalibratedFocalLength")
    cal_cx, cal_cy = _num(x, "CalibratedOpticalCenterX"), _num(x, "CalibratedOpticalCenterY")
    dewarp = x.get("DewarpData", "")
    if cal_f and cal_cx and cal_cy:
        # The calibration describes the native sensor, whose nominal centre the optical centre
        # tags hold; DewarpData gives the principal point as an offset from that centre. The
        # file may have been downsampled or cropped since.
        native_w, native_h = 2 * cal_cx, 2 * cal_cy
        fx = fy = cal_f
        cx, cy, k = cal_cx, cal_cy, [0.0] * 5
        tags = "CalibratedFocalLength, CalibratedOpticalCenterX/Y"
        try:
            vals = [float(t) for t in dewarp.split(";", 1)[1].split(",")] if ";" in dewarp else []
        except ValueError:
            vals = []
        if len(vals) >= 9:
            fx, fy = vals[0], vals[1]
            cx, cy = native_w / 2 + vals[2], native_h / 2 + vals[3]
            k = vals[4:9]
            tags = "CalibratedFocalLength, DewarpData"
        # DJI optical centres are measured from the image corner (width/2 at the centre);
        # ours from the centre of the top-left pixel.
        native = Camera(int(round(native_w)), int(round(native_h)), fx, fy, cx - 0.5, cy - 0.5,
                        k1=k[0], k2=k[1], p1=k[2], p2=k[3], k3=k[4], name=name,
                        source=f"XMP calibration ({tags})")
        return fit_to_image(native, w, h)
    f_mm = _num(e, "FocalLength")
    table = sensor_camera(str(e.get("Model", "")), w, h, f_mm, name=name)
    if table is not None:
        return table
    res = _num(e, "FocalPlaneXResolution")
    unit = {2: 25.4, 3: 10.0, 4: 1.0}.get(int(_num(e, "FocalPlaneResolutionUnit") or 2), 25.4)
    exif_w = _num(e, "ExifImageWidth", "PixelXDimension") or w
    f35 = _num(e, "FocalLengthIn35mmFilm")
    if f_mm and res:
        f = f_mm * res / unit * (w / exif_w)
        source = "EXIF focal plane resolution"
    elif f35:
        nw, nh = assumed_native_frame(w, h)
        f = focal_from_35mm(f35, nw, nh)
        source = "35 mm equivalent (guess)"
        warnings.warn(f"{meta.path.name}: {name} has no calibration tags, is not in the sensor table "
                      f"and has no focal plane resolution: the focal length {f:.0f} px is a guess from "
                      f"the {f35:g} mm equivalent on an assumed {nw:.0f}x{nh:.0f} native frame; give a "
                      "camera JSON file", WaterwayWarning, stacklevel=2)
    else:
        raise CameraError("no focal length in EXIF/XMP; give a camera JSON file", meta.path)
    return Camera(w, h, f, f, (w - 1) / 2, (h - 1) / 2, name=name, source=source)


def exposure_from_meta(meta: ImageMeta) -> Exposure:
    """Interpret metadata as a POS record, applying the known DJI firmware quirks."""
    x, e, g = meta.xmp, meta.exif, meta.gps
    notes: list[str] = []
    lat = _num(x, "GpsLatitude", "Latitude")
    lon = _num(x, "GpsLongitude", "GpsLongtitude", "Longitude")
    if lat is None or lon is None:
        lat = gps_degrees(g.get("GPSLatitude"), g.get("GPSLatitudeRef"))
        lon = gps_degrees(g.get("GPSLongitude"), g.get("GPSLongitudeRef"))
    if lat is None or lon is None or (lat == 0 and lon == 0):
        raise PosError("no GPS position in EXIF or XMP", meta.path)
    alt = _num(x, "AbsoluteAltitude")
    if alt is None:
        alt = _num(g, "GPSAltitude")
        ref = g.get("GPSAltitudeRef")
        if alt is not None and ref in (b"\x01", 1):
            alt = -alt
    if alt is None:
        raise PosError("no altitude in EXIF or XMP", meta.path)
    rel = _num(x, "RelativeAltitude")
    gimbal = [_num(x, f"Gimbal{a}Degree") for a in ("Yaw", "Pitch", "Roll")]
    flight = [_num(x, f"Flight{a}Degree") for a in ("Yaw", "Pitch", "Roll")]
    sensefly = [_num(x, a) for a in ("Yaw", "Pitch", "Roll")]
    if all(v is not None for v in gimbal) and any(v != 0 for v in gimbal):
        yaw, pitch, roll = gimbal
    elif all(v is not None for v in gimbal) and flight[0] is not None:
        yaw, pitch, roll = flight[0], -90.0, 0.0
        notes.append("gimbal angles all 0.00 (firmware quirk): flight yaw used, nadir camera assumed")
    elif sensefly[0] is not None:
        # senseFly: Pitch/Roll are deviations from nadir, Yaw the heading.
        yaw, pitch, roll = sensefly[0], -90.0 + (sensefly[1] or 0.0), sensefly[2] or 0.0
    elif flight[0] is not None:
        yaw, pitch, roll = flight[0], -90.0, 0.0
        notes.append("no gimbal angles: flight yaw used, nadir camera assumed")
    else:
        yaw, pitch, roll = 0.0, -90.0, 0.0
        notes.append("no attitude in metadata: nadir, yaw 0 assumed")
    if abs(abs(roll) - 180.0) < 5.0:
        # M3E quirk: roll +-180 with yaw+180 describes the same nadir view.
        yaw, roll = yaw + 180.0, roll - 180.0 * np.sign(roll)
        notes.append("roll ±180 with yaw+180 normalised")
    yaw = (yaw + 180.0) % 360.0 - 180.0
    exp = Exposure(meta.path.name, meta.path, meta.width, meta.height, lat, lon, alt, yaw, pitch,
                   roll, time=exif_datetime(e), rel_alt=rel, make=str(e.get("Make", "")),
                   model=str(e.get("Model", "")), warnings=notes)
    if any("assumed" in n for n in notes):
        # The attitude is a guess (nadir): let the refinement move it further than a gimbal's.
        exp.std_att = ASSUMED_STD_ATT
    flag = _num(x, "RtkFlag")
    if flag is not None:
        exp.rtk_flag = int(flag)
        std_lon, std_lat, std_hgt = (_num(x, k) for k in ("RtkStdLon", "RtkStdLat", "RtkStdHgt"))
        if flag >= 16 and std_lon and std_lat:
            exp.std_h = float(np.hypot(std_lon, std_lat) / np.sqrt(2))
            exp.std_v = std_hgt or exp.std_v
    acc_h, acc_v = _num(x, "GPSXYAccuracy"), _num(x, "GPSZAccuracy")
    if acc_h:
        exp.std_h = acc_h
    if acc_v:
        exp.std_v = acc_v
    return exp


def detect_strips(e: np.ndarray, n: np.ndarray, turn_deg: float = 45.0) -> np.ndarray:
    """Strip index per exposure (in time order) from changes of the course over ground.

    Consecutive legs with a similar course form a strip; a single leg between two strips (the
    turn) is a transition, and each exposure takes the strip of the leg that brought it in, unless
    that leg is a transition.
    """
    count = len(e)
    if count < 3:
        return np.zeros(count, dtype=int)
    course = np.degrees(np.arctan2(np.diff(e), np.diff(n)))
    group = np.zeros(len(course), dtype=int)
    ref = course[0]
    for i in range(1, len(course)):
        if abs((course[i] - ref + 180) % 360 - 180) > turn_deg:
            group[i] = group[i - 1] + 1
            ref = course[i]
        else:
            group[i] = group[i - 1]
    sizes = np.bincount(group)
    transition = (sizes[group] == 1) & (np.arange(len(course)) > 0) & (np.arange(len(course)) < len(course) - 1)
    leg = np.empty(count, dtype=int)
    leg[0] = group[0]
    for i in range(1, count):
        incoming = i - 1
        if transition[incoming] and i < count - 1:
            leg[i] = group[i]
        else:
            leg[i] = group[incoming]
    return np.unique(leg, return_inverse=True)[1]


@dataclass
class Survey:
    """A flight: exposures in time order, camera, working CRS and ground reference."""

    folder: Path
    exposures: list[Exposure]
    camera: Camera
    crs: WorkingCRS
    ground_z: float
    skipped: list[str] = field(default_factory=list)
    ground_slope: tuple[float, float] = (0.0, 0.0)    # dz/dE, dz/dN of the ground plane through
    ground_origin: tuple[float, float] = (0.0, 0.0)   # ground_z at this grid point (a refined POS)

    @property
    def names(self) -> list[str]:
        return [x.name for x in self.exposures]

    def grid_positions(self) -> np.ndarray:
        """(N, 3) camera centres in the working CRS (E, N, altitude)."""
        lat = np.array([x.lat for x in self.exposures])
        lon = np.array([x.lon for x in self.exposures])
        e, n = self.crs.to_grid(lat, lon)
        return np.stack([e, n, [x.alt for x in self.exposures]], axis=1)

    def poses(self) -> list[Pose]:
        """Grid poses of every exposure (convergence applied)."""
        pos = self.grid_positions()
        out = []
        for x, p in zip(self.exposures, pos):
            gamma = float(self.crs.convergence_deg(x.lat, x.lon))
            out.append(Pose.from_dji(p[0], p[1], p[2], x.yaw, x.pitch, x.roll, gamma))
        return out

    def with_pos(self, table: dict[str, PosRecord], source: str = "POS table") -> Survey:
        """A copy whose exposures take position/attitude from a POS table (by image name)."""
        new = []
        missing = []
        for x in self.exposures:
            rec = table.get(x.name) or table.get(Path(x.name).stem)
            if rec is None:
                missing.append(x.name)
                continue
            new.append(replace(x, lat=rec.lat, lon=rec.lon, alt=rec.alt if rec.alt is not None else x.alt,
                               yaw=rec.yaw if rec.yaw is not None else x.yaw,
                               pitch=rec.pitch if rec.pitch is not None else x.pitch,
                               roll=rec.roll if rec.roll is not None else x.roll,
                               std_h=rec.std_h or x.std_h, std_v=rec.std_v or x.std_v,
                               std_att=rec.std_att or x.std_att, warnings=list(x.warnings)))
        if not new:
            raise PosError(f"no image of the survey is listed in the {source}")
        if missing:
            warnings.warn(f"{len(missing)} images not in the {source}, left out: "
                          f"{', '.join(missing[:5])}", WaterwayWarning, stacklevel=2)
        return replace(self, exposures=new, skipped=self.skipped + missing)


def list_images(folder: Path) -> list[Path]:
    """Image files of a survey folder, sorted by name."""
    return sorted(p for p in folder.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES and p.is_file())


# DJI multi-sensor payloads (M3T, M30T, H20T) write each exposure once per sensor: _W wide,
# _Z zoom, _T thermal, _V visible; the wide camera is the mapping camera.
DJI_WIDE = re.compile(r"_W\.(jpe?g|tiff?)$", re.IGNORECASE)


def matches_camera(name: str, pattern: str) -> bool:
    """Whether an image file name belongs to the camera ``pattern``: a glob (``*_W.JPG``) or a
    part of the name (``_W``), case-insensitive."""
    if any(c in pattern for c in "*?["):
        return fnmatch.fnmatch(name.lower(), pattern.lower())
    return pattern.lower() in name.lower()


def _one_camera(exposures: list[Exposure], folder: Path) -> tuple[list[Exposure], list[str]]:
    """Frames of one camera when a folder holds several (image sizes differ): the DJI wide
    camera (``_W``) if there is one, else the camera with the most frames; the others are left
    out with a warning."""
    groups: dict[tuple[int, int], list[Exposure]] = {}
    for x in exposures:
        groups.setdefault((x.width, x.height), []).append(x)
    if len(groups) == 1:
        return exposures, []
    wide = [k for k, g in groups.items() if all(DJI_WIDE.search(x.name) for x in g)]
    key = wide[0] if len(wide) == 1 else max(groups, key=lambda k: (len(groups[k]), k[0] * k[1]))
    left = [x.name for k, g in groups.items() if k != key for x in g]
    why = "the DJI wide camera (_W)" if wide else "the camera with the most frames"
    warnings.warn(f"{folder}: images of {len(groups)} cameras (sizes {sorted(groups)}); mapping {why}, "
                  f"{groups[key][0].width}x{groups[key][0].height}, and leaving out {len(left)} frame(s) "
                  f"({', '.join(left[:3])}{' …' if len(left) > 3 else ''}): choose another with --camera PATTERN",
                  WaterwayWarning, stacklevel=3)
    return groups[key], left


def read_survey(folder: str | Path, pos_csv: str | Path | None = None,
                camera_json: str | Path | None = None, ground_z: float | None = None,
                crs_epsg: int | None = None, camera: str | None = None) -> Survey:
    """Read a survey folder; images without GPS are skipped with a warning. ``camera``: a file
    name pattern choosing one camera of a multi-sensor folder (default: the DJI wide camera, or
    the camera with the most frames).

    Raises :class:`SurveyError` when the folder holds no usable image.
    """
    folder = Path(folder)
    if not folder.is_dir():
        raise SurveyError("not a folder", folder)
    files = list_images(folder)
    if not files:
        raise SurveyError("no JPEG or TIFF images in the folder", folder)
    if camera:
        files = [f for f in files if matches_camera(f.name, camera)]
        if not files:
            raise SurveyError(f"no image name matches the camera pattern {camera!r}", folder)
    exposures, skipped, cameras = [], [], {}
    for f in files:
        try:
            meta = read_image_meta(f)
            check_finite(meta)
            x = exposure_from_meta(meta) if pos_csv is None else _exposure_no_gps(meta)
            cameras.setdefault((meta.width, meta.height), meta)
        except (PosError, SurveyError) as exc:
            warnings.warn(f"skipped: {exc.one_line()}", WaterwayWarning, stacklevel=2)
            skipped.append(f.name)
            continue
        exposures.append(x)
    if not exposures:
        raise SurveyError(f"no usable image ({len(skipped)} skipped: no GPS or unreadable)", folder)
    sizes = {(x.width, x.height) for x in exposures}
    if len(sizes) > 1 and camera:
        raise SurveyError(f"the images matching {camera!r} have different sizes {sorted(sizes)}: "
                          "give a pattern that selects one camera", folder)
    exposures, left_out = _one_camera(exposures, folder)
    skipped += left_out
    sizes = {(x.width, x.height) for x in exposures}
    size = next(iter(sizes))
    cam = load_camera(camera_json) if camera_json else camera_from_meta(cameras.get(size) or next(iter(cameras.values())))
    if (cam.width, cam.height) != size:
        cam = cam.scaled(*size)
    survey = Survey(folder, exposures, cam, WorkingCRS(4326), 0.0, skipped)
    if pos_csv is not None:
        table = read_pos_csv(pos_csv)
        survey = survey.with_pos(table, f"POS table {Path(pos_csv).name}")
        # A refined POS states the ground its altitudes were refined against, under each exposure
        # (the plane the refinement gave the slope the ties see); deriving the ground from the
        # refined altitudes instead would move it with every height correction and break the
        # geometry the refinement found.
        used = {x.name for x in survey.exposures}
        refs = {r.image: r.ground_z for r in table.values() if r.ground_z is not None and r.image in used}
        given = ground_z is not None
        if not given and refs:
            ground_z = float(np.median(list(refs.values())))
        survey = finalise_survey(survey, ground_z, crs_epsg)
        return with_ground_plane(survey, refs, keep_z=given) if refs else survey
    return finalise_survey(survey, ground_z, crs_epsg)


def with_ground_plane(survey: Survey, refs: dict[str, float], keep_z: bool = False) -> Survey:
    """The survey on the plane through the ground elevations ``refs`` a POS table gives under
    its exposures (by name): level at their median when they agree to a millimetre, else the
    least-squares plane, its elevation at the exposures' centre as ``ground_z`` (``keep_z``: the
    survey's own there, an elevation the user gave). Elevations that no plane explains to 5 cm
    are no plane the refinement wrote: the median, level."""
    keep = [k for k, x in enumerate(survey.exposures) if x.name in refs]
    z = np.array([refs[survey.exposures[k].name] for k in keep])
    if len(z) < 3 or np.ptp(z) < 1e-3:
        return survey
    pos = survey.grid_positions()[keep, :2]
    origin = pos.mean(axis=0)
    A = np.column_stack([np.ones(len(z)), pos - origin])
    coef = np.linalg.lstsq(A, z, rcond=None)[0]
    if np.abs(A @ coef - z).max() > 0.05:
        return survey
    return replace(survey, ground_z=survey.ground_z if keep_z else float(coef[0]),
                   ground_slope=(float(coef[1]), float(coef[2])), ground_origin=(float(origin[0]), float(origin[1])))


def _exposure_no_gps(meta: ImageMeta) -> Exposure:
    try:
        return exposure_from_meta(meta)
    except PosError:
        return Exposure(meta.path.name, meta.path, meta.width, meta.height, 0.0, 0.0, 0.0, 0.0,
                        -90.0, 0.0, time=exif_datetime(meta.exif))


def working_crs(epsg: int | None, lat: np.ndarray, lon: np.ndarray) -> WorkingCRS:
    """The CRS the survey is computed in: the output CRS when it is projected (metres); for a
    geographic output CRS (CGCS2000 EPSG:4490, WGS84 EPSG:4326) its projected companion
    (CGCS2000 3-degree GK zone, UTM zone), the deliverables being reprojected at the end;
    else the UTM zone."""
    if epsg is None:
        return WorkingCRS.for_points(lat, lon)
    from pyproj import CRS
    from pyproj.exceptions import CRSError

    from .geodesy import GEOGRAPHIC_OUTPUTS, processing_epsg

    try:
        crs = CRS.from_epsg(int(epsg))
    except (CRSError, ValueError) as exc:
        raise SurveyError(f"unknown CRS EPSG:{epsg}") from exc
    if int(epsg) in GEOGRAPHIC_OUTPUTS:
        return WorkingCRS(processing_epsg(int(epsg), float(np.nanmean(lat)), float(np.nanmean(lon))))
    if not crs.is_projected or crs.axis_info[0].unit_name not in ("metre", "meter"):
        raise SurveyError(f"EPSG:{epsg} ({crs.name}) is neither a projected CRS in metres nor a supported "
                          "geographic one; choose UTM, a CGCS2000 Gauss-Krüger zone such as EPSG:4547, "
                          "or CGCS2000 geographic EPSG:4490")
    return WorkingCRS(int(epsg))


def finalise_survey(survey: Survey, ground_z: float | None = None, crs_epsg: int | None = None) -> Survey:
    """Order by time, choose the working CRS, the ground elevation and the strips."""
    xs = sorted(survey.exposures, key=lambda x: (x.time or datetime.min, x.name))
    lat = np.array([x.lat for x in xs])
    lon = np.array([x.lon for x in xs])
    crs = working_crs(crs_epsg, lat, lon)
    if ground_z is None:
        rel = [x.alt - x.rel_alt for x in xs if x.rel_alt is not None]
        ground_z = float(np.median(rel)) if rel else float(np.median([x.alt for x in xs]) - 100.0)
        if not rel:
            warnings.warn(f"{survey.folder}: no RelativeAltitude; ground assumed 100 m below the "
                          "median altitude (give --ground-elevation)", WaterwayWarning, stacklevel=2)
    e, n = crs.to_grid(lat, lon)
    for x, s in zip(xs, detect_strips(np.asarray(e), np.asarray(n))):
        x.strip = int(s)
    return replace(survey, exposures=xs, crs=crs, ground_z=float(ground_z))
