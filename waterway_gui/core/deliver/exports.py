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

from ..atomic import write_text_atomic
from ..change.rasters import change_specs, finalize_change_rasters, write_mask_rat
from ..diskspace import raw_bytes, replacing_bytes, require_free_space
from ..errors import WaterwayError
from ..ortho import cog
from ..progress import Progress
from ..runfolder import RunFolder
from ..survey.geodesy import GEOGRAPHIC_OUTPUTS

_NAMES = RunFolder(".")
# Deliverables by file name, with the resampling their values need.
RASTERS = {_NAMES.dom("before").name: Resampling.bilinear, _NAMES.dom("after").name: Resampling.bilinear,
           _NAMES.after_dom_coreg.name: Resampling.bilinear,
           _NAMES.change_magnitude.name: Resampling.bilinear, _NAMES.change_mask.name: Resampling.nearest,
           _NAMES.change_color.name: Resampling.nearest}
CHANGE_RASTERS = (_NAMES.change_magnitude.name, _NAMES.change_mask.name, _NAMES.change_color.name)
POLYGONS = _NAMES.changes_geojson.name


def output_name(name: str, epsg: int) -> str:
    """``after_dom.tif`` -> ``after_dom_epsg4490.tif``."""
    return _NAMES.in_crs(Path(name), epsg).name


def reproject_raster(src_path: Path, dst_path: Path, epsg: int, resampling: Resampling,
                     check=None) -> None:
    """Warp a GeoTIFF into ``epsg`` as a Cloud-Optimized GeoTIFF (nodata, mask or alpha kept,
    band descriptions, units, tags and colour table carried over), block by block, written to a
    temporary file and renamed.

    Each destination block is warped from the source window that covers it (plus a margin);
    the source validity mask is warped with it (nearest), so uncovered ground stays nodata.
    """
    import numpy as np
    from rasterio.enums import ColorInterp, Compression
    from rasterio.warp import reproject, transform_bounds
    from rasterio.windows import from_bounds

    dst_crs = rasterio.crs.CRS.from_epsg(epsg)
    with rasterio.open(src_path) as src, cog.scratch_path(dst_path) as tmp:
        transform, width, height = calculate_default_transform(src.crs, dst_crs, src.width, src.height,
                                                               *src.bounds)
        profile = src.profile.copy()
        profile.update(driver="GTiff", crs=dst_crs, transform=transform, width=width, height=height,
                       tiled=True, blockxsize=512, blockysize=512, **cog.SCRATCH,
                       BIGTIFF="IF_SAFER")
        profile.pop("photometric", None)  # a JPEG source's YCbCr is not for the DEFLATE scratch copy
        if src.count in (3, 4) and src.colorinterp[0] == ColorInterp.red:
            profile["photometric"] = "RGB"
        alpha = ColorInterp.alpha in src.colorinterp
        if alpha:
            profile["alpha"] = "YES"  # the TIFF ExtraSamples tag: set at creation only
        use_mask = src.nodata is None and not alpha
        fill = src.nodata if src.nodata is not None else 0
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
            _copy_metadata(src, dst)
            dst.update_tags(reprojected_from=f"EPSG:{src.crs.to_epsg()}", **cog.software_tags())
        jpeg = src.compression == Compression.jpeg
        spec = cog.CogSpec("nearest" if resampling == Resampling.nearest else "average",
                           "jpeg" if jpeg else "deflate", statistics=src.dtypes[0].startswith("float"))
        cog.convert(tmp, dst_path, spec, check, scratch=True)
    if Path(src_path).name == _NAMES.change_mask.name:
        write_mask_rat(dst_path)


