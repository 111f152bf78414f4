"""Survey-level building blocks shared by the CLI, the pipeline and the GUI."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
from shapely.ops import unary_union

from ..errors import SurveyError
from ..progress import Progress
from ..survey.metadata import check_complete
from ..survey.pose import Pose
from ..survey.reader import Survey
from .footprint import default_gsd, footprint
from .ground import DemGround, GroundPlane, load_dem
from .matching import MatchOptions, TiePair, candidate_pairs, match_survey
from .seams import SeamReport, seam_error


def make_ground(survey: Survey, ground_z: float | None = None, dem: str | Path | None = None,
                poses: list[Pose] | None = None) -> GroundPlane | DemGround:
    """The ground model: a DEM reprojected over the survey, or a plane at the given elevation."""
    z = survey.ground_z if ground_z is None else float(ground_z)
    plane = GroundPlane(z)
    if dem is None:
        return plane
    poses = poses or survey.poses()
    fps = unary_union([footprint(p, survey.camera, plane) for p in poses]).buffer(50.0)
    return load_dem(dem, survey.crs.epsg, fps.bounds, z, res=1.0)


def image_loader(survey: Survey):
    """A function returning the RGB pixels of exposure ``k``; a file that is undecodable or cut
    short (OpenCV would fill the missing part with grey) raises :class:`SurveyError` naming it."""

    def load(k: int) -> np.ndarray:
        path = survey.exposures[k].path
        check_complete(path)
        img = cv2.imread(str(path), cv2.IMREAD_COLOR)
        if img is None:
            raise SurveyError("cannot decode image", path)
        return cv2.cvtColor(img, cv2.COLOR_BGR2RGB)

    return load


def survey_ties(survey: Survey, poses: list[Pose], ground, options: MatchOptions | None = None,
                progress: Progress | None = None, skip: set[tuple[int, int]] | None = None) -> list[TiePair]:
    """Tie points of all overlapping pairs predicted by ``poses`` (but those in ``skip``)."""
    strips = [x.strip for x in survey.exposures]
    return match_survey(image_loader(survey), poses, survey.camera, ground, strips, options, progress,
                        skip=skip)


def overlapping_pairs(survey: Survey, poses: list[Pose], ground,
                      options: MatchOptions | None = None) -> list[tuple[int, int]]:
    """Frame pairs whose footprints overlap under ``poses``."""
    strips = [x.strip for x in survey.exposures]
    return [(i, j) for i, j, _, _ in candidate_pairs(poses, survey.camera, ground, strips,
                                                     options or MatchOptions())]


def survey_seams(survey: Survey, poses: list[Pose], ground, ties: list[TiePair] | None = None,
                 gsd: float | None = None, progress: Progress | None = None) -> SeamReport:
    """Seam error of a survey under ``poses`` (ties matched with those poses if not given)."""
    ties = ties if ties is not None else survey_ties(survey, poses, ground, progress=progress)
    gsd = gsd or default_gsd(poses, survey.camera, ground)
    return seam_error(ties, poses, survey.camera, ground, gsd)
