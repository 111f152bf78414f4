"""Where a frame lands on the ground: its footprint and its ground sample distance."""

from __future__ import annotations

import numpy as np
from shapely.geometry import Polygon

from ..survey.camera import Camera
from ..survey.ground import Ground, ground_points
from ..survey.pose import Pose


def footprint(pose: Pose, camera: Camera, ground: Ground, samples: int = 16) -> Polygon:
    """Ground polygon of a frame from rays along its border."""
    t = np.linspace(0.0, 1.0, samples, endpoint=False)
    w, h = camera.width - 1.0, camera.height - 1.0
    u = np.concatenate([t * w, np.full_like(t, w), (1 - t) * w, np.zeros_like(t)])
    v = np.concatenate([np.zeros_like(t), t * h, np.full_like(t, h), (1 - t) * h])
    pts = ground.intersect(pose, pose.rays(camera, u, v))
    ok = np.isfinite(pts).all(axis=1)
    return Polygon(pts[ok, :2]).buffer(0)


def native_gsd(pose: Pose, camera: Camera, ground: Ground) -> float:
    """Ground distance of one pixel at the principal point of a frame (metres)."""
    c = np.array([camera.cx, camera.cx + 1.0]), np.array([camera.cy, camera.cy])
    p = ground_points(pose, camera, ground, *c)
    return float(np.hypot(*(p[1, :2] - p[0, :2])))


def default_gsd(poses: list[Pose], camera: Camera, ground: Ground) -> float:
    """Median native GSD of the frames, rounded to the centimetre (millimetres below 5 cm)."""
    g = float(np.median([native_gsd(p, camera, ground) for p in poses]))
    step = 0.01 if g >= 0.05 else 0.001
    return max(round(g / step) * step, step)
