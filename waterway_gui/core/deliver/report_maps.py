"""Maps and figures of the PDF reports: a DOM (with the change overlay) rendered for a world
rectangle, the map flowable with its vector frame, ticks, scale bar, north arrow and region
outlines with their numbers, the change legend and the EKF innovation chart.

Map images go into the PDF as JPEG at print resolution (:data:`PRINT_DPI`): a lossless image of
a textured DOM costs about 1 MB per 500 x 500 px, and a report of a large reach would not fit in
an e-mail.

Kept apart from the report texts so the change and survey reports share one map renderer; this
module imports neither of them.
"""

from __future__ import annotations

import io
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import rasterio
from PIL import Image
from rasterio.enums import Resampling
from reportlab.graphics.charts.barcharts import VerticalBarChart
from reportlab.graphics.shapes import Drawing, String
from reportlab.lib import colors
from reportlab.lib.units import mm
from reportlab.lib.utils import ImageReader
from reportlab.platypus import Flowable, Table, TableStyle
from shapely.geometry import box
from shapely.geometry.base import BaseGeometry

from ..change.outputs import legend_classes
from ..runfiles import read_residual_rows
from ..runfolder import RunFolder

PRINT_DPI = 250       # map images are resampled to at most this many pixels per inch on the page
JPEG_QUALITY = 85
OUTLINE_COLOUR = colors.Color(0.0, 0.35, 1.0)


@dataclass
class Outline:
    """A region drawn on a map: its polygon (map coordinates), its number, and whether it is the
    region the map is about (a heavier line)."""

    geometry: BaseGeometry
    label: str | None = None
    emphasis: bool = False


@dataclass
class MapImage:
    """An RGB image covering a world rectangle (row 0 = north)."""

    rgb: np.ndarray
    bounds: tuple[float, float, float, float]


def _read(path: Path, bounds=None, max_px: int = 1400, resampling=Resampling.average):
    """``path`` over ``bounds`` (None: all of it) at most ``max_px`` wide and high, with its
    validity; outside the raster is empty. The part inside the raster is read through its
    overviews: a boundless read goes through a warped VRT which, inside a ``rasterio.Env``,
    read a 285 Mpx DOM at full resolution (35 s instead of 0.3 s in the pipeline's report)."""
    with rasterio.open(path) as ds:
        full = rasterio.windows.Window(0, 0, ds.width, ds.height)
        win = (full if bounds is None else
               rasterio.windows.from_bounds(*bounds, transform=ds.transform).round_offsets().round_lengths())
        scale = max(win.width / max_px, win.height / max_px, 1.0)
        h, w = max(int(win.height / scale), 1), max(int(win.width / scale), 1)
        data = np.zeros((ds.count, h, w), ds.dtypes[0])
        mask = np.zeros((h, w), bool)
        c0, r0 = max(win.col_off, 0), max(win.row_off, 0)
        c1, r1 = min(win.col_off + win.width, ds.width), min(win.row_off + win.height, ds.height)
        # The output pixels the inside covers (rounded to whole output pixels).
        oc0, oc1 = (int(round((c - win.col_off) * w / win.width)) for c in (c0, c1))
        or0, or1 = (int(round((r - win.row_off) * h / win.height)) for r in (r0, r1))
        if oc1 > oc0 and or1 > or0:
            inner = rasterio.windows.Window(c0, r0, c1 - c0, r1 - r0)
            data[:, or0:or1, oc0:oc1] = ds.read(window=inner, out_shape=(ds.count, or1 - or0, oc1 - oc0),
                                                resampling=resampling)
            mask[or0:or1, oc0:oc1] = ds.read_masks(1, window=inner, out_shape=(or1 - or0, oc1 - oc0)) > 0
        b = rasterio.windows.bounds(win, ds.transform)
    return data, mask, (b[0], b[1], b[2], b[3])


MAP_BAND_ROWS = 128


