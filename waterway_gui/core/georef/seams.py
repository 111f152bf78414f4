"""Seam error: how far apart two frames put the same ground feature, in DOM pixels."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np

from ..survey.camera import Camera
from ..survey.ground import Ground
from ..survey.pose import Pose
from .matching import TiePair


@dataclass
class PairSeam:
    """Seam statistics of one overlapping pair (None when it had too few matches)."""

    i: int
    j: int
    kind: str
    count: int
    median_px: float | None
    p95_px: float | None


@dataclass
class SeamReport:
    """Seam error per pair and pooled over all tie points."""

    gsd: float
    pairs: list[PairSeam] = field(default_factory=list)
    median_px: float | None = None
    p95_px: float | None = None
    count: int = 0
    pairs_measured: int = 0
    pairs_too_few: int = 0

    def to_dict(self) -> dict:
        return asdict(self)


def tie_distances(tie: TiePair, poses: list[Pose], camera: Camera, ground: Ground) -> np.ndarray:
    """Ground distance (metres) between the two projections of every tie point."""
    gi = ground.intersect(poses[tie.i], poses[tie.i].rays(camera, tie.uv_i[:, 0], tie.uv_i[:, 1]))
    gj = ground.intersect(poses[tie.j], poses[tie.j].rays(camera, tie.uv_j[:, 0], tie.uv_j[:, 1]))
    return np.hypot(gi[:, 0] - gj[:, 0], gi[:, 1] - gj[:, 1])


def seam_error(ties: list[TiePair], poses: list[Pose], camera: Camera, ground: Ground, gsd: float,
               min_matches: int = 8) -> SeamReport:
    """Seam error in DOM pixels for every pair with at least ``min_matches`` tie points."""
    rep = SeamReport(gsd)
    pooled = []
    for t in ties:
        if t.count < min_matches:
            rep.pairs.append(PairSeam(t.i, t.j, t.kind, t.count, None, None))
            rep.pairs_too_few += 1
            continue
        d = tie_distances(t, poses, camera, ground) / gsd
        d = d[np.isfinite(d)]
        pooled.append(d)
        rep.pairs.append(PairSeam(t.i, t.j, t.kind, t.count, float(np.median(d)),
                                  float(np.percentile(d, 95))))
        rep.pairs_measured += 1
    if pooled:
        allp = np.concatenate(pooled)
        rep.median_px, rep.p95_px, rep.count = float(np.median(allp)), float(np.percentile(allp, 95)), len(allp)
    return rep
