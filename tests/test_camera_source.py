"""Where the intrinsics come from (issue #15): XMP calibration, sensor table, focal plane
resolution, 35 mm guess; simulator metadata written the way real DJI files write it."""

import json
import warnings
from dataclasses import replace
from pathlib import Path

import cv2
import numpy as np
import pytest

from waterway_gui.core.errors import WaterwayWarning
from waterway_gui.core.georef.blocks import make_ground, survey_ties
from waterway_gui.core.georef.footprint import default_gsd
from waterway_gui.core.refine.run import refine_survey
from waterway_gui.core.sim.simulate import SimConfig, simulate
from waterway_gui.core.survey.camera import Camera, focal_from_35mm, load_camera, m3e_wide
from waterway_gui.core.survey.ground import GroundPlane, ground_points
from waterway_gui.core.survey.metadata import ImageMeta, read_image_meta
from waterway_gui.core.survey.reader import camera_from_meta, read_survey
from waterway_gui.core.survey.sensors import SENSORS, fit_to_image, sensor_camera


def _meta(width: int, height: int, **exif) -> ImageMeta:
    return ImageMeta(Path("frame.jpg"), width, height, exif=exif)


def test_real_fc7303_focal_from_the_sensor_table(real_data):
    """Real Mavic Mini 2 frames (no Calibrated* tags): 4.49 mm on a 6.17 mm wide 4000x3000 sensor,
    the 16:9 stills a full-width crop. The 35 mm equivalent on the file's own diagonal was 12.5 % short."""
    s = read_survey(real_data / "dji_mavic_mini_ilkeston")
    cam = s.camera
    assert (cam.width, cam.height) == (4000, 2250)
    assert cam.fx == pytest.approx(2911, rel=0.01) and cam.fy == cam.fx
    assert (cam.cx, cam.cy) == (1999.5, 1124.5)
    assert "sensor table" in cam.source and "FC7303" in cam.source and "4.49 mm" in cam.source
    old = focal_from_35mm(24, 4000, 2250)
    assert old == pytest.approx(2546, abs=1) and cam.fx / old - 1 > 0.12


def test_sensor_table_downsample_crop_and_portrait():
    f7303 = 4.49 / 6.17 * 4000
    assert sensor_camera("FC7303", 4000, 3000, 4.49).fx == pytest.approx(f7303)
    assert sensor_camera("fc7303 ", 2000, 1500).fx == pytest.approx(f7303 / 2)      # downsampled
    assert sensor_camera("FC7303", 2000, 1125).fx == pytest.approx(f7303 / 2)      # 16:9, downsampled
    assert sensor_camera("FC7303", 4000, 2250, 4.0).fx == pytest.approx(4.0 / 6.17 * 4000)  # EXIF mm
    assert sensor_camera("FC9999", 4000, 3000) is None
    # Mini 3 Pro vertical shooting: a 12 MP portrait file of the 8064x6048 sensor, binned 2x.
    cam = sensor_camera("FC3582", 3024, 4032, 6.72)
    assert cam.fx == pytest.approx(6.72 / 9.7 * 8064 / 2) and (cam.cx, cam.cy) == (1511.5, 2015.5)
    # P4 RTK table entry agrees with the real file's calibration (3666.7 px at 5472) within 1 %.
    assert SENSORS["FC6310R"].focal_px() == pytest.approx(3666.7, rel=0.01)
    # A crop keeps the principal point's offset from the centre, scaled; a resample scales it.
    native = Camera(4000, 3000, 2900.0, 2900.0, 1999.5 + 40, 1499.5 - 20)
    crop = fit_to_image(native, 2000, 1125)
    assert (crop.fx, crop.cx, crop.cy) == pytest.approx((1450.0, 999.5 + 20, 562.0 - 10))
    assert fit_to_image(native, 1000, 750) == native.scaled(1000, 750)


