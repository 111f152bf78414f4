"""Sensor table of drone cameras that write no calibration tags, and native-to-file intrinsics.

A camera without ``Calibrated*`` XMP tags still has a known sensor: with the sensor width, the
native image width and the lens focal length, ``f_px = f_mm / sensor_width_mm * native_width``.
A file is the native frame downsampled (same aspect ratio) and/or cropped about the centre (a
16:9 still of a 4:3 sensor keeps the full width), which :func:`fit_to_image` maps.

Sources of the figures: manufacturer specifications (sensor format, still resolution, 35 mm
equivalent) and the EXIF ``FocalLength`` that the cameras write; a sensor format is converted
with the usual widths (1/2.3-inch 6.17 mm, 1/2-inch 6.4 mm, 1/1.3-inch 9.7 mm, 1-inch 13.2 mm,
4/3-inch 17.3 mm). Checked against real files where the project has them: FC7303 (EXIF 4.49 mm,
4000x2250 16:9 stills) and FC6310R (XMP CalibratedFocalLength 3666.7 px at 5472 px, i.e.
8.85 mm on 13.2 mm).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

from .camera import Camera

ASPECT_TOLERANCE = 0.02   # relative aspect-ratio difference still read as a plain downsample


@dataclass(frozen=True)
class Sensor:
    """One fixed-lens camera: EXIF Make/Model, sensor width, native still size, nominal lens."""

    make: str
    model: str
    product: str
    width_mm: float
    native_width: int
    native_height: int
    focal_mm: float

    def focal_px(self, focal_mm: float | None = None) -> float:
        """Focal length in native pixels for ``focal_mm`` (the nominal lens when None)."""
        return (focal_mm or self.focal_mm) / self.width_mm * self.native_width


_TABLE = (
    # 1/2.3-inch 12 MP, 4000x3000, 3.61 mm (20 mm equivalent): Phantom 3 and Phantom 4.
    Sensor("DJI", "FC300S", "Phantom 3 Advanced/Professional", 6.17, 4000, 3000, 3.61),
    Sensor("DJI", "FC300X", "Phantom 3 Professional", 6.17, 4000, 3000, 3.61),
    Sensor("DJI", "FC300C", "Phantom 3 Standard", 6.17, 4000, 3000, 3.61),
    Sensor("DJI", "FC330", "Phantom 4", 6.17, 4000, 3000, 3.61),
    # 1-inch 20 MP, 5472x3648 (3:2 native), 8.8 mm (24 mm equivalent).
    Sensor("DJI", "FC6310", "Phantom 4 Pro", 13.2, 5472, 3648, 8.8),
    Sensor("DJI", "FC6310S", "Phantom 4 Pro V2.0", 13.2, 5472, 3648, 8.8),
    Sensor("DJI", "FC6310R", "Phantom 4 RTK", 13.2, 5472, 3648, 8.8),
    # 1/2.3-inch 12 MP.
    Sensor("DJI", "FC220", "Mavic Pro", 6.17, 4000, 3000, 4.73),        # 26 mm equivalent
    Sensor("DJI", "FC2103", "Mavic Air", 6.17, 4056, 3040, 4.5),       # 24 mm equivalent
    Sensor("DJI", "FC7203", "Mavic Mini", 6.17, 4000, 3000, 4.49),     # 24 mm equivalent
    Sensor("DJI", "FC7303", "Mini 2", 6.17, 4000, 3000, 4.49),         # 24 mm equivalent
    # 1/2-inch 48 MP Quad Bayer, 8000x6000 (12 MP files are 2x binned), 24 mm equivalent.
    Sensor("DJI", "FC3170", "Air 2", 6.4, 8000, 6000, 4.49),
    # 1-inch 20 MP, 22 mm equivalent.
    Sensor("DJI", "FC3411", "Air 2S", 13.2, 5472, 3648, 8.38),
    # 1-inch 20 MP Hasselblad, 28 mm equivalent (EXIF Make "Hasselblad").
    Sensor("Hasselblad", "L1D-20c", "Mavic 2 Pro", 13.2, 5472, 3648, 10.26),
    # 4/3-inch 20 MP, 5280x3956, 12.29 mm (24 mm equivalent).
    Sensor("Hasselblad", "L2D-20c", "Mavic 3", 17.3, 5280, 3956, 12.29),
    Sensor("DJI", "M3E", "Mavic 3 Enterprise wide", 17.3, 5280, 3956, 12.29),
    # 1/1.3-inch 48 MP, 8064x6048 (12 MP files are 2x binned), 6.72 mm (24 mm equivalent).
    Sensor("DJI", "FC3582", "Mini 3 Pro", 9.7, 8064, 6048, 6.72),
    Sensor("DJI", "FC8482", "Mini 4 Pro", 9.7, 8064, 6048, 6.72),
)
SENSORS: dict[str, Sensor] = {s.model.upper(): s for s in _TABLE}


def lookup_sensor(model: str) -> Sensor | None:
    """The table entry of an EXIF Model (case and surrounding blanks ignored), or None."""
    return SENSORS.get(str(model).strip().upper())


def fit_to_image(native: Camera, width: int, height: int) -> Camera:
    """Intrinsics of the native frame ``native`` for a file of ``width x height``.

    Same aspect ratio (within :data:`ASPECT_TOLERANCE`): a resampling, as :meth:`Camera.scaled`.
    Otherwise a centred crop, possibly downsampled too: the full width is kept when the file is
    wider than the native frame (a 16:9 still of a 4:3 sensor), the full height when narrower;
    the scale is then the ratio of that kept side and the principal point keeps its offset from
    the centre (scaled).
    """
    aspect, native_aspect = width / height, native.width / native.height
    if abs(aspect / native_aspect - 1.0) <= ASPECT_TOLERANCE:
        return native.scaled(width, height)
    s = width / native.width if aspect > native_aspect else height / native.height
    cx = (native.cx + 0.5 - native.width / 2) * s + width / 2 - 0.5
    cy = (native.cy + 0.5 - native.height / 2) * s + height / 2 - 0.5
    return replace(native, width=width, height=height, fx=native.fx * s, fy=native.fy * s, cx=cx, cy=cy)


def sensor_camera(model: str, width: int, height: int, focal_mm: float | None = None,
                  name: str = "camera") -> Camera | None:
    """Intrinsics from the sensor table for a file of ``width x height`` (None: not in the table).

    ``focal_mm`` is the file's EXIF FocalLength, used when given, else the table's nominal lens.
    A portrait file of a landscape sensor (Mini 3/4 Pro vertical shooting) is the sensor turned
    by 90 degrees. The principal point is the image centre and there is no distortion model.
    """
    sensor = lookup_sensor(model)
    if sensor is None:
        return None
    f_mm = focal_mm if focal_mm and focal_mm > 0 else sensor.focal_mm
    nw, nh = sensor.native_width, sensor.native_height
    if (width < height) != (nw < nh):
        nw, nh = nh, nw
    f = f_mm / sensor.width_mm * sensor.native_width
    which = "EXIF FocalLength" if f_mm == focal_mm else "nominal lens"
    source = (f"sensor table: {sensor.make} {sensor.model} ({sensor.product}), {f_mm:g} mm "
              f"({which}) on a {sensor.width_mm:g} mm sensor, {nw}x{nh} native")
    native = Camera(nw, nh, f, f, (nw - 1) / 2, (nh - 1) / 2, name=name, source=source)
    return fit_to_image(native, width, height)


def assumed_native_frame(width: int, height: int) -> tuple[float, float]:
    """The frame a 35 mm equivalent focal length refers to, for a camera nothing is known of.

    The equivalent is defined on the full sensor diagonal. A file wider than 3:2 (16:9, 2:1) is
    taken as a full-width crop of a 4:3 sensor, the format of nearly every drone camera:
    ``long side x 3/4 long side``. A 4:3 or 3:2 file is taken as the full sensor (3:2 is native
    on 1-inch and full-frame sensors); a 3:2 crop of a 4:3 sensor would then come out about 4 %
    short. Portrait files are treated as their landscape equivalent.
    """
    long, short = max(width, height), min(width, height)
    if long / short > 1.5 * (1 + ASPECT_TOLERANCE):
        return float(long), 0.75 * long
    return float(long), float(short)
