"""Gross POS errors found and repaired from the images, before the EKF (which assumes small,
Gaussian errors): yaw off by 90/180° (a reversed strip), altitude inconsistent with the image
scale (barometric drift), position jumps and duplicates; frames without GPS and the zero-gimbal
quirk are reported too. Every repair is listed: nothing is changed silently.
"""

from __future__ import annotations

from collections import deque
from dataclasses import asdict, dataclass, replace
from itertools import combinations
from pathlib import Path

import cv2
import numpy as np

from ..georef.matching import MatchOptions, detect_features, frame_features
from ..georef.streaming import FeatureStore
from ..progress import Progress
from ..settings import is_finite, require
from ..survey.ground import Ground
from ..survey.pose import Pose
from ..survey.reader import Exposure, Survey


@dataclass
class Repair:
    """One finding: which frame, what was wrong, what was done."""

    image: str
    problem: str
    action: str
    kind: str = "repair"     # "repair" (POS changed), "suspect" (left as recorded), "note"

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
    gate_frac: float = 0.12          # match gate around the predicted position (share of width)
    dominance: float = 3.0           # a pose hypothesis must beat every other by this factor
    min_spread: float = 0.25         # flip inliers must span this share of the frame width
    yaw_search: float = 12.0         # residual yaw (deg) tried on either frame under each hypothesis

    def __post_init__(self) -> None:
        for key in ("max_dim", "min_inliers"):
            require(getattr(self, key) >= 1, key, "a whole number >= 1", getattr(self, key))
        for key in ("angle_tol", "flip_min", "alt_min_m", "jump_min_m", "jump_std_m", "gate_frac", "yaw_search"):
            require(is_finite(getattr(self, key)) and getattr(self, key) > 0, key, "a number > 0", getattr(self, key))
        # "beats every other hypothesis by this factor" means nothing at a factor of 1 or less
        require(is_finite(self.dominance) and self.dominance > 1, "dominance", "a factor > 1", self.dominance)
        require(self.max_scale_ratio > 1, "max_scale_ratio", "a ratio > 1", self.max_scale_ratio)
        require(0 <= self.min_spread <= 1, "min_spread", "a share from 0 to 1", self.min_spread)


HYPOTHESES = (0.0, 90.0, 180.0, -90.0)


@dataclass
class PairEvidence:
    """What the whole-frame matches of a pair say about frame j's yaw relative to frame i."""

    i: int
    j: int
    counts: dict[float, int]      # consistent inliers under each yaw hypothesis for frame j
    q: float | None               # the hypothesis the matches decide for, None if ambiguous
    dyaw: float = 0.0             # residual angle (deg) under that hypothesis
    dlog: float = 0.0             # log measured/predicted scale
    inliers: int = 0
    turn: float = 0.0             # frame i's turn under that hypothesis (frame j's: turn + q)

    @property
    def consistent(self) -> bool:
        """The matches confirm both frames' recorded yaws as they are."""
        return self.q == 0.0 and self.turn == 0.0


def _matches(fa, fb, ratio: float = 0.75) -> tuple[np.ndarray, np.ndarray]:
    """Ratio-test matches of two feature sets (L2 for SIFT, Hamming for binary descriptors)."""
    if len(fa.uv) < 2 or len(fb.uv) < 2:
        return np.zeros((0, 2), np.float32), np.zeros((0, 2), np.float32)
    norm = cv2.NORM_HAMMING if fa.desc.dtype == np.uint8 else cv2.NORM_L2
    good = [m[0] for m in cv2.BFMatcher(norm).knnMatch(fa.desc, fb.desc, k=2)
            if len(m) == 2 and m[0].distance < ratio * m[1].distance]
    return (fa.uv[[m.queryIdx for m in good]].astype(np.float32).reshape(-1, 2),
            fb.uv[[m.trainIdx for m in good]].astype(np.float32).reshape(-1, 2))


