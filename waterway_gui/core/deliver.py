"""Deliverables in a geographic output CRS (CGCS2000 EPSG:4490, or WGS84 EPSG:4326).

Orthorectification, GSD, areas and the change analysis need metres, so a run whose output CRS
is geographic is computed in its projected companion (the CGCS2000 3-degree Gauss-Krüger zone,
or UTM) and its rasters and polygons are then reprojected into the output CRS, as
``<name>_epsg<code>.tif`` / ``changes_epsg<code>.geojson`` beside the projected ones. Rasters are
warped block by block, so memory stays bounded by the block size.
"""

from __future__ import annotations

import json
from pathlib import Path

import rasterio
from rasterio.enums import Resampling
from rasterio.warp import calculate_default_transform

from .atomic import atomic_path, write_text_atomic
from .errors import WaterwayError
from .geodesy import GEOGRAPHIC_OUTPUTS
from .progress import Progress

RASTERS = {"before_dom.tif": Resampling.bilinear, "after_dom.tif": Resampling.bilinear,
           "change_magnitude.tif": Resampling.bilinear, "change_mask.tif": Resampling.nearest,
           "change_color.tif": Resampling.nearest}
CHANGE_RASTERS = ("change_magnitude.tif", "change_mask.tif", "change_color.tif")


def output_name(name: str, epsg: int) -> str:
    """``after_dom.tif`` -> ``after_dom_epsg4490.tif``."""
    p = Path(name)
    return f"{p.stem}_epsg{epsg}{p.suffix}"


def reproject_raster(src_path: Path, dst_path: Path, epsg: int, resampling: Resampling) -> None:
    """Warp a GeoTIFF into ``epsg`` (tiled, compressed, nodata or mask kept, overviews rebuilt),
    block by block, written to a temporary file and renamed.

    Each destination block is warped from the source window that covers it (plus a margin);
    the source validity mask is warped with it (nearest), so uncovered ground stays nodata.
    """
    import numpy as np
    from rasterio.warp import reproject, transform_bounds
    from rasterio.windows import from_bounds

    from .overviews import build as build_overviews

    dst_crs = rasterio.crs.CRS.from_epsg(epsg)
    with rasterio.open(src_path) as src:
        transform, width, height = calculate_default_transform(src.crs, dst_crs, src.width, src.height,
                                                               *src.bounds)
        profile = src.profile.copy()
        profile.update(driver="GTiff", crs=dst_crs, transform=transform, width=width, height=height,
                       tiled=True, blockxsize=512, blockysize=512, compress="deflate", BIGTIFF="IF_SAFER")
        use_mask = src.nodata is None
        fill = src.nodata if src.nodata is not None else 0
        levels = src.overviews(1)
        with atomic_path(dst_path) as tmp:
            with rasterio.Env(GDAL_TIFF_INTERNAL_MASK=True), rasterio.open(tmp, "w", **profile) as dst:
                for _, win in dst.block_windows(1):
                    b = transform_bounds(dst_crs, src.crs, *dst.window_bounds(win), densify_pts=21)
                    sw = from_bounds(*b, transform=src.transform)
                    c0, r0 = int(np.floor(sw.col_off)) - 2, int(np.floor(sw.row_off)) - 2
                    sw = rasterio.windows.Window(c0, r0, int(np.ceil(sw.col_off + sw.width)) + 2 - c0,
                                                 int(np.ceil(sw.row_off + sw.height)) + 2 - r0)
                    data = src.read(window=sw, boundless=True, fill_value=fill)
                    valid = src.read_masks(1, window=sw, boundless=True)
                    if use_mask:
                        data[:, valid == 0] = fill
                    out = np.full((src.count, win.height, win.width), fill, dtype=src.dtypes[0])
                    kw = {"src_transform": src.window_transform(sw), "src_crs": src.crs,
                          "dst_transform": dst.window_transform(win), "dst_crs": dst_crs}
                    reproject(data, out, src_nodata=fill, dst_nodata=fill, resampling=resampling, **kw)
                    dst.write(out, window=win)
                    if use_mask:
                        m = np.zeros((win.height, win.width), np.uint8)
                        reproject(valid, m, src_nodata=None, resampling=Resampling.nearest, **kw)
                        dst.write_mask(m, window=win)
                dst.update_tags(**src.tags(), reprojected_from=f"EPSG:{src.crs.to_epsg()}")
            build_overviews(tmp, [lv for lv in levels if lv < max(width, height)])


def reproject_polygons(src_path: Path, dst_path: Path, epsg: int) -> None:
    """Copy ``changes.geojson`` (RFC 7946 lon/lat) into ``epsg`` lon/lat, with the legacy named-CRS
    member that QGIS and GDAL read."""
    import numpy as np
    import shapely
    from pyproj import Transformer
    from shapely.geometry import mapping, shape

    doc = json.loads(src_path.read_text())
    tr = Transformer.from_crs(4326, epsg, always_xy=True)
    for f in doc.get("features", []):
        if f.get("geometry"):
            g = shapely.transform(shape(f["geometry"]),
                                  lambda xy: np.column_stack(tr.transform(xy[:, 0], xy[:, 1])))
            f["geometry"] = mapping(g)
    doc["crs"] = {"type": "name", "properties": {"name": f"urn:ogc:def:crs:EPSG::{epsg}"}}
    write_text_atomic(dst_path, json.dumps(doc))


def export_output_crs(run_dir: str | Path, epsg: int, names: tuple[str, ...] | None = None,
                      progress: Progress | None = None) -> list[Path]:
    """Reproject the run's deliverables (or only ``names``) into the geographic output CRS."""
    if epsg not in GEOGRAPHIC_OUTPUTS:
        raise WaterwayError(f"EPSG:{epsg} is not a geographic output CRS (supported: "
                            f"{', '.join(f'EPSG:{k}' for k in GEOGRAPHIC_OUTPUTS)})")
    run_dir = Path(run_dir)
    progress = progress or Progress()
    todo = [n for n in (names or tuple(RASTERS) + ("changes.geojson",)) if (run_dir / n).exists()]
    written = []
    for k, name in enumerate(todo):
        progress.update(k / max(1, len(todo)), f"reprojecting {name} to EPSG:{epsg}")
        dst = run_dir / output_name(name, epsg)
        if name.endswith(".geojson"):
            reproject_polygons(run_dir / name, dst, epsg)
        else:
            reproject_raster(run_dir / name, dst, epsg, RASTERS[name])
        written.append(dst)
    progress.update(1.0, f"{len(written)} deliverable(s) in EPSG:{epsg}")
    return written


def refresh_change_outputs(run_dir: str | Path, progress: Progress | None = None) -> list[Path]:
    """After a re-threshold: bring the geographic copies of the change products up to date
    (nothing when the run's output CRS is projected)."""
    run_dir = Path(run_dir)
    try:
        epsg = json.loads((run_dir / "run.json").read_text()).get("output_crs_epsg")
    except (OSError, ValueError):
        return []
    if epsg not in GEOGRAPHIC_OUTPUTS:
        return []
    return export_output_crs(run_dir, int(epsg), CHANGE_RASTERS + ("changes.geojson",), progress)
