"""An independent quality figure for a refined block: seam error on check points.

The seam error on the refinement's own tie points cannot show a wrong solution that the ties
agree with (a frame turned by a false repair loses its ties, the rest fit). Here a fixed share
of every pair's tie points is held out of the refinement, a fresh matching pass under the
refined poses adds the overlapping pairs that gave no usable tie, and the check seam error is
measured on those points only, per pair and per frame. Frames that disagree with their
neighbours, or that no check point ties to a neighbour they overlap, are named.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np

from ..survey.camera import Camera
from ..survey.ground import Ground
from ..survey.pose import Pose
from .matching import TiePair
from .seams import tie_distances

HOLDOUT_SHARE = 0.2       # share of each pair's ties held out of the refinement
MIN_CHECK_POINTS = 2      # a pair with fewer check points is not measured
BAD_PAIR_PX = 1.5         # a pair whose median check error exceeds this (and 4x the block's) is bad


@dataclass
class PairCheck:
    """Check seam error of one overlapping pair (None when it has no check point)."""

    i: int
    j: int
    kind: str
    count: int
    median_px: float | None
    max_px: float | None
    bad: bool = False


@dataclass
class FrameCheck:
    """What the check points say about one frame."""

    image: str
    pairs: int
    pairs_measured: int
    bad_pairs: int
    median_px: float | None
    status: str          # "ok", "disagrees" (named as the cause of bad pairs), "unverified"


@dataclass
class CheckReport:
    """Check seam error pooled, per pair and per frame, and the frames it flags."""

    gsd: float
    median_px: float | None = None
    p95_px: float | None = None
    count: int = 0
    pairs_measured: int = 0
    pairs_unmatched: int = 0
    pairs: list[PairCheck] = field(default_factory=list)
    frames: list[FrameCheck] = field(default_factory=list)

    @property
    def flagged(self) -> list[str]:
        """Frames whose geometry the check points contradict."""
        return [f.image for f in self.frames if f.status == "disagrees"]

    @property
    def unverified(self) -> list[str]:
        """Frames that overlap neighbours but share no check point with any of them."""
        return [f.image for f in self.frames if f.status == "unverified"]

    def summary(self) -> dict:
        """The pooled figures and the named frames (what run.json and the report show)."""
        return {"median_px": self.median_px, "p95_px": self.p95_px, "count": self.count,
                "pairs": self.pairs_measured, "pairs_unmatched": self.pairs_unmatched,
                "flagged": self.flagged, "unverified": self.unverified}

    def to_dict(self) -> dict:
        return {**self.summary(), "gsd": self.gsd, "pairs_detail": [asdict(p) for p in self.pairs],
                "frames": [asdict(f) for f in self.frames]}


def check_line(epoch: str, summary: dict) -> str:
    """One line for the check figure and the frames it names (CLI output and the GUI log)."""
    def fmt(v):
        return "n/a" if v is None else f"{v:.2f}"

    line = (f"{epoch + ': ' if epoch else ''}check points (never used by the solver): median "
            f"{fmt(summary.get('median_px'))} px, p95 {fmt(summary.get('p95_px'))} px over "
            f"{summary.get('count', 0)} points in {summary.get('pairs', 0)} pairs")
    if summary.get("flagged"):
        line += f"; frames that disagree with their neighbours: {', '.join(summary['flagged'])}"
    if summary.get("unverified"):
        line += f"; frames no check point ties to a neighbour: {', '.join(summary['unverified'])}"
    return line


def split_ties(ties: list[TiePair], share: float = HOLDOUT_SHARE,
               seed: int = 0) -> tuple[list[TiePair], list[TiePair]]:
    """Split every pair's ties into those the refinement may use and held-out check points.

    Deterministic for a given seed; a pair with fewer than 8 ties keeps them all for fitting
    (its check comes from the fresh matching pass, if any)."""
    rng = np.random.default_rng(seed)
    fit, check = [], []
    for t in ties:
        n = t.count
        k = max(MIN_CHECK_POINTS, int(round(share * n))) if n >= 8 else 0
        # SIFT keeps a keypoint once per dominant orientation: ties at the same spot go to the
        # same side, or the solver would see its own check points.
        _, group = np.unique(np.round(t.uv_i, 1), axis=0, return_inverse=True)
        group = group.ravel()
        order = rng.permutation(group.max() + 1) if n else np.zeros(0, int)
        hold = np.zeros(n, bool)
        for g in order:
            if hold.sum() >= k:
                break
            hold |= group == g
        fit.append(TiePair(t.i, t.j, t.kind, t.uv_i[~hold], t.uv_j[~hold], t.candidates))
        check.append(TiePair(t.i, t.j, t.kind, t.uv_i[hold], t.uv_j[hold], 0))
    return fit, check


def merge_check_ties(held_out: list[TiePair], fresh: list[TiePair]) -> list[TiePair]:
    """Held-out points plus freshly matched pairs (a fresh pair replaces an empty held-out one)."""
    by_pair = {(t.i, t.j): t for t in held_out}
    for t in fresh:
        old = by_pair.get((t.i, t.j))
        if old is None or old.count < MIN_CHECK_POINTS <= t.count:
            by_pair[(t.i, t.j)] = t
    return [by_pair[k] for k in sorted(by_pair)]


def check_block(check_ties: list[TiePair], poses: list[Pose], camera: Camera, ground: Ground, gsd: float,
                names: list[str], expected: list[tuple[int, int]] | None = None) -> CheckReport:
    """Check seam error of ``poses`` on check points, and the frames it names.

    ``expected`` are the pairs that overlap under ``poses``; an expected pair without check
    points counts against its frames' verification. A bad pair is blamed on the frame that has
    the most bad pairs (and no good one to vouch for it), repeatedly, so that one wrong frame
    does not make its neighbours look wrong.
    """
    rep = CheckReport(gsd)
    pooled = []
    measured: dict[tuple[int, int], PairCheck] = {}
    for t in check_ties:
        if t.count < MIN_CHECK_POINTS:
            continue
        d = tie_distances(t, poses, camera, ground) / gsd
        d = np.where(np.isfinite(d), d, 1e6)
        pooled.append(np.minimum(d, 1e6))
        measured[(t.i, t.j)] = PairCheck(t.i, t.j, t.kind, len(d), float(np.median(d)), float(d.max()))
    pairs = set(measured) | set(expected or [])
    if pooled:
        allp = np.concatenate(pooled)
        rep.median_px, rep.p95_px, rep.count = float(np.median(allp)), float(np.percentile(allp, 95)), len(allp)
        block_median = float(np.median([p.median_px for p in measured.values()]))
        for p in measured.values():
            p.bad = p.median_px > max(BAD_PAIR_PX, 4.0 * block_median)
    rep.pairs_measured = len(measured)
    rep.pairs_unmatched = len(pairs - set(measured))
    rep.pairs = [measured.get(k) or PairCheck(k[0], k[1], "", 0, None, None) for k in sorted(pairs)]
    blamed = _blame([p for p in measured.values() if p.bad], list(measured.values()))
    for k, name in enumerate(names):
        mine = [p for p in rep.pairs if k in (p.i, p.j)]
        meas = [p for p in mine if p.median_px is not None]
        # a frame no check point ties to a neighbour is unverified, also when it overlaps no
        # frame at all under the poses (a frame left turned and shrunk out of its strip's
        # overlap: two of a reversed strip's six were "ok" so, with no evidence)
        status = "disagrees" if k in blamed else ("unverified" if not meas and len(names) > 1 else "ok")
        rep.frames.append(FrameCheck(name, len(mine), len(meas), sum(p.bad for p in meas),
                                     float(np.median([p.median_px for p in meas])) if meas else None, status))
    return rep


def _blame(bad: list[PairCheck], measured: list[PairCheck]) -> set[int]:
    """Frames that explain the bad pairs: most bad pairs first, while a frame has two bad pairs
    or has no good pair to vouch for it."""
    good: dict[int, int] = {}
    for p in measured:
        if not p.bad:
            for k in (p.i, p.j):
                good[k] = good.get(k, 0) + 1
    left, blamed = list(bad), set()
    while left:
        count: dict[int, int] = {}
        for p in left:
            for k in (p.i, p.j):
                count[k] = count.get(k, 0) + 1
        k = max(count, key=lambda f: (count[f], -good.get(f, 0)))
        if count[k] < 2 and good.get(k, 0) > 0:
            break
        blamed.add(k)
        left = [p for p in left if k not in (p.i, p.j)]
    return blamed
