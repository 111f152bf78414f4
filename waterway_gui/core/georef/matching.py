"""Tie points between overlapping frames: SIFT inside the overlap that the POS predicts, ratio
test, mutual consistency and RANSAC. One place for matching: the seam-error measure and the EKF
both use it."""

from __future__ import annotations

import threading
from collections import Counter
from collections.abc import MutableMapping
from concurrent.futures import Executor, ThreadPoolExecutor
from dataclasses import dataclass

import cv2
import numpy as np
from shapely.geometry import Polygon

from ..georef.footprint import footprint
from ..progress import Progress
from ..settings import is_finite, require
from ..survey.camera import Camera
from ..survey.ground import Ground
from ..survey.pose import Pose


@dataclass
class FrameFeatures:
    """Keypoints (full-resolution pixel coordinates) and SIFT descriptors of one frame."""

    uv: np.ndarray
    desc: np.ndarray


@dataclass
class TiePair:
    """Matched observations of the same ground features in frames ``i`` and ``j``."""

    i: int
    j: int
    kind: str              # "forward" (same strip) or "side" (neighbouring strips)
    uv_i: np.ndarray       # (n, 2) pixels in frame i
    uv_j: np.ndarray       # (n, 2) pixels in frame j
    candidates: int = 0    # putative matches before RANSAC

    @property
    def count(self) -> int:
        return len(self.uv_i)


@dataclass
class MatchOptions:
    """Feature matching parameters."""

    max_dim: int = 1400          # frames are downscaled to at most this many pixels wide
    n_features: int = 6000
    ratio: float = 0.8
    ransac_px: float = 3.0       # in downscaled pixels
    margin_m: float = 12.0       # search margin around the predicted overlap (POS error)
    min_overlap_m2: float = 20.0
    min_matches: int = 8
    refine_patch: int = 24       # ground patch (px) for sub-pixel refinement; 0 disables
    refine_min_response: float = 0.2
    area_fallback: bool = True   # area-based ties where SIFT finds too few (narrow overlaps)
    area_template: int = 27      # template length (ground px) along the overlap band, a third across
    area_search: int = 8         # search radius (px) of its coarse level, at half resolution
    area_min_ncc: float = 0.7    # normalised cross-correlation a template must reach
    area_max_patches: int = 400

    def __post_init__(self) -> None:
        for key in ("max_dim", "n_features", "min_matches", "area_template", "area_search", "area_max_patches"):
            require(getattr(self, key) >= 1, key, "a whole number >= 1", getattr(self, key))
        require(0 < self.ratio <= 1, "ratio", "a ratio in (0, 1]", self.ratio)
        for key in ("ransac_px",):
            require(is_finite(getattr(self, key)) and getattr(self, key) > 0, key, "a number > 0", getattr(self, key))
        for key in ("margin_m", "min_overlap_m2"):
            require(is_finite(getattr(self, key)) and getattr(self, key) >= 0, key, "a number >= 0", getattr(self, key))
        require(self.refine_patch >= 0, "refine_patch", "a whole number >= 0 (0: off)", self.refine_patch)
        require(-1 <= self.refine_min_response <= 1, "refine_min_response", "a correlation from -1 to 1",
                self.refine_min_response)
        require(-1 <= self.area_min_ncc <= 1, "area_min_ncc", "a correlation from -1 to 1", self.area_min_ncc)


