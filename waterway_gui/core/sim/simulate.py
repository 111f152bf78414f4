"""Demo survey simulator: a river reach in UTM, a serpentine low-overlap flight, DJI-like JPEGs.

Frames are rendered by exact projection through the true pose (camera with distortion, ground
plane or terrain). The recorded POS carries errors like a non-RTK M3E. Ground truth (true poses,
true orthophotos, change mask, DEM) is written beside the image folders, never inside them.
"""

from __future__ import annotations

import json
import shutil
from contextlib import ExitStack
from dataclasses import asdict, dataclass, field, replace
from datetime import datetime, timedelta
from pathlib import Path

import cv2
import numpy as np
import rasterio
from PIL import Image
from rasterio.transform import from_origin
from rasterio.windows import Window

from ..atomic import atomic_path
from ..progress import Progress
from ..survey.camera import Camera, m3e_wide
from ..survey.geodesy import WorkingCRS
from ..survey.ground import GroundPlane
from ..survey.pose import Pose
from .realscene import real_scene
from .scene import WATER, Colouring, LandCover, SceneLayout


@dataclass
class PosErrorModel:
    """POS error magnitudes (1 sigma unless stated) of a non-RTK consumer drone."""

    gnss_bias_h: float = 1.5      # metres, magnitude of the per-flight horizontal bias
    gnss_bias_v: float = 0.8      # metres
    gnss_drift: float = 0.3       # metres over the flight (random walk end-point sigma)
    gnss_noise: float = 0.3       # metres per axis per exposure
    gnss_noise_v: float = 0.2
    yaw_bias: float = 1.5         # degrees
    tilt_bias: float = 0.4        # degrees (pitch and roll)
    att_noise: float = 0.3        # degrees per exposure
    baro_bias: float = 0.3        # metres, magnitude of the barometric RelativeAltitude bias
    baro_noise: float = 0.1       # metres per exposure
    yaw_noise: float | None = None   # degrees per exposure in yaw (None: att_noise)
    yaw_outlier_share: float = 0.0   # share of frames whose yaw is a further 10-15° off
    takeoff_below_ground: float = 0.0  # metres the ground lies above the take-off point that
    # RelativeAltitude is referenced to (real flights: 3-4.5 m)

    @classmethod
    def zero(cls) -> PosErrorModel:
        return cls(0, 0, 0, 0, 0, 0, 0, 0, 0, 0)

    @classmethod
    def consumer(cls) -> PosErrorModel:
        """The errors measured on a real consumer DJI flight (../shared/FINDINGS.md): image
        content rotated 3-10° (up to 14°) between neighbours while the recorded yaws agree to 3°,
        the ground 4 m above take-off, a flight-wide GNSS and compass bias."""
        return cls(gnss_bias_h=2.0, gnss_bias_v=1.0, gnss_noise=0.5, gnss_noise_v=0.3, yaw_bias=3.0,
                   tilt_bias=1.0, att_noise=1.5, yaw_noise=5.0, yaw_outlier_share=0.12,
                   takeoff_below_ground=4.0)


@dataclass
class Faults:
    """Gross POS faults seen on real DJI data, injected into the recorded POS (before epoch)."""

    reversed_yaw_strip: int | None = None   # the camera kept facing; the POS yaw is 180° off
    zero_gimbal: bool = False               # all Gimbal*Degree written as 0.00 (Mavic Mini)
    altitude_drift_m: float = 0.0           # linear drift of the recorded altitude over the flight
    gps_jump: tuple[int, float] | None = None   # (frame, metres east) jump of one position
    missing_gps: int | None = None          # frame written without any GPS
    yaw_turn_frames: dict[int, float] = field(default_factory=dict)  # frame: degrees the camera
    # was turned by (true attitude) while the POS kept the flight yaw