def _hypothesis_inliers(a: np.ndarray, b: np.ndarray, M: np.ndarray, gate: float,
                        st: RobustSettings, ref: np.ndarray | None = None) -> tuple[int, float, float, float]:
    """Inliers of the matches near where the pose hypothesis ``M`` (a -> b) puts them, with the
    residual angle, log scale (against ``ref``, the hypothesis before a residual yaw was tried;
    default ``M``) and the inliers' spread (px) of their similarity."""
    ref = M if ref is None else ref
    near = np.hypot(*(a @ M[:, :2].T + M[:, 2] - b).T) < gate
    if near.sum() < st.min_inliers:
        return 0, 0.0, 0.0, 0.0
    F, inl = cv2.estimateAffinePartial2D(a[near], b[near], method=cv2.RANSAC, ransacReprojThreshold=6.0,
                                         maxIters=4000)
    if F is None or inl is None:
        return 0, 0.0, 0.0, 0.0
    dang = _wrap(np.degrees(np.arctan2(F[1, 0], F[0, 0]) - np.arctan2(ref[1, 0], ref[0, 0])))
    dlog = float(np.log(max(np.hypot(F[0, 0], F[1, 0]), 1e-9) / max(np.hypot(ref[0, 0], ref[1, 0]), 1e-9)))
    if abs(dang) > st.angle_tol or abs(dlog) > np.log(st.max_scale_ratio):
        return 0, 0.0, 0.0, 0.0
    pts = a[near][inl.ravel().astype(bool)]
    spread = float(np.hypot(*(pts.max(axis=0) - pts.min(axis=0)))) if len(pts) else 0.0
    return int(inl.sum()), float(dang), dlog, spread


def pair_evidence(fa, fb, pa: Pose, pb: Pose, camera, ground: Ground, st: RobustSettings,
                  i: int = 0, j: int = 1) -> PairEvidence:
    """Test the pair's recorded yaws against each frame turned by 0, 90, 180 or -90 degrees.

    Each hypothesis (frame a turned by ``ra``, frame b by ``rb``) predicts where a's matches
    must land in b (within the POS uncertainty) and with what rotation; only matches there
    count. A relative offset q = rb - ra is frame b turned by q, frame a by -q, or both turned
    alike (a reversed strip: the rotation between the images is the recorded one, but the
    overlap lies on the other side): the same rotation between the images, the overlap in
    different places. Repetitive or uniform texture gives matches under several hypotheses, or a
    few scattered ones: such a pair decides nothing. A turn needs solid, well-spread inliers
    that beat every other hypothesis by ``st.dominance``.
    """
    a, b = _matches(fa, fb)
    gate = st.gate_frac * camera.width
    fits: dict[tuple[float, float], tuple[int, float, float, float]] = {}
    d = st.yaw_search
    grid = _sample_grid(camera)
    for q in HYPOTHESES:
        for ra in HYPOTHESES:
            rb = _wrap(ra + q)
            fits[(q, ra)] = none = (0, 0.0, 0.0, 0.0)
            if not len(a):
                continue
            M0 = _predicted_matrix(Pose(pa.C, _turn(pa.R, ra)), Pose(pb.C, _turn(pb.R, rb)), camera, ground, grid)
            if M0 is None:
                continue
            # A consumer flight's yaws scatter by 5-15° per exposure: the overlap of a hypothesis
            # is looked for also with either frame, or both, turned a little further.
            for da, db in ((0.0, 0.0), (d, 0.0), (-d, 0.0), (0.0, d), (0.0, -d), (d, d), (-d, -d)):
                M = M0 if not (da or db) else _predicted_matrix(
                    Pose(pa.C, _turn(pa.R, ra + da)), Pose(pb.C, _turn(pb.R, rb + db)), camera, ground, grid)
                fit = _hypothesis_inliers(a, b, M, gate, st, M0) if M is not None else none
                fits[(q, ra)] = max(fits[(q, ra)], fit, key=lambda f: f[0])
    counts = {q: max(fits[(q, ra)][0] for ra in HYPOTHESES) for q in HYPOTHESES}
    best = max(fits, key=lambda h: (fits[h][0], h == (0.0, 0.0)))
    n1 = fits[best][0]
    n2 = max(n for h, (n, *_rest) in fits.items() if h != best)
    turned = best != (0.0, 0.0)
    need = 2 * st.min_inliers if turned else st.min_inliers
    decided = n1 >= need and n1 >= st.dominance * n2
    if turned and fits[best][3] < st.min_spread * camera.width:
        decided = False
    ev = PairEvidence(i, j, counts, best[0] if decided else None)
    if decided:
        ev.dyaw, ev.dlog, ev.inliers, ev.turn = fits[best][1], fits[best][2], n1, best[1]
    return ev


