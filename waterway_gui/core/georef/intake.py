"""Taking in an inspector's own survey: what a folder holds (images, GPS, camera and where its
intrinsics came from, strips, warnings) before anything is processed, the geometry check that
refuses frames that cannot be mapped, and where a run's outputs go by default."""

from __future__ import annotations

import os
import sys
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import SurveyError, WaterwayError, WaterwayWarning
from ..survey.ground import Ground


def check_geometry(survey, poses, ground: Ground) -> None:
    """Every pose is finite, no frame is a copy of another, every camera is above the ground and
    looks at it; raises :class:`SurveyError` naming the frames otherwise (a ground elevation
    above the flight, a frame aimed at the horizon)."""
    from .crosscheck import check_duplicates, check_finite_poses
    from .footprint import native_gsd

    check_finite_poses(survey, poses)
    check_duplicates(survey)
    z = float(getattr(ground, "z", survey.ground_z))
    names = [x.name for x in survey.exposures]
    low = [n for n, p in zip(names, poses) if not p.C[2] > z]
    if low:
        raise SurveyError(f"{len(low)} of {len(names)} cameras at or below the ground elevation {z:.1f} m "
                          f"({', '.join(low[:3])}): check --ground-elevation, the DEM and the altitudes",
                          survey.folder)
    with np.errstate(all="ignore"):
        blind = [x for x, p in zip(survey.exposures, poses)
                 if not np.isfinite(native_gsd(p, survey.camera, ground))]
    if blind:
        shown = ", ".join(f"{x.name} (pitch {x.pitch:.1f} deg)" for x in blind[:3])
        raise SurveyError(f"{len(blind)} frame(s) whose optical axis does not reach the ground: {shown}; "
                          "only downward-looking frames can be mapped", survey.folder)


@dataclass
class SurveySummary:
    """What a survey folder holds, as the New inspection dialog and ``info`` show it."""

    folder: str
    images: int = 0                 # frames with a position (the ones that will be mapped)
    skipped: list[str] = field(default_factory=list)     # files left out (no GPS, unreadable)
    camera: str = ""
    size: str = ""
    focal_px: float | None = None
    intrinsics_from: str = ""
    strips: int = 0
    start: str | None = None
    end: str | None = None
    height_above_ground_m: float | None = None
    gsd_m: float | None = None
    rtk: int = 0                    # frames with an RTK fixed solution
    warnings: list[str] = field(default_factory=list)
    error: str | None = None        # the survey cannot be used as it is
    coverage: object | None = field(default=None, repr=False)   # the frames' footprints (shapely)
    epsg: int | None = None         # the working CRS of ``coverage``

    @property
    def usable(self) -> bool:
        """True when the survey can be run."""
        return self.error is None and self.images > 0


def summarize_survey(folder: str | Path, pos: str | Path | None = None,
                     ground_elevation: float | None = None, dem: str | Path | None = None,
                     camera: str | None = None) -> SurveySummary:
    """Read a survey folder (its metadata, or the POS table given) without processing it.

    Never raises for a bad survey: the problem is the summary's ``error``, the survey's warnings
    its ``warnings`` (a dialog shows both at once, instead of failing later in a run)."""
    from ..survey.reader import read_survey
    from .blocks import make_ground
    from .crosscheck import coverage
    from .footprint import default_gsd

    out = SurveySummary(str(folder))
    image_notes: list[str] = []
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", WaterwayWarning)
        try:
            survey = read_survey(folder, pos_csv=pos, ground_z=ground_elevation, camera=camera)
            poses = survey.poses()
            ground = make_ground(survey, ground_elevation, str(dem) if dem else None, poses)
            _describe(out, survey)
            image_notes = image_warning_lines(image_rows(survey))
            check_geometry(survey, poses, ground)
            out.gsd_m = float(default_gsd(poses, survey.camera, ground))
            out.coverage, out.epsg = coverage(survey, poses, ground), survey.crs.epsg
        except WaterwayError as exc:
            out.error = str(exc)
        except (OSError, ValueError) as exc:   # a file the readers did not expect
            out.error = f"{folder}: {exc}"
    out.warnings = list(dict.fromkeys(str(w.message) for w in caught if issubclass(w.category, WaterwayWarning)))
    out.warnings += image_notes
    return out