@dataclass
class SimConfig:
    """Parameters of a simulated survey pair."""

    seed: int = 7
    lat0: float = 29.975           # the Jiayu reach of the Yangtze
    lon0: float = 113.93
    ground_z: float = 22.0         # water level / take-off elevation (m)
    altitude: float = 100.0        # flying height above the water (m)
    overlap_forward: float = 0.10
    overlap_side: float = 0.10
    n_strips: int = 3
    frames_per_strip: int = 10
    scale: float = 0.2             # image size relative to the full 5280x3956 M3E frame
    camera_model: str = "M3E"      # camera and metadata profile (CAMERA_PROFILES); scale is of its full frame
    speed: float = 10.0            # m/s
    terrain: bool = False          # banks and dikes rise above the water (DEM in truth/)
    ground_slope: tuple[float, float] = (0.0, 0.0)   # dz/dE, dz/dN of a sloping ground (no
    # terrain), through ground_z at the flight's centre: the drone flies level above take-off
    errors: PosErrorModel = field(default_factory=PosErrorModel)
    jpeg_quality: int = 92
    noise_sigma: float = 1.5
    faults: Faults = field(default_factory=Faults)
    river_fraction: float | None = None   # river width as a fraction of the scene width
    texture: str | None = None     # real-imagery recipe (realscene.RECIPES) instead of synthetic
    texture_dir: str | None = None  # real data root holding the recipe's images
    after_epoch: bool = True       # False: the before flight alone (the same frames, half the time)


def plan_flight(cfg: SimConfig, camera: Camera, shift: tuple[float, float] = (0.0, 0.0)):
    """Planned exposure centres (local x, y), grid headings and strip index, serpentine."""
    gsd = cfg.altitude / camera.fx
    along, across = camera.height * gsd, camera.width * gsd
    step, spacing = (1 - cfg.overlap_forward) * along, (1 - cfg.overlap_side) * across
    pts = []
    for s in range(cfg.n_strips):
        xs = s * spacing
        ys = np.arange(cfg.frames_per_strip) * step
        heading = 0.0 if s % 2 == 0 else 180.0
        if s % 2:
            ys = ys[::-1]
        pts += [(xs + shift[0], y + shift[1], heading, s) for y in ys]
    return pts, along, across


SCENE_BLOCK_PX = 1_000_000     # pixels of a row block of the scene while it is generated
_TILE = 256                    # tile size of the scene's rasters (row blocks are whole tile rows)