def _copy_metadata(src, dst) -> None:
    """Band descriptions, units, colour interpretation, colour table and tags of ``src``."""
    from rasterio.enums import ColorInterp

    dst.update_tags(**src.tags())
    for i in range(1, src.count + 1):
        if src.descriptions[i - 1]:
            dst.set_band_description(i, src.descriptions[i - 1])
        if src.units[i - 1]:
            dst.set_band_unit(i, src.units[i - 1])
    if src.colorinterp[0] == ColorInterp.palette:
        dst.write_colormap(1, src.colormap(1))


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
    """Reproject the run's deliverables (or only ``names``) into the geographic output CRS; a
    copy written after its source was is up to date and left as it is (a rerun that reuses
    every step reprojected every raster again). Returns the copies, written now or before."""
    if epsg not in GEOGRAPHIC_OUTPUTS:
        raise WaterwayError(f"EPSG:{epsg} is not a geographic output CRS (supported: "
                            f"{', '.join(f'EPSG:{k}' for k in GEOGRAPHIC_OUTPUTS)})")
    run_dir = Path(run_dir)
    progress = progress or Progress()
    todo = [n for n in (names or tuple(RASTERS) + (POLYGONS,)) if (run_dir / n).exists()]
    # Each raster's plain scratch copy, then its COG the size of its source (an estimate).
    plan = [(raw_bytes(run_dir / n) + (run_dir / n).stat().st_size, (run_dir / n).stat().st_size,
             run_dir / output_name(n, epsg)) for n in todo
            if n.endswith(".tif") and not _up_to_date(run_dir / n, run_dir / output_name(n, epsg))]
    require_free_space(run_dir, replacing_bytes(plan), f"the deliverables in EPSG:{epsg} ({len(plan)} rasters)")
    written = []
    for k, name in enumerate(todo):
        progress.update(k / max(1, len(todo)), f"reprojecting {name} to EPSG:{epsg}")
        dst = run_dir / output_name(name, epsg)
        if _up_to_date(run_dir / name, dst):
            written.append(dst)
            continue
        if name.endswith(".geojson"):
            reproject_polygons(run_dir / name, dst, epsg)
        else:
            reproject_raster(run_dir / name, dst, epsg, RASTERS[name])
        written.append(dst)
    progress.update(1.0, f"{len(written)} deliverable(s) in EPSG:{epsg}")
    return written


def _up_to_date(source: Path, copy: Path) -> bool:
    """Whether ``copy`` exists and was written after ``source`` (both are renamed into place
    when complete, so a modification time is when a whole file arrived)."""
    try:
        return copy.stat().st_mtime_ns > source.stat().st_mtime_ns
    except FileNotFoundError:
        return False


def finalize_change_outputs(run_dir: str | Path, progress: Progress | None = None) -> list[Path]:
    """After a detection or a re-threshold: the change rasters as Cloud-Optimized GeoTIFFs (with
    colour table and attribute table for the mask) and the review fields in ``changes.geojson``
    / ``changes.csv``. Returns the rasters converted."""
    from .review import write_review_fields

    progress = progress or Progress()
    progress.update(0.97, "writing the change rasters as Cloud-Optimized GeoTIFFs")
    done = finalize_change_rasters(RunFolder(run_dir), check=progress.check)
    write_review_fields(run_dir)
    return done


def refresh_change_outputs(run_dir: str | Path, progress: Progress | None = None) -> list[Path]:
    """After a re-threshold: change rasters as COGs, review fields in the polygon exports, the
    QGIS project (its class labels are the new bounds; a project of an earlier version drew the
    classes as RGBA) and the geographic copies of the change products up to date (none when the
    run's output CRS is projected). Returns the geographic copies written."""
    from .qgis_project import write_qgis_project

    run_dir = Path(run_dir)
    run = RunFolder(run_dir)
    finalize_change_outputs(run_dir, progress)
    try:
        doc = run.load_run() if run.run_json.exists() else {}
    except WaterwayError:
        doc = None
    if run.qgis_project.exists():
        write_qgis_project(run_dir, ((doc or {}).get("parameters") or {}).get("title"))
    if doc is None:
        return []
    epsg = doc.get("output_crs_epsg")
    if epsg not in GEOGRAPHIC_OUTPUTS:
        return []
    # Its own step, as in a run: its fractions start again at 0.
    return export_output_crs(run_dir, int(epsg), CHANGE_RASTERS + (POLYGONS,), (progress or Progress()).for_step("export"))