def _sample_grid(camera) -> tuple[np.ndarray, np.ndarray]:
    """A 5x5 grid of pixels over the frame and their camera-frame ray directions (undistorted
    once: every hypothesis of a pair turns the same rays)."""
    v, u = np.mgrid[0.1:0.91:0.2, 0.1:0.91:0.2]
    u, v = u.ravel() * camera.width, v.ravel() * camera.height
    xn, yn = camera.undistort(u, v)
    return np.column_stack([u, v]), np.stack([xn, yn, np.ones_like(xn)], axis=-1)


def _predicted_matrix(pa: Pose, pb: Pose, camera, ground: Ground,
                      grid: tuple[np.ndarray, np.ndarray] | None = None) -> np.ndarray | None:
    """2x3 similarity a -> b that the poses predict (through the ground); ``grid``: the sample
    pixels and their rays, from ``_sample_grid``."""
    uv, dirs = grid or _sample_grid(camera)
    g = ground.intersect(pa, dirs @ pa.R.T)
    ub, vb, ok = pb.project(camera, g)
    ok &= np.isfinite(ub)
    if ok.sum() < 4:
        return None
    M, _ = cv2.estimateAffinePartial2D(uv[ok].astype(np.float32),
                                       np.column_stack([ub, vb])[ok].astype(np.float32), method=cv2.LMEDS)
    return M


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


def check_and_repair(survey: Survey, load_image, ground: Ground, settings: RobustSettings | None = None,
                     progress: Progress | None = None,
                     work_dir: str | Path | None = None) -> tuple[Survey, list[Repair], list[int]]:
    """Repaired survey, the list of repairs and the exposures to leave out of the mosaic
    (``work_dir``: where the frames' features are kept meanwhile, default a temporary folder)."""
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
    needed = sorted({k for p in pairs for k in p})
    with FeatureStore(work_dir) as feats:   # on disk: what the stage holds does not grow with the frames
        for n, k in enumerate(needed):
            progress.update(0.6 * (n + 1) / max(len(needed), 1), f"checking POS against images {n + 1}/{len(needed)}")
            feats[k] = frame_features(load_image, k, opts)
        evidence = []
        for n, (i, j) in enumerate(pairs):
            progress.update(0.6 + 0.3 * (n + 1) / max(len(pairs), 1), "relative motion from the images")
            evidence.append(pair_evidence(feats[i], feats[j], poses[i], poses[j], cam, ground, st, i, j))
    decided = [e for e in evidence if e.q is not None]
    verified = {k for e in decided for k in (e.i, e.j)}
    repairs += _repair_yaw(survey, evidence, pairs, load_image, ground, st)
    # With the attitude unknown (assumed nadir), a tilted camera changes the scale between frames
    # just as an altitude error would: the two cannot be told apart, so the altitude is left alone.
    if not any(x.std_att > 3.0 for x in survey.exposures):
        repairs += _repair_altitude(survey, decided, st)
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


def _times(xs: list[Exposure]) -> np.ndarray:
    """Seconds from the first of ``xs`` when every one has a time, else their order (0, 1, ...):
    never frame numbers among seconds."""
    if xs and all(x.time for x in xs):
        return np.array([(x.time - xs[0].time).total_seconds() for x in xs])
    return np.arange(len(xs), dtype=float)


JUMP_WINDOW = 3       # strip neighbours on either side a frame's position is predicted from


def _line_at(t: np.ndarray, p: np.ndarray, t0: float) -> np.ndarray:
    """The least-squares line through positions ``p`` at times ``t``, at time ``t0``."""
    A = np.column_stack([np.ones(len(t)), t - t0])
    return np.linalg.lstsq(A, p, rcond=None)[0][0]