class SceneRaster:
    """The rendered scene of one epoch on disk (RGB, classes and, with terrain, elevation;
    georeferenced): each frame reads the window it sees, so memory follows the frame, not the
    reach. ``psf_sigma``: the camera's point spread in scene cells, applied to the window read
    with a halo (the same pixels as blurring the whole scene at once)."""

    def __init__(self, rgb_path: Path, cls_path: Path, elev_path: Path | None, origin: tuple[float, float],
                 cell: float, psf_sigma: float, elev_max: float = 0.0) -> None:
        self.origin, self.cell, self.psf_sigma, self.elev_max = origin, cell, psf_sigma, elev_max
        self.rgb = rasterio.open(rgb_path)
        self.cls = rasterio.open(cls_path)
        self.elev = rasterio.open(elev_path) if elev_path else None
        self.height, self.width = self.rgb.height, self.rgb.width

    def close(self) -> None:
        for ds in (self.rgb, self.cls, self.elev):
            if ds is not None:
                ds.close()

    @property
    def transform(self):
        return from_origin(self.origin[0], self.origin[1], self.cell, self.cell)

    def to_pixel(self, e: np.ndarray, n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Grid coordinates to fractional (col, row) of cell centres."""
        return (e - self.origin[0]) / self.cell - 0.5, (self.origin[1] - n) / self.cell - 0.5

    def window(self, c: np.ndarray, r: np.ndarray, halo: int) -> Window:
        """The scene's window holding every pixel (col ``c``, row ``r``) with ``halo`` more."""
        c0 = int(np.clip(np.floor(np.nanmin(c)) - halo, 0, self.width - 1))
        c1 = int(np.clip(np.floor(np.nanmax(c)) + 2 + halo, c0 + 1, self.width))
        r0 = int(np.clip(np.floor(np.nanmin(r)) - halo, 0, self.height - 1))
        r1 = int(np.clip(np.floor(np.nanmax(r)) + 2 + halo, r0 + 1, self.height))
        return Window(c0, r0, c1 - c0, r1 - r0)

    def sample(self, ds, c: np.ndarray, r: np.ndarray, interpolation: int, border: int,
               halo: int = 1, blur: float = 0.0) -> np.ndarray:
        """``cv2.remap`` of the raster ``ds`` at (``c``, ``r``, float32), read on the window the
        coordinates need (blurred by ``blur`` cells first); the coordinates are shifted by the
        window's whole-pixel offset in float32, which is exact, so the samples are those of the
        whole raster."""
        ksize = int(round(blur * 4 * 2 + 1)) | 1 if blur > 0 else 1
        win = self.window(c, r, halo + ksize // 2 + 1)
        data = ds.read(window=win)
        data = np.ascontiguousarray(np.moveaxis(data, 0, 2)) if data.shape[0] > 1 else data[0]
        if blur > 0:
            data = cv2.GaussianBlur(data, (0, 0), blur)
        cw, rw = c - np.float32(win.col_off), r - np.float32(win.row_off)
        return cv2.remap(data, cw, rw, interpolation, borderMode=border)

    def elevation(self, e: np.ndarray, n: np.ndarray, ground_z: float) -> np.ndarray:
        c, r = self.to_pixel(e, n)
        z = self.sample(self.elev, c.astype(np.float32), r.astype(np.float32), cv2.INTER_LINEAR,
                        cv2.BORDER_REPLICATE)
        return ground_z + z


def render_frame(scene: SceneRaster, pose: Pose, camera: Camera, ground_z: float, terrain: bool,
                 vignette: float = 0.25, glint: tuple[float, float] | None = None,
                 slope: tuple[float, float] = (0.0, 0.0), origin: tuple[float, float] = (0.0, 0.0)) -> np.ndarray:
    """Image seen through ``pose``: exact ray casting onto the ground (level, or the plane of
    ``slope`` through ``ground_z`` at ``origin``), bilinear texture lookup."""
    v, u = np.mgrid[0:camera.height, 0:camera.width].astype(np.float64)
    rays = pose.rays(camera, u, v)
    pts = GroundPlane(ground_z, slope, origin).intersect(pose, rays)
    if terrain:
        for _ in range(6):
            z = scene.elevation(pts[..., 0], pts[..., 1], ground_z)
            t = (z - pose.C[2]) / rays[..., 2]
            pts = pose.C + rays * t[..., None]
    c, r = scene.to_pixel(pts[..., 0], pts[..., 1])
    c, r = c.astype(np.float32), r.astype(np.float32)
    img = scene.sample(scene.rgb, c, r, cv2.INTER_LINEAR, cv2.BORDER_REFLECT,
                       blur=scene.psf_sigma).astype(np.float32)
    rr = np.hypot((u - camera.cx) / camera.width, (v - camera.cy) / camera.width)
    img *= (1.0 - vignette * (rr / 0.6) ** 2)[..., None]
    if glint is not None:
        water = scene.sample(scene.cls, c, r, cv2.INTER_NEAREST, cv2.BORDER_REFLECT) == WATER
        g = np.exp(-(((u - glint[0] * camera.width) ** 2 + (v - glint[1] * camera.height) ** 2)
                     / (2 * (0.08 * camera.width) ** 2)))
        img += (120 * g * water)[..., None]
    return img


def _dms(deg: float) -> tuple[float, float, float]:
    a = abs(deg)
    d = int(a)
    m = int((a - d) * 60)
    return float(d), float(m), round((a - d - m / 60) * 3600, 6)


@dataclass(frozen=True)
class CameraProfile:
    """A simulated camera: its true intrinsics and how its files record themselves."""

    make: str
    model: str
    native: Camera            # true intrinsics of the full-size file (what ``scale`` refers to)
    sensor_size: tuple[int, int]   # native sensor frame (px) the XMP calibration refers to
    sensor_mm: float          # sensor width
    focal_mm: float           # EXIF FocalLength
    f35: int                  # EXIF FocalLengthIn35mmFilm
    calibrated: bool          # XMP Calibrated*/DewarpData, RtkFlag and EXIF focal plane resolution


_M3E = m3e_wide()
CAMERA_PROFILES: dict[str, CameraProfile] = {
    # Mavic 3 Enterprise wide: calibrated XMP like the real files; the true principal point is
    # 12 px right of and 8 px above the nominal centre (native pixels), as DewarpData states.
    "M3E": CameraProfile("DJI", "M3E", replace(_M3E, cx=_M3E.cx + 12.0, cy=_M3E.cy - 8.0,
                                                  source="simulator truth"),
                         (5280, 3956), 17.3, 12.29, 24, True),
    # Phantom 3 (FC300S): 16:9 stills, a full-width 4000x2250 crop of the 4000x3000 1/2.3-inch
    # sensor (6.17 mm), 3.61 mm lens (20 mm equivalent); no calibration tags, no focal plane
    # resolution, XMP with altitudes and gimbal/flight angles only (2 decimals).
    "FC300S": CameraProfile("DJI", "FC300S", Camera(4000, 2250, 3.61 / 6.17 * 4000, 3.61 / 6.17 * 4000,
                                                    1999.5, 1124.5, name="DJI FC300S",
                                                    source="simulator truth"),
                            (4000, 3000), 6.17, 3.61, 20, False),
}


def sim_camera(cfg: SimConfig) -> Camera:
    """The true camera of a simulated survey: the profile's full-size file at ``cfg.scale``."""
    try:
        full = CAMERA_PROFILES[cfg.camera_model].native
    except KeyError:
        raise ValueError(f"unknown camera_model {cfg.camera_model!r}; one of {sorted(CAMERA_PROFILES)}") from None
    if cfg.scale == 1.0:
        return full
    return full.scaled(int(round(full.width * cfg.scale)), int(round(full.height * cfg.scale)))


def _profile(camera: Camera) -> CameraProfile:
    """The profile a (scaled) simulated camera belongs to; M3E for any other camera."""
    return next((p for p in CAMERA_PROFILES.values() if p.native.name == camera.name),
                CAMERA_PROFILES["M3E"])


def _baro_error(m: PosErrorModel, seed: int, epoch: int, frame: int) -> float:
    """Barometric RelativeAltitude error of one frame: a per-flight bias and per-frame noise,
    drawn from their own random stream so that the rest of the simulation is unchanged."""
    sign = np.random.default_rng((seed, epoch, 0xBA20)).choice([-1.0, 1.0])
    noise = np.random.default_rng((seed, epoch, 0xBA20, frame + 1)).standard_normal()
    return float(m.baro_bias * sign + m.baro_noise * noise)


def _xmp(pos: dict, camera: Camera) -> bytes:
    """DJI XMP packet of one frame as the profile's camera writes it.

    Calibrated profiles (M3E): ``CalibratedOpticalCenterX/Y`` hold the nominal centre of the
    native sensor, ``CalibratedFocalLength`` and ``DewarpData`` (``date;fx,fy,cx,cy,k1,k2,p1,p2,k3``,
    cx and cy from the centre) describe the true camera at native size.
    """
    prof = _profile(camera)
    gimbal = (0.0, 0.0, 0.0) if pos.get("zero_gimbal") else (pos["yaw"], pos["pitch"], pos["roll"])
    if prof.calibrated:
        attrs = {} if pos.get("no_gps") else {
            "GpsLatitude": f"{pos['lat']:.10f}", "GpsLongitude": f"{pos['lon']:.10f}"}
        nw, nh = prof.sensor_size
        full = camera.scaled(prof.native.width, prof.native.height)
        dx, dy = full.cx + 0.5 - nw / 2, full.cy + 0.5 - nh / 2
        attrs.update({
            "AbsoluteAltitude": f"{pos['alt']:+.3f}", "RelativeAltitude": f"{pos['rel_alt']:+.3f}",
            "GimbalYawDegree": f"{gimbal[0]:+.4f}", "GimbalPitchDegree": f"{gimbal[1]:+.4f}",
            "GimbalRollDegree": f"{gimbal[2]:+.4f}", "FlightYawDegree": f"{pos['yaw']:+.2f}",
            "FlightPitchDegree": "+0.00", "FlightRollDegree": "+0.00", "RtkFlag": "0",
            "CalibratedFocalLength": f"{full.fx:.6f}",
            "CalibratedOpticalCenterX": f"{nw / 2:.6f}",
            "CalibratedOpticalCenterY": f"{nh / 2:.6f}",
            "DewarpData": f"2026-01-01;{full.fx:.6f},{full.fy:.6f},{dx:.6f},{dy:.6f},{full.k1:.9f},"
                          f"{full.k2:.9f},{full.p1:.9f},{full.p2:.9f},{full.k3:.9f}",
        })
    else:
        # Phantom 3/4: GPS in EXIF only, altitudes and angles with 2 decimals, in this order.
        attrs = {
            "AbsoluteAltitude": f"{pos['alt']:+.2f}", "RelativeAltitude": f"{pos['rel_alt']:+.2f}",
            "GimbalRollDegree": f"{gimbal[2]:+.2f}", "GimbalYawDegree": f"{gimbal[0]:+.2f}",
            "GimbalPitchDegree": f"{gimbal[1]:+.2f}", "FlightRollDegree": "+0.00",
            "FlightYawDegree": f"{pos['yaw']:+.2f}", "FlightPitchDegree": "+0.00",
        }
    body = "\n".join(f'   drone-dji:{k}="{v}"' for k, v in attrs.items())
    return (
        '<x:xmpmeta xmlns:x="adobe:ns:meta/">\n <rdf:RDF xmlns:rdf="http://www.w3.org/1999/02/'
        '22-rdf-syntax-ns#">\n  <rdf:Description rdf:about="DJI Meta Data"\n'
        '    xmlns:tiff="http://ns.adobe.com/tiff/1.0/"\n'
        '    xmlns:drone-dji="http://www.dji.com/drone-dji/1.0/"\n'
        f'   tiff:Make="{prof.make}"\n   tiff:Model="{prof.model}"\n' + body + ">\n  </rdf:Description>\n"
        " </rdf:RDF>\n</x:xmpmeta>").encode()


def write_dji_jpeg(path: Path, img: np.ndarray, pos: dict, camera: Camera, when: datetime,
                   quality: int) -> None:
    """Write a JPEG with EXIF GPS/time/camera tags and a DJI XMP packet, atomically.

    The tags are those of the camera's profile (:data:`CAMERA_PROFILES`, by ``camera.name``).
    """
    prof = _profile(camera)
    exif = Image.Exif()
    exif[0x010F], exif[0x0110] = prof.make, prof.model
    sub = exif.get_ifd(0x8769)
    sub[0x9003] = when.strftime("%Y:%m:%d %H:%M:%S")
    sub[0x9291] = f"{when.microsecond // 1000:03d}"
    sub[0x920A] = prof.focal_mm
    sub[0xA405] = prof.f35
    sub[0xA002], sub[0xA003] = camera.width, camera.height
    if prof.calibrated:
        # Pixels per cm of the file over the sensor width.
        sub[0xA20E] = sub[0xA20F] = camera.width / (prof.sensor_mm / 10)
        sub[0xA210] = 3
    if not pos.get("no_gps"):
        gps = exif.get_ifd(0x8825)
        gps[0] = b"\x02\x03\x00\x00"
        gps[1], gps[2] = ("N" if pos["lat"] >= 0 else "S"), _dms(pos["lat"])
        gps[3], gps[4] = ("E" if pos["lon"] >= 0 else "W"), _dms(pos["lon"])
        gps[5], gps[6] = (b"\x01" if pos["alt"] < 0 else b"\x00"), round(abs(pos["alt"]), 3)
    with atomic_path(path) as tmp:
        Image.fromarray(img).save(tmp, "JPEG", quality=quality, exif=exif.tobytes(),
                                  xmp=_xmp(pos, camera))


def _pos_errors(rng: np.random.Generator, n: int, m: PosErrorModel) -> dict[str, np.ndarray]:
    ang = rng.uniform(0, 2 * np.pi)
    bias = np.array([m.gnss_bias_h * np.cos(ang), m.gnss_bias_h * np.sin(ang),
                     m.gnss_bias_v * rng.choice([-1, 1])])
    walk = np.cumsum(rng.standard_normal((n, 3)), axis=0) / np.sqrt(max(n, 1)) * m.gnss_drift
    walk[:, 2] *= 0.5
    noise = rng.standard_normal((n, 3)) * [m.gnss_noise, m.gnss_noise, m.gnss_noise_v]
    att_bias = np.array([m.yaw_bias * rng.choice([-1, 1]), m.tilt_bias * rng.standard_normal(),
                         m.tilt_bias * rng.standard_normal()])
    att = att_bias + rng.standard_normal((n, 3)) * m.att_noise
    if m.yaw_noise is not None:
        att[:, 0] = att_bias[0] + rng.standard_normal(n) * m.yaw_noise
    if m.yaw_outlier_share > 0:
        out = rng.random(n) < m.yaw_outlier_share
        att[out, 0] += rng.choice([-1, 1], out.sum()) * rng.uniform(10.0, 15.0, out.sum())
    return {"pos": bias + walk + noise, "att": att}


def simulate(outdir: str | Path, cfg: SimConfig | None = None, progress: Progress | None = None) -> dict:
    """Write ``before/``, ``after/`` image folders and ``truth/`` under ``outdir``.

    Returns a summary (paths, CRS, frame counts). Deterministic for a given seed.
    """
    cfg = cfg or SimConfig()
    if cfg.terrain and tuple(cfg.ground_slope) != (0.0, 0.0):
        raise ValueError("a sloping ground is simulated without terrain (the DEM written is level)")
    progress = progress or Progress()
    out = Path(outdir)
    camera = sim_camera(cfg)
    crs = WorkingCRS.for_points(np.array([cfg.lat0]), np.array([cfg.lon0]))
    e0, n0 = crs.to_grid(cfg.lat0, cfg.lon0)
    pts, along, across = plan_flight(cfg, camera)
    margin = 0.6 * max(along, across) + 20
    xs = np.array([p[0] for p in pts])
    ys = np.array([p[1] for p in pts])
    width_m = xs.max() - xs.min() + 2 * margin
    height_m = ys.max() - ys.min() + 2 * margin
    gsd = cfg.altitude / camera.fx
    cell = round(0.7 * gsd, 3)
    river = cfg.river_fraction * width_m if cfg.river_fraction else min(100.0, 0.3 * width_m)
    layout = SceneLayout(width_m, height_m, river_width=river, seed=cfg.seed)
    # Local frame origin (lower-left) in grid coordinates; the flight is centred in the scene.
    origin_e = float(e0) - width_m / 2
    origin_n = float(n0) - height_m / 2
    offset_x = width_m / 2 - (xs.max() + xs.min()) / 2
    offset_y = height_m / 2 - (ys.max() + ys.min()) / 2
    truth = out / "truth"
    truth.mkdir(parents=True, exist_ok=True)
    rng_master = np.random.default_rng(cfg.seed)
    summary: dict = {"crs_epsg": crs.epsg, "camera": asdict(camera), "epochs": {},
                     "config": asdict(cfg)}
    scratch = truth / ".scene"
    scratch.mkdir(exist_ok=True)
    try:
        for epoch, name in enumerate(("before", "after") if cfg.after_epoch else ("before",)):
            gain = (1.0, 1.0, 1.0) if epoch == 0 else (0.86, 0.92, 1.06)
            scene, changes = _build_scene(cfg, layout, cell, gsd, epoch, name, truth, scratch, crs.epsg,
                                          (origin_e, origin_n + height_m), gain, progress)
            try:
                summary["epochs"][name] = _fly(cfg, camera, crs, scene, epoch, name, out, rng_master, along,
                                               (origin_e, origin_n, offset_x, offset_y), progress)
            finally:
                scene.close()
            summary["epochs"][name]["changes"] = [{**c, "e": origin_e + c["x"], "n": origin_n + c["y"]}
                                                  for c in changes]
        if cfg.after_epoch:
            _write_change_mask(truth / "change_mask.tif", scratch, crs.epsg, scene.transform)
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
    summary.update({"cell": cell, "ground_z": cfg.ground_z, "scene_origin": [origin_e, origin_n + height_m]})
    (truth / "scene.json").write_text(json.dumps(summary, indent=1, default=str))
    progress.update(1.0, "simulation done")
    return summary


def _scene_rows(width: int) -> int:
    """Rows of a row block of a scene this wide: whole tile rows, about SCENE_BLOCK_PX pixels."""
    return max(_TILE, (SCENE_BLOCK_PX // max(width, 1)) // _TILE * _TILE)


def _build_scene(cfg: SimConfig, layout: SceneLayout, cell: float, gsd: float, epoch: int, name: str,
                 truth: Path, scratch: Path, epsg: int, origin: tuple[float, float],
                 gain: tuple[float, float, float], progress: Progress) -> tuple[SceneRaster, list[dict]]:
    """Generate one epoch's scene by row blocks into its truth rasters (the orthophoto; the DEM
    and the water mask of the first epoch) and the scratch rasters the frames are rendered from:
    the memory of a block, whatever the size of the reach."""
    cover = LandCover(layout, cell, epoch)
    h, w = cover.shape
    offset = 0.0 if epoch == 0 else 6.0
    real = colouring = None
    if cfg.texture:
        real = real_scene(cfg.texture, cfg.texture_dir, cover.shape, cell, cfg.seed, epoch, layout,
                          gain, offset=offset)
        changes: list[dict] = []
    else:
        colouring = Colouring(cover.shape, cell, cfg.seed + 100, gain, offset)
        changes = cover.changes
    profile = {"driver": "GTiff", "width": w, "height": h, "crs": f"EPSG:{epsg}",
               "transform": from_origin(origin[0], origin[1], cell, cell), "tiled": True,
               "blockxsize": _TILE, "blockysize": _TILE, "compress": "deflate"}
    cls_path, elev_path = scratch / f"{name}_classes.tif", scratch / f"{name}_elevation.tif"
    elev_max = 0.0
    with ExitStack() as stack:
        def raster(path: Path, count: int, dtype: str, nodata: float | None = None, final: bool = True):
            tmp = stack.enter_context(atomic_path(path)) if final else path
            return stack.enter_context(rasterio.open(tmp, "w", count=count, dtype=dtype, nodata=nodata,
                                                     **profile))

        ortho = raster(truth / f"{name}_ortho.tif", 3, "uint8")
        classes = raster(cls_path, 1, "uint8", final=False)
        elev_ds = raster(elev_path, 1, "float32", final=False) if cfg.terrain else None
        dem = raster(truth / "dem.tif", 1, "float32", -9999.0) if cfg.terrain and epoch == 0 else None
        water = raster(truth / "water_mask.tif", 1, "uint8") if epoch == 0 else None
        rows = _scene_rows(w)
        for r0 in range(0, h, rows):
            r1 = min(r0 + rows, h)
            progress.update(0.48 * epoch + 0.05 * r0 / h,
                            f"building the {name} scene: {r0 * w / 1e6:.0f} of {h * w / 1e6:.0f} Mpx")
            cls, elev = cover.rows(r0, r1)
            if real is not None:
                cls, rgb = real.cls[r0:r1], real.rgb[r0:r1]
            else:
                rgb = colouring.rows(cls, r0)
            win = Window(0, r0, w, r1 - r0)
            ortho.write(np.moveaxis(rgb, 2, 0), window=win)
            classes.write(cls[None], window=win)
            if elev_ds is not None:
                elev_ds.write(elev[None], window=win)
                elev_max = max(elev_max, float(elev.max()))
            if dem is not None:
                dem.write((elev + cfg.ground_z).astype(np.float32)[None], window=win)
            if water is not None:
                water.write((cls == WATER).astype(np.uint8)[None], window=win)
    # The camera integrates over its pixel: frames see a low-passed scene (PSF), not aliased.
    scene = SceneRaster(truth / f"{name}_ortho.tif", cls_path, elev_path if cfg.terrain else None, origin,
                        cell, 0.5 * gsd / cell, elev_max)
    return scene, changes


def _write_change_mask(path: Path, scratch: Path, epsg: int, transform) -> None:
    """Truth change mask: the cells whose class differs between the epochs, by row blocks."""
    with rasterio.open(scratch / "before_classes.tif") as a, rasterio.open(scratch / "after_classes.tif") as b, \
            atomic_path(path) as tmp, \
            rasterio.open(tmp, "w", driver="GTiff", width=a.width, height=a.height, count=1, dtype="uint8",
                          crs=f"EPSG:{epsg}", transform=transform, tiled=True, compress="deflate") as out:
        rows = _scene_rows(a.width)
        for r0 in range(0, a.height, rows):
            win = Window(0, r0, a.width, min(rows, a.height - r0))
            out.write((a.read(1, window=win) != b.read(1, window=win)).astype(np.uint8)[None], window=win)


def _fly(cfg: SimConfig, camera: Camera, crs: WorkingCRS, scene: SceneRaster, epoch: int, name: str,
         out: Path, rng_master: np.random.Generator, along: float, offset: tuple[float, float, float, float],
         progress: Progress) -> dict:
    """Fly one epoch over its scene: render, write every frame with its metadata, and the true
    poses; returns the epoch's summary. ``offset``: the local frame's origin in grid
    coordinates and the flight's offset in it."""
    origin_e, origin_n, offset_x, offset_y = offset
    planned = plan_flight(cfg, camera)[0]
    mid = [(min(p[a] for p in planned) + max(p[a] for p in planned)) / 2 for a in (0, 1)]
    centre = (origin_e + offset_x + mid[0], origin_n + offset_y + mid[1])   # the ground's slope origin
    truth = out / "truth"
    shift = (0.0, 0.0) if epoch == 0 else (4.0, -6.0)
    plan, _, _ = plan_flight(cfg, camera, shift)
    rng = np.random.default_rng(rng_master.integers(1 << 31))
    errs = _pos_errors(rng, len(plan), cfg.errors)
    start = datetime(2026, 6, 2, 9, 30) if epoch == 0 else datetime(2026, 10, 20, 14, 5)
    folder = out / name
    folder.mkdir(parents=True, exist_ok=True)
    records = []
    t = start
    for i, (px, py, heading, strip) in enumerate(plan):
        progress.update(0.05 + 0.48 * epoch + 0.43 * i / len(plan), f"{name}: frame {i + 1}/{len(plan)}")
        if i > 0:
            t += timedelta(seconds=along * (1 - cfg.overlap_forward) / cfg.speed
                           if plan[i - 1][3] == strip else 25.0)
        e = origin_e + px + offset_x + rng.normal(0, 1.0)
        n = origin_n + py + offset_y + rng.normal(0, 1.0)
        z = cfg.ground_z + cfg.altitude + rng.normal(0, 0.5)
        lat, lon = crs.to_geographic(e, n)
        gamma = float(crs.convergence_deg(lat, lon))
        faults = cfg.faults if epoch == 0 else Faults()
        true_yaw = heading + rng.normal(0, 2.0) + gamma
        # Reversed-yaw strip: the camera kept facing the other way; the POS reports the
        # flight heading as usual, so the recorded yaw is 180° away from the image content.
        pos_yaw = true_yaw
        if faults.reversed_yaw_strip == strip:
            true_yaw = true_yaw + 180.0
        true_yaw += faults.yaw_turn_frames.get(i, 0.0)
        true_pitch, true_roll = -90.0 + rng.normal(0, 0.6), rng.normal(0, 0.6)
        pose = Pose.from_dji(e, n, z, true_yaw, true_pitch, true_roll, gamma)
        glint = (0.7 + 0.1 * np.sin(i), 0.3) if epoch == 1 else (0.3, 0.6)
        img = render_frame(scene, pose, camera, cfg.ground_z, cfg.terrain, glint=glint,
                           slope=cfg.ground_slope, origin=centre)
        img += rng.normal(0, cfg.noise_sigma, img.shape)
        img = np.clip(img, 0, 255).astype(np.uint8)
        de, dn, dz = errs["pos"][i]
        dz += faults.altitude_drift_m * i / max(len(plan) - 1, 1)
        if faults.gps_jump and faults.gps_jump[0] == i:
            de += faults.gps_jump[1]
        rlat, rlon = crs.to_geographic(e + de, n + dn)
        rec = {"image": f"DJI_{t:%Y%m%d%H%M%S}_{i + 1:04d}_W.JPG", "lat": float(rlat),
               "lon": float(rlon), "alt": float(z + dz),
               "rel_alt": float(z - cfg.ground_z + cfg.errors.takeoff_below_ground
                                + _baro_error(cfg.errors, cfg.seed, epoch, i)),
               "yaw": float((pos_yaw + errs["att"][i, 0] + 180) % 360 - 180),
               "pitch": float(true_pitch + errs["att"][i, 1]),
               "roll": float(true_roll + errs["att"][i, 2])}
        flags = {"zero_gimbal": faults.zero_gimbal, "no_gps": faults.missing_gps == i}
        write_dji_jpeg(folder / rec["image"], img, {**rec, **flags}, camera, t, cfg.jpeg_quality)
        records.append({"recorded": rec, "true": {
            "e": e, "n": n, "z": z, "lat": float(lat), "lon": float(lon),
            "yaw": float((true_yaw + 180) % 360 - 180), "pitch": true_pitch, "roll": true_roll,
            "strip": strip, "time": t.isoformat()}})
    (truth / f"{name}_poses.json").write_text(json.dumps(records, indent=1))
    return {"folder": str(folder), "frames": len(records), "ground_origin": list(centre)}
