# PyInstaller spec: one-folder build holding both executables, `waterway-gui` (windowed) and
# `waterway-inspect` (console), that share one `_internal/` folder of libraries and data.
# Build with `packaging/build.sh` (Linux/macOS) or, on Windows, `pyinstaller packaging\waterway-gui.spec`
# from a venv where the project and PyInstaller are installed. Run from the repository root.
# -*- mode: python -*-

import sys
from pathlib import Path

from PyInstaller.utils.hooks import collect_data_files, collect_dynamic_libs, collect_submodules

ROOT = Path(SPECPATH).resolve().parent  # noqa: F821 (SPECPATH is set by PyInstaller)
ICONS = ROOT / "resources" / "icons"

# rasterio has no hook of its own: its Cython modules import each other at run time, and it
# finds GDAL's and PROJ's data next to its package (rasterio/gdal_data, rasterio/proj_data).
# isal's C modules import each other (isal_zlib needs igzip_lib) where PyInstaller cannot see it.
hiddenimports = collect_submodules("rasterio") + collect_submodules("isal") + [
    "waterway_gui.core.ortho.overviews",
    "waterway_gui.core.ortho.jobs",
    "waterway_gui.core.ortho.compose",   # worker-process tasks (imported by name in the workers)
    "waterway_gui.core.change.tasks",
    "pyproj.database",
    "reportlab.pdfbase._fontdata",
    "reportlab.graphics.barcode.common",
]
datas = (
    collect_data_files("rasterio")  # gdal_data/, proj_data/
    + collect_data_files("pyproj")  # proj.db and grids shipped with the wheel
    + collect_data_files("reportlab")  # standard font metrics, CID font maps
    + collect_data_files("waterway_gui")  # translations (.qm) and the application icon
)
binaries = collect_dynamic_libs("rasterio")

# Nothing in the application imports these; filterpy only mentions matplotlib in docstrings
# and plotting helpers that are never called.
excludes = [
    "matplotlib", "tkinter", "_tkinter", "IPython", "pytest", "hypothesis", "pypdf",
    "pyqtgraph.opengl", "OpenGL", "pyqtgraph.examples", "PySide6.QtWebEngineCore",
    "PySide6.Qt3DCore", "PySide6.QtQuick", "PySide6.QtQml", "PySide6.QtMultimedia",
]

icon = str(ICONS / "waterway-inspector.ico") if sys.platform == "win32" else None


def analysis(script: str) -> "Analysis":  # noqa: F821
    return Analysis(  # noqa: F821
        [str(ROOT / "packaging" / script)],
        pathex=[str(ROOT)],
        binaries=binaries,
        datas=datas,
        hiddenimports=hiddenimports,
        excludes=excludes,
        noarchive=False,
    )


gui_a = analysis("entry_gui.py")
cli_a = analysis("entry_cli.py")

gui_pyz = PYZ(gui_a.pure)  # noqa: F821
cli_pyz = PYZ(cli_a.pure)  # noqa: F821

gui_exe = EXE(  # noqa: F821
    gui_pyz, gui_a.scripts, [], exclude_binaries=True, name="waterway-gui",
    console=False, icon=icon, strip=False, upx=False,
)
cli_exe = EXE(  # noqa: F821
    cli_pyz, cli_a.scripts, [], exclude_binaries=True, name="waterway-inspect",
    console=True, icon=icon, strip=False, upx=False,
)

coll = COLLECT(  # noqa: F821
    gui_exe, gui_a.binaries, gui_a.datas,
    cli_exe, cli_a.binaries, cli_a.datas,
    strip=False, upx=False, name="waterway-inspector",
)

if sys.platform == "darwin":
    app = BUNDLE(  # noqa: F821
        coll, name="Waterway Inspector.app", icon=None,
        bundle_identifier="org.waterway-inspector.gui",
        info_plist={"CFBundleDocumentTypes": [{
            "CFBundleTypeName": "Waterway Inspector project",
            "CFBundleTypeExtensions": ["wwi"],
            "CFBundleTypeRole": "Editor",
        }]},
    )
