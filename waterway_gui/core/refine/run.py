"""Refine the POS of a survey: ties, then EKF / EKF-RTS / bundle adjustment; write the refined
POS CSV and the per-exposure residual table."""

from __future__ import annotations

import csv
import io
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..atomic import write_text_atomic
from ..errors import RefinementError
from ..georef.matching import TiePair
from ..progress import Progress
from ..survey.ground import Ground
from ..survey.pos import PosRecord, write_pos_csv
from ..survey.pose import GroundPlane, Pose
from ..survey.reader import Survey
from . import DATUMS, METHODS
from .ba import adaptive_bundle_adjust
from .ekf import EkfSettings, ExposureResidual, ekf_refine
from .model import PosBase, TieGeometry


@dataclass
class Refinement:
    """Result of a refinement: corrected poses, sigmas, residual table."""

    method: str
    corrections: np.ndarray
    std: np.ndarray
    poses: list[Pose]
    residuals: list[ExposureResidual]
    seconds: float
    info: dict = field(default_factory=dict)
    ground: Ground | None = None     # the ground solved on (the plane given the slope the ties
    # see), None: the one given; the check and the DOMs are made on it


def refine_survey(survey: Survey, ties: list[TiePair], ground: Ground, gsd: float, method: str = "ekf-rts",
                  settings: EkfSettings | None = None, progress: Progress | None = None,
                  datum: str = "gnss") -> Refinement:
    """Refine the POS of ``survey`` from tie points with the chosen method; with ``datum="gnss"``
    a block on a ground plane is then given the GNSS positions' rotation and scale
    (:func:`restore_datum`); on a DEM the ties across relief fix it."""
    if method not in METHODS:
        raise RefinementError(f"unknown refinement method {method!r} (choose from {', '.join(METHODS)})")
    if datum not in DATUMS:
        raise RefinementError(f"unknown datum {datum!r} (choose from {', '.join(DATUMS)})")
    base = PosBase.from_survey(survey)
    n = len(base.enu)
    t0 = time.perf_counter()
    tg = TieGeometry(ties, survey.camera)
    s = settings or EkfSettings()
    if method == "none" or tg.count == 0:
        X, std = np.zeros((n, 6)), base.std.copy()
        res = [ExposureResidual() for _ in range(n)]
        info = {"note": "no ties" if method != "none" else "raw POS"}
    elif method == "ba":
        X, std, info = adaptive_bundle_adjust(base, tg, ground, gsd, s, progress)
        res = _ba_residuals(tg, n)
    else:
        t_first = survey.exposures[0].time
        times = np.array([(x.time - t_first).total_seconds() if x.time and t_first else 10.0 * k
                          for k, x in enumerate(survey.exposures)])
        info: dict = {}
        X, std, res = ekf_refine(base, tg, ground, gsd, times, s, smooth=(method == "ekf-rts"),
                                 progress=progress, stats=info)
    solved_on = info.pop("ground", None) or ground
    if datum == "gnss" and method != "none" and tg.count:
        X, info["datum"] = gnss_datum(base, X, solved_on)
    return Refinement(method, X, std, base.poses(X), res, time.perf_counter() - t0, info, solved_on)


def fit_similarity(src: np.ndarray, dst: np.ndarray) -> tuple[np.ndarray, float, float]:
    """Least-squares 2D similarity taking the points ``src`` (n, 2) onto ``dst``: rotation
    matrix, scale and the rotation angle (deg, counter-clockwise in E/N), about the centroids."""
    a, b = src - src.mean(axis=0), dst - dst.mean(axis=0)
    u, sv, vt = np.linalg.svd(a.T @ b)
    d = np.sign(np.linalg.det(u @ vt))
    rot = (u @ np.diag([1.0, d]) @ vt).T
    scale = float((sv * [1.0, d]).sum() / max((a ** 2).sum(), 1e-9))
    return rot, scale, float(np.degrees(np.arctan2(rot[1, 0], rot[0, 0])))


def gnss_datum(base: PosBase, X: np.ndarray, ground: Ground) -> tuple[np.ndarray, dict]:
    """The GNSS datum of a solved block: on a ground plane :func:`restore_datum`; over a DEM the
    block stays as solved, because ties across relief place it on the terrain and moving it by a
    similarity would shift every frame against the DEM and open the seams (terrain survey: check
    p95 0.66 px as solved, 3.69 px after the move)."""
    if isinstance(ground, GroundPlane):
        return restore_datum(base, X, ground.elevation(base.enu[:, 0], base.enu[:, 1]))
    return X, {"note": "terrain: the block stays where the ties put it on the DEM"}


