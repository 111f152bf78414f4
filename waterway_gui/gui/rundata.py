"""Loading a run folder for display (called in the worker: no widget is touched here)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import rasterio
from rasterio.enums import Resampling

from ..core.errors import InputError
from ..core.runfiles import read_refined_pos, read_region_features, read_residual_rows
from ..core.runfolder import RunFolder
from ..core.survey.geodesy import WorkingCRS

MAX_DISPLAY = 1600


@dataclass
class RasterView:
    """A raster read at display resolution over a world rectangle."""

    data: np.ndarray                 # (h, w, bands) or (h, w); row 0 = north
    valid: np.ndarray                # (h, w) bool
    bounds: tuple[float, float, float, float]

    @property
    def pixel(self) -> float:
        return (self.bounds[2] - self.bounds[0]) / self.data.shape[1]


def read_view(path: Path, bounds: tuple[float, float, float, float] | None = None,
              max_size: int = MAX_DISPLAY, resampling=Resampling.average) -> RasterView:
    """Read ``bounds`` (default: whole raster) of a GeoTIFF at most ``max_size`` px wide/high,
    through its overviews."""
    with rasterio.open(path) as ds:
        if bounds is None:
            win = rasterio.windows.Window(0, 0, ds.width, ds.height)
        else:
            win = rasterio.windows.from_bounds(*bounds, transform=ds.transform).round_offsets().round_lengths()
            win = win.intersection(rasterio.windows.Window(0, 0, ds.width, ds.height))
        scale = max(win.width / max_size, win.height / max_size, 1.0)
        h, w = max(int(win.height / scale), 1), max(int(win.width / scale), 1)
        data = ds.read(window=win, out_shape=(ds.count, h, w), resampling=resampling)
        valid = ds.read_masks(1, window=win, out_shape=(h, w), resampling=Resampling.nearest) > 0
        if ds.nodata is not None:
            valid &= data[0] != ds.nodata
        b = rasterio.windows.bounds(win, ds.transform)
    arr = np.moveaxis(data, 0, 2) if data.shape[0] > 1 else data[0]
    return RasterView(arr, valid, (b[0], b[1], b[2], b[3]))


@dataclass
class EpochData:
    """Flight path and residuals of one epoch."""

    names: list[str]
    raw: np.ndarray                  # (N, 2) E, N of the recorded POS
    refined: np.ndarray              # (N, 2)
    strips: np.ndarray
    residuals: dict[str, np.ndarray] = field(default_factory=dict)
    footprints: list[np.ndarray] = field(default_factory=list)
    check_status: list[str] = field(default_factory=list)   # per frame: ok, disagrees, unverified


@dataclass
class RunData:
    """Everything the window shows of a run folder."""

    run_dir: Path
    run: dict
    epsg: int
    gsd: float
    before: RasterView | None = None
    after: RasterView | None = None
    magnitude: RasterView | None = None
    mask_valid: np.ndarray | None = None
    epochs: dict[str, EpochData] = field(default_factory=dict)
    regions: list[dict] = field(default_factory=list)


def load_epoch(run_dir: Path, name: str, crs: WorkingCRS, survey_dir: str | None) -> EpochData | None:
    """Raw and refined positions, residual table and footprints of one epoch, if present."""
    folder = RunFolder(run_dir)
    ref_csv = folder.pos_refined(name)
    if not ref_csv.exists():
        return None
    refined = read_refined_pos(ref_csv)
    names = list(refined)
    res_path = folder.residuals(name)
    residuals: dict[str, np.ndarray] = {}
    strips = np.zeros(len(names), int)
    check_status: list[str] = []
    if res_path.exists():
        rows = read_residual_rows(res_path)
        if [r["image"] for r in rows] != names:
            raise InputError(f"its {len(rows)} rows are not the {len(names)} frames of {ref_csv.name}, in "
                             "their order", res_path)
        for key in ("innovation_px", "nis", "nis_bound", "ties_used", "ties_rejected", "d_e", "d_n", "d_yaw",
                    "check_px"):
            residuals[key] = np.array([float(r.get(key) or "nan") for r in rows])
        check_status = [r.get("check") or "" for r in rows]
        strips = np.array([int(float(r["strip"])) for r in rows])
    raw_latlon = dict(refined)
    if survey_dir:
        import warnings

        from ..core.survey.reader import read_survey

        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            try:
                s = read_survey(survey_dir)
                raw_latlon.update({x.name: (x.lat, x.lon) for x in s.exposures})
            except Exception:  # the raw POS is optional for display
                pass
    to_xy = lambda d: np.array([crs.to_grid(*d[n]) for n in names]).reshape(-1, 2)  # noqa: E731
    fps = []
    fp_path = folder.footprints(name)
    if fp_path.exists():
        from ..core.ortho.mosaic import footprints_in_crs

        by_name = footprints_in_crs(fp_path, crs.epsg)
        fps = [by_name.get(n, np.zeros((0, 2))) for n in names]
    return EpochData(names, to_xy(raw_latlon), to_xy(refined), strips, residuals, fps, check_status)


def load_run(run_dir: str | Path, max_size: int = MAX_DISPLAY) -> RunData:
    """Read a run folder for display: every file the window shows is read (and checked by the
    core's readers) here, in the worker, so a malformed one fails the load with an error naming
    it instead of failing on the GUI thread."""
    run_dir = Path(run_dir)
    folder = RunFolder(run_dir)
    if not folder.held_by_a_live_job():
        folder.recover()   # a step's switch that was interrupted is completed before reading
    run = folder.load_run()
    epsg = int(run.get("crs_epsg") or 4326)
    data = RunData(run_dir, run, epsg, float(run.get("gsd") or 0.0))
    for name in ("before", "after"):
        dom = folder.display_dom(name)
        if dom.exists():
            setattr(data, name, read_view(dom, max_size=max_size))
    mag = folder.change_magnitude
    if mag.exists():
        bounds = data.before.bounds if data.before else None
        data.magnitude = read_view(mag, bounds, max_size=max_size, resampling=Resampling.nearest)
        mask = read_view(folder.change_mask, bounds, max_size=max_size, resampling=Resampling.nearest)
        data.mask_valid = mask.data != 255
    crs = WorkingCRS(epsg)
    params = run.get("parameters", {})
    for name in ("before", "after"):
        ep = load_epoch(run_dir, name, crs, survey_folder(run_dir, params.get(name),
                                                          run.get("surveys_relative", {}).get(name)))
        if ep is not None:
            data.epochs[name] = ep
    data.regions = load_regions(run_dir)
    if data.regions:
        read_region_features(folder.changes_geojson)   # checked here: the review reads it on the GUI thread
    return data


def survey_folder(run_dir: Path, stored: str | None, relative: str | None) -> str | None:
    """The survey folder of a run: as stored if it exists, else relative to the run folder (a
    project moved as a whole), else None (the raw POS is then not shown)."""
    for candidate in (stored, str(run_dir / relative) if relative else None):
        if candidate and Path(candidate).is_dir():
            return candidate
    return None


def load_regions(run_dir: Path) -> list[dict]:
    """Rows of ``changes.csv`` (the core's reader)."""
    from ..core.deliver.review import load_region_rows

    return load_region_rows(run_dir)
