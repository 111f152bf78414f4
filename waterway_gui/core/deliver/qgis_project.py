"""A QGIS project of a run folder (``inspection.qgs``) and the styles QGIS loads beside the
layers (``changes.qml``): what an inspector's colleague opens to see the run as the inspector
did, DOMs, change classes and the reviewed regions on top, in the run's CRS.

Paths in the project are relative (``./before_dom.tif``), so the run folder, or the export
folder that holds the same files, can be moved or shared as a whole. Written with the standard
library's ElementTree (writing XML needs no hardening; nothing here parses a user's XML).
"""

from __future__ import annotations

import json
import uuid
import warnings
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import rasterio
from pyproj import CRS

from ..atomic import write_text_atomic
from ..runfolder import RunFolder

QGIS_VERSION = "3.22.0-Białowieża"   # the oldest QGIS this project file is tested in (Debian 12)
REGION_FILL = "230,25,25,45"
REGION_OUTLINE = "200,0,0,255"


@dataclass
class Layer:
    """One layer of the project, bottom first."""

    path: Path
    name: str
    kind: str                 # "rgb", "rgba", "paletted", "classes", "gray", "polygons"
    visible: bool = True


def run_layers(run: RunFolder, root: Path | None = None) -> list[Layer]:
    """The layers of a run that exist, bottom first: DOMs, change rasters, regions, footprints.
    ``root``: the folder the project will sit in (files are looked up there)."""
    root = root or run.root
    here = RunFolder(root)
    after = here.after_dom_coreg if here.after_dom_coreg.exists() else here.dom("after")
    candidates = [
        Layer(here.dom("before"), "Before DOM", "rgb"),
        Layer(after, "After DOM (co-registered)" if after == here.after_dom_coreg else "After DOM", "rgb"),
        Layer(here.change_magnitude, "Change magnitude D", "gray", visible=False),
        Layer(here.change_mask, "Change mask", "paletted", visible=False),
        Layer(here.change_color, "Change classes", _classes_kind(here.change_color)),
        Layer(here.footprints("before"), "Before frame footprints", "polygons", visible=False),
        Layer(here.footprints("after"), "After frame footprints", "polygons", visible=False),
        Layer(here.changes_reviewed_geojson if here.changes_reviewed_geojson.exists() else here.changes_geojson,
              "Changed regions", "polygons"),
    ]
    return [c for c in candidates if c.path.exists()]


def _classes_kind(path: Path) -> str:
    """How the change classes raster is drawn: its class numbers through their colours
    ("classes"), or an RGBA raster of an earlier version ("rgba")."""
    if not path.exists():
        return "classes"
    with rasterio.open(path) as ds:
        return "rgba" if ds.count == 4 else "classes"


def _class_entries(path: Path) -> list[tuple[int, str, str]]:
    """(value, label, colour) of each change class: the colour from the raster's colour table,
    the label from the class bounds in ``change_legend.json`` beside it ("12.5 - 20.0 DN")."""
    with rasterio.open(path) as ds:
        table = ds.colormap(1)
    legend = RunFolder(path.parent).change_legend
    bounds, unit = [], ""
    if legend.exists():
        try:
            doc = json.loads(legend.read_text(encoding="utf-8"))
            bounds, unit = [float(b) for b in doc.get("bounds", [])], str(doc.get("unit", ""))
        except (ValueError, TypeError, OSError):
            bounds = []
    # The classes: as many as the bounds make, else the coloured entries (a TIFF table has 256).
    values = (range(1, len(bounds)) if len(bounds) > 1 else
              sorted(v for v, rgba in table.items() if v > 0 and any(rgba[:3])))
    out = []
    for value in values:
        label = (f"{bounds[value - 1]:.1f} - {bounds[value]:.1f} {unit}".strip()
                 if value < len(bounds) else f"class {value}")
        out.append((value, label, "#{:02x}{:02x}{:02x}".format(*table[value][:3])))
    return out


def _spatialrefsys(parent: ET.Element, epsg: int) -> None:
    crs = CRS.from_epsg(epsg)
    with warnings.catch_warnings():   # a PROJ string loses detail; QGIS reads the WKT first
        warnings.simplefilter("ignore", UserWarning)
        proj4 = crs.to_proj4() or ""
    srs = ET.SubElement(parent, "spatialrefsys")
    for tag, text in (("wkt", crs.to_wkt()), ("proj4", proj4), ("srsid", "0"),
                      ("srid", str(epsg)), ("authid", f"EPSG:{epsg}"), ("description", crs.name),
                      ("projectionacronym", ""), ("ellipsoidacronym", ""),
                      ("geographicflag", "true" if crs.is_geographic else "false")):
        ET.SubElement(srs, tag).text = text