def restore_datum(base: PosBase, X: np.ndarray, ground_z: float | np.ndarray) -> tuple[np.ndarray, dict]:
    """Give the refined block the rotation, scale and position of the GNSS positions.

    Tie points fix a GCP-free block only up to a similarity: its offset, rotation about the
    vertical and scale are set by the POS alone, and a sequential filter lets them wander. The
    least-squares 2D similarity from the refined camera centres onto the recorded ones is applied
    to the whole block (centres; heights above the ground, ``ground_z`` one elevation or each
    camera's, scaled alike; yaw turned alike): every
    ground point of every frame moves by that same similarity, so the seams stay as they are.
    """
    c = base.enu + X[:, :3]
    if len(c) < 3:
        return X, {}
    rot, scale, theta = fit_similarity(c[:, :2], base.enu[:, :2])
    out = X.copy()
    new_xy = scale * (c[:, :2] - c[:, :2].mean(axis=0)) @ rot.T + base.enu[:, :2].mean(axis=0)
    out[:, :2] = new_xy - base.enu[:, :2]
    out[:, 2] = ground_z + scale * (c[:, 2] - ground_z) - base.enu[:, 2]
    out[:, 3] = X[:, 3] - theta  # yaw is clockwise from north
    return out, {"rotation_deg": theta, "scale": scale}


def _ba_residuals(tg: TieGeometry, n: int) -> list[ExposureResidual]:
    res = [ExposureResidual() for _ in range(n)]
    for t in tg.pairs:
        res[t.i].ties_used += t.count
        res[t.j].ties_used += t.count
    return res


def write_refined_pos(path: str | Path, survey: Survey, ref: Refinement) -> None:
    """Refined POS CSV in the input's columns (DJI convention), with sigma columns and the ground
    elevation the refinement used (``ground_z``: the DOM must be built on the same ground; under
    each exposure, so that a sloping plane is read back as the plane, see ``read_survey``)."""
    base = PosBase.from_survey(survey)
    plane = ref.ground if isinstance(ref.ground, GroundPlane) and ref.ground.tilted else None
    at = base.enu[:, :2] + ref.corrections[:, :2]       # under the refined positions the CSV holds
    under = (plane.elevation(at[:, 0], at[:, 1]) if plane is not None else np.full(len(base.enu), survey.ground_z))
    recs = []
    for k, x in enumerate(survey.exposures):
        e, n, z = base.enu[k] + ref.corrections[k, :3]
        lat, lon = survey.crs.to_geographic(e, n)
        yaw, pitch, roll = base.ypr[k] + ref.corrections[k, 3:]
        sd = ref.std[k]
        recs.append(PosRecord(x.name, float(lat), float(lon), float(z), float((yaw + 180) % 360 - 180),
                              float(pitch), float(roll), float(np.hypot(sd[0], sd[1]) / np.sqrt(2)),
                              float(sd[2]), float(np.max(sd[3:])), float(under[k])))
    write_pos_csv(path, recs)


def write_residual_table(path: str | Path, survey: Survey, ref: Refinement, repairs=(), check=None) -> None:
    """Per-exposure residual table: innovation, NIS and bound, ties, corrections, repairs, and
    the check seam error and verdict of each frame when a check report is given."""
    frames = {f.image: f for f in check.frames} if check is not None else {}
    notes: dict[str, list[str]] = {}
    for r in repairs:
        notes.setdefault(r.image, []).append(f"{r.problem}: {r.action}")
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["image", "strip", "innovation_px", "nis", "nis_bound", "ties_used", "ties_rejected",
                "d_e", "d_n", "d_u", "d_yaw", "d_pitch", "d_roll", "std_e", "std_n", "std_u",
                "std_yaw", "std_pitch", "std_roll", "repairs", "check_px", "check"])
    for k, x in enumerate(survey.exposures):
        r = ref.residuals[k]
        w.writerow([x.name, x.strip, f"{r.innovation_px:.3f}", f"{r.nis:.3f}", f"{r.nis_bound:.3f}",
                    r.ties_used, r.ties_rejected] + [f"{v:.4f}" for v in ref.corrections[k]] +
                   [f"{v:.4f}" for v in ref.std[k]] + [" | ".join(notes.get(x.name, []))] +
                   _check_cells(frames.get(x.name)))
    write_text_atomic(path, buf.getvalue())


def _check_cells(frame) -> list[str]:
    if frame is None:
        return ["", ""]
    return ["" if frame.median_px is None else f"{frame.median_px:.3f}", frame.status]
