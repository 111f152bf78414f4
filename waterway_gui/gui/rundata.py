"""Loading a run folder for display (called in the worker: no widget is touched here)."""

from __future__ import annotations

import csv
import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import rasterio
from rasterio.enums import Resampling

from ..core.geodesy import WorkingCRS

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


def _pos_table(path: Path) -> dict[str, tuple[float, float]]:
    with open(path, newline="") as fh:
        return {r["image"]: (float(r["lat"]), float(r["lon"])) for r in csv.DictReader(fh)}


def load_epoch(run_dir: Path, name: str, crs: WorkingCRS, survey_dir: str | None) -> EpochData | None:
    """Raw and refined positions, residual table and footprints of one epoch, if present."""
    ref_csv = run_dir / f"{name}_pos_refined.csv"
    if not ref_csv.exists():
        return None
    refined = _pos_table(ref_csv)
    names = list(refined)
    res_path = run_dir / f"{name}_ekf.csv"
    residuals: dict[str, np.ndarray] = {}
    strips = np.zeros(len(names), int)
    if res_path.exists():
        with open(res_path, newline="") as fh:
            rows = list(csv.DictReader(fh))
        for key in ("innovation_px", "nis", "nis_bound", "ties_used", "ties_rejected", "d_e", "d_n", "d_yaw"):
            residuals[key] = np.array([float(r[key]) if r[key] not in ("", "nan") else np.nan for r in rows])
        strips = np.array([int(r["strip"]) for r in rows])
    raw_latlon = dict(refined)
    if survey_dir:
        import warnings

        from ..core.survey import read_survey

        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            try:
                s = read_survey(survey_dir)
                raw_latlon.update({x.name: (x.lat, x.lon) for x in s.exposures})
            except Exception:  # the raw POS is optional for display
                pass
    to_xy = lambda d: np.array([crs.to_grid(*d[n]) for n in names]).reshape(-1, 2)  # noqa: E731
    fps = []
    fp_path = run_dir / f"{name}_footprints.geojson"
    if fp_path.exists():
        by_name = {f["properties"]["image"]: np.array(f["geometry"]["coordinates"][0])
                   for f in json.loads(fp_path.read_text())["features"] if f["geometry"]["type"] == "Polygon"}
        fps = [by_name.get(n, np.zeros((0, 2))) for n in names]
    return EpochData(names, to_xy(raw_latlon), to_xy(refined), strips, residuals, fps)


def load_run(run_dir: str | Path, max_size: int = MAX_DISPLAY) -> RunData:
    """Read a run folder for display."""
    from ..core.errors import WaterwayError

    run_dir = Path(run_dir)
    run_path = run_dir / "run.json"
    if not run_path.exists():
        raise WaterwayError("not a run folder (no run.json)", run_dir)
    run = json.loads(run_path.read_text())
    epsg = int(run.get("crs_epsg") or 4326)
    data = RunData(run_dir, run, epsg, float(run.get("gsd") or 0.0))
    for name in ("before", "after"):
        dom = run_dir / f"{name}_dom.tif"
        if dom.exists():
            setattr(data, name, read_view(dom, max_size=max_size))
    mag = run_dir / "change_magnitude.tif"
    if mag.exists():
        bounds = data.before.bounds if data.before else None
        data.magnitude = read_view(mag, bounds, max_size=max_size, resampling=Resampling.nearest)
        mask = read_view(run_dir / "change_mask.tif", bounds, max_size=max_size, resampling=Resampling.nearest)
        data.mask_valid = mask.data != 255
    crs = WorkingCRS(epsg)
    params = run.get("parameters", {})
    for name in ("before", "after"):
        ep = load_epoch(run_dir, name, crs, params.get(name))
        if ep is not None:
            data.epochs[name] = ep
    data.regions = load_regions(run_dir)
    return data


def load_regions(run_dir: Path) -> list[dict]:
    """Rows of ``changes.csv`` (the core's reader)."""
    from ..core.review import load_region_rows

    return load_region_rows(run_dir)
