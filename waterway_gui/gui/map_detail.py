"""The map's detail layers: the visible window of the DOMs and change rasters read at the
screen's resolution in a thread, shown over the overview-resolution layers when the view is
zoomed in further than those resolve (large DOMs)."""

from __future__ import annotations

import threading

import numpy as np
import pyqtgraph as pg
from PySide6.QtCore import QRectF, QTimer
from rasterio.enums import Resampling

from ..core.runfolder import RunFolder
from .rundata import read_view


def world_rect(bounds: tuple[float, float, float, float]) -> QRectF:
    """The world rectangle of ``bounds`` (xmin, ymin, xmax, ymax)."""
    return QRectF(bounds[0], bounds[1], bounds[2] - bounds[0], bounds[3] - bounds[1])


class DetailLayers:
    """The detail layers of :class:`.mapview.MapView` (a mixin: it uses the view's plot, view box,
    base and overlay layers, data, lookup table, composition and its ``detail_ready`` and
    ``detail_failed`` signals)."""

    def _init_detail(self) -> None:
        """The two detail layers, over the base and the overlay, and the timer that asks for a
        read once the view has stopped moving."""
        self.detail = pg.ImageItem()
        self.detail_overlay = pg.ImageItem()
        self.plot.addItem(self.detail)
        self.plot.addItem(self.detail_overlay)
        self.detail_views: tuple | None = None
        self.detail_error: str | None = None
        self.detail_d8: np.ndarray | None = None
        self._detail_request = 0
        self._detail_timer = QTimer(self)
        self._detail_timer.setSingleShot(True)
        self._detail_timer.setInterval(150)
        self._detail_timer.timeout.connect(self.request_detail)
        self.detail_ready.connect(self._detail_arrived)
        self.vb.sigRangeChanged.connect(lambda *_: self._detail_timer.start())

    def needs_detail(self) -> tuple[float, float, float, float] | None:
        """The visible world rectangle if the overview-resolution layers are coarser than the
        screen there (else None)."""
        d = self.data
        ref = (d.before or d.after) if d else None
        if ref is None or self.width() < 10:
            return None
        r = self.vb.viewRect()
        x0, y0 = max(r.left(), ref.bounds[0]), max(r.top(), ref.bounds[1])
        x1, y1 = min(r.right(), ref.bounds[2]), min(r.bottom(), ref.bounds[3])
        if x1 <= x0 or y1 <= y0:
            return None
        screen_px = r.width() / max(self.vb.width(), 1.0)
        native = float(d.gsd or 0.0) or ref.pixel
        if ref.pixel <= 1.25 * max(screen_px, native):
            return None
        return (x0, y0, x1, y1)

    def request_detail(self, bounds: tuple[float, float, float, float] | None = None) -> None:
        """Read the visible window (or ``bounds``) of the DOMs and change rasters in a thread,
        at the screen's resolution at most (newest request wins)."""
        bounds = bounds or self.needs_detail()
        self._detail_request += 1
        if bounds is None:
            self._clear_detail()
            return
        n, run_dir = self._detail_request, self.data.run_dir
        size = int(max(self.vb.width(), self.vb.height()) * 1.2)

        def work() -> None:
            try:
                views = []
                folder = RunFolder(run_dir)
                for path, res in ((folder.dom("before"), Resampling.average),
                                  (folder.display_dom("after"), Resampling.average),
                                  (folder.change_magnitude, Resampling.nearest),
                                  (folder.change_mask, Resampling.nearest)):
                    views.append(read_view(path, bounds, max_size=size, resampling=res) if path.exists() else None)
            except Exception as exc:  # noqa: BLE001 - a missing detail only leaves the overview shown
                self.detail_error = f"{type(exc).__name__}: {exc}"
                self.detail_failed.emit(self.detail_error)
                return
            self.detail_ready.emit(n, tuple(views))

        threading.Thread(target=work, daemon=True).start()

    def _detail_arrived(self, n: int, views: tuple) -> None:
        if n != self._detail_request or self.data is None:
            return
        b, a, mag, mask = views
        self.detail_views = (b, a, mag, mask)
        self.detail_d8 = None
        if mag is not None and mask is not None and mag.data.shape == mask.data.shape:
            d8 = np.clip(np.rint(np.nan_to_num(mag.data.astype(np.float32), nan=0.0)), 0, 255).astype(np.uint8)
            d8[mask.data == 255] = 0
            self.detail_d8 = d8
        self._compose_detail()

    def _compose_detail(self) -> None:
        if self.detail_views is None:
            return
        b, a, mag, mask = self.detail_views
        ref = b or a
        if ref is None:
            return
        valid = (mask.data != 255) if mask is not None else None
        if valid is not None and valid.shape != ref.data.shape[:2]:
            valid = None
        img = self._compose(b, a, self.detail_d8 if valid is not None else None, valid)
        self.detail.setImage(img[::-1], autoLevels=False, levels=(0, 255))
        self.detail.setRect(world_rect(ref.bounds))
        self.detail.setVisible(self.base.isVisible())
        if self.detail_d8 is not None:
            self.detail_overlay.setImage(self.detail_d8[::-1], autoLevels=False, levels=(0, 255), lut=self.lut)
            self.detail_overlay.setRect(world_rect(mag.bounds))
            self.detail_overlay.setVisible(self.overlay.isVisible())
        self.sync_detail()

    def sync_detail(self) -> None:
        """Keep the detail layers in the visibility, opacity and order of the layers they refine."""
        has = self.detail_views is not None
        for item, parent in ((self.detail, self.base), (self.detail_overlay, self.overlay)):
            item.setVisible(has and parent.isVisible())
            item.setOpacity(parent.opacity())
            item.setZValue(parent.zValue() + 1)
        if self.detail_d8 is None:
            self.detail_overlay.setVisible(False)

    def _clear_detail(self) -> None:
        self.detail_views, self.detail_d8 = None, None
        self.detail.setVisible(False)
        self.detail_overlay.setVisible(False)
