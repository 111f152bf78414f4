"""Open a project in QGIS itself and render it (run by the Python that has QGIS's bindings,
Debian's python3-qgis, as a child of the tests: it cannot be imported into the project's venv).

Usage: python3 qgis_render.py PROJECT.qgs OUT_DIR WIDTH HEIGHT
Writes OUT_DIR/all.png (the visible layers), OUT_DIR/<layer id>.png (each raster layer alone) and
prints one JSON object: the project's CRS, each layer's validity, CRS, extent and visibility.
"""

import json
import os
import sys

os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")

from qgis.core import (  # noqa: E402
    QgsApplication,
    QgsMapRendererParallelJob,
    QgsMapSettings,
    QgsProject,
    QgsRectangle,
)
from qgis.PyQt.QtCore import QSize  # noqa: E402
from qgis.PyQt.QtGui import QColor  # noqa: E402


def render(project, layers, extent, size, path):
    settings = QgsMapSettings()
    settings.setLayers(layers)
    settings.setDestinationCrs(project.crs())
    settings.setExtent(extent)
    settings.setOutputSize(size)
    settings.setBackgroundColor(QColor(255, 255, 255))
    job = QgsMapRendererParallelJob(settings)
    job.start()
    job.waitForFinished()
    job.renderedImage().save(path)
    return [e.message for e in job.errors()]


def main(argv):
    project_path, out_dir, w, h = argv[1], argv[2], int(argv[3]), int(argv[4])
    QgsApplication.setPrefixPath("/usr", True)
    app = QgsApplication([], False)
    app.initQgis()
    project = QgsProject.instance()
    ok = project.read(project_path)
    root = project.layerTreeRoot()
    order = [n.layer() for n in root.findLayers()][::-1]            # bottom first
    visible = [n.layer() for n in root.findLayers() if n.isVisible()]   # top first, as QgsMapSettings wants
    canvas = project.viewSettings().defaultViewExtent()
    extent = QgsRectangle(canvas) if not canvas.isEmpty() else order[0].extent()
    size = QSize(w, h)
    report = {"read": ok, "crs": project.crs().authid(), "title": project.title(),
              "extent": [extent.xMinimum(), extent.yMinimum(), extent.xMaximum(), extent.yMaximum()],
              "layers": [], "errors": []}
    for lay in order:
        report["layers"].append({"id": lay.id(), "name": lay.name(), "valid": lay.isValid(),
                                 "crs": lay.crs().authid(), "source": lay.source(),
                                 "visible": lay in visible, "type": lay.type().name if hasattr(lay.type(), "name")
                                 else str(lay.type())})
        if lay.isValid() and lay.type() == lay.RasterLayer:
            report["errors"] += render(project, [lay], extent, size, os.path.join(out_dir, f"{lay.id()}.png"))
    report["errors"] += render(project, visible, extent, size, os.path.join(out_dir, "all.png"))
    print(json.dumps(report))
    app.exitQgis()


if __name__ == "__main__":
    main(sys.argv)
