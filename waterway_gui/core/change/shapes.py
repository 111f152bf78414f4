"""Region shapes: the polygons of labelled components traced on the ground, and what a region's
polygon gives (area, perimeter, centre, GeoJSON), shared by the labelling pass
(:mod:`.regions`), the threshold index (:mod:`.levels`) and detect."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import rasterio
import shapely
from rasterio.features import shapes
from scipy.ndimage import find_objects
from shapely.geometry import mapping

from ..survey.geodesy import WorkingCRS
from .options import Region, significance_of


@dataclass
class RegionShape:
    """What a region's polygon gives (the same for the same pixels, whatever the threshold)."""

    geometry: dict
    area_m2: float
    perimeter_m: float
    centroid: tuple[float, float]
    latlon: tuple[float, float]
    bbox: tuple[float, float, float, float]
    max_d: float = float("nan")
    dsum: float = float("nan")
    vertices: int = 0


def region_shape(geom, wcrs: WorkingCRS, half_px: float) -> RegionShape:
    """A region's polygon simplified to about half a pixel (area and shape kept to that), and
    its figures. Normalised first: the same region gives the same polygon whatever order its
    parts were joined in (row blocks, workers)."""
    poly = geom.normalize().simplify(half_px, preserve_topology=True)
    c = poly.centroid
    lat, lon = wcrs.to_geographic(c.x, c.y)
    return RegionShape(geojson(poly), float(poly.area), float(poly.length), (float(c.x), float(c.y)),
                       (float(lat), float(lon)), tuple(float(v) for v in poly.bounds),
                       vertices=int(shapely.get_num_coordinates(poly)))


def _rings(poly) -> tuple:
    return tuple(tuple(map(tuple, np.asarray(r.coords).tolist())) for r in (poly.exterior, *poly.interiors))


def geojson(geom) -> dict:
    """``shapely.geometry.mapping(geom)`` of a polygon or multipolygon (the same tuples),
    without its loop over every coordinate in Python; other geometries by ``mapping``."""
    if geom.geom_type == "Polygon" and not geom.is_empty:
        return {"type": "Polygon", "coordinates": _rings(geom)}
    if geom.geom_type == "MultiPolygon" and not any(g.is_empty for g in geom.geoms):
        return {"type": "MultiPolygon", "coordinates": [_rings(g) for g in geom.geoms]}
    return mapping(geom)


def make_region(s: RegionShape, n_px: float, dsum: float, dmax: float, threshold: float) -> Region:
    """A region of the list (id 0 until the list is ordered) from its shape and D's figures."""
    mean_d = float(dsum / n_px)
    return Region(0, s.area_m2, s.perimeter_m, s.centroid[0], s.centroid[1], s.latlon[0], s.latlon[1], mean_d,
                  float(dmax), s.bbox, s.geometry, significance=significance_of(s.area_m2, mean_d, threshold))


def order_regions(regions: list[Region]) -> list[Region]:
    """Most significant first (a stable sort: equal ones in raster order), numbered from 1."""
    regions.sort(key=lambda r: -r.significance)
    for k, r in enumerate(regions, start=1):
        r.id = k
    return regions


def component_polygons(lab: np.ndarray, gid: np.ndarray, transform: rasterio.Affine) -> dict[int, list]:
    """The polygons of a block's kept components (``lab``: 8-connected labels, ``gid``: region
    id per label, 0 where not kept) by region id, on the ground through the block's
    ``transform``. Each component is traced on its bounding box only: GDAL's polygonize scans
    every pixel it is given, and a 4 Mpx row block with a few regions took twice as long traced
    whole."""
    parts: dict[int, list] = {}
    with rasterio.Env():    # one GDAL environment for the block's traces, not one per trace
        for label, box in enumerate(find_objects(lab), start=1):
            if box is None or gid[label] == 0:
                continue
            rows, cols = box
            parts.setdefault(int(gid[label]), []).extend(
                trace_component(lab[box] == label, cols.start, rows.start, transform))
    return parts


def trace_component(inside: np.ndarray, c0: int, r0: int, transform: rasterio.Affine) -> list:
    """The polygons of one component, ``inside`` its bounding box at column ``c0`` and row ``r0``
    of a block whose ``transform`` is given. The traced pixel corners are put on the ground as
    GDAL would put them (x = c + col * a + row * b), so the polygons are the same as tracing the
    block at once."""
    return [polygon_of(g, c0, r0, transform) for g, _ in shapes(inside.view(np.uint8), mask=inside, connectivity=8)]


def polygon_of(g: dict, c0: int, r0: int, t: rasterio.Affine) -> shapely.Polygon:
    """A traced polygon (GeoJSON-like, in the traced image's pixel corners) moved by ``c0``
    columns and ``r0`` rows and put on the ground through ``t``. The rings are made from arrays
    (shapely's constructor from the traced tuples loops over every vertex in Python)."""

    def ring(coords: list) -> shapely.LinearRing:
        xy = np.asarray(coords, dtype=float)
        col, row = xy[:, 0] + c0, xy[:, 1] + r0
        return shapely.linearrings(np.column_stack([t.c + col * t.a + row * t.b, t.f + col * t.d + row * t.e]))

    rings = g["coordinates"]
    return shapely.Polygon(ring(rings[0]), [ring(r) for r in rings[1:]])