def detect_features(image: np.ndarray, options: MatchOptions,
                    full_size: tuple[int, int] | None = None) -> FrameFeatures:
    """SIFT on a downscaled grey frame; coordinates returned in full-resolution pixels.
    ``image`` may be a reduced decode of a frame of ``full_size`` (width, height) pixels."""
    grey = cv2.cvtColor(image, cv2.COLOR_RGB2GRAY) if image.ndim == 3 else image
    w, h = full_size or (grey.shape[1], grey.shape[0])
    s = min(1.0, options.max_dim / max(w, h))
    # A reduced decode holds the means of r x r blocks (r = full width / its width, 1 for the
    # full frame): scaled by exactly s r, a feature pixel is where the full frame downscaled by s
    # puts it (a size rounded to whole pixels instead would shift the features by up to half a
    # pixel).
    f = s * round(w / grey.shape[1])
    small = cv2.resize(grey, None, fx=f, fy=f, interpolation=cv2.INTER_AREA) if f < 1 else grey
    sift = cv2.SIFT_create(nfeatures=options.n_features)
    kps, desc = sift.detectAndCompute(small, None)
    if desc is None or not kps:
        return FrameFeatures(np.zeros((0, 2)), np.zeros((0, 128), np.float32))
    uv = (np.array([k.pt for k in kps]) + 0.5) / s - 0.5
    return FrameFeatures(uv, desc)


def _in_polygon(uv: np.ndarray, pose: Pose, camera: Camera, ground: Ground, poly: Polygon) -> np.ndarray:
    """Which pixels of a frame fall, on the ground, inside ``poly``."""
    import shapely

    if len(uv) == 0 or poly.is_empty:
        return np.zeros(len(uv), bool)
    pts = ground.intersect(pose, pose.rays(camera, uv[:, 0], uv[:, 1]))
    ok = np.isfinite(pts).all(axis=1)
    inside = np.zeros(len(uv), bool)
    inside[ok] = shapely.contains_xy(poly, pts[ok, 0], pts[ok, 1])
    return inside


def candidate_pairs(poses: list[Pose], camera: Camera, ground: Ground, strips: list[int],
                    options: MatchOptions) -> list[tuple[int, int, str, Polygon]]:
    """Pairs of frames whose footprints overlap (with the search margin), and the search area."""
    fps = [footprint(p, camera, ground) for p in poses]
    out = []
    for i in range(len(poses)):
        for j in range(i + 1, len(poses)):
            a, b = fps[i], fps[j]
            if a.is_empty or b.is_empty or not a.buffer(options.margin_m).intersects(b):
                continue
            area = a.buffer(options.margin_m).intersection(b.buffer(options.margin_m))
            if area.area < options.min_overlap_m2:
                continue
            kind = "forward" if strips[i] == strips[j] else "side"
            out.append((i, j, kind, area))
    return out


def frame_features(load_image, k: int, options: MatchOptions) -> FrameFeatures:
    """The features of exposure ``k``: from a reduced grey decode where the loader has one
    (:meth:`~waterway_gui.core.georef.blocks.ImageLoader.grey`), else from its full pixels."""
    grey = getattr(load_image, "grey", None)
    if grey is None:
        return detect_features(load_image(k), options)
    image, size = grey(k, options.max_dim)
    return detect_features(image, options, size)


def match_pair(fi: FrameFeatures, fj: FrameFeatures, pose_i: Pose, pose_j: Pose, camera: Camera,
               ground: Ground, area: Polygon, options: MatchOptions) -> tuple[np.ndarray, np.ndarray, int]:
    """Mutual nearest-neighbour SIFT matches inside ``area`` passing ratio test and RANSAC."""
    si = _in_polygon(fi.uv, pose_i, camera, ground, area)
    sj = _in_polygon(fj.uv, pose_j, camera, ground, area)
    if si.sum() < options.min_matches or sj.sum() < options.min_matches:
        return np.zeros((0, 2)), np.zeros((0, 2)), 0
    ui, di = fi.uv[si], fi.desc[si]
    uj, dj = fj.uv[sj], fj.desc[sj]
    bf = cv2.BFMatcher(cv2.NORM_L2)
    fwd = bf.knnMatch(di, dj, k=2)
    back = {m[0].queryIdx: m[0].trainIdx for m in bf.knnMatch(dj, di, k=1) if m}
    pairs = [(m[0].queryIdx, m[0].trainIdx) for m in fwd
             if len(m) == 2 and m[0].distance < options.ratio * m[1].distance
             and back.get(m[0].trainIdx) == m[0].queryIdx]
    if len(pairs) < options.min_matches:
        return np.zeros((0, 2)), np.zeros((0, 2)), len(pairs)
    a = ui[[p[0] for p in pairs]]
    b = uj[[p[1] for p in pairs]]
    s = min(1.0, options.max_dim / max(camera.width, camera.height))
    # The ground is near-planar at this scale: a homography explains true matches.
    _, inl = cv2.findHomography(a, b, cv2.USAC_MAGSAC, options.ransac_px / s, maxIters=5000,
                                confidence=0.999)
    if inl is None:
        return np.zeros((0, 2)), np.zeros((0, 2)), len(pairs)
    keep = inl.ravel().astype(bool)
    return a[keep], b[keep], len(pairs)


