"""Gross POS errors found and repaired from the images, before the EKF (which assumes small,
Gaussian errors): yaw off by 90/180° (a reversed strip), altitude inconsistent with the image
scale (barometric drift), position jumps and duplicates; frames without GPS and the zero-gimbal
quirk are reported too. Every repair is listed: nothing is changed silently.
"""

from __future__ import annotations

from collections import deque
from dataclasses import asdict, dataclass, replace

import cv2
import numpy as np

from ..matching import MatchOptions, detect_features
from ..pose import Pose
from ..progress import Progress
from ..survey import Survey


@dataclass
class Repair:
    """One finding: which frame, what was wrong, what was done."""

    image: str
    problem: str
    action: str

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass
class RobustSettings:
    """Thresholds of the gross-error checks."""

    max_dim: int = 900               # frames downscaled for whole-frame matching
    min_inliers: int = 12
    angle_tol: float = 20.0          # degrees from a multiple of 90 to call it a flip
    flip_min: float = 60.0           # smaller mismatches are left to the EKF
    alt_min_m: float = 5.0           # drifts below this over the flight are left to the EKF
    jump_min_m: float = 8.0
    jump_std_m: float = 5.0          # sigma given to a repaired position
    max_scale_ratio: float = 1.5     # a measured/predicted scale beyond this is a false match


def _similarity(fa, fb, opts: MatchOptions, min_inliers: int):
    """Similarity a -> b (angle deg, scale, inliers) from whole-frame SIFT matches, or None."""
    if len(fa.uv) < min_inliers or len(fb.uv) < min_inliers:
        return None
    bf = cv2.BFMatcher(cv2.NORM_L2)
    good = [m[0] for m in bf.knnMatch(fa.desc, fb.desc, k=2) if len(m) == 2 and m[0].distance < 0.75 * m[1].distance]
    if len(good) < min_inliers:
        return None
    a = fa.uv[[m.queryIdx for m in good]].astype(np.float32)
    b = fb.uv[[m.trainIdx for m in good]].astype(np.float32)
    M, inl = cv2.estimateAffinePartial2D(a, b, method=cv2.RANSAC, ransacReprojThreshold=6.0, maxIters=4000)
    if M is None or inl is None or inl.sum() < min_inliers:
        return None
    return float(np.degrees(np.arctan2(M[1, 0], M[0, 0]))), float(np.hypot(M[0, 0], M[1, 0])), int(inl.sum())


def _predicted(pa: Pose, pb: Pose, camera, ground):
    """Similarity a -> b that the POS predicts (through the ground)."""
    v, u = np.mgrid[0.1:0.91:0.2, 0.1:0.91:0.2]
    u, v = u.ravel() * camera.width, v.ravel() * camera.height
    g = ground.intersect(pa, pa.rays(camera, u, v))
    ub, vb, ok = pb.project(camera, g)
    ok &= np.isfinite(ub)
    if ok.sum() < 4:
        return None
    M, _ = cv2.estimateAffinePartial2D(np.column_stack([u, v])[ok].astype(np.float32),
                                       np.column_stack([ub, vb])[ok].astype(np.float32), method=cv2.LMEDS)
    if M is None:
        return None
    return float(np.degrees(np.arctan2(M[1, 0], M[0, 0]))), float(np.hypot(M[0, 0], M[1, 0]))


def _wrap(a: float) -> float:
    return (a + 180.0) % 360.0 - 180.0


def _pairs(survey: Survey, pos: np.ndarray, across: float) -> list[tuple[int, int]]:
    """Consecutive frames of a strip, and the nearest frames of neighbouring strips."""
    xs = survey.exposures
    out = [(k, k + 1) for k in range(len(xs) - 1) if xs[k].strip == xs[k + 1].strip]
    strips = sorted({x.strip for x in xs})
    for s1, s2 in zip(strips, strips[1:]):
        a = [k for k, x in enumerate(xs) if x.strip == s1]
        b = [k for k, x in enumerate(xs) if x.strip == s2]
        for i in a:
            d = [np.hypot(*(pos[i, :2] - pos[j, :2])) for j in b]
            j = b[int(np.argmin(d))]
            if min(d) < 1.3 * across:
                out.append((i, j))
    return out