def test_35mm_fallback_warns_and_uses_the_native_aspect_ratio():
    with pytest.warns(WaterwayWarning, match="guess.*camera JSON"):
        cam = camera_from_meta(_meta(4000, 2250, Make="Acme", Model="X1", FocalLengthIn35mmFilm=24))
    # A 16:9 file is a full-width crop of an assumed 4:3 sensor: diagonal of 4000 x 3000.
    assert cam.fx == pytest.approx(24 * 5000 / np.hypot(36, 24))
    assert cam.source == "35 mm equivalent (guess)"
    with pytest.warns(WaterwayWarning):
        portrait = camera_from_meta(_meta(2250, 4000, FocalLengthIn35mmFilm=24))
    assert portrait.fx == pytest.approx(cam.fx)
    for w, h in ((4000, 3000), (5472, 3648)):       # 4:3 and 3:2 files are the full sensor
        with pytest.warns(WaterwayWarning):
            assert camera_from_meta(_meta(w, h, FocalLengthIn35mmFilm=24)).fx == pytest.approx(
                focal_from_35mm(24, w, h))
    with warnings.catch_warnings():
        warnings.simplefilter("error", WaterwayWarning)
        plane = camera_from_meta(_meta(4000, 3000, FocalLength=5.0, FocalPlaneXResolution=4000 / 0.617,
                                       FocalPlaneResolutionUnit=3, FocalLengthIn35mmFilm=24))
    assert plane.fx == pytest.approx(5.0 / 6.17 * 4000) and plane.source == "EXIF focal plane resolution"


def test_camera_file_source_kept_by_scaling_and_not_compared(tmp_path):
    cam = replace(m3e_wide(), source="sensor table: x")
    cam.to_json(tmp_path / "m3e.json")
    back = load_camera(tmp_path / "m3e.json")
    assert back.source == "camera file m3e.json" and back == cam
    assert back.scaled(528, 396).source == "camera file m3e.json"


@pytest.fixture(scope="module")
def sim_fc300s(tmp_path_factory) -> Path:
    """Phantom 3 (FC300S) survey: 640x360 frames (0.16 of its 4000x2250 16:9 stills)."""
    out = tmp_path_factory.mktemp("sim_fc300s")
    simulate(out, SimConfig(n_strips=3, frames_per_strip=4, scale=0.16, seed=3, camera_model="FC300S"))
    return out


def test_fc300s_files_carry_no_calibration(sim_fc300s):
    meta = read_image_meta(sorted((sim_fc300s / "before").glob("*.JPG"))[0])
    assert (meta.exif["Make"], meta.exif["Model"]) == ("DJI", "FC300S")
    assert meta.exif["FocalLength"] == pytest.approx(3.61) and meta.exif["FocalLengthIn35mmFilm"] == 20
    assert "FocalPlaneXResolution" not in meta.exif
    assert not [k for k in meta.xmp if k.startswith("Calibrated") or k == "DewarpData"]
    assert {"AbsoluteAltitude", "RelativeAltitude", "GimbalYawDegree", "GimbalPitchDegree",
            "GimbalRollDegree"} <= set(meta.xmp)


def test_fc300s_survey_focal_and_refined_heights(sim_fc300s, capsys):
    """The sensor table reads the simulated Phantom 3 within 2 % (the old 35 mm equivalent on the
    16:9 file diagonal was ~9 % short), and the EKF then leaves the heights at the barometric ones."""
    from waterway_gui.cli import main

    truth = json.loads((sim_fc300s / "truth" / "scene.json").read_text())["camera"]
    s = read_survey(sim_fc300s / "before")
    assert (s.camera.width, s.camera.height) == (truth["width"], truth["height"]) == (640, 360)
    assert s.camera.fx == pytest.approx(truth["fx"], rel=0.02)
    assert "sensor table" in s.camera.source and "FC300S" in s.camera.source
    old = focal_from_35mm(20, 640, 360)
    assert 0.08 < 1 - old / truth["fx"] < 0.11
    assert main(["info", str(sim_fc300s / "before")]) == 0
    assert "sensor table: DJI FC300S" in capsys.readouterr().out
    g = make_ground(s)
    poses = s.poses()
    ties = survey_ties(s, poses, g)
    ref = refine_survey(s, ties, g, default_gsd(poses, s.camera, g), "ekf-rts")
    baro = np.array([s.ground_z + x.rel_alt for x in s.exposures])
    refined = np.array([x.alt for x in s.exposures]) + ref.corrections[:, 2]
    print(f"refined - barometric heights: mean {np.mean(refined - baro):+.2f} m, "
          f"max {np.max(np.abs(refined - baro)):.2f} m")
    assert np.max(np.abs(refined - baro)) < 2.0