def render_map(run_dir: Path, layer: str, bounds=None, max_px: int = 1400, alpha: float = 0.85) -> MapImage:
    """``before``, ``after`` or ``change`` (after DOM with the coloured change overlay)."""
    names = RunFolder(run_dir)
    dom = names.display_dom("before" if layer == "before" else "after")
    data, mask, b = _read(dom, bounds, max_px)
    h, w = mask.shape
    col = None
    if layer == "change":
        col = class_colours(names.change_color, _read(names.change_color, b, max_px, Resampling.nearest)[0])
        col = np.asarray(Image.fromarray(col).resize((w, h), Image.NEAREST))
    # Blended band by band (the same arithmetic, pixel for pixel): the whole map's float64
    # blend took 178 MB for a 1600 x 1533 px overview, more the squarer the survey.
    out = np.empty((h, w, 3), np.uint8)
    for r0 in range(0, h, MAP_BAND_ROWS):
        rows = slice(r0, r0 + MAP_BAND_ROWS)
        rgb = np.moveaxis(data[:3, rows], 0, 2).astype(np.float32)
        rgb[~mask[rows]] = 255.0
        if col is not None:
            a = (col[rows, :, 3:4] / 255.0) * alpha
            rgb = rgb * (1 - a) + col[rows, :, :3] * a
        out[rows] = np.clip(rgb, 0, 255).astype(np.uint8)
    return MapImage(out, b)


def class_colours(path: Path, data: np.ndarray) -> np.ndarray:
    """The (h, w, 4) RGBA colours of the change classes read from ``path``: its class numbers
    through its colour table, no change (its nodata) clear; an RGBA raster of an earlier
    version as it is."""
    if data.shape[0] == 4:
        return np.moveaxis(data, 0, 2)
    with rasterio.open(path) as ds:
        table, nodata = ds.colormap(1), ds.nodata
    lut = np.zeros((256, 4), np.uint8)
    for value, rgba in table.items():
        lut[value] = rgba
    lut[0 if nodata is None else int(nodata), 3] = 0   # no change: clear (TIFF tables hold no alpha)
    return lut[data[0]]


def _nice(x: float) -> float:
    e = 10 ** np.floor(np.log10(x))
    for m in (1, 2, 5, 10):
        if m * e >= x:
            return float(m * e)
    return float(10 * e)


