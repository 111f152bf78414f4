"""The change step's rasters as COGs (:mod:`..ortho.cog` writes them): the specs of the
magnitude D, the mask and the colour classes, the tags they all carry (the software, the
epochs' acquisition times), and the mask's raster attribute table (GDAL PAM ``.aux.xml``)
naming its classes."""

from __future__ import annotations

from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from xml.sax.saxutils import escape

import rasterio

from ..atomic import write_text_atomic
from ..ortho.cog import CogSpec, convert, software_tags
from ..runfolder import EPOCHS, RunFolder

# D is LERC (Esri's Limited Error Raster Compression, read by GDAL >= 2.4, QGIS, ArcGIS) with a
# maximum error of half D's quantum: D is stored on that grid (change.methods.quantize), so LERC
# keeps its values exactly. Measured on the 5 MP bench pair's D against DEFLATE 1 with the
# floating-point predictor: 2.4x smaller, written 2.3x and read 2.4x faster.
MAGNITUDE_MAX_ERROR = 1.0 / 256
# change_mask.tif: value -> (class name, RGBA). Unchanged ground is grey but fully transparent,
# so the mask laid over a DOM shows the changes only.
MASK_CLASSES = {0: ("unchanged", (160, 160, 160, 0)), 1: ("changed", (220, 30, 30, 255))}
MASK_NODATA = 255


def _epoch_tags(run: RunFolder) -> dict[str, str]:
    """``BEFORE_ACQUISITION_TIME`` / ``AFTER_...`` from the DOMs' tags, where known."""
    out = {}
    for epoch in EPOCHS:
        path = run.dom(epoch)
        if path.exists():
            with rasterio.open(path) as ds:
                value = ds.tags().get("ACQUISITION_TIME")
            if value:
                out[f"{epoch.upper()}_ACQUISITION_TIME"] = value
    return out


def magnitude_spec(run: RunFolder, unit: str, tags: dict[str, str] | None = None,
                   method: str | None = None) -> CogSpec:
    """The COG spec of ``change_magnitude.tif``: D in ``unit``, with statistics, LERC holding
    D's quantised values exactly (its overviews, averages, within half a quantum); ``method``
    (the change method that made D) is tagged with the unit, as a re-threshold reads it."""
    tags = dict(tags) if tags is not None else change_tags(run)
    if method is not None:
        tags.update(method=method, unit=unit)
    return CogSpec("average", "lerc", max_error=MAGNITUDE_MAX_ERROR, predictor=False, statistics=True,
                   descriptions=("change magnitude D",), units=(unit,), tags=tags)


def change_tags(run: RunFolder) -> dict[str, str]:
    """The tags every change raster of ``run`` carries: the software, the epochs' times."""
    return {**software_tags(), **_epoch_tags(run)}


# DEFLATE level of the change mask and classes, written by the direct COG writer (ISA-L). On the
# 5 MP bench pair's mask (128 Mpx): level 1 0.48 s and 7.3 MB, ISA-L's level 3 0.98 s and 9.3 MB,
# zlib's level 6 2.2 s and 4.3 MB; GDAL's copy (libdeflate level 6, in a child) 1.6 s and 4.0 MB.
CLASS_LEVEL = 1


def mask_spec(tags: dict[str, str]) -> CogSpec:
    """The COG spec of ``change_mask.tif``: 0 unchanged, 1 changed, 255 not analysed."""
    return CogSpec("nearest", predictor=False, level=CLASS_LEVEL, tags=tags,
                   descriptions=("change mask (0 unchanged, 1 changed, 255 no data)",),
                   colormap={v: rgba for v, (_, rgba) in MASK_CLASSES.items()} | {MASK_NODATA: (0, 0, 0, 0)})


def classes_spec(tags: dict[str, str], colormap: dict | None) -> CogSpec:
    """The COG spec of ``change_color.tif``: one band of colour classes with their table."""
    return CogSpec("nearest", predictor=False, level=CLASS_LEVEL, tags=tags, colormap=colormap,
                   descriptions=("change class (0 none, 1 .. n by D as change_legend.json bounds them)",))


def change_specs(run: RunFolder) -> dict[Path, CogSpec]:
    """COG specs of the change rasters that exist in ``run``."""
    tags = change_tags(run)
    specs = {}
    if run.change_magnitude.exists():
        with rasterio.open(run.change_magnitude) as ds:
            unit = ds.tags().get("unit") or ds.units[0] or "DN"
        specs[run.change_magnitude] = magnitude_spec(run, unit, tags)
    if run.change_mask.exists():
        specs[run.change_mask] = mask_spec(tags)
    if run.change_color.exists():
        table = None
        with rasterio.open(run.change_color) as ds:
            bands = ds.count
            try:
                table = ds.colormap(1) if bands == 1 else None
            except ValueError:   # no colour table (a file not written by this program)
                pass
        if bands == 1:
            specs[run.change_color] = classes_spec(tags, table)
        else:   # the RGBA classes of an earlier version
            specs[run.change_color] = CogSpec("nearest", tags=tags, descriptions=("red", "green", "blue", "alpha"))
    return specs


def finalize_change_rasters(run: RunFolder, check: Callable[[], None] | None = None) -> list[Path]:
    """Turn the change rasters of a run folder (magnitude D, mask, colour classes) into COGs in
    place, with their descriptions, units, colour table and the mask's attribute table."""
    specs = change_specs(run)
    # One child process each, at the same time: the overview builders run on one core each.
    with ThreadPoolExecutor(max(len(specs), 1)) as pool:
        done = list(pool.map(lambda item: convert(item[0], item[0], item[1], check), specs.items()))
    if run.change_mask.exists():
        write_mask_rat(run.change_mask)
    return done


def write_mask_rat(path: Path) -> Path:
    """The raster attribute table of ``change_mask.tif`` as GDAL PAM (``.aux.xml`` beside it):
    value, class name and colour per class, read by GDAL, QGIS (3.30+) and ArcGIS."""
    fields = [("Value", 0, 5), ("Class", 2, 2), ("Red", 0, 6), ("Green", 0, 7), ("Blue", 0, 8), ("Alpha", 0, 9)]
    lines = ['<PAMDataset>', '  <PAMRasterBand band="1">', '    <GDALRasterAttributeTable tableType="thematic">']
    lines += [f'      <FieldDefn index="{k}"><Name>{n}</Name><Type>{t}</Type><Usage>{u}</Usage></FieldDefn>'
              for k, (n, t, u) in enumerate(fields)]
    for row, (value, (name, rgba)) in enumerate(MASK_CLASSES.items()):
        cells = "".join(f"<F>{escape(str(v))}</F>" for v in (value, name, *rgba))
        lines.append(f'      <Row index="{row}">{cells}</Row>')
    lines += ['    </GDALRasterAttributeTable>', '  </PAMRasterBand>', '</PAMDataset>', '']
    aux = RunFolder(path.parent).raster_attributes(path)
    write_text_atomic(aux, "\n".join(lines))
    return aux