def export_deliverables(run_dir: str | Path, to: str | Path | None = None,
                        progress: Progress | None = None) -> list[Path]:
    """Copy a run's deliverables into ``to`` (default ``RUN_DIR/export``): the reviewed region
    list (``changes_reviewed.geojson`` / ``.csv``), the rasters as Cloud-Optimized GeoTIFFs
    (converted on the way when a run of an older version wrote them otherwise), their copies in
    the output CRS and the report, if present."""
    import re
    import shutil

    from ..atomic import atomic_path
    from .review import export_reviewed, load_reviews

    folder = RunFolder(run_dir)
    run = folder.load_run()
    out = RunFolder(Path(to) if to is not None else folder.export_dir)
    progress = progress or Progress()
    written = []
    if folder.changes_csv.exists() and folder.changes_geojson.exists():
        progress.update(0.0, "writing the reviewed region list")
        written += export_reviewed(folder.root, load_reviews(folder.review_json), out.root)
    rasters = [p for p in folder.rasters() if p.exists()]
    epsg = run.get("output_crs_epsg")
    if epsg in GEOGRAPHIC_OUTPUTS:
        rasters += [folder.in_crs(p, int(epsg)) for p in rasters if folder.in_crs(p, int(epsg)).exists()]
    specs = {**{folder.dom(e): cog.dom_spec() for e in ("before", "after")}, **change_specs(folder)}
    copies = [(src, out.root / src.name) for src in rasters] + [
        (src, dst) for src, dst in ((folder.report_pdf, out.report_pdf), (folder.change_legend, out.change_legend))
        if src.exists()]
    # Every copy the size of its source, each replacing an older export's file once it is whole.
    need = replacing_bytes((src.stat().st_size, src.stat().st_size, dst) for src, dst in copies)
    require_free_space(out.root, need, f"the export of {len(copies)} files")
    for k, src in enumerate(rasters):
        progress.update(0.1 + 0.85 * k / max(len(rasters), 1), f"exporting {src.name}")
        dst = out.root / src.name
        if cog.is_cog(src):
            with atomic_path(dst) as tmp:
                shutil.copyfile(src, tmp)
        else:
            base = re.sub(r"_epsg\d+(?=\.tif$)", "", src.name)
            spec = specs.get(src, cog.CogSpec("nearest" if RASTERS.get(base) == Resampling.nearest
                                              else "average"))
            cog.convert(src, dst, spec, check=progress.check)
        written.append(dst)
        if src.name.startswith(_NAMES.change_mask.stem):
            written.append(write_mask_rat(dst))
    # The legend: the change classes' bounds of D (the project labels the classes with them).
    for src, dst in ((folder.report_pdf, out.report_pdf), (folder.change_legend, out.change_legend)):
        if src.exists():
            with atomic_path(dst) as tmp:
                shutil.copyfile(src, tmp)
            written.append(dst)
    from .geopackage import write_geopackage
    from .qgis_project import write_qgis_project

    progress.update(0.97, "writing the GeoPackage")
    reviewed = out.changes_reviewed_geojson if out.changes_reviewed_geojson.exists() else None
    if write_geopackage(folder.root, out.geopackage, reviewed) is not None:
        written.append(out.geopackage)
    project = write_qgis_project(out.root, (run.get("parameters") or {}).get("title"))
    if project is not None:
        written += [project] + [p.with_suffix(".qml") for p in (out.changes_reviewed_geojson,)
                                if p.with_suffix(".qml").exists()]
    progress.update(1.0, f"{len(written)} file(s) exported to {out.root}")
    return written
