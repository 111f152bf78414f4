"""Render the application icon (SVG) to the PNG sizes of a freedesktop hicolor icon theme.

Run after changing ``waterway_gui/resources/icons/waterway-inspector.svg``:
``QT_QPA_PLATFORM=offscreen python tools/make_icons.py``. The PNGs go to
``resources/icons/hicolor/<N>x<N>/apps/`` (desktop integration, packaging), and a
multi-size ``.ico`` for Windows builds to ``resources/icons/waterway-inspector.ico``.
"""

from __future__ import annotations

import sys
from pathlib import Path

from PIL import Image
from PySide6.QtCore import Qt
from PySide6.QtGui import QGuiApplication, QImage, QPainter
from PySide6.QtSvg import QSvgRenderer

ROOT = Path(__file__).resolve().parents[1]
SVG = ROOT / "waterway_gui" / "resources" / "icons" / "waterway-inspector.svg"
OUT = ROOT / "resources" / "icons"
SIZES = (16, 24, 32, 48, 64, 128, 256)


def render(size: int) -> QImage:
    """The icon rasterised at ``size`` x ``size`` pixels with a transparent background."""
    img = QImage(size, size, QImage.Format_ARGB32)
    img.fill(Qt.transparent)
    painter = QPainter(img)
    painter.setRenderHint(QPainter.Antialiasing)
    QSvgRenderer(str(SVG)).render(painter)
    painter.end()
    return img


def main() -> int:
    """Write every size and the .ico; print what was written."""
    QGuiApplication.instance() or QGuiApplication(sys.argv[:1])
    for size in SIZES:
        target = OUT / "hicolor" / f"{size}x{size}" / "apps" / "waterway-inspector.png"
        target.parent.mkdir(parents=True, exist_ok=True)
        if not render(size).save(str(target)):
            raise SystemExit(f"could not write {target}")
        print(target.relative_to(ROOT))
    big = Image.open(OUT / "hicolor" / "256x256" / "apps" / "waterway-inspector.png")
    big.save(OUT / "waterway-inspector.ico", sizes=[(s, s) for s in (16, 24, 32, 48, 64, 128, 256)])
    print((OUT / "waterway-inspector.ico").relative_to(ROOT))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