def _consensus_prediction(k: int, nb: list[int], t: np.ndarray, pos: np.ndarray, tol: float) -> np.ndarray:
    """Frame ``k``'s position predicted from the neighbours ``nb`` that agree with each other.

    Each line through two neighbours is scored by the median distance to it over the window,
    frame ``k`` included (a few neighbours, as at a short strip's end, cannot tell alone which
    of them is off: the frame itself is one more witness). The neighbours within ``tol`` of the
    best line are fitted by least squares; frame ``k`` never is, so a jumped frame is judged
    against the others, and a right frame is not judged against a jumped neighbour.
    """
    win = [k, *nb]
    h = len(win) // 2
    best: tuple[float, float] | None = None
    line = np.zeros((len(win), 2))
    for a, b in combinations(nb, 2):
        if t[b] == t[a]:
            continue
        fit = pos[a] + np.outer(t[win] - t[a], (pos[b] - pos[a]) / (t[b] - t[a]))
        r = np.hypot(*(pos[win] - fit).T)
        score = (float(np.sort(r)[h]), float(r.sum()))
        if best is None or score < best:
            best, line = score, fit
    if best is None:
        return _line_at(t[nb], pos[nb], t[k])
    agree = [j for n, j in enumerate(nb, 1) if np.hypot(*(pos[j] - line[n])) <= tol]
    return _line_at(t[agree], pos[agree], t[k])


def _repair_jumps(survey: Survey, st: RobustSettings) -> list[Repair]:
    """Positions far from the line through their strip neighbours (in time when every frame of
    the strip has one, else in frame order) are replaced, worst first. Each frame is judged
    against the neighbours on both sides (one side at a strip's end) that agree with each other,
    so that a jump does not make its neighbours look wrong."""
    xs = survey.exposures
    pos = survey.grid_positions()[:, :2]
    t = np.zeros(len(xs))
    strips: dict[int, list[int]] = {}
    for k, x in enumerate(xs):
        strips.setdefault(x.strip, []).append(k)
    place = {}
    for members in strips.values():
        t[members] = _times([xs[k] for k in members])
        place.update({k: (members, n) for n, k in enumerate(members)})
    flagged: set[int] = set()
    out = []

    def neighbours(k: int) -> list[int]:
        """The nearest frames of the strip that are not jumps themselves: as many on either side,
        more on one side where the other ends (one-sided at a strip's end)."""
        members, n = place[k]
        before = [j for j in members[:n] if j not in flagged][::-1]
        after = [j for j in members[n + 1:] if j not in flagged]
        n_before = max(JUMP_WINDOW, 2 * JUMP_WINDOW - len(after))
        n_after = max(JUMP_WINDOW, 2 * JUMP_WINDOW - len(before))
        return sorted(before[:n_before] + after[:n_after])

    def predict(k: int, tol: float | None) -> np.ndarray | None:
        """From all the neighbours (``tol`` None), or from those that agree (within ``tol``)."""
        nb = neighbours(k)
        if len(nb) < 2:
            return None
        return _line_at(t[nb], pos[nb], t[k]) if tol is None else _consensus_prediction(k, nb, t, pos, tol)

    def residuals(tol: float | None) -> tuple[dict[int, np.ndarray], dict[int, float]]:
        preds = {k: predict(k, tol) for k in range(len(xs)) if k not in flagged}
        preds = {k: p for k, p in preds.items() if p is not None}
        return preds, {k: float(np.hypot(*(pos[k] - p))) for k, p in preds.items()}

    thr = st.jump_min_m
    for _ in range(len(xs)):
        _, plain = residuals(None)       # the flight's own scatter: the median frame's
        if not plain:
            break
        thr = max(st.jump_min_m, 6 * float(np.median(list(plain.values()))))
        preds, resid = residuals(thr / 2)
        k = max(resid, key=resid.get)
        if resid[k] <= thr:
            break
        flagged.add(k)
        lat, lon = survey.crs.to_geographic(*preds[k])
        out.append(Repair(xs[k].name, f"position jump of {resid[k]:.1f} m against its strip neighbours",
                          f"position interpolated from the neighbours, de-weighted (σ {st.jump_std_m:g} m)"))
        xs[k].lat, xs[k].lon, xs[k].std_h = float(lat), float(lon), st.jump_std_m
        pos[k] = preds[k]
    for k in range(1, len(xs)):
        later = xs[k].time and xs[k - 1].time and (xs[k].time - xs[k - 1].time).total_seconds() > 1.0
        if k not in flagged and later and np.hypot(*(pos[k] - pos[k - 1])) < 0.05:
            p = predict(k, thr / 2)
            if p is not None:
                lat, lon = survey.crs.to_geographic(*p)
                xs[k].lat, xs[k].lon, xs[k].std_h = float(lat), float(lon), st.jump_std_m
                out.append(Repair(xs[k].name, "position duplicated from the previous frame",
                                  "position interpolated from the neighbours, de-weighted"))
    return out