def _patch_axes(angle: float) -> tuple[np.ndarray, np.ndarray]:
    """Ground (E, N) unit vectors of a patch's columns (along ``angle``) and rows (across it)."""
    return np.array([np.cos(angle), np.sin(angle)]), np.array([np.sin(angle), -np.cos(angle)])


def _patch_pixels(pose: Pose, camera: Camera, ground: Ground, centres: np.ndarray, step: float,
                  size: int | tuple[int, int], angle: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Frame pixels (u, v), each (n, rows, cols), of the ground-rectified patches around ground
    points (see :func:`_ground_patches`); -1e4 where a ground point does not project."""
    rows, cols = (size, size) if isinstance(size, int) else size
    ax, bx = _patch_axes(angle)
    oc, orow = np.meshgrid((np.arange(cols) - (cols - 1) / 2) * step, (np.arange(rows) - (rows - 1) / 2) * step)
    e = centres[:, 0, None, None] + oc[None] * ax[0] + orow[None] * bx[0]
    n = centres[:, 1, None, None] + oc[None] * ax[1] + orow[None] * bx[1]
    z = ground.elevation(e.reshape(-1, cols), n.reshape(-1, cols)).reshape(e.shape)
    u, v, _ = pose.project(camera, np.stack([e, n, z], axis=-1))
    return np.nan_to_num(u, nan=-1e4), np.nan_to_num(v, nan=-1e4)


REMAP_MAX_ROWS = 32766


def _ground_patches(image: np.ndarray, pose: Pose, camera: Camera, ground: Ground, centres: np.ndarray,
                    step: float, size: int | tuple[int, int], angle: float = 0.0) -> np.ndarray:
    """Grey ground-rectified patches (n, rows, cols) around ground points; columns run along
    the direction ``angle`` (radians from east, counter-clockwise), rows across it (angle 0:
    north up). Pixels outside the frame are -1."""
    rows, cols = (size, size) if isinstance(size, int) else size
    u, v = _patch_pixels(pose, camera, ground, centres, step, size, angle)
    # Only the part of the frame the patches sample is made grey and float (a 20 MP frame whole
    # took most of the call, six calls a pair): the box of every bilinear tap inside the frame;
    # samples beyond the frame fall beyond the box too and stay -1.
    h, w = image.shape[:2]
    near = (u > -2) & (u < w + 1) & (v > -2) & (v < h + 1)
    if not near.any():
        return np.full((len(centres), rows, cols), -1.0, np.float32)
    c0, c1 = max(int(np.floor(u[near].min())) - 1, 0), min(int(np.ceil(u[near].max())) + 2, w)
    r0, r1 = max(int(np.floor(v[near].min())) - 1, 0), min(int(np.ceil(v[near].max())) + 2, h)
    crop = image[r0:r1, c0:c1]
    grey = cv2.cvtColor(crop, cv2.COLOR_RGB2GRAY) if crop.ndim == 3 else crop
    src = grey.astype(np.float32)
    mu, mv = (u - c0).reshape(-1, cols).astype(np.float32), (v - r0).reshape(-1, cols).astype(np.float32)
    # OpenCV's remap takes fewer than 32767 rows: the patches stacked in chunks of whole patches.
    chunk = (REMAP_MAX_ROWS // rows) * rows
    out = np.concatenate([cv2.remap(src, mu[k:k + chunk], mv[k:k + chunk], cv2.INTER_LINEAR,
                                    borderMode=cv2.BORDER_CONSTANT, borderValue=-1.0)
                          for k in range(0, len(mu), chunk)])
    return out.reshape(-1, rows, cols)


def _ground_step(pose: Pose, camera: Camera, ground: Ground) -> float:
    """Ground distance (m) of one pixel at the principal point: the frame's native GSD."""
    xy = ground.intersect(pose, pose.rays(camera, np.array([camera.cx, camera.cx + 1]), np.array([camera.cy] * 2)))
    return float(np.hypot(*np.diff(xy, axis=0)[0, :2]))


def refine_ties(img_i: np.ndarray, img_j: np.ndarray, pose_i: Pose, pose_j: Pose, camera: Camera,
                ground: Ground, uv_i: np.ndarray, uv_j: np.ndarray, options: MatchOptions) -> tuple[np.ndarray, np.ndarray]:
    """Sub-pixel ties: phase correlation of ground-rectified patches around each SIFT match.

    Frame i's observation is kept; frame j's is moved to where the patch content really lies.
    Ties whose correlation is weak or disagrees with SIFT by more than 3 px are dropped.
    """
    size = options.refine_patch
    if size <= 0 or len(uv_i) == 0:
        return uv_i, uv_j
    gi = ground.intersect(pose_i, pose_i.rays(camera, uv_i[:, 0], uv_i[:, 1]))
    gj = ground.intersect(pose_j, pose_j.rays(camera, uv_j[:, 0], uv_j[:, 1]))
    step = _ground_step(pose_j, camera, ground)
    pa = _ground_patches(img_i, pose_i, camera, ground, gi, step, size)
    pb = _ground_patches(img_j, pose_j, camera, ground, gj, step, size)
    win = cv2.createHanningWindow((size, size), cv2.CV_64F)
    keep = np.zeros(len(uv_i), bool)
    target = gj.copy()
    for k in range(len(uv_i)):
        a, b = pa[k], pb[k]
        if (a < 0).any() or (b < 0).any() or a.std() < 1.0:
            continue
        (dx, dy), resp = cv2.phaseCorrelate((a - a.mean()).astype(np.float64),
                                            (b - b.mean()).astype(np.float64), win)
        if resp < options.refine_min_response or np.hypot(dx, dy) > 3.0:
            continue
        target[k, 0] += dx * step
        target[k, 1] -= dy * step
        keep[k] = True
    u, v, _ = pose_j.project(camera, target[keep])
    return uv_i[keep], np.column_stack([u, v])


def _valid_box(search: np.ndarray) -> tuple[int, int, int, int]:
    """Largest box (r0, r1, c0, c1) of ``search`` free of the -1 fill, shrinking the side with
    the most fill first (the fill is what lies outside the frame: a half-plane or a corner)."""
    bad = search < 0
    r0, r1, c0, c1 = 0, bad.shape[0], 0, bad.shape[1]
    while r1 > r0 and c1 > c0 and bad[r0:r1, c0:c1].any():
        sub = bad[r0:r1, c0:c1]
        sides = (sub[0].sum(), sub[-1].sum(), sub[:, 0].sum(), sub[:, -1].sum())
        k = int(np.argmax(sides))
        r0, r1, c0, c1 = (r0 + (k == 0), r1 - (k == 1), c0 + (k == 2), c1 - (k == 3))
    return r0, r1, c0, c1


def _ncc_peak(template: np.ndarray, search: np.ndarray) -> tuple[float, float, float, float] | None:
    """Sub-pixel (dx, dy) of ``template`` in ``search`` (offsets from the centred position, in
    columns and rows), its normalised cross-correlation and the best score outside the peak's
    5 x 5 neighbourhood; None when the part of ``search`` inside the frame cannot hold the peak."""
    r0, r1, c0, c1 = _valid_box(search)
    th, tw = template.shape
    if r1 - r0 < th + 2 or c1 - c0 < tw + 2:
        return None
    res = cv2.matchTemplate(search[r0:r1, c0:c1], template, cv2.TM_CCOEFF_NORMED)
    _, best, _, (px, py) = cv2.minMaxLoc(res)
    if not (0 < px < res.shape[1] - 1 and 0 < py < res.shape[0] - 1):
        return None            # on the border: the true peak may lie outside the search
    others = res.copy()
    others[max(py - 2, 0):py + 3, max(px - 2, 0):px + 3] = -1.0
    second = float(others.max())

    def vertex(a: float, b: float, c: float) -> float:
        d = a - 2 * b + c
        return 0.0 if d >= 0 else 0.5 * (a - c) / d

    fx, fy = vertex(*res[py, px - 1:px + 2]), vertex(*res[py - 1:py + 2, px])
    return (px + fx + c0 - (search.shape[1] - tw) / 2, py + fy + r0 - (search.shape[0] - th) / 2,
            float(best), second)


def _template_shifts(templates: np.ndarray, searches: np.ndarray, min_ncc: float, unique: bool = False,
                     limit: float = np.inf) -> np.ndarray:
    """Shift (columns, rows) of each template in its search window, NaN where the template is
    partly outside its frame or flat, the correlation is weak, the shift reaches ``limit``, or
    (``unique``) a second peak comes within 0.1 of the best."""
    out = np.full((len(templates), 2), np.nan)
    for k, (a, b) in enumerate(zip(templates, searches)):
        if (a < 0).any() or a.std() < 2.0:
            continue
        peak = _ncc_peak(a, b)
        if (peak is None or peak[2] < min_ncc or (unique and peak[3] >= peak[2] - 0.1)
                or max(abs(peak[0]), abs(peak[1])) >= limit):
            continue
        out[k] = peak[:2]
    return out


def _band_axes(overlap: Polygon) -> float:
    """Direction (radians from east) of the long side of an overlap's minimum rectangle."""
    xy = np.asarray(overlap.minimum_rotated_rectangle.exterior.coords)[:3]
    d1, d2 = xy[1] - xy[0], xy[2] - xy[1]
    d = d1 if np.hypot(*d1) >= np.hypot(*d2) else d2
    return float(np.arctan2(d[1], d[0]))


def area_ties(img_i: np.ndarray, img_j: np.ndarray, pose_i: Pose, pose_j: Pose, camera: Camera,
              ground: Ground, options: MatchOptions) -> tuple[np.ndarray, np.ndarray]:
    """Ties by normalised cross-correlation of ground-rectified templates over the overlap.

    At 10 % overlap on small or weakly textured frames SIFT can leave a pair with a handful of
    matches, and a frame whose only land neighbour is such a pair keeps its raw POS error. Area
    matching uses every textured part of the overlap band (not corner overlaps shorter than four
    templates): templates three times longer along the band than across it (the band can be a
    few dozen pixels wide), a coarse search at half resolution (+-2 * ``area_search`` px), a fine
    one around it; templates that are flat, ambiguous at the coarse level (a second peak nearly as
    good: repeated rows, roofs) or weakly correlated are dropped, and the survivors must agree on
    one similarity transform (RANSAC).
    """
    import shapely

    empty = np.zeros((0, 2)), np.zeros((0, 2))
    t = options.area_template
    tsize, csize = (t // 3 | 1, t), (max(t // 6, 2) | 1, t // 2 | 1)
    step = _ground_step(pose_i, camera, ground)
    overlap = footprint(pose_i, camera, ground).intersection(footprint(pose_j, camera, ground))
    if overlap.is_empty or overlap.area < tsize[0] * tsize[1] * step ** 2 * options.min_matches:
        return empty
    angle = _band_axes(overlap)
    ax, bx = _patch_axes(angle)
    rel = np.asarray(overlap.exterior.coords) - np.asarray(overlap.centroid.coords[0])
    along, across = rel @ ax, rel @ bx
    if along.max() - along.min() < 4 * t * step:
        # A corner overlap: a few templates in one spot pin only that corner, where a ground
        # model a metre off errs most (10 % overlap bench: footprints 0.18 -> 0.20 px with them).
        return empty
    sa, sb = 0.75 * tsize[1] * step, 0.75 * tsize[0] * step
    grow = float(np.sqrt(overlap.area / (sa * sb) / options.area_max_patches))
    sa, sb = sa * max(grow, 1.0), sb * max(grow, 1.0)
    ga, gb = np.meshgrid(np.arange(along.min() + sa / 2, along.max(), sa),
                         np.arange(across.min() + sb / 2, across.max(), sb))
    pts = np.asarray(overlap.centroid.coords[0]) + ga.ravel()[:, None] * ax + gb.ravel()[:, None] * bx
    centres = pts[shapely.contains_xy(overlap, pts[:, 0], pts[:, 1])]
    if len(centres) < options.min_matches:
        return empty

    def to_ground(shift: np.ndarray, scale: float) -> np.ndarray:
        return (shift[:, :1] * ax + shift[:, 1:] * bx) * scale

    r = options.area_search
    coarse_i = _ground_patches(img_i, pose_i, camera, ground, centres, 2 * step, csize, angle)
    coarse_j = _ground_patches(img_j, pose_j, camera, ground, centres, 2 * step,
                               (csize[0] + 2 * r, csize[1] + 2 * r), angle)
    shift = _template_shifts(coarse_i, coarse_j, options.area_min_ncc, unique=True)
    ok = np.isfinite(shift[:, 0])
    if ok.sum() < options.min_matches:
        return empty
    target = centres[ok] + to_ground(shift[ok], 2 * step)
    fr = 3
    fine_i = _ground_patches(img_i, pose_i, camera, ground, centres[ok], step, tsize, angle)
    fine_j = _ground_patches(img_j, pose_j, camera, ground, target, step,
                             (tsize[0] + 2 * fr, tsize[1] + 2 * fr), angle)
    fine = _template_shifts(fine_i, fine_j, options.area_min_ncc, limit=fr)
    good = np.isfinite(fine[:, 0])
    if good.sum() < options.min_matches:
        return empty
    src, dst = centres[ok][good], target[good] + to_ground(fine[good], step)
    ui, vi, _ = pose_i.project(camera, np.column_stack([src, ground.elevation(src[:, 0], src[:, 1])]))
    uj, vj, _ = pose_j.project(camera, np.column_stack([dst, ground.elevation(dst[:, 0], dst[:, 1])]))
    a, b = np.column_stack([ui, vi]), np.column_stack([uj, vj])
    _, inl = cv2.estimateAffinePartial2D(a, b, method=cv2.RANSAC, ransacReprojThreshold=1.5,
                                         maxIters=2000, confidence=0.999)
    if inl is None or inl.sum() < options.min_matches:
        return empty
    keep = inl.ravel().astype(bool)
    return a[keep], b[keep]


def match_survey(load_image, poses: list[Pose], camera: Camera, ground: Ground, strips: list[int],
                 options: MatchOptions | None = None, progress: Progress | None = None,
                 executor: Executor | None = None,
                 skip: set[tuple[int, int]] | None = None,
                 features: MutableMapping[tuple[int, int, int], FrameFeatures] | None = None) -> list[TiePair]:
    """Tie points for every overlapping pair of a survey (features once per frame), leaving
    out the pairs in ``skip``. ``features``: frame features kept between passes over the same
    images (keyed by frame and the options they depend on; a :class:`~.streaming.FeatureStore`
    keeps them on disk), read and filled here; a frame's features do not depend on the poses, so
    a second pass finds the same ones. Without it they are kept in a store of this call's own.
    The pairs are matched in an order that needs few frames at once (:func:`~.streaming.pair_order`); a
    frame is let go by the loader (its ``release``, where it has one) once its last pair is
    matched, so what the pass holds does not grow with the number of frames. The ties are
    returned in the pairs' own order."""
    from .streaming import FeatureStore, pair_order

    opts = options or MatchOptions()
    progress = progress or Progress()
    pairs = [p for p in candidate_pairs(poses, camera, ground, strips, opts) if (p[0], p[1]) not in (skip or ())]
    needed = sorted({k for p in pairs for k in p[:2]})
    own = executor is None
    pool = executor or ThreadPoolExecutor(max_workers=2)
    known = features if features is not None else FeatureStore()
    key = lambda k: (k, opts.max_dim, opts.n_features)  # noqa: E731
    todo = [k for k in needed if key(k) not in known]
    uses = Counter(k for p in pairs for k in p[:2])
    release = getattr(load_image, "release", None)
    lock = threading.Lock()

    def done_with(*frames: int) -> None:
        with lock:
            for k in frames:
                uses[k] -= 1
                if uses[k] == 0 and release is not None:
                    release(k)

    def job(p):
        i, j, kind, area = p
        try:
            a, b, cand = match_pair(known[key(i)], known[key(j)], poses[i], poses[j], camera, ground, area, opts)
            if len(a) >= opts.min_matches:
                a, b = refine_ties(load_image(i), load_image(j), poses[i], poses[j], camera, ground,
                                   a, b, opts)
            if len(a) < opts.min_matches and opts.area_fallback:
                a, b = area_ties(load_image(i), load_image(j), poses[i], poses[j], camera, ground, opts)
        finally:
            done_with(i, j)
        return TiePair(i, j, kind, a, b, cand)

    try:
        for n, (k, f) in enumerate(zip(todo, pool.map(lambda k: frame_features(load_image, k, opts), todo))):
            known[key(k)] = f
            progress.update(0.6 * (n + 1) / max(len(todo), 1), f"features {n + 1}/{len(todo)}")
        order = pair_order(pairs, len(poses))
        out: list[TiePair | None] = [None] * len(pairs)
        for n, (m, tp) in enumerate(zip(order, pool.map(job, [pairs[m] for m in order]))):
            out[m] = tp
            progress.update(0.6 + 0.4 * (n + 1) / max(len(pairs), 1), f"pairs {n + 1}/{len(pairs)}")
    finally:
        if own:
            pool.shutdown(wait=True)
        if features is None:
            known.close()
    return [tp for tp in out if tp is not None]


def save_ties(path, ties: list[TiePair]) -> None:
    """Store tie points as a plain .npz (no pickle) so a later step can reuse them."""
    from ..atomic import atomic_path

    rows = [np.column_stack([np.full(t.count, t.i), np.full(t.count, t.j),
                             np.full(t.count, 1 if t.kind == "side" else 0), t.uv_i, t.uv_j])
            for t in ties if t.count]
    arr = np.vstack(rows) if rows else np.zeros((0, 7))
    meta = np.array([[t.i, t.j, 1 if t.kind == "side" else 0, t.candidates] for t in ties]).reshape(-1, 4)
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as fh:
            np.savez_compressed(fh, ties=arr, pairs=meta)


def load_ties(path) -> list[TiePair]:
    """Read tie points written by :func:`save_ties`."""
    with np.load(path, allow_pickle=False) as z:
        arr, meta = z["ties"], z["pairs"]
    out = []
    for i, j, side, cand in meta.astype(int):
        sel = (arr[:, 0] == i) & (arr[:, 1] == j)
        out.append(TiePair(int(i), int(j), "side" if side else "forward", arr[sel, 3:5], arr[sel, 5:7], int(cand)))
    return out