def check_and_repair(survey: Survey, load_image, ground, settings: RobustSettings | None = None,
                     progress: Progress | None = None) -> tuple[Survey, list[Repair], list[int]]:
    """Repaired survey, the list of repairs and the exposures to leave out of the mosaic."""
    st = settings or RobustSettings()
    progress = progress or Progress()
    repairs: list[Repair] = [Repair(name, "no GPS position", "left out") for name in survey.skipped]
    for x in survey.exposures:
        for w in x.warnings:
            if "firmware quirk" in w or "no gimbal" in w:
                repairs.append(Repair(x.name, "gimbal angles recorded as all zeros",
                                      "flight yaw used, nadir camera assumed"))
    xs = [replace(x) for x in survey.exposures]
    survey = replace(survey, exposures=xs)
    repairs += _repair_jumps(survey, st)
    cam = survey.camera
    poses = survey.poses()
    pos = survey.grid_positions()
    across = cam.width * float(np.median(pos[:, 2] - survey.ground_z)) / cam.fx
    pairs = _pairs(survey, pos, across)
    opts = MatchOptions(max_dim=st.max_dim, n_features=4000)
    feats = {}
    needed = sorted({k for p in pairs for k in p})
    for n, k in enumerate(needed):
        progress.update(0.6 * (n + 1) / max(len(needed), 1), f"checking POS against images {n + 1}/{len(needed)}")
        feats[k] = detect_features(load_image(k), opts)
    edges = []
    for n, (i, j) in enumerate(pairs):
        progress.update(0.6 + 0.3 * (n + 1) / max(len(pairs), 1), "relative motion from the images")
        meas = _similarity(feats[i], feats[j], opts, st.min_inliers)
        pred = _predicted(poses[i], poses[j], cam, ground)
        if meas is None or pred is None or meas[1] <= 0 or pred[1] <= 0:
            continue
        # How the predicted angle moves with frame j's yaw gives the sign of the correction.
        alt = _predicted(poses[i], Pose(poses[j].C, _turn(poses[j].R, 10.0)), cam, ground)
        sign = np.sign(_wrap(alt[0] - pred[0])) if alt else 1.0
        dlog = float(np.log(meas[1] / pred[1]))
        if abs(dlog) > np.log(st.max_scale_ratio):
            # No POS height error halves or doubles the scale between neighbours: such a
            # "match" is texture that repeats (water, glint) and says nothing about the pose.
            continue
        edges.append((i, j, _wrap(meas[0] - pred[0]) / (sign or 1.0), dlog, meas[2]))
    verified = {k for e in edges for k in e[:2]}
    repairs += _repair_yaw(survey, edges, st)
    # With the attitude unknown (assumed nadir), a tilted camera changes the scale between frames
    # just as an altitude error would: the two cannot be told apart, so the altitude is left alone.
    if not any(x.std_att > 3.0 for x in survey.exposures):
        repairs += _repair_altitude(survey, edges, st)
    excluded = [k for k, x in enumerate(survey.exposures)
                if k not in verified and any(r.image == x.name and "jump" in r.problem for r in repairs)]
    for k in excluded:
        repairs.append(Repair(survey.exposures[k].name, "cannot be placed (no image match to a neighbour)",
                              "left out of the mosaic"))
    progress.update(1.0, f"{len(repairs)} POS repairs")
    return survey, repairs, excluded


def _turn(R: np.ndarray, deg: float) -> np.ndarray:
    """Rotation R turned by ``deg`` about the world vertical (a yaw change for any attitude)."""
    a = np.radians(-deg)
    rz = np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]])
    return rz @ R


def _repair_jumps(survey: Survey, st: RobustSettings) -> list[Repair]:
    """Positions far from the line through their strip neighbours (by time) are replaced, worst
    first, so that one jump does not make its neighbours look wrong."""
    xs = survey.exposures
    pos = survey.grid_positions()[:, :2]
    t = np.array([(x.time - xs[0].time).total_seconds() if x.time and xs[0].time else float(k)
                  for k, x in enumerate(xs)])
    flagged: set[int] = set()
    out = []

    def predict(k: int):
        nb = [j for j in (k - 3, k - 2, k - 1, k + 1, k + 2, k + 3)
              if 0 <= j < len(xs) and xs[j].strip == xs[k].strip and j not in flagged]
        if len(nb) < 2:
            return None
        A = np.column_stack([np.ones(len(nb)), t[nb] - t[k]])
        return np.linalg.lstsq(A, pos[nb], rcond=None)[0][0]

    for _ in range(len(xs)):
        preds = {k: predict(k) for k in range(len(xs)) if k not in flagged}
        resid = {k: float(np.hypot(*(pos[k] - p))) for k, p in preds.items() if p is not None}
        if not resid:
            break
        base = float(np.median(list(resid.values())))
        k = max(resid, key=resid.get)
        if resid[k] <= max(st.jump_min_m, 6 * base):
            break
        flagged.add(k)
        lat, lon = survey.crs.to_geographic(*preds[k])
        out.append(Repair(xs[k].name, f"position jump of {resid[k]:.1f} m against its strip neighbours",
                          f"position interpolated from the neighbours, de-weighted (σ {st.jump_std_m:g} m)"))
        xs[k].lat, xs[k].lon, xs[k].std_h = float(lat), float(lon), st.jump_std_m
        pos[k] = preds[k]
    for k in range(1, len(xs)):
        if k not in flagged and np.hypot(*(pos[k] - pos[k - 1])) < 0.05 and t[k] - t[k - 1] > 1.0:
            p = predict(k)
            if p is not None:
                lat, lon = survey.crs.to_geographic(*p)
                xs[k].lat, xs[k].lon, xs[k].std_h = float(lat), float(lon), st.jump_std_m
                out.append(Repair(xs[k].name, "position duplicated from the previous frame",
                                  "position interpolated from the neighbours, de-weighted"))
    return out