def _yaw_offsets(n: int, decided: list[PairEvidence]) -> dict[int, float]:
    """Frame-level yaw offsets in multiples of 90° from the decided pairs (graph walk). Each
    decided pair also says how its first frame is turned (the side its overlap lies on): in each
    connected block the reference the most pairs agree on is taken as right, the majority of
    frames where the pairs are split evenly."""
    adj: dict[int, list[tuple[int, float]]] = {k: [] for k in range(n)}
    for e in decided:
        adj[e.i].append((e.j, e.q))
        adj[e.j].append((e.i, -e.q))
    corr: dict[int, float] = {}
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
        members = set(comp)
        votes = [_wrap(corr[e.i] - e.turn) for e in decided if e.i in members]
        vals, counts = np.unique(np.round(votes), return_counts=True)
        if len(counts) == 0 or (len(counts) > 1 and np.sort(counts)[-2] == counts.max()):
            vals, counts = np.unique(np.round([corr[k] for k in comp]), return_counts=True)
        ref = vals[int(np.argmax(counts))]
        for k in comp:
            corr[k] = _wrap(corr[k] - ref)
    return corr


def _second_features(image: np.ndarray, st: RobustSettings):
    """A second, independent set of keypoints to verify a turn that the first set proposed:
    SIFT at a coarser scale (0.6x), whose keypoints are mostly other blobs than the first set's."""
    return detect_features(image, MatchOptions(max_dim=int(0.6 * st.max_dim), n_features=3000))


def _repair_yaw(survey: Survey, evidence: list[PairEvidence], pairs, load_image, ground: Ground,
                st: RobustSettings) -> list[Repair]:
    """Turn frames by the offsets the decided pairs give, each only when a second detector
    confirms it against its neighbours; otherwise the frame is reported as suspect."""
    n = len(survey.exposures)
    corr = _yaw_offsets(n, [e for e in evidence if e.q is not None])
    proposed = {k: c for k, c in corr.items() if abs(c) >= st.flip_min}
    out = []
    vouched = {k for e in evidence if e.consistent for k in (e.i, e.j)}
    suspects = {k for e in evidence if e.q is None and max(e.counts, key=e.counts.get) != 0
                and max(e.counts.values()) >= 2 * st.min_inliers for k in (e.i, e.j)} - vouched
    if proposed:
        cam, poses = survey.camera, survey.poses()
        turned = [Pose(p.C, _turn(p.R, proposed.get(k, 0.0))) for k, p in enumerate(poses)]
        feats: dict[int, object] = {}
        checked: dict[tuple[int, int], tuple[PairEvidence, PairEvidence]] = {}

        def f(k):
            if k not in feats:
                feats[k] = _second_features(load_image(k), st)
            return feats[k]

        def before_after(i: int, j: int) -> tuple[PairEvidence, PairEvidence]:
            """The pair under the recorded and the turned poses, by the second detector (the
            same for both frames of the pair: tested once)."""
            if (i, j) not in checked:
                checked[(i, j)] = (pair_evidence(f(i), f(j), poses[i], poses[j], cam, ground, st, i, j),
                                   pair_evidence(f(i), f(j), turned[i], turned[j], cam, ground, st, i, j))
            return checked[(i, j)]

        for k, c in sorted(proposed.items()):
            support = oppose = 0
            for i, j in pairs:
                if k not in (i, j):
                    continue
                before, after = before_after(i, j)
                support += after.consistent and not before.consistent
                oppose += before.consistent
            x = survey.exposures[k]
            if support >= 1 and oppose == 0:
                x.yaw = _wrap(x.yaw + c)
                x.std_att = max(x.std_att, 2.0)
                out.append(Repair(x.name, f"yaw inconsistent with the image content by {c:+.0f}°",
                                  f"yaw corrected by {c:+.0f}° from the image evidence "
                                  f"(confirmed against {support} neighbour(s))"))
            else:
                suspects.add(k)
    for k in sorted(suspects - {k for k in proposed if any(r.image == survey.exposures[k].name for r in out)}):
        x = survey.exposures[k]
        out.append(Repair(x.name, "image matches hint at a yaw error but are weak or ambiguous "
                          "(repetitive or uniform texture)", "left as recorded (suspect)", "suspect"))
    return out


