"""The central map: DOMs with pan/zoom, a before/after swipe, the change overlay rendered through
a 256-entry lookup table, frame footprints and exposure markers, all in world coordinates."""

from __future__ import annotations

import numpy as np
import pyqtgraph as pg
from PySide6.QtCore import QRectF, Qt, Signal
from PySide6.QtGui import QColor, QGuiApplication
from PySide6.QtWidgets import QMenu

from ..core.change import colour_lut
from .map_detail import DetailLayers, world_rect
from .rundata import RasterView, RunData

pg.setConfigOptions(imageAxisOrder="row-major", antialias=True)
MODES = ("before", "swipe", "after", "difference")


class MetreAxis(pg.AxisItem):
    """Axis with plain metre labels (no scientific notation for UTM coordinates)."""

    def __init__(self, *args, **kw) -> None:
        super().__init__(*args, **kw)
        self.enableAutoSIPrefix(False)

    def tickStrings(self, values, scale, spacing):
        return [f"{v:.0f}" for v in values]


def metre_axes() -> dict:
    return {"bottom": MetreAxis("bottom"), "left": MetreAxis("left")}


class MapView(DetailLayers, pg.GraphicsLayoutWidget):
    """World-coordinate map (x = easting, y = northing, north up)."""

    cursor_moved = Signal(float, float)
    detail_ready = Signal(int, object)  # request number, (before, after, magnitude, mask) views
    detail_failed = Signal(str)  # why the visible window could not be read (the overview stays)
    sketch_finished = Signal(str, list)  # "polygon" | "line", [(easting, northing), ...]
    sketch_changed = Signal(int)  # number of points so far (-1: sketch ended)

    def __init__(self, parent=None) -> None:
        super().__init__(parent)
        self.setBackground(QColor(40, 44, 52))
        self.plot = self.addPlot(axisItems=metre_axes())
        self.plot.setAspectLocked(True)
        self.plot.showGrid(x=False, y=False)
        self.plot.getAxis("bottom").setLabel(self.tr("Easting (m)"))
        self.plot.getAxis("left").setLabel(self.tr("Northing (m)"))
        self.vb = self.plot.getViewBox()
        self.base = pg.ImageItem()
        self.overlay = pg.ImageItem()
        self.base.setZValue(0)
        self.overlay.setZValue(10)
        self.plot.addItem(self.base)
        self.plot.addItem(self.overlay)
        self._init_detail()
        self.divider = pg.InfiniteLine(angle=90, movable=True, pen=pg.mkPen("w", width=2),
                                       hoverPen=pg.mkPen("y", width=3))
        self.divider.setZValue(30)
        self.divider.setVisible(False)
        self.plot.addItem(self.divider)
        # The swipe's sides, named at the top of the view on either side of the divider.
        self.side_labels = {
            "before": pg.TextItem(self.tr("◀ before"), color="w", fill=pg.mkBrush(0, 0, 0, 170), anchor=(1, 0)),
            "after": pg.TextItem(self.tr("after ▶"), color="w", fill=pg.mkBrush(0, 0, 0, 170), anchor=(0, 0))}
        for label in self.side_labels.values():
            label.setZValue(35)
            label.setVisible(False)
            self.plot.addItem(label)
        self.divider.sigPositionChanged.connect(self._place_side_labels)
        self.vb.sigRangeChanged.connect(self._keep_divider_in_view)
        self.footprint_items: list[pg.PlotDataItem] = []
        self.highlight = pg.PlotDataItem(pen=pg.mkPen((0, 230, 255), width=3), connect="finite")
        self.highlight.setZValue(40)
        self.plot.addItem(self.highlight)
        self.sketch_item = pg.PlotDataItem(pen=pg.mkPen((255, 235, 59), width=2, style=Qt.DashLine),
                                           symbol="o", symbolSize=7, symbolBrush=(255, 235, 59))
        self.sketch_item.setZValue(50)
        self.plot.addItem(self.sketch_item)
        self.sketch_kind: str | None = None
        self.sketch_points: list[tuple[float, float]] = []
        self.mode = "after"
        self.data: RunData | None = None
        self.d8: np.ndarray | None = None
        self.lut = np.zeros((256, 4), np.uint8)
        self.divider.sigPositionChanged.connect(self.compose)
        self.scene().sigMouseMoved.connect(self._mouse)
        self.scene().sigMouseClicked.connect(self._clicked)
        # A map's right-click menu, not pyqtgraph's plot menu (Transforms, Downsample, FFT…).
        self.plot.setMenuEnabled(False)
        self.vb.setMenuEnabled(False)
        self.context_actions: list[str] = []

    def set_data(self, data: RunData) -> None:
        """Show a run: DOMs, change magnitude and footprints."""
        self.data = data
        self._clear_detail()
        ref = data.before or data.after
        if ref is None:
            return
        if data.magnitude is not None:
            d = np.nan_to_num(data.magnitude.data.astype(np.float32), nan=0.0)
            d8 = np.clip(np.rint(d), 0, 255).astype(np.uint8)
            if data.mask_valid is not None:
                d8[~data.mask_valid] = 0
            self.d8 = d8
        self.divider.setValue((ref.bounds[0] + ref.bounds[2]) / 2)
        self._draw_footprints()
        self.compose()
        self.vb.setRange(world_rect(ref.bounds), padding=0.02)

    def _draw_footprints(self) -> None:
        for it in self.footprint_items:
            self.plot.removeItem(it)
        self.footprint_items = []
        if not self.data:
            return
        colours = {"before": (120, 200, 255, 160), "after": (255, 200, 120, 160)}
        for name, ep in self.data.epochs.items():
            # One item per epoch, polygons separated by NaN: cheap to add and to draw.
            polys = [np.vstack([p, [[np.nan, np.nan]]]) for p in ep.footprints if len(p)]
            if not polys:
                continue
            xy = np.vstack(polys)
            it = pg.PlotDataItem(xy[:, 0], xy[:, 1], pen=pg.mkPen(colours[name], width=1), connect="finite")
            it.setZValue(20)
            self.plot.addItem(it)
            self.footprint_items.append(it)

    def set_footprints_visible(self, visible: bool) -> None:
        for it in self.footprint_items:
            it.setVisible(visible)

    def set_mode(self, mode: str) -> None:
        """before | swipe | after | difference."""
        self.mode = mode
        self.divider.setVisible(mode == "swipe")
        for label in self.side_labels.values():
            label.setVisible(mode == "swipe")
        self._keep_divider_in_view()
        self._place_side_labels()
        self.compose()

    def _keep_divider_in_view(self, *_args) -> None:
        """In swipe mode the divider is never left outside the view: after a zoom or pan that
        loses it, it comes back to the middle of what is shown."""
        if self.mode != "swipe" or self.data is None:
            return
        r = self.vb.viewRect()
        if not r.left() < self.divider.value() < r.right():
            self.divider.setValue(r.center().x())
        else:
            self._place_side_labels()

    def _place_side_labels(self, *_args) -> None:
        """The before/after names at the top of the view, either side of the divider."""
        if self.mode != "swipe":
            return
        r = self.vb.viewRect()
        x, top = self.divider.value(), max(r.top(), r.bottom())
        for label in self.side_labels.values():
            label.setPos(x, top)

    def divider_column(self, view: RasterView) -> int:
        """Column of ``view`` at the divider's easting."""
        x = self.divider.value()
        return int(np.clip((x - view.bounds[0]) / view.pixel, 0, view.data.shape[1]))

    def composed(self) -> np.ndarray | None:
        """The RGB(A) array the base layer shows in the current mode (row 0 = north)."""
        d = self.data
        if d is None:
            return None
        return self._compose(d.before, d.after, self.d8, d.mask_valid)

    def _compose(self, b: RasterView | None, a: RasterView | None, d8: np.ndarray | None,
                 valid: np.ndarray | None) -> np.ndarray:
        if self.mode == "difference" and d8 is not None and valid is not None and d8.shape == valid.shape:
            g = np.clip(d8.astype(np.float32) * 3, 0, 255).astype(np.uint8)
            return np.dstack([g, g, g, np.where(valid, 255, 0).astype(np.uint8)])
        if self.mode == "before" or (a is None and b is not None):
            return _rgba(b)
        if self.mode == "after" or b is None:
            return _rgba(a)
        if b.data.shape != a.data.shape:
            return _rgba(a)
        out = _rgba(b)
        col = self.divider_column(b)
        out[:, col:] = _rgba(a)[:, col:]
        return out

    def compose(self) -> None:
        """Redraw the base layer for the mode and divider position."""
        img = self.composed()
        if img is None:
            return
        view = self.data.before or self.data.after
        self.base.setImage(img[::-1], autoLevels=False, levels=(0, 255))
        self.base.setRect(world_rect(view.bounds))
        self._overlay()
        self._compose_detail()

    def set_lut(self, lut: np.ndarray) -> None:
        """New change colours: only the 256-entry table changes, not the data."""
        self.lut = lut
        self._overlay()
        if self.detail_d8 is not None and self.detail.isVisible():
            self.detail_overlay.setImage(self.detail_d8[::-1], autoLevels=False, levels=(0, 255), lut=self.lut)

    def _overlay(self) -> None:
        if self.d8 is None or self.data is None or self.data.magnitude is None:
            return
        self.overlay.setImage(self.d8[::-1], autoLevels=False, levels=(0, 255), lut=self.lut)
        self.overlay.setRect(world_rect(self.data.magnitude.bounds))

    def threshold_lut(self, threshold: float, bounds: list[float] | None = None) -> np.ndarray:
        """LUT for a threshold: the colours of the change classes ``bounds`` (those of the
        legend), clear at and below the threshold (the pixels a region is grown to below it are
        coloured in the change classes raster only)."""
        b = list(bounds) if bounds and len(bounds) > 1 else list(np.linspace(threshold, threshold + 60, 6))
        lut = colour_lut(b)
        lut[(np.arange(len(lut)) + 0.5) <= threshold, 3] = 0
        return lut

    def highlight_polygon(self, poly: np.ndarray | None) -> None:
        if poly is None or not len(poly):
            self.highlight.setData([], [])
        else:
            self.highlight.setData(poly[:, 0], poly[:, 1])

    def zoom_to(self, bounds, pad: float = 0.5) -> None:
        """Show a region's bounding box with a margin; in swipe mode the divider goes through
        the region's middle, before on its left, after on its right."""
        w, h = bounds[2] - bounds[0], bounds[3] - bounds[1]
        m = max(w, h) * pad + 5
        if self.mode == "swipe":
            self.divider.setValue((bounds[0] + bounds[2]) / 2)
        self.vb.setRange(QRectF(bounds[0] - m, bounds[1] - m, w + 2 * m, h + 2 * m), padding=0)

    # -- sketching: a polygon (a region drawn by hand) or a polyline (a cut line) ---------------
    def start_sketch(self, kind: str) -> None:
        """Collect points from left clicks; double click or Enter ends, Backspace undoes, Esc cancels."""
        self.sketch_kind, self.sketch_points = kind, []
        self.sketch_item.setData([], [])
        self.setCursor(Qt.CrossCursor)
        self.setFocus()
        self.sketch_changed.emit(0)

    def add_sketch_point(self, x: float, y: float) -> None:
        if self.sketch_kind is None:
            return
        self.sketch_points.append((float(x), float(y)))
        self._draw_sketch()

    def finish_sketch(self) -> None:
        """End the sketch and hand its points on (nothing if too few for its kind)."""
        kind, pts = self.sketch_kind, list(self.sketch_points)
        self.cancel_sketch()
        if kind is not None and len(pts) >= (3 if kind == "polygon" else 2):
            self.sketch_finished.emit(kind, pts)

    def cancel_sketch(self) -> None:
        self.sketch_kind, self.sketch_points = None, []
        self.sketch_item.setData([], [])
        self.unsetCursor()
        self.sketch_changed.emit(-1)

    def _draw_sketch(self) -> None:
        pts = list(self.sketch_points)
        if self.sketch_kind == "polygon" and len(pts) > 2:
            pts.append(pts[0])
        xy = np.asarray(pts, float).reshape(-1, 2)
        self.sketch_item.setData(xy[:, 0], xy[:, 1])
        self.sketch_changed.emit(len(self.sketch_points))

    def _clicked(self, ev) -> None:
        if ev.button() == Qt.RightButton and self.sketch_kind is None:
            if self.plot.sceneBoundingRect().contains(ev.scenePos()):
                ev.accept()
                p = self.vb.mapSceneToView(ev.scenePos())
                self.context_menu(p.x(), p.y()).popup(ev.screenPos().toPoint())
            return
        if self.sketch_kind is None or ev.button() != Qt.LeftButton:
            return
        if not self.plot.sceneBoundingRect().contains(ev.scenePos()):
            return
        ev.accept()
        if ev.double():
            return  # handled by mouseDoubleClickEvent
        p = self.vb.mapSceneToView(ev.scenePos())
        self.add_sketch_point(p.x(), p.y())

    def layer_bounds(self) -> dict[str, tuple[float, float, float, float]]:
        """World rectangles of the layers shown: the DOMs, the change map, the changed regions."""
        d = self.data
        out = {}
        if d is None:
            return out
        for key, view in (("before", d.before), ("after", d.after), ("change", d.magnitude)):
            if view is not None:
                out[key] = view.bounds
        keys = ("bbox_xmin", "bbox_ymin", "bbox_xmax", "bbox_ymax")
        boxes = [r for r in d.regions if all(r.get(k) not in (None, "") for k in keys)]
        if boxes:
            b = np.array([[float(r[k]) for k in keys] for r in boxes])
            out["regions"] = (b[:, 0].min(), b[:, 1].min(), b[:, 2].max(), b[:, 3].max())
        if out:
            a = np.array(list(out.values()))
            out["full"] = (a[:, 0].min(), a[:, 1].min(), a[:, 2].max(), a[:, 3].max())
        return out

    def zoom_to_layer(self, bounds: tuple[float, float, float, float]) -> None:
        """Show a layer's world rectangle (with a small margin)."""
        self.vb.setRange(QRectF(bounds[0], bounds[1], bounds[2] - bounds[0], bounds[3] - bounds[1]), padding=0.02)

    def coordinate_text(self, e: float, n: float) -> str:
        """A clicked point as text for the clipboard: easting, northing in the map CRS, and
        latitude, longitude (WGS 84)."""
        from ..core.survey.geodesy import WorkingCRS

        if self.data is None:
            return f"{e:.2f}, {n:.2f}"
        lat, lon = WorkingCRS(self.data.epsg).to_geographic(e, n)
        return f"{e:.2f}, {n:.2f} (EPSG:{self.data.epsg}); {float(lat):.7f}, {float(lon):.7f} (lat, lon)"

    def context_menu(self, e: float, n: float) -> QMenu:
        """Zoom to a layer or the full extent; copy the coordinate under the cursor."""
        menu = QMenu(self)
        names = {"full": self.tr("Zoom to full extent"), "before": self.tr("Zoom to the before DOM"),
                 "after": self.tr("Zoom to the after DOM"), "change": self.tr("Zoom to the change map"),
                 "regions": self.tr("Zoom to the changed regions")}
        bounds = self.layer_bounds()
        for key in ("full", "before", "after", "change", "regions"):
            if key in bounds:
                act = menu.addAction(names[key])
                act.triggered.connect(lambda _=False, b=bounds[key]: self.zoom_to_layer(b))
        menu.addSeparator()
        text = self.coordinate_text(e, n)
        copy = menu.addAction(self.tr("Copy coordinate") + f"  {e:.1f}, {n:.1f}")
        copy.triggered.connect(lambda: QGuiApplication.clipboard().setText(text))
        self.context_actions = [a.text() for a in menu.actions() if a.text()]
        return menu

    def mouseDoubleClickEvent(self, ev) -> None:
        """A double click ends a sketch (Qt turns the second press of a double click into this
        event, so the click before it has already placed the last point)."""
        if self.sketch_kind is not None and ev.button() == Qt.LeftButton:
            ev.accept()
            self.finish_sketch()
            return
        super().mouseDoubleClickEvent(ev)

    def keyPressEvent(self, ev) -> None:
        """Sketch keys (Enter, Backspace, Esc) while sketching; else arrow keys nudge the swipe
        divider (Shift: ten times further)."""
        if self.sketch_kind is not None:
            if ev.key() in (Qt.Key_Return, Qt.Key_Enter):
                self.finish_sketch()
            elif ev.key() == Qt.Key_Escape:
                self.cancel_sketch()
            elif ev.key() == Qt.Key_Backspace and self.sketch_points:
                self.sketch_points.pop()
                self._draw_sketch()
            else:
                super().keyPressEvent(ev)
                return
            ev.accept()
            return
        if self.mode == "swipe" and ev.key() in (Qt.Key_Left, Qt.Key_Right) and self.data:
            view = self.data.before or self.data.after
            step = view.pixel * (10 if ev.modifiers() & Qt.ShiftModifier else 1) * 4
            self.divider.setValue(self.divider.value() + (step if ev.key() == Qt.Key_Right else -step))
            ev.accept()
            return
        super().keyPressEvent(ev)

    def _mouse(self, pos) -> None:
        if self.plot.sceneBoundingRect().contains(pos):
            p = self.vb.mapSceneToView(pos)
            self.cursor_moved.emit(p.x(), p.y())

    def value_at(self, e: float, n: float) -> str:
        """Text for the status bar: D and RGB under the cursor."""
        d = self.data
        if d is None:
            return ""
        parts = []
        for name, view in (("D", d.magnitude), ("after", d.after)):
            if view is None:
                continue
            c = int((e - view.bounds[0]) / view.pixel)
            r = int((view.bounds[3] - n) / view.pixel)
            if 0 <= r < view.data.shape[0] and 0 <= c < view.data.shape[1] and view.valid[r, c]:
                v = view.data[r, c]
                parts.append(f"{name} {float(v):.1f}" if np.ndim(v) == 0 else f"{name} RGB {tuple(int(x) for x in v[:3])}")
        return "  ".join(parts)


def _rgba(view: RasterView | None) -> np.ndarray:
    if view is None:
        return np.zeros((1, 1, 4), np.uint8)
    rgb = view.data if view.data.ndim == 3 else np.dstack([view.data] * 3)
    return np.dstack([rgb[..., :3], np.where(view.valid, 255, 0).astype(np.uint8)]).copy()