def pair_problem(before: SurveySummary | None, after: SurveySummary | None) -> str | None:
    """Why two usable flights' summaries are not epochs of one reach (their recorded footprints
    do not overlap), or None: the New inspection dialog says it before Run, as a run would."""
    from .crosscheck import overlap_problem

    if before is None or after is None or before.coverage is None or after.coverage is None:
        return None
    return overlap_problem(before.coverage, before.epsg, after.coverage, after.epsg, before.folder)


def image_rows(survey) -> list[dict]:
    """One row per exposure of a survey as ``waterway-inspect info`` lists it: time, position,
    height above ground, attitude, camera, strip, RTK and the reader's warnings (the metadata
    repairs a run applies, e.g. gimbal angles recorded as all zeros)."""
    return [{"image": x.name, "time": x.time.isoformat() if x.time else None,
             "lat": x.lat, "lon": x.lon, "alt": x.alt,
             "height_above_ground": x.alt - survey.ground_z, "yaw": x.yaw,
             "pitch": x.pitch, "roll": x.roll, "camera": f"{x.make} {x.model}".strip(),
             "strip": x.strip, "std_h": x.std_h, "rtk_flag": x.rtk_flag,
             "warnings": list(x.warnings)} for x in survey.exposures]


def image_warning_lines(rows: list[dict], shown: int = 3) -> list[str]:
    """The per-image warnings of :func:`image_rows`, one line per kind: the warning, how many
    images it concerns and the first few of their names."""
    by_text: dict[str, list[str]] = {}
    for r in rows:
        for w in r["warnings"]:
            by_text.setdefault(w, []).append(r["image"])
    lines = []
    for text, names in by_text.items():
        more = ", …" if len(names) > shown else ""
        lines.append(f"{text}: {len(names)} of {len(rows)} images ({', '.join(names[:shown])}{more})")
    return lines


def _describe(out: SurveySummary, survey) -> None:
    xs = survey.exposures
    cam = survey.camera
    out.images = len(xs)
    out.skipped = list(survey.skipped)
    first = xs[0]
    out.camera = f"{first.make} {first.model}".strip() or cam.name
    out.size = f"{cam.width} × {cam.height}"
    out.focal_px = float(cam.fx)
    out.intrinsics_from = cam.source or "unknown"
    out.strips = len({x.strip for x in xs})
    times = sorted(x.time for x in xs if x.time is not None)
    if times:
        out.start, out.end = times[0].isoformat(sep=" ")[:19], times[-1].isoformat(sep=" ")[:19]
    out.height_above_ground_m = float(np.median([x.alt for x in xs]) - survey.ground_z)
    out.rtk = sum(1 for x in xs if x.rtk_flag == 50)


REMOVABLE_ROOTS = ("/media/", "/run/media/", "/mnt/", "/Volumes/")


def on_removable_media(path: str | Path) -> bool:
    """Whether ``path`` is (likely) on a memory card or USB drive: outputs written there are lost
    with the card, and slow. Windows: the drive type; elsewhere: the usual mount roots, or a
    block device Linux marks removable."""
    p = Path(path).absolute()
    if sys.platform == "win32":
        import ctypes

        drive = p.drive + "\\"
        return bool(drive.strip("\\")) and ctypes.windll.kernel32.GetDriveTypeW(drive) == 2  # DRIVE_REMOVABLE
    text = str(p) + "/"
    if text.startswith(REMOVABLE_ROOTS):
        return True
    return _linux_removable(p)


def _linux_removable(p: Path) -> bool:
    """/sys/dev/block/MAJOR:MINOR/…/removable of the device holding the nearest existing parent."""
    while not p.exists() and p != p.parent:
        p = p.parent
    try:
        dev = os.stat(p).st_dev
        node = Path(f"/sys/dev/block/{os.major(dev)}:{os.minor(dev)}").resolve()
    except (OSError, ValueError):
        return False
    for d in (node, node.parent):
        flag = d / "removable"
        try:
            return flag.read_text().strip() == "1"
        except OSError:
            continue
    return False


def default_run_folder(before: str | Path, project_path: str | Path | None = None,
                       documents: str | Path | None = None) -> Path:
    """Where a new inspection's outputs go unless the inspector says otherwise: beside the project
    file when there is one; else beside the survey folder unless that is on removable media;
    else in the user's documents folder."""
    name = f"{Path(before).name or 'survey'}_run"
    if project_path:
        return Path(project_path).parent / f"{Path(project_path).stem}_run"
    beside = Path(before).absolute().parent / name
    if not on_removable_media(beside):
        return beside
    return Path(documents or Path.home() / "Documents") / "Waterway Inspector" / name
