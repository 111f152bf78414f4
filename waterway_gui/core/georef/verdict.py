"""The plain verdict on a map: fit for measurement, usable with visible seams, or not usable.

It rests on the check points, which the solver never saw (``check.CheckReport``), and on the
refinement's own sanity (a block pulled onto its ground plane has no seam left to see and must not
pass). Thresholds are in camera pixels (the DOM's cells at the default GSD) and are given in
metres on the ground for the survey's GSD beside them.
"""

from __future__ import annotations

from .check import CheckReport

FIT_MEDIAN_PX = 1.0      # fit for measurement: check median at most this ...
FIT_P95_PX = 3.0         # ... and p95 at most this
SEAMS_MEDIAN_PX = 4.0    # usable with visible seams: median at most this; beyond: not usable
MIN_HEIGHT_RATIO = 0.7   # the refinement kept the cameras at least this share of their height
MAX_DOUBTFUL_SHARE = 0.1  # frames the check points contradict or cannot verify: beyond this
# share of the frames the map is not usable, below it at best usable with visible seams (a
# frame whose recorded yaw is 180° off and was not repaired ties to no neighbour: its check
# figure is empty while the rest of the block measures 0.3 px)

FIT, SEAMS, NOT_USABLE, UNVERIFIED = "fit", "visible seams", "not usable", "unverified"
TEXT = {FIT: "fit for measurement", SEAMS: "usable with visible seams", NOT_USABLE: "not usable",
        UNVERIFIED: "unverified (no check point)"}


def map_verdict(check: CheckReport, error_model: dict | None = None) -> dict:
    """Verdict, the figure it rests on and the frames to blame (worst first), as run.json holds
    it and the CLI, the report and the GUI show it."""
    gsd = check.gsd
    med, p95 = check.median_px, check.p95_px
    frames = list(check.flagged) + [f for f in check.unverified if f not in check.flagged]
    doubtful = len(frames) / max(len(check.frames), 1)
    heights = (error_model or {}).get("height_ratio", 1.0)
    if heights < MIN_HEIGHT_RATIO:
        verdict = NOT_USABLE
        reason = (f"the refinement moved the cameras to {100 * heights:.0f} % of their height above "
                  "the ground: a degenerate fit, whatever the seams say")
    elif med is None or check.count == 0:
        verdict, reason = UNVERIFIED, "no check point: the seams between frames could not be measured"
    else:
        if med <= FIT_MEDIAN_PX and (p95 or 0.0) <= FIT_P95_PX and not frames:
            verdict = FIT
        elif med <= SEAMS_MEDIAN_PX and doubtful <= MAX_DOUBTFUL_SHARE:
            verdict = SEAMS
        else:
            verdict = NOT_USABLE
        reason = (f"check points median {med:.2f} px ({med * gsd:.2f} m), p95 {p95:.2f} px "
                  f"({p95 * gsd:.2f} m) over {check.count} points")
        if frames:
            reason += (f"; {len(frames)} of {len(check.frames)} frames contradicted by or without "
                       "check points")
        worst = sorted((f for f in check.frames if f.median_px is not None and f.median_px > FIT_P95_PX
                        and f.image not in frames), key=lambda f: -f.median_px)
        frames += [f.image for f in worst]
    return {"verdict": verdict, "text": TEXT[verdict], "reason": reason, "frames": frames,
            "gsd_m": gsd, "thresholds_px": {"fit_median": FIT_MEDIAN_PX, "fit_p95": FIT_P95_PX,
                                            "seams_median": SEAMS_MEDIAN_PX}}


def verdict_line(epoch: str, v: dict) -> str | None:
    """The ``warning:``-worthy line of a verdict that is not "fit" (None when it is)."""
    if not v or v.get("verdict") == FIT:
        return None
    blame = f"; frames to blame: {', '.join(v['frames'][:12])}" if v.get("frames") else ""
    return f"{epoch + ': ' if epoch else ''}map {v['text']}: {v['reason']}{blame}"
