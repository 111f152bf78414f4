"""Pose-correction model shared by the refinement solvers.

A correction of one exposure is ``x = (dE, dN, dU [m], dyaw, dpitch, droll [deg])`` added to its
recorded POS. A tie observation says that the two frames put the same feature on the same ground
point; its residual is the horizontal ground distance between the two projections (metres).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..georef.matching import TiePair
from ..survey.camera import Camera
from ..survey.ground import Ground, GroundPlane
from ..survey.pose import Pose, rotation_from_dji
from ..survey.reader import Survey


@dataclass
class PosBase:
    """Recorded POS of each exposure in grid terms."""

    enu: np.ndarray        # (N, 3)
    ypr: np.ndarray        # (N, 3) DJI yaw, pitch, roll (deg)
    gamma: np.ndarray      # (N,) meridian convergence (deg)
    std: np.ndarray        # (N, 6) prior sigma of the correction

    @classmethod
    def from_survey(cls, survey: Survey, std_att: float | None = None) -> PosBase:
        enu = survey.grid_positions()
        xs = survey.exposures
        ypr = np.array([[x.yaw, x.pitch, x.roll] for x in xs], float)
        gamma = np.array([float(survey.crs.convergence_deg(x.lat, x.lon)) for x in xs])
        std = np.array([[x.std_h, x.std_h, x.std_v] + [std_att or x.std_att] * 3 for x in xs], float)
        return cls(enu, ypr, gamma, std)

    def pose(self, k: int, x: np.ndarray) -> Pose:
        """Pose of exposure ``k`` with correction ``x`` applied."""
        c = self.enu[k] + x[:3]
        ypr = self.ypr[k] + x[3:6]
        return Pose(c, rotation_from_dji(ypr[0], ypr[1], ypr[2], self.gamma[k]))

    def poses(self, X: np.ndarray) -> list[Pose]:
        return [self.pose(k, X[k]) for k in range(len(self.enu))]


def split_prior(std: np.ndarray, bias: tuple[float, float], noise: tuple[float, float]
                ) -> tuple[np.ndarray, np.ndarray]:
    """Split each exposure's POS sigma (N, 6) into one flight-wide systematic part (6,) and a
    per-exposure noise part (N, 6), as the EKF's bias model and the adjustment's bias
    parameters share them. ``bias``/``noise`` are (position m, attitude deg); a bias of 0 means
    independent errors. The two add up to the exposure's sigma, never more (the solvers' prior
    is the POS's): the noise keeps ``noise`` of it (at most the whole), the bias takes the rest up
    to ``bias``, and as the bias is one for the flight it takes no more than any exposure leaves
    (one RTK frame among others leaves none: errors independent per exposure)."""
    b = np.array([bias[0]] * 3 + [bias[1]] * 3)
    least = np.minimum(np.array([noise[0]] * 3 + [noise[1]] * 3), std)
    room = np.sqrt(np.clip(std ** 2 - least ** 2, 0, None))
    sig_b = np.maximum(np.minimum(b, room.min(axis=0)) if len(std) else b, 1e-4)
    return sig_b, np.sqrt(np.clip(std ** 2 - sig_b ** 2, 0, None))


class TieGeometry:
    """Ties with their undistorted normalised coordinates precomputed (pose-independent)."""

    def __init__(self, ties: list[TiePair], camera: Camera, min_count: int = 8) -> None:
        self.pairs = [t for t in ties if t.count >= min_count]
        self.rays_i = [np.stack([*camera.undistort(t.uv_i[:, 0], t.uv_i[:, 1]), np.ones(t.count)], 1)
                       for t in self.pairs]
        self.rays_j = [np.stack([*camera.undistort(t.uv_j[:, 0], t.uv_j[:, 1]), np.ones(t.count)], 1)
                       for t in self.pairs]

    @property
    def count(self) -> int:
        return sum(t.count for t in self.pairs)


def ground_xy(pose: Pose, cam_rays: np.ndarray, ground: Ground) -> np.ndarray:
    """Horizontal ground coordinates (n, 2) of camera-frame rays under ``pose``."""
    return ground.intersect(pose, cam_rays @ pose.R.T)[:, :2]


def tie_residual(base: PosBase, ground: Ground, rays_i, rays_j, i, j, xi, xj) -> np.ndarray:
    """Ground disagreement (n, 2) in metres of one pair under corrections ``xi``, ``xj``."""
    return ground_xy(base.pose(i, xi), rays_i, ground) - ground_xy(base.pose(j, xj), rays_j, ground)


def ground_jacobian(base: PosBase, k: int, c: np.ndarray, rays: np.ndarray, ground: Ground,
                    eps: np.ndarray) -> np.ndarray:
    """d(ground xy)/d(c) of exposure ``k``'s rays at correction ``c``, by central differences,
    shape (2n, 6)."""
    cols = []
    for m in range(6):
        d = np.zeros(6)
        d[m] = eps[m]
        gp = ground_xy(base.pose(k, c + d), rays, ground)
        gm = ground_xy(base.pose(k, c - d), rays, ground)
        cols.append(((gp - gm) / (2 * eps[m])).ravel())
    return np.stack(cols, axis=1)


def consistent_ties(gi: np.ndarray, gj: np.ndarray, tie_sigma: float) -> tuple[np.ndarray, np.ndarray]:
    """Ties of a pair that a pose change can explain: a pose error moves the ties of a pair
    together, almost affinely on the ground, a false match does not. Returns the indices kept
    (empty below 4) and every tie's deviation from the affine fit (m); two passes, so that the
    outliers do not set the fit."""
    ok = np.isfinite(gi).all(1) & np.isfinite(gj).all(1)
    dev = np.full(len(gi), np.inf)
    for _ in range(2):
        if ok.sum() < 4:
            return np.zeros(0, int), dev
        A = np.column_stack([gi[ok], np.ones(ok.sum())])
        coef = np.linalg.lstsq(A, gj[ok], rcond=None)[0]
        dev = np.full(len(gi), np.inf)
        dev[ok] = np.hypot(*(gj[ok] - A @ coef).T)
        ok = dev < max(4.0 * 1.4826 * np.median(dev[ok]), 3 * tie_sigma)
    idx = np.nonzero(ok)[0]
    return (idx if len(idx) >= 4 else np.zeros(0, int)), dev


def sloped(ground: Ground, slope: np.ndarray | None, origin: tuple[float, float] | None) -> Ground:
    """``ground`` (a plane) through its elevation at ``origin`` with the slope ``slope`` (m/km
    E, N) added: the ground the solvers estimate the slope of; ``ground`` itself without one."""
    if slope is None or origin is None or not isinstance(ground, GroundPlane):
        return ground
    z = float(ground.elevation(origin[0], origin[1]))
    return GroundPlane(z, (ground.slope[0] + slope[0] / 1000.0, ground.slope[1] + slope[1] / 1000.0), origin)


def slope_jacobian(base: PosBase, i: int, j: int, xi: np.ndarray, xj: np.ndarray, rays_i: np.ndarray,
                   rays_j: np.ndarray, ground: Ground, slope: np.ndarray, origin: tuple[float, float],
                   eps: float = 0.5) -> np.ndarray:
    """d(tie residual)/d(slope) of one pair's rays at the corrections and slope given, by
    central differences (``eps`` m/km), shape (2n, 2)."""
    cols = []
    for m in range(2):
        d = np.zeros(2)
        d[m] = eps
        rp = tie_residual(base, sloped(ground, slope + d, origin), rays_i, rays_j, i, j, xi, xj)
        rm = tie_residual(base, sloped(ground, slope - d, origin), rays_i, rays_j, i, j, xi, xj)
        cols.append(((rp - rm) / (2 * eps)).ravel())
    return np.stack(cols, axis=1)