class MapFlowable(Flowable):
    """A map image with a frame, coordinate ticks, scale bar and north arrow in vector."""

    def __init__(self, img: MapImage, width: float, epsg: int | None = None, ticks: bool = True,
                 title: str | None = None, max_height: float | None = None, font: str | None = None,
                 outlines: Sequence[Outline] = ()) -> None:
        super().__init__()
        self.font = font
        self.img = img
        self.outlines = outlines
        h, w = img.rgb.shape[:2]
        if max_height is not None and width * h / w > max_height:
            width = max_height * w / h
        self.width = width
        self.height = width * h / w
        self.epsg, self.ticks, self.title = epsg, ticks, title
        self.pad = 9 * mm if ticks else 0

    def wrap(self, aw, ah):
        return self.width + self.pad, self.height + self.pad + (4 * mm if self.title else 0)

    def draw(self) -> None:
        c = self.canv
        x0, y0 = self.pad, self.pad
        c.drawImage(ImageReader(print_jpeg(self.img.rgb, self.width)), x0, y0, self.width, self.height)
        xmin, ymin, xmax, ymax = self.img.bounds
        sx = self.width / (xmax - xmin)
        if self.outlines:
            self._draw_outlines(x0, y0, sx)
        c.setStrokeColor(colors.black)
        c.setLineWidth(0.6)
        c.rect(x0, y0, self.width, self.height)
        if self.title:
            c.setFont(self.font or "Helvetica-Bold", 8)
            c.drawString(x0, y0 + self.height + 1.5 * mm, self.title)
        if self.ticks:
            c.setFont("Helvetica", 6)
            step = _nice((xmax - xmin) / 4)
            for e in np.arange(np.ceil(xmin / step) * step, xmax, step):
                x = x0 + (e - xmin) * sx
                c.line(x, y0, x, y0 - 1.5 * mm)
                c.drawCentredString(x, y0 - 4 * mm, f"{e:.0f}")
            for n in np.arange(np.ceil(ymin / step) * step, ymax, step):
                y = y0 + (n - ymin) * sx
                c.line(x0, y, x0 - 1.5 * mm, y)
                c.saveState()
                c.translate(x0 - 2.5 * mm, y)
                c.rotate(90)
                c.drawCentredString(0, 0, f"{n:.0f}")
                c.restoreState()
        # Scale bar: a round length near a fifth of the width.
        length = _nice((xmax - xmin) / 5)
        bar = length * sx
        bx, by = x0 + 3 * mm, y0 + 3 * mm
        c.setFillColor(colors.white)
        c.rect(bx - 1.5 * mm, by - 1.5 * mm, bar + 3 * mm, 6 * mm, stroke=0, fill=1)
        c.setFillColor(colors.black)
        c.rect(bx, by, bar / 2, 1.2 * mm, stroke=1, fill=1)
        c.rect(bx + bar / 2, by, bar / 2, 1.2 * mm, stroke=1, fill=0)
        c.setFont("Helvetica", 6)
        c.drawString(bx, by + 2 * mm, f"0        {length:g} m")
        # North arrow (the grid is north-up).
        ax, ay = x0 + self.width - 7 * mm, y0 + self.height - 11 * mm
        c.setFillColor(colors.white)
        c.circle(ax, ay + 3 * mm, 4.5 * mm, stroke=0, fill=1)
        c.setFillColor(colors.black)
        p = c.beginPath()
        p.moveTo(ax, ay + 6.5 * mm)
        p.lineTo(ax - 2 * mm, ay)
        p.lineTo(ax, ay + 1.2 * mm)
        p.lineTo(ax + 2 * mm, ay)
        p.close()
        c.drawPath(p, stroke=0, fill=1)
        c.setFont("Helvetica-Bold", 6)
        c.drawCentredString(ax, ay - 2.5 * mm, "N")
        if self.epsg:
            c.setFont("Helvetica", 6)
            c.drawRightString(x0 + self.width - 1 * mm, y0 + 1.2 * mm, f"EPSG:{self.epsg}")


    def _draw_outlines(self, x0: float, y0: float, sx: float) -> None:
        """The regions' outlines, clipped to the map, and their numbers in white boxes (a number
        with no free corner is left out: the table lists every region)."""
        c = self.canv
        xmin, ymin, xmax, ymax = self.img.bounds
        sy = self.height / (ymax - ymin)
        view = box(xmin, ymin, xmax, ymax)

        def page(x: float, y: float) -> tuple[float, float]:
            return x0 + (x - xmin) * sx, y0 + (y - ymin) * sy

        c.saveState()
        clip = c.beginPath()
        clip.rect(x0, y0, self.width, self.height)
        c.clipPath(clip, stroke=0, fill=0)
        c.setStrokeColor(OUTLINE_COLOUR)
        shown = [o for o in self.outlines if o.geometry.intersects(view)]
        for o in shown:
            c.setLineWidth(1.4 if o.emphasis else 0.7)
            for ring in _rings(o.geometry):
                p = c.beginPath()
                for k, (x, y) in enumerate(ring):
                    (p.moveTo if k == 0 else p.lineTo)(*page(x, y))
                p.close()
                c.drawPath(p, stroke=1, fill=0)
        c.restoreState()
        placed: list[tuple[float, float, float, float]] = []
        c.setFont("Helvetica-Bold", 6.5)
        for o in shown:
            if not o.label:
                continue
            w, h = c.stringWidth(o.label, "Helvetica-Bold", 6.5) + 2, 8.0
            rect = self._label_place(o.geometry.bounds, w, h, page, placed)
            if rect is None:
                continue
            placed.append(rect)
            px, py = rect[:2]
            c.setFillColor(colors.white)
            c.setStrokeColor(OUTLINE_COLOUR)
            c.setLineWidth(0.5)
            c.rect(px, py, w, h, stroke=1, fill=1)
            c.setFillColor(colors.black)
            c.drawCentredString(px + w / 2, py + 2, o.label)

    def _label_place(self, bounds: tuple[float, float, float, float], w: float, h: float,
                     page: Callable[[float, float], tuple[float, float]],
                     placed: list[tuple[float, float, float, float]]) -> tuple[float, float, float, float] | None:
        """Where a region's number goes: beside a corner of its box (up right first), inside the
        map and clear of the numbers already placed; None if every corner is taken."""
        gx0, gy0, gx1, gy1 = bounds
        (left, bottom), (right, top) = page(gx0, gy0), page(gx1, gy1)
        x_lo, y_lo = self.pad + 1, self.pad + 1
        x_hi, y_hi = self.pad + self.width - w - 1, self.pad + self.height - h - 1
        for px, py in ((right + 1, top + 1), (right + 1, bottom - h - 1), (left - w - 1, top + 1),
                       (left - w - 1, bottom - h - 1)):
            px, py = min(max(px, x_lo), x_hi), min(max(py, y_lo), y_hi)
            rect = (px, py, px + w, py + h)
            if not any(rect[0] < r[2] and r[0] < rect[2] and rect[1] < r[3] and r[1] < rect[3] for r in placed):
                return rect
        return None


