"""Inputs checked against each other before any work: frames that are copies of one exposure,
poses that are not finite, frames libjpeg reports as corrupt, an output GSD the frames cannot
give, and two epochs whose recorded footprints do not overlap. Each refusal is a
:class:`SurveyError` naming the folder or file and what is wrong, raised before the first
tie is matched or DOM pixel written (each of these failed late, or not at all, before)."""

from __future__ import annotations

import os
import warnings
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
from shapely.ops import unary_union

from ..errors import SurveyError, gdal_reason
from ..survey.ground import Ground
from ..survey.pose import Pose
from .footprint import footprint, native_gsd

# An output GSD finer than this fraction of the frames' finest native GSD only interpolates
# (and multiplies the DOM's size by its inverse squared).
MIN_GSD_OF_NATIVE = 0.25
# A frame spans at least this many DOM pixels along its shorter side at the coarsest GSD allowed.
MIN_FRAME_PX = 16
# Two epochs overlap when their recorded footprints share this fraction of the smaller coverage.
MIN_OVERLAP = 0.01
JPEG_SUFFIXES = (".jpg", ".jpeg")


def check_finite_poses(survey, poses: list[Pose]) -> None:
    """Every pose's centre and rotation are finite numbers."""
    bad = [x.name for x, p in zip(survey.exposures, poses)
           if not (np.isfinite(p.C).all() and np.isfinite(p.R).all())]
    if bad:
        raise SurveyError(f"{len(bad)} frame(s) with a position or attitude that is not a finite number "
                          f"({', '.join(bad[:3])}): check their metadata or POS table", survey.folder)


def check_duplicates(survey) -> None:
    """No two frames are copies of one exposure (the same time, position and attitude): a copy
    gives a pair that matches itself exactly, weighs twice in the refinement and the mosaic."""
    seen: dict[tuple, str] = {}
    copies: list[tuple[str, str]] = []
    for x in survey.exposures:
        key = (x.time, round(x.lat, 9), round(x.lon, 9), round(x.alt, 3), round(x.yaw, 3),
               round(x.pitch, 3), round(x.roll, 3))
        if key in seen:
            copies.append((seen[key], x.name))
        else:
            seen[key] = x.name
    if copies:
        shown = "; ".join(f"{b} is a copy of {a}" for a, b in copies[:3])
        raise SurveyError(f"{len(copies)} frame(s) repeat another exposure (the same time, position and "
                          f"attitude): {shown}{' …' if len(copies) > 3 else ''}; remove the copies",
                          survey.folder)