def _drift(survey: Survey, decided: list[PairEvidence]) -> tuple[np.ndarray, float, float] | None:
    """Linear altitude drift in time fitted to the heights that the measured scale between
    frames gives (log(h_true/h_rec) by least squares, anchored on the first frame, where the
    barometric altitude is best): the drift per frame, its span and the scatter about it."""
    n = len(survey.exposures)
    rows, rhs, w = [], [], []
    for e in decided:
        r = np.zeros(n)
        r[e.i], r[e.j] = 1.0, -1.0   # scale a->b = h_a/h_b, so log ratio = c_i - c_j
        rows.append(r)
        rhs.append(e.dlog)
        w.append(np.sqrt(e.inliers))
    if len(rows) < 2:
        return None
    anchor = np.zeros(n)
    anchor[0] = 10.0
    A = np.vstack([np.array(rows) * np.array(w)[:, None], anchor])
    b = np.concatenate([np.array(rhs) * np.array(w), [0.0]])
    c = np.linalg.lstsq(A, b, rcond=None)[0]
    heights = np.array([x.alt - survey.ground_z for x in survey.exposures])
    t = _times(survey.exposures)
    dh = heights * (np.exp(c) - 1.0)
    T = np.column_stack([np.ones(n), t])
    fit = T @ np.linalg.lstsq(T, dh, rcond=None)[0]
    return fit - fit[0], float(fit[-1] - fit[0]), float(np.std(dh - fit)) + 1e-6


def _repair_altitude(survey: Survey, decided: list[PairEvidence], st: RobustSettings) -> list[Repair]:
    """Repair a barometric/GNSS altitude drift (smooth in time) that is large, clearly above the
    scatter of the per-frame scale heights, and found alike by two disjoint halves of the pairs
    (the repair must not rest on a few matches)."""
    n = len(survey.exposures)
    whole = _drift(survey, decided)
    if whole is None:
        return []
    delta, span, scatter = whole
    if abs(span) < st.alt_min_m or abs(span) < 4 * scatter / np.sqrt(max(n / 4, 1)):
        return []
    halves = [_drift(survey, decided[k::2]) for k in (0, 1)]
    if any(h is None or h[1] * span <= 0 or abs(h[1]) < 0.5 * abs(span) for h in halves):
        x = survey.exposures[-1]
        return [Repair(x.name, f"the image scale hints at an altitude drift of {span:+.1f} m over the "
                       "flight, but the pairs do not agree on it", "left as recorded (suspect)", "suspect")]
    out = []
    for k, x in enumerate(survey.exposures):
        if abs(delta[k]) >= 1.0:
            x.alt = float(x.alt + delta[k])
            if x.rel_alt is not None:
                x.rel_alt = float(x.rel_alt + delta[k])
            out.append(Repair(x.name, f"altitude drift: {delta[k]:+.1f} m against the image scale "
                              f"({abs(span):.1f} m over the flight)",
                              "altitude corrected by the drift fitted to the measured scale between frames"))
    return out
