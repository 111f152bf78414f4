"""Maps and figures of the PDF reports: a DOM (with the change overlay) rendered for a world
rectangle, the map flowable with its vector frame, ticks, scale bar and north arrow, the change
legend and the EKF innovation chart.

Kept apart from the report texts so the change and survey reports share one map renderer; this
module imports neither of them.
"""

from __future__ import annotations

import io
import math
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
from reportlab.platypus import Flowable, Table, TableStyle

from ..change.outputs import legend_classes
from ..runfiles import read_residual_rows
from ..runfolder import RunFolder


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


def render_map(run_dir: Path, layer: str, bounds=None, max_px: int = 1400, alpha: float = 0.85) -> MapImage:
    """``before``, ``after`` or ``change`` (after DOM with the coloured change overlay)."""
    names = RunFolder(run_dir)
    dom = names.display_dom("before" if layer == "before" else "after")
    data, mask, b = _read(dom, bounds, max_px)
    rgb = np.moveaxis(data[:3], 0, 2).astype(np.float32)
    rgb[~mask] = 255.0
    if layer == "change":
        col = class_colours(names.change_color, _read(names.change_color, b, max_px, Resampling.nearest)[0])
        col = np.asarray(Image.fromarray(col).resize((rgb.shape[1], rgb.shape[0]), Image.NEAREST))
        a = (col[..., 3:4] / 255.0) * alpha
        rgb = rgb * (1 - a) + col[..., :3] * a
    return MapImage(np.clip(rgb, 0, 255).astype(np.uint8), b)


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
                 title: str | None = None, max_height: float | None = None, font: str | None = None) -> None:
        super().__init__()
        self.font = font
        self.img = img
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
        buf = io.BytesIO()
        Image.fromarray(self.img.rgb).save(buf, "PNG")
        buf.seek(0)
        from reportlab.lib.utils import ImageReader

        c.drawImage(ImageReader(buf), x0, y0, self.width, self.height)
        c.setStrokeColor(colors.black)
        c.setLineWidth(0.6)
        c.rect(x0, y0, self.width, self.height)
        xmin, ymin, xmax, ymax = self.img.bounds
        sx = self.width / (xmax - xmin)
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
