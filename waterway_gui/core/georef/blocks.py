"""Survey-level building blocks shared by the CLI, the pipeline and the GUI."""

from __future__ import annotations

import threading
from collections import OrderedDict
from collections.abc import MutableMapping
from pathlib import Path

import cv2
import numpy as np
from shapely.ops import unary_union

from ..errors import SurveyError
from ..progress import Progress
from ..survey.ground import DemGround, Ground, GroundPlane, load_dem
from ..survey.metadata import check_complete
from ..survey.pose import Pose
from ..survey.reader import Survey
from .footprint import default_gsd, footprint
from .matching import MatchOptions, TiePair, candidate_pairs, match_survey
from .seams import SeamReport, seam_error


def make_ground(survey: Survey, ground_z: float | None = None, dem: str | Path | None = None,
                poses: list[Pose] | None = None) -> GroundPlane | DemGround:
    """The ground model: a DEM reprojected over the survey, or a plane at the given elevation
    (with the slope a refined POS gives, through that elevation at its origin)."""
    z = survey.ground_z if ground_z is None else float(ground_z)
    plane = GroundPlane(z, survey.ground_slope, survey.ground_origin)
    if dem is None:
        return plane
    poses = poses or survey.poses()
    fps = unary_union([footprint(p, survey.camera, plane) for p in poses]).buffer(50.0)
    return load_dem(dem, survey.crs.epsg, fps.bounds, z, res=1.0)


LOADER_CACHE_BYTES = 512 * 2 ** 20
# OpenCV's reduced decodes: a JPEG decoded at 1/2, 1/4 or 1/8 of its size by libjpeg's DCT
# scaling (a fraction of a full decode's work; other formats are decoded, then reduced).
_REDUCED_GREY = {1: cv2.IMREAD_GRAYSCALE, 2: cv2.IMREAD_REDUCED_GRAYSCALE_2,
                 4: cv2.IMREAD_REDUCED_GRAYSCALE_4, 8: cv2.IMREAD_REDUCED_GRAYSCALE_8}


class ImageLoader:
    """``loader(k)``: the grey pixels of exposure ``k`` at full size (all that tie matching and
    the robust stage read of a frame: JPEG's own luma, decoded 2.5-3.5x faster than colour on a
    20 MP frame, in a third of its memory; on real Mavic Mini frames it differs from the colour
    decode made grey by more than 1 DN in 1 pixel in 10 000, by 9 DN at most), the most
    recently used frames kept up to ``capacity_bytes`` (tie matching reads a frame for its
    features and again for each of its pairs: 7 reads per frame on a 35-frame survey without the
    cache). Thread-safe. A file that is undecodable or cut short (OpenCV would fill the missing
    part with grey) raises :class:`SurveyError` naming it."""

    def __init__(self, survey: Survey, capacity_bytes: int = LOADER_CACHE_BYTES) -> None:
        self.paths = [x.path for x in survey.exposures]
        self.size = (survey.camera.width, survey.camera.height)
        self.capacity = capacity_bytes
        self.decodes = 0
        self._cache: OrderedDict[int, np.ndarray] = OrderedDict()
        self._lock = threading.Lock()

    def __call__(self, k: int) -> np.ndarray:
        with self._lock:
            if k in self._cache:
                self._cache.move_to_end(k)
                return self._cache[k]
        path = self.paths[k]
        check_complete(path)
        img = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
        if img is None:
            raise SurveyError("cannot decode image", path)
        img.flags.writeable = False      # shared between callers: nobody may draw on it
        with self._lock:
            self.decodes += 1
            self._cache[k] = img
            size = sum(x.nbytes for x in self._cache.values())
            while len(self._cache) > 1 and size > self.capacity:
                size -= self._cache.popitem(last=False)[1].nbytes
        return img

    def release(self, k: int) -> None:
        """Let exposure ``k``'s pixels go from the cache: the pass reading them needs them no
        more (a later read decodes the frame again)."""
        with self._lock:
            self._cache.pop(k, None)

    def grey(self, k: int, max_dim: int) -> tuple[np.ndarray, tuple[int, int]]:
        """Exposure ``k`` in grey at the least resolution that still has ``max_dim`` pixels
        along its longer side, and the frame's full size (width, height): feature detection
        works on a frame downscaled to ``max_dim``, and a reduced decode of a 20 MP JPEG costs
        a fraction of a full one. Not cached (a stage asks once per frame); the same pixels
        whatever the cache holds, so results never depend on the order frames were read in."""
        w, h = self.size
        r = max([f for f in _REDUCED_GREY if max(w, h) / f >= max_dim] or [1])
        path = self.paths[k]
        check_complete(path)
        img = None
        # Only a JPEG is reduced by its DCT (OpenCV resamples other formats bilinearly, which
        # aliases), and only one stored upright: OpenCV turns a frame by its EXIF orientation
        # after reducing it, which moves the blocks of an odd size off the full decode's.
        if path.suffix.lower() in (".jpg", ".jpeg") and _upright(path):
            img = cv2.imread(str(path), _REDUCED_GREY[r])
            if img is None:
                raise SurveyError("cannot decode image", path)
        if img is None or img.shape != (-(-h // r), -(-w // r)):
            # Not reducible, or not the camera's size: the full pixels, as they are.
            full = self(k)
            return full, (full.shape[1], full.shape[0])
        return img, (w, h)


def _upright(path: Path) -> bool:
    """Whether a JPEG's EXIF orientation is 1 (or absent): its header only, through Pillow."""
    from PIL import Image

    try:
        with Image.open(path) as im:
            return im.getexif().get(0x0112, 1) in (1, 0)
    except (OSError, ValueError, SyntaxError):
        return False


def image_loader(survey: Survey) -> ImageLoader:
    """A function returning the grey pixels of exposure ``k`` (see :class:`ImageLoader`)."""
    return ImageLoader(survey)


def survey_ties(survey: Survey, poses: list[Pose], ground: Ground, options: MatchOptions | None = None,
                progress: Progress | None = None, skip: set[tuple[int, int]] | None = None,
                features: MutableMapping | None = None) -> list[TiePair]:
    """Tie points of all overlapping pairs predicted by ``poses`` (but those in ``skip``;
    ``features``: see :func:`~.matching.match_survey`)."""
    strips = [x.strip for x in survey.exposures]
    return match_survey(image_loader(survey), poses, survey.camera, ground, strips, options, progress,
                        skip=skip, features=features)


def overlapping_pairs(survey: Survey, poses: list[Pose], ground: Ground,
                      options: MatchOptions | None = None) -> list[tuple[int, int]]:
    """Frame pairs whose footprints overlap under ``poses``."""
    strips = [x.strip for x in survey.exposures]
    return [(i, j) for i, j, _, _ in candidate_pairs(poses, survey.camera, ground, strips,
                                                     options or MatchOptions())]


def survey_seams(survey: Survey, poses: list[Pose], ground: Ground, ties: list[TiePair] | None = None,
                 gsd: float | None = None, progress: Progress | None = None) -> SeamReport:
    """Seam error of a survey under ``poses`` (ties matched with those poses if not given)."""
    ties = ties if ties is not None else survey_ties(survey, poses, ground, progress=progress)
    gsd = gsd or default_gsd(poses, survey.camera, ground)
    return seam_error(ties, poses, survey.camera, ground, gsd)