def corrupt_decode(path: Path) -> str | None:
    """What libjpeg reports as corrupt in a JPEG's entropy-coded data (a scan that ends before
    the frame its header declares, a bad Huffman code), or None when it decodes cleanly.

    Decoded at 1/8 scale (the DCT's own reduction: every coefficient is still read, at a
    fraction of a full decode's cost) with GDAL, which turns libjpeg's warnings into errors;
    OpenCV and Pillow only print them and fill the rest of the frame with grey."""
    import rasterio
    from rasterio.errors import NotGeoreferencedWarning, RasterioError

    try:
        with warnings.catch_warnings(), rasterio.Env(GDAL_ERROR_ON_LIBJPEG_WARNING=True):
            warnings.simplefilter("ignore", NotGeoreferencedWarning)   # a frame has no georeferencing
            with rasterio.open(path, driver="JPEG") as ds:
                ds.read(1, out_shape=(max(ds.height // 8, 1), max(ds.width // 8, 1)))
    except RasterioError as exc:
        why = gdal_reason(exc)
        # GDAL's line names the file and the block before libjpeg's words: the words alone.
        return why[why.find("libjpeg"):] if "libjpeg" in why else why
    return None


def check_decodes(survey, workers: int | None = None) -> None:
    """Every JPEG frame decodes without an error libjpeg reports (:func:`corrupt_decode`)."""
    paths = [x.path for x in survey.exposures if x.path.suffix.lower() in JPEG_SUFFIXES]
    with ThreadPoolExecutor(workers or min(4, os.cpu_count() or 1)) as pool:
        found = [(p, why) for p, why in zip(paths, pool.map(corrupt_decode, paths)) if why]
    if found:
        path, why = found[0]
        more = f" (and {len(found) - 1} other frame(s): {', '.join(p.name for p, _ in found[1:4])})" if len(found) > 1 else ""
        raise SurveyError(f"corrupt JPEG data ({why}): the file is damaged or was not copied whole{more}", path)


def gsd_range(poses: list[Pose], camera, ground: Ground) -> tuple[float, float]:
    """The output GSDs the frames can give: from a quarter of their finest native GSD to the
    GSD at which a frame spans :data:`MIN_FRAME_PX` pixels."""
    with np.errstate(all="ignore"):
        native = np.array([native_gsd(p, camera, ground) for p in poses])
    native = native[np.isfinite(native)]
    return (float(native.min()) * MIN_GSD_OF_NATIVE,
            float(native.max()) * min(camera.width, camera.height) / MIN_FRAME_PX)


def check_gsd(gsd: float | None, survey, poses: list[Pose], ground: Ground) -> None:
    """An output GSD (``--gsd``, the project's) within :func:`gsd_range` of the survey."""
    if gsd is None:
        return
    lo, hi = gsd_range(poses, survey.camera, ground)
    if gsd < lo:
        raise SurveyError(f"output GSD {gsd:g} m is finer than the frames can give (their native GSD is "
                          f"{lo / MIN_GSD_OF_NATIVE:.3g} m at best; at most 4 x finer, {lo:.3g} m, is allowed)",
                          survey.folder)
    if gsd > hi:
        raise SurveyError(f"output GSD {gsd:g} m is coarser than the frames can give: a frame would span fewer "
                          f"than {MIN_FRAME_PX} DOM pixels (at most {hi:.3g} m; native "
                          f"{hi * MIN_FRAME_PX / min(survey.camera.width, survey.camera.height):.3g} m)",
                          survey.folder)


def coverage(survey, poses: list[Pose], ground: Ground):
    """The union of the frames' footprints under ``poses`` (a shapely geometry)."""
    with np.errstate(all="ignore"):
        return unary_union([footprint(p, survey.camera, ground) for p in poses])


def overlap_problem(cb, epsg_b: int, ca, epsg_a: int, before_folder) -> str | None:
    """Why two coverages (shapely geometries in their working CRSs) are not one reach's epochs,
    or None when they share :data:`MIN_OVERLAP` of the smaller one."""
    if epsg_b != epsg_a:
        from pyproj import Transformer
        from shapely.ops import transform

        ca = transform(Transformer.from_crs(epsg_a, epsg_b, always_xy=True).transform, ca)
    smaller = min(cb.area, ca.area)
    common = cb.intersection(ca).area
    if smaller > 0 and common >= MIN_OVERLAP * smaller:
        return None
    gap = cb.distance(ca)
    where = (f"their recorded footprints are {gap / 1000:.2f} km apart" if gap > 0 else
             f"their recorded footprints share {common:.0f} m2, {100 * common / max(smaller, 1e-9):.2f} % of "
             "the smaller coverage")
    return (f"the after survey does not overlap the before survey {before_folder} ({where}): check that "
            "both folders are flights of the same reach")


def check_overlap(before: tuple, after: tuple) -> None:
    """The two epochs' recorded footprints overlap by :data:`MIN_OVERLAP` of the smaller
    coverage (:func:`overlap_problem`); ``before`` and ``after`` are (survey, poses, ground)."""
    (sb, pb, gb), (sa, pa, ga) = before, after
    why = overlap_problem(coverage(sb, pb, gb), sb.crs.epsg, coverage(sa, pa, ga), sa.crs.epsg, sb.folder)
    if why:
        raise SurveyError(why, sa.folder)


def check_epochs(epochs: dict[str, tuple], gsd: float | None = None, decode: bool = True) -> None:
    """All the checks of this module on a run's epochs ({name: (survey, poses, ground)}): each
    epoch's frames (finite poses, no copies, clean decodes when ``decode``), the output GSD
    against the before epoch's frames, and the two epochs' overlap."""
    for survey, poses, _ in epochs.values():
        check_finite_poses(survey, poses)
        check_duplicates(survey)
        if decode:
            check_decodes(survey)
    first = next(iter(epochs.values()))
    check_gsd(gsd, *first)
    if len(epochs) == 2:
        check_overlap(*epochs.values())