def test_simulated_relative_altitude_is_barometric(sim_small, sim_exact):
    """RelativeAltitude is the true height above take-off plus a small barometric error, not the
    GNSS altitude minus the ground (which made ground_z = alt - rel_alt exact by construction)."""
    for folder, exact in ((sim_small, False), (sim_exact, True)):
        truth = json.loads((folder / "truth" / "before_poses.json").read_text())
        ground = json.loads((folder / "truth" / "scene.json").read_text())["ground_z"]
        baro_err = np.array([t["recorded"]["rel_alt"] - (t["true"]["z"] - ground) for t in truth])
        gnss_err = np.array([t["recorded"]["alt"] - t["true"]["z"] for t in truth])
        if exact:
            assert np.max(np.abs(baro_err)) < 1e-9
        else:
            assert np.max(np.abs(baro_err)) < 0.7 and np.std(baro_err) < 0.2
            assert np.max(np.abs(gnss_err - baro_err)) > 0.3


def test_m3e_xmp_nominal_centre_and_dewarp_principal_point(sim_small, sim_exact):
    """CalibratedOpticalCenterX/Y hold the native sensor's nominal centre; the true principal point
    (12, -8 native px off it) is in DewarpData, read back exactly; the frames are rendered with it."""
    meta = read_image_meta(sorted((sim_small / "before").glob("*.JPG"))[0])
    assert float(meta.xmp["CalibratedOpticalCenterX"]) == 2640.0
    assert float(meta.xmp["CalibratedOpticalCenterY"]) == 1978.0
    assert float(meta.xmp["CalibratedFocalLength"]) == pytest.approx(3724.0)
    assert [float(v) for v in meta.xmp["DewarpData"].split(";")[1].split(",")[2:4]] == [12.0, -8.0]
    truth = Camera(**json.loads((sim_small / "truth" / "scene.json").read_text())["camera"])
    cam = read_survey(sim_small / "before").camera
    assert "DewarpData" in cam.source
    assert (cam.fx, cam.fy, cam.cx, cam.cy, cam.k1, cam.k2) == pytest.approx(
        (truth.fx, truth.fy, truth.cx, truth.cy, truth.k1, truth.k2), abs=1e-6)
    nominal = m3e_wide(0.1)
    assert (truth.cx - nominal.cx, truth.cy - nominal.cy) == pytest.approx((1.2, -0.8), abs=0.01)
    # The rendered frame matches the true ortho through the true camera, not the nominal one.
    import rasterio
    from PIL import Image

    s = read_survey(sim_exact / "before")
    with rasterio.open(sim_exact / "truth" / "before_ortho.tif") as ds:
        ortho, inv = ds.read().mean(axis=0).astype(np.float32), ~ds.transform
    img = np.asarray(Image.open(s.exposures[1].path), dtype=float).mean(axis=2)
    v, u = np.mgrid[40:356:2, 40:488:2]
    corr = {}
    for name, c in (("true", s.camera), ("nominal", nominal)):
        pts = ground_points(s.poses()[1], c, GroundPlane(s.ground_z), u.ravel() * 1.0, v.ravel() * 1.0)
        col, row = inv @ (pts[:, 0], pts[:, 1])
        ref = cv2.remap(ortho, (col - 0.5).reshape(v.shape).astype(np.float32),
                        (row - 0.5).reshape(v.shape).astype(np.float32), cv2.INTER_LINEAR)
        corr[name] = np.corrcoef(ref.ravel(), img[v, u].ravel())[0, 1]
    assert corr["true"] > 0.95 and corr["true"] > corr["nominal"] + 0.05
