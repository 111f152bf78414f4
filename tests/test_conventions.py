"""Camera and pose conventions against hand-computed cases at the Jiayu reach (lon ~114 E)."""

import numpy as np
import pytest

from waterway_gui.core.survey.camera import Camera
from waterway_gui.core.survey.geodesy import WorkingCRS, utm_epsg
from waterway_gui.core.survey.ground import GroundPlane, ground_points
from waterway_gui.core.survey.pose import Pose, dji_from_rotation, rotation_from_dji

LAT, LON = 29.975, 113.93


def test_utm_zone_and_convergence():
    assert utm_epsg(LAT, LON) == 32649
    gamma = float(WorkingCRS(32649).convergence_deg(LAT, LON))
    assert gamma == pytest.approx(1.465, abs=0.005)


def _image_axes(yaw, pitch=-90.0, roll=0.0, gamma=0.0):
    r = rotation_from_dji(yaw, pitch, roll, gamma)
    return r[:, 0], -r[:, 1], r[:, 2]  # image right, image up, optical axis (world ENU)


def test_nadir_yaw_0_top_is_north_right_is_east():
    right, up, axis = _image_axes(0.0)
    np.testing.assert_allclose(axis, [0, 0, -1], atol=1e-12)
    np.testing.assert_allclose(up, [0, 1, 0], atol=1e-12)
    np.testing.assert_allclose(right, [1, 0, 0], atol=1e-12)


def test_nadir_yaw_90_top_is_east():
    right, up, _ = _image_axes(90.0)
    np.testing.assert_allclose(up, [1, 0, 0], atol=1e-12)
    np.testing.assert_allclose(right, [0, -1, 0], atol=1e-12)


def test_nadir_yaw_minus_135_top_is_south_west():
    _, up, _ = _image_axes(-135.0)
    np.testing.assert_allclose(up, [-np.sqrt(0.5), -np.sqrt(0.5), 0], atol=1e-12)


def test_oblique_pitch_minus_60_looks_ahead_and_down():
    _, _, axis = _image_axes(0.0, pitch=-60.0)
    np.testing.assert_allclose(axis, [0, 0.5, -np.sqrt(3) / 2], atol=1e-12)


def test_convergence_turns_true_north_to_grid():
    gamma = float(WorkingCRS(32649).convergence_deg(LAT, LON))
    _, up, _ = _image_axes(0.0, gamma=gamma)
    # True north lies at grid azimuth -gamma: the top edge points west of grid north.
    azimuth = np.degrees(np.arctan2(up[0], up[1]))
    assert azimuth == pytest.approx(-1.465, abs=0.005)


def test_roll_at_nadir_turns_the_image_about_the_optical_axis():
    right, up, axis = _image_axes(0.0, pitch=-90.0, roll=10.0)
    np.testing.assert_allclose(axis, [0, 0, -1], atol=1e-12)
    assert np.degrees(np.arccos(up @ [0, 1, 0])) == pytest.approx(10.0, abs=1e-9)


def test_pitch_minus_80_tilts_forward_by_10_degrees():
    _, _, axis = _image_axes(90.0, pitch=-80.0)
    np.testing.assert_allclose(axis, [np.sin(np.radians(10)), 0, -np.cos(np.radians(10))], atol=1e-12)


def test_dji_angle_round_trip_oblique():
    r = rotation_from_dji(37.0, -60.0, 3.0, 1.2)
    yaw, pitch, roll = dji_from_rotation(r, 1.2)
    assert (yaw, pitch, roll) == pytest.approx((37.0, -60.0, 3.0), abs=1e-9)


def test_project_and_back_is_sub_pixel_with_distortion():
    cam = Camera(1056, 791, 745.0, 745.0, 527.5, 395.0, k1=-0.012, k2=0.004, p1=1e-4, p2=-2e-4)
    pose = Pose.from_dji(500000.0, 3300000.0, 122.0, 33.0, -88.0, 1.5, 1.4)
    ground = GroundPlane(22.0)
    rng = np.random.default_rng(0)
    u, v = rng.uniform(0, 1055, 500), rng.uniform(0, 790, 500)
    pts = ground_points(pose, cam, ground, u, v)
    assert np.allclose(pts[:, 2], 22.0)
    u2, v2, ok = pose.project(cam, pts)
    assert ok.all()
    assert np.max(np.hypot(u2 - u, v2 - v)) < 1e-6