def _options(parent: ET.Element, values: dict[str, str]) -> None:
    """Symbol-layer properties as QGIS 3.22 writes them: an Option map and the older props."""
    opt = ET.SubElement(parent, "Option", type="Map")
    for k, v in values.items():
        ET.SubElement(opt, "Option", name=k, type="QString", value=v)
    for k, v in values.items():
        ET.SubElement(parent, "prop", k=k, v=v)


def _fill_renderer(parent: ET.Element, fill: str, outline: str, width_mm: str) -> None:
    rend = ET.SubElement(parent, "renderer-v2", type="singleSymbol", symbollevels="0", enableorderby="0",
                         forceraster="0")
    symbols = ET.SubElement(rend, "symbols")
    sym = ET.SubElement(symbols, "symbol", type="fill", name="0", alpha="1", clip_to_extent="1", force_rhr="0")
    layer = ET.SubElement(sym, "layer", {"class": "SimpleFill", "enabled": "1", "pass": "0", "locked": "0"})
    _options(layer, {"color": fill, "outline_color": outline, "outline_style": "solid",
                     "outline_width": width_mm, "outline_width_unit": "MM", "style": "solid",
                     "joinstyle": "miter"})


def _raster_pipe(parent: ET.Element, layer: Layer) -> None:
    pipe = ET.SubElement(parent, "pipe")
    if layer.kind in ("rgb", "rgba"):
        # Band 4: the alpha of the RGBA classes; for a DOM, the internal mask, which QGIS's GDAL
        # provider exposes as a fourth band (without it, the area outside the coverage is black).
        r = ET.SubElement(pipe, "rasterrenderer", type="multibandcolor", opacity="1", redBand="1", greenBand="2",
                          blueBand="3", alphaBand="4")
        ET.SubElement(r, "rasterTransparency")
        for band in ("red", "green", "blue"):
            ce = ET.SubElement(r, f"{band}ContrastEnhancement")
            ET.SubElement(ce, "minValue").text = "0"
            ET.SubElement(ce, "maxValue").text = "255"
            ET.SubElement(ce, "algorithm").text = "NoEnhancement"
    elif layer.kind in ("paletted", "classes"):
        # The mask's one class, or the change classes with their colours and bounds of D.
        entries = [(1, "change", "#d7191c")] if layer.kind == "paletted" else _class_entries(layer.path)
        r = ET.SubElement(pipe, "rasterrenderer", type="paletted", opacity="1", band="1", alphaBand="-1")
        ET.SubElement(r, "rasterTransparency")
        pal = ET.SubElement(r, "colorPalette")
        ET.SubElement(pal, "paletteEntry", value="0", label="no change", alpha="0", color="#ffffff")
        for value, label, colour in entries:
            ET.SubElement(pal, "paletteEntry", value=str(value), label=label, alpha="255", color=colour)
    else:
        with rasterio.open(layer.path) as ds:
            stats = ds.tags(1)
        r = ET.SubElement(pipe, "rasterrenderer", type="singlebandgray", opacity="1", grayBand="1",
                          alphaBand="-1", gradient="BlackToWhite")
        ET.SubElement(r, "rasterTransparency")
        ce = ET.SubElement(r, "contrastEnhancement")
        ET.SubElement(ce, "minValue").text = "0"
        ET.SubElement(ce, "maxValue").text = str(stats.get("STATISTICS_MAXIMUM", "100"))
        ET.SubElement(ce, "algorithm").text = "StretchToMinimumMaximum"


def _layer_crs(layer: Layer) -> int:
    if layer.kind == "polygons":
        return 4326          # RFC 7946 GeoJSON
    with rasterio.open(layer.path) as ds:
        return int(ds.crs.to_epsg())


def _map_layer(parent: ET.Element, layer: Layer, lid: str, project_dir: Path) -> None:
    vector = layer.kind == "polygons"
    attrs = {"type": "vector", "geometry": "Polygon"} if vector else {"type": "raster"}
    ml = ET.SubElement(parent, "maplayer", attrs)
    ET.SubElement(ml, "id").text = lid
    ET.SubElement(ml, "datasource").text = "./" + layer.path.relative_to(project_dir).as_posix()
    ET.SubElement(ml, "layername").text = layer.name
    _spatialrefsys(ET.SubElement(ml, "srs"), _layer_crs(layer))
    if vector:
        ET.SubElement(ml, "provider", encoding="UTF-8").text = "ogr"
        if layer.path.name.endswith("footprints.geojson"):
            _fill_renderer(ml, "0,0,0,0", "80,160,230,255", "0.3")
        else:
            _fill_renderer(ml, REGION_FILL, REGION_OUTLINE, "0.6")
    else:
        ET.SubElement(ml, "provider").text = "gdal"
        _raster_pipe(ml, layer)