def _rings(geom: BaseGeometry) -> list[list[tuple[float, float]]]:
    """The exterior and interior rings of a polygon or multipolygon."""
    polys = getattr(geom, "geoms", [geom])
    return [list(r.coords) for p in polys if p.geom_type == "Polygon" for r in (p.exterior, *p.interiors)]


def print_jpeg(rgb: np.ndarray, width_pt: float, dpi: float = PRINT_DPI) -> io.BytesIO:
    """``rgb`` as a JPEG of at most ``dpi`` pixels per inch when drawn ``width_pt`` points wide."""
    img = Image.fromarray(rgb)
    most = max(1, int(round(width_pt / 72.0 * dpi)))
    if img.width > most:
        img = img.resize((most, max(1, round(img.height * most / img.width))), Image.LANCZOS)
    buf = io.BytesIO()
    img.save(buf, "JPEG", quality=JPEG_QUALITY, optimize=True)
    buf.seek(0)
    return buf


def _legend(bounds: list[float], T=lambda t: t, font: str = "Helvetica") -> Table:
    """The change classes (:func:`~..change.outputs.legend_classes`, as the GUI shows them)."""
    cells, styles = [], []
    for k, (label, c) in enumerate(legend_classes(bounds)):
        cells.append(["", f"D {label}" + (T(" and above") if k == len(bounds) - 2 else "")])
        styles.append(("BACKGROUND", (0, k), (0, k), colors.Color(c[0] / 255, c[1] / 255, c[2] / 255)))
    t = Table(cells, colWidths=[6 * mm, 52 * mm], rowHeights=4.5 * mm)
    t.setStyle(TableStyle(styles + [("FONTSIZE", (0, 0), (-1, -1), 7), ("FONTNAME", (0, 0), (-1, -1), font),
                                    ("BOX", (0, 0), (0, -1), 0.3, colors.grey)]))
    return t


def _residual_chart(run_dir: Path, width: float, T=lambda t: t, font: str = "Helvetica") -> Drawing | None:
    """EKF innovation per exposure of both epochs, side by side in one drawing (one line of the page)."""
    series = []
    for name in ("before", "after"):
        path = RunFolder(run_dir).residuals(name)
        if path.exists():
            vals = [v if math.isfinite(v := float(r["innovation_px"] or "nan")) else 0.0
                    for r in read_residual_rows(path)]
            if vals:
                series.append((name, vals))
    if not series:
        return None
    d = Drawing(width, 32 * mm)
    part = width / len(series)
    for k, (name, vals) in enumerate(series):
        ch = VerticalBarChart()
        ch.x, ch.y, ch.width, ch.height = k * part + 10 * mm, 6 * mm, part - 14 * mm, 22 * mm
        ch.data = [vals]
        ch.bars[0].fillColor = colors.Color(0.35, 0.6, 0.85)
        ch.categoryAxis.visibleLabels = False
        ch.valueAxis.valueMin = 0
        ch.valueAxis.labels.fontSize = 6
        d.add(ch)
        d.add(String(k * part + 10 * mm, 29 * mm,
                     T("{0}: EKF innovation per exposure (px, before the update)").format(T(name)),
                     fontSize=7, fontName=font))
    return d