def _repair_yaw(survey: Survey, edges, st: RobustSettings) -> list[Repair]:
    """Frame-level yaw offsets in multiples of 90° from the pair mismatches (graph walk)."""
    n = len(survey.exposures)
    adj: dict[int, list[tuple[int, float]]] = {k: [] for k in range(n)}
    for i, j, dyaw, _dscale, inl in edges:
        q = 90.0 * round(dyaw / 90.0)
        if q != 0 and inl < 2 * st.min_inliers:
            continue  # a flip is declared on solid evidence only, never on a weak match
        if abs(dyaw - q) <= st.angle_tol:
            adj[i].append((j, q))
            adj[j].append((i, -q))
    corr = {}
    for start in range(n):
        if start in corr or not adj[start]:
            continue
        comp, queue = [start], deque([start])
        corr[start] = 0.0
        while queue:
            k = queue.popleft()
            for j, q in adj[k]:
                if j not in corr:
                    corr[j] = _wrap(corr[k] + q)
                    comp.append(j)
                    queue.append(j)
        # The majority of frames is taken as right: offsets are relative to it.
        vals, counts = np.unique(np.round([corr[k] for k in comp]), return_counts=True)
        ref = vals[int(np.argmax(counts))]
        for k in comp:
            corr[k] = _wrap(corr[k] - ref)
    out = []
    for k, c in sorted(corr.items()):
        if abs(c) >= st.flip_min:
            x = survey.exposures[k]
            x.yaw = _wrap(x.yaw + c)
            x.std_att = max(x.std_att, 2.0)
            out.append(Repair(x.name, f"yaw inconsistent with the image content by {c:+.0f}°",
                              f"yaw corrected by {c:+.0f}° from the image evidence"))
    return out


def _repair_altitude(survey: Survey, edges, st: RobustSettings) -> list[Repair]:
    """Heights from the measured scale between frames: log(h_true/h_rec) by least squares,
    anchored on the first frame (take-off, where barometric altitude is best)."""
    n = len(survey.exposures)
    rows, rhs, w = [], [], []
    for i, j, _dyaw, dlog, inl in edges:
        r = np.zeros(n)
        r[i], r[j] = 1.0, -1.0   # scale a->b = h_a/h_b, so log ratio = c_i - c_j
        rows.append(r)
        rhs.append(dlog)
        w.append(np.sqrt(inl))
    if len(rows) < 2:
        return []
    anchor = np.zeros(n)
    anchor[0] = 10.0
    A = np.vstack([np.array(rows) * np.array(w)[:, None], anchor])
    b = np.concatenate([np.array(rhs) * np.array(w), [0.0]])
    c = np.linalg.lstsq(A, b, rcond=None)[0]
    heights = np.array([x.alt - survey.ground_z for x in survey.exposures])
    # Barometric/GNSS height errors drift smoothly: fit a linear drift in time to the per-frame
    # scale residuals and repair only a drift that is large and clearly above their scatter.
    xs = survey.exposures
    t = np.array([(x.time - xs[0].time).total_seconds() if x.time and xs[0].time else float(k)
                  for k, x in enumerate(xs)])
    dh = heights * (np.exp(c) - 1.0)
    A = np.column_stack([np.ones(n), t])
    coef, *_ = np.linalg.lstsq(A, dh, rcond=None)
    fit = A @ coef
    scatter = float(np.std(dh - fit)) + 1e-6
    span = abs(fit[-1] - fit[0])
    if span < st.alt_min_m or span < 4 * scatter / np.sqrt(max(n / 4, 1)):
        return []
    delta = fit - fit[0]
    out = []
    for k, x in enumerate(survey.exposures):
        if abs(delta[k]) >= 1.0:
            x.alt = float(x.alt + delta[k])
            if x.rel_alt is not None:
                x.rel_alt = float(x.rel_alt + delta[k])
            out.append(Repair(x.name, f"altitude drift: {delta[k]:+.1f} m against the image scale "
                              f"({span:.1f} m over the flight)",
                              "altitude corrected by the drift fitted to the measured scale between frames"))
    return out