def project_xml(run_dir: str | Path, title: str, epsg: int, bounds: tuple[float, float, float, float]) -> str:
    """The ``.qgs`` document of the run folder ``run_dir`` (layers found there)."""
    root_dir = Path(run_dir)
    layers = run_layers(RunFolder(root_dir))
    qgis = ET.Element("qgis", projectname=title, version=QGIS_VERSION)
    ET.SubElement(qgis, "homePath", path="")
    ET.SubElement(qgis, "title").text = title
    _spatialrefsys(ET.SubElement(qgis, "projectCrs"), epsg)
    # Deterministic ids, long enough: QGIS 3.22 replaces ids of 10 characters or fewer by random ones.
    ids = [f"{lay.path.stem}_{uuid.uuid5(uuid.NAMESPACE_URL, lay.path.name).hex[:12]}" for lay in layers]
    tree = ET.SubElement(qgis, "layer-tree-group")
    ET.SubElement(tree, "customproperties")
    for lay, lid in reversed(list(zip(layers, ids))):           # the tree lists the top layer first
        ET.SubElement(tree, "layer-tree-layer", id=lid, name=lay.name,
                      source="./" + lay.path.relative_to(root_dir).as_posix(),
                      providerKey="ogr" if lay.kind == "polygons" else "gdal",
                      checked="Qt::Checked" if lay.visible else "Qt::Unchecked", expanded="0")
    canvas = ET.SubElement(qgis, "mapcanvas", name="theMapCanvas", annotationsVisible="1")
    ET.SubElement(canvas, "units").text = "degrees" if CRS.from_epsg(epsg).is_geographic else "meters"
    ext = ET.SubElement(canvas, "extent")
    for tag, v in zip(("xmin", "ymin", "xmax", "ymax"), bounds):
        ET.SubElement(ext, tag).text = repr(float(v))
    _spatialrefsys(ET.SubElement(canvas, "destinationsrs"), epsg)
    view = ET.SubElement(qgis, "ProjectViewSettings", UseProjectScales="0", rotation="0")
    ET.SubElement(view, "Scales")
    dve = ET.SubElement(view, "DefaultViewExtent", dict(zip(("xmin", "ymin", "xmax", "ymax"),
                                                            (repr(float(v)) for v in bounds))))
    _spatialrefsys(dve, epsg)
    pl = ET.SubElement(qgis, "projectlayers")
    for lay, lid in zip(layers, ids):
        _map_layer(pl, lay, lid, root_dir)
    props = ET.SubElement(qgis, "properties")
    paths = ET.SubElement(props, "Paths")
    ET.SubElement(paths, "Absolute", type="bool").text = "false"
    ET.SubElement(ET.SubElement(props, "SpatialRefSys"), "ProjectionsEnabled", type="int").text = "1"
    ET.indent(qgis)
    return ("<!DOCTYPE qgis PUBLIC 'http://mrcc.com/qgis.dtd' 'SYSTEM'>\n"
            + ET.tostring(qgis, encoding="unicode") + "\n")


def region_style_xml() -> str:
    """``changes.qml``: the style QGIS applies when ``changes.geojson`` is dragged in alone
    (otherwise an opaque random fill hides the map)."""
    qgis = ET.Element("qgis", version=QGIS_VERSION, styleCategories="Symbology")
    _fill_renderer(qgis, REGION_FILL, REGION_OUTLINE, "0.6")
    ET.indent(qgis)
    return "<!DOCTYPE qgis PUBLIC 'http://mrcc.com/qgis.dtd' 'SYSTEM'>\n" + ET.tostring(qgis, encoding="unicode") + "\n"


def write_qgis_project(run_dir: str | Path, title: str | None = None) -> Path | None:
    """Write ``inspection.qgs`` (and ``changes.qml`` when there are regions) in ``run_dir``,
    atomically; None when the folder holds no DOM yet."""
    run = RunFolder(run_dir)
    layers = run_layers(run)
    if not layers or layers[0].kind != "rgb":
        return None
    with rasterio.open(layers[0].path) as ds:
        epsg = int(ds.crs.to_epsg())
        b = ds.bounds
    for regions in (run.changes_geojson, run.changes_reviewed_geojson):
        if regions.exists():
            write_text_atomic(regions.with_suffix(".qml"), region_style_xml())
    path = run.qgis_project
    write_text_atomic(path, project_xml(run.root, title or run.root.name, epsg, (b.left, b.bottom, b.right, b.top)))
    return path
