"""The refine action for one epoch, shared by ``waterway-inspect refine``, ``run`` and the GUI:
gross-error check, ties, held-out check points, refinement, seams on the fitted ties and the
independent check figure."""

from __future__ import annotations

from collections.abc import MutableMapping
from dataclasses import dataclass, replace
from pathlib import Path

from ..georef.blocks import image_loader, overlapping_pairs, survey_seams, survey_ties
from ..georef.check import CheckReport, check_block, merge_check_ties, split_ties
from ..georef.footprint import default_gsd, footprint
from ..georef.matching import MatchOptions, TiePair, save_ties
from ..georef.seams import SeamReport
from ..georef.streaming import FeatureStore
from ..georef.verdict import map_verdict
from ..memory import release_heap
from ..progress import Progress
from ..survey.ground import Ground
from ..survey.reader import Survey
from .ekf import EkfSettings
from .robust import Repair, RobustSettings, check_and_repair
from .run import Refinement, refine_survey, write_refined_pos, write_residual_table

EXPECTED_OVERLAP = 0.03   # a pair is expected to share check points above this share of a footprint


@dataclass
class EpochRefinement:
    """Everything the refine action found for one epoch."""

    survey: Survey
    repairs: list[Repair]
    excluded: list[int]
    ties: list[TiePair]
    gsd: float
    raw: SeamReport
    refined: SeamReport
    check: CheckReport
    refinement: Refinement

    @property
    def verdict(self) -> dict:
        """The map's verdict from the check points and the refinement (georef.verdict)."""
        return map_verdict(self.check, self.refinement.info.get("error_model"))

    def figures(self, name: str) -> dict:
        """The epoch's figures as run.json stores them (``name`` is the epoch)."""
        s = self.survey
        out = {f"{name}_repairs": [r.to_dict() for r in self.repairs],
               f"{name}_excluded": [s.exposures[k].name for k in self.excluded],
               f"{name}_seam_check": self.check.summary(),
               f"{name}_check": self.check.to_dict(),
               f"{name}_verdict": self.verdict,
               f"{name}_frames": len(s.exposures), f"{name}_skipped": s.skipped,
               f"{name}_start": str(s.exposures[0].time), f"{name}_crs_epsg": s.crs.epsg}
        for tag, rep in (("raw", self.raw), ("refined", self.refined)):
            out[f"{name}_seam_{tag}"] = {"median_px": rep.median_px, "p95_px": rep.p95_px,
                                         "count": rep.count, "pairs": rep.pairs_measured,
                                         "pairs_too_few": rep.pairs_too_few}
        if "error_model" in self.refinement.info:
            out[f"{name}_error_model"] = self.refinement.info["error_model"]
        return out


def refine_epoch(survey: Survey, ground: Ground, method: str = "ekf-rts", datum: str = "gnss",
                 gsd: float | None = None, progress: Progress | None = None,
                 label: str = "", settings: EkfSettings | None = None,
                 robust: RobustSettings | None = None, match: MatchOptions | None = None,
                 work_dir: str | Path | None = None) -> EpochRefinement:
    """Check the POS for gross errors, match ties, hold a share out, refine, and check the
    refined block on the held-out points and a fresh matching pass (``label`` names the epoch
    in progress messages; ``settings``: the refinement's noise model and iteration; ``robust``:
    the gross-error check's thresholds; ``match``: the tie matching's options; ``work_dir``:
    where the frames' features are kept between the passes, default a temporary folder)."""
    progress = progress or Progress()
    match = match or MatchOptions()
    step = lambda name: progress.for_step(f"{name} {label}".strip())  # noqa: E731
    s, repairs, excluded = check_and_repair(survey, image_loader(survey), ground, robust,
                                            progress=step("check"), work_dir=work_dir)
    release_heap()   # the check's frames and SIFT pyramids, freed, given back before the ties
    poses = s.poses()
    gsd = gsd or default_gsd(poses, s.camera, ground)
    # The check's fresh matching pass reuses the tie pass's frame features (the same images and
    # options): half the SIFT of an epoch, the same ties. They wait on disk, not in memory.
    with FeatureStore(work_dir) as features:
        ties = survey_ties(s, poses, ground, match, progress=step("ties"), features=features)
        release_heap()
        fit, held = split_ties(ties)
        raw = survey_seams(s, poses, ground, fit, gsd)
        ref = refine_survey(s, fit, ground, gsd, method, settings, progress=step("refine"), datum=datum)
        solved_on = ref.ground or ground      # the plane given the slope the ties see
        refined = survey_seams(s, ref.poses, solved_on, fit, gsd)
        check = check_refinement(s, ref.poses, solved_on, gsd, ties, held, step("check points"), features, match)
    return EpochRefinement(s, repairs, excluded, ties, gsd, raw, refined, check, ref)


def check_refinement(survey: Survey, poses, ground: Ground, gsd: float, ties: list[TiePair],
                     held_out: list[TiePair], progress: Progress | None = None,
                     features: MutableMapping | None = None, match: MatchOptions | None = None) -> CheckReport:
    """Check figure of ``poses``: held-out points plus a fresh matching pass over the pairs that
    overlap under ``poses`` and gave no usable tie (water, a false repair, a pair the raw POS
    did not predict); ``features``: the tie pass's frame features, reused (``match``: the
    options they were matched with)."""
    opts = match or MatchOptions()
    have = {(t.i, t.j) for t in ties if t.count >= opts.min_matches}
    fresh = survey_ties(survey, poses, ground, opts, progress=progress, skip=have, features=features)
    area = min(footprint(p, survey.camera, ground).area for p in poses)
    expected = overlapping_pairs(survey, poses, ground,
                                 replace(opts, margin_m=0.0, min_overlap_m2=EXPECTED_OVERLAP * area))
    return check_block(merge_check_ties(held_out, fresh), poses, survey.camera, ground, gsd,
                       survey.names, expected)


def write_epoch(result: EpochRefinement, pos_csv: str | Path, residuals_csv: str | Path | None = None,
                ties_npz: str | Path | None = None) -> None:
    """Write the refined POS CSV, the per-exposure residual table and the ties of an epoch."""
    write_refined_pos(pos_csv, result.survey, result.refinement)
    if residuals_csv is not None:
        write_residual_table(residuals_csv, result.survey, result.refinement, result.repairs, result.check)
    if ties_npz is not None:
        save_ties(ties_npz, result.ties)
