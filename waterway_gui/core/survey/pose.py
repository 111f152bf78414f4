"""Exterior orientation: DJI gimbal angles to rotation matrices, projection and ray casting.

Conventions (documented in README): world = the projected working CRS (E, N, Up). DJI angles are
NED, ZYX order: yaw about down, clockwise from *true* north; pitch -90 is nadir; roll about the
optical axis. The rotation is built in the local tangent frame of the exposure and then turned
into grid coordinates with the meridian convergence (grid azimuth = true azimuth - gamma).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .camera import Camera

# The ground models live in .ground; GroundPlane and ground_points stay importable from here for
# the code written against this module before they moved (refine.run, tests being written).
from .ground import GroundPlane, ground_points  # noqa: F401

# Columns: camera x (image right), y (image down), z (optical axis) in the gimbal body frame
# (x forward, y right, z down).
_BODY_FROM_CAM = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
# NED -> ENU.
_ENU_FROM_NED = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])


def _rz(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _ry(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def _rx(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rotation_from_dji(yaw: float, pitch: float, roll: float, convergence: float = 0.0) -> np.ndarray:
    """World-from-camera rotation for DJI gimbal angles in degrees.

    ``convergence`` is the meridian convergence gamma in degrees at the exposure (pyproj sign);
    the yaw is turned from true north to grid north by subtracting it.
    """
    ned_from_body = _rz(np.radians(yaw - convergence)) @ _ry(np.radians(pitch)) @ _rx(np.radians(roll))
    return _ENU_FROM_NED @ ned_from_body @ _BODY_FROM_CAM


def dji_from_rotation(r_world_cam: np.ndarray, convergence: float = 0.0) -> tuple[float, float, float]:
    """Inverse of :func:`rotation_from_dji` (yaw, pitch, roll in degrees). At pitch ±90 (nadir)
    yaw and roll turn the image about the same axis: the turn is given to the yaw, roll 0."""
    ned_from_body = _ENU_FROM_NED.T @ r_world_cam @ _BODY_FROM_CAM.T
    pitch = np.degrees(np.arcsin(-np.clip(ned_from_body[2, 0], -1, 1)))
    if np.hypot(ned_from_body[0, 0], ned_from_body[1, 0]) < 1e-9:
        # Rz(yaw) Ry(±90): the second column is (-sin yaw, cos yaw, 0)
        yaw = np.degrees(np.arctan2(-ned_from_body[0, 1], ned_from_body[1, 1])) + convergence
        roll = 0.0
    else:
        yaw = np.degrees(np.arctan2(ned_from_body[1, 0], ned_from_body[0, 0])) + convergence
        roll = np.degrees(np.arctan2(ned_from_body[2, 1], ned_from_body[2, 2]))
    return float((yaw + 180) % 360 - 180), float(pitch), float(roll)


@dataclass
class Pose:
    """Camera centre ``C`` (E, N, Up in metres) and world-from-camera rotation ``R``."""

    C: np.ndarray
    R: np.ndarray

    @classmethod
    def from_dji(cls, e: float, n: float, z: float, yaw: float, pitch: float, roll: float,
                 convergence: float = 0.0) -> Pose:
        """Pose from a grid position and DJI angles."""
        return cls(np.array([e, n, z], dtype=float), rotation_from_dji(yaw, pitch, roll, convergence))

    def to_camera(self, X: np.ndarray) -> np.ndarray:
        """World points (..., 3) to camera-frame points (..., 3)."""
        return (np.asarray(X, dtype=float) - self.C) @ self.R

    def project(self, camera: Camera, X: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """World points to pixel coordinates; returns ``(u, v, in_front)``."""
        Xc = self.to_camera(X)
        z = Xc[..., 2]
        safe = np.where(z > 1e-6, z, np.nan)
        u, v = camera.distort(Xc[..., 0] / safe, Xc[..., 1] / safe)
        return u, v, z > 1e-6

    def rays(self, camera: Camera, u: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Unit-free world ray directions (..., 3) through pixels ``(u, v)``."""
        xn, yn = camera.undistort(u, v)
        d = np.stack([xn, yn, np.ones_like(xn)], axis=-1)
        return d @ self.R.T
