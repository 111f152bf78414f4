#!/usr/bin/env bash
# Build the frozen one-folder application with PyInstaller, in a virtual environment of its own.
#   packaging/build.sh          -> build/packaging/dist/waterway-inspector/ and a .tar.gz beside it
#   packaging/build.sh --deb    -> also a Debian package (needs dpkg-deb)
# WATERWAY_BUILD_DIR overrides the build folder; PYTHON the interpreter (3.11 or newer).
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT="$(pwd)"
BUILD="${WATERWAY_BUILD_DIR:-$ROOT/build/packaging}"
PYTHON="${PYTHON:-python3}"
WANT_DEB=0
for arg in "$@"; do
    case "$arg" in
        --deb) WANT_DEB=1 ;;
        *) echo "usage: packaging/build.sh [--deb]" >&2; exit 2 ;;
    esac
done

VERSION="$("$PYTHON" -c 'import re,sys; print(re.search(r"__version__ = \"([^\"]+)\"", open("waterway_gui/__init__.py").read()).group(1))')"
ARCH="$(uname -m)"
mkdir -p "$BUILD"
if [ ! -x "$BUILD/venv/bin/python" ]; then
    "$PYTHON" -m venv "$BUILD/venv"
fi
"$BUILD/venv/bin/python" -m pip install -q --upgrade pip
"$BUILD/venv/bin/python" -m pip install -q '.[gui]' 'pyinstaller>=6.10'
# A regular (non-editable) install of this very tree, so PyInstaller collects it from site-packages.
"$BUILD/venv/bin/python" -m pip install -q --force-reinstall --no-deps .

"$BUILD/venv/bin/pyinstaller" --noconfirm --clean --log-level WARN \
    --distpath "$BUILD/dist" --workpath "$BUILD/work" packaging/waterway-gui.spec

APP="$BUILD/dist/waterway-inspector"
# Desktop integration files travel with the folder; install-desktop.sh registers them per user.
mkdir -p "$APP/share/applications" "$APP/share/mime/packages"
cp -r resources/icons/hicolor "$APP/share/icons-hicolor"
cp waterway_gui/resources/icons/waterway-inspector.svg "$APP/share/waterway-inspector.svg"
cp resources/linux/waterway-inspector.desktop "$APP/share/applications/"
cp resources/linux/waterway-inspector-mime.xml "$APP/share/mime/packages/waterway-inspector.xml"
cp packaging/linux/install-desktop.sh "$APP/"
cp LICENSE README.md "$APP/"

TARBALL="$BUILD/waterway-inspector-$VERSION-linux-$ARCH.tar.gz"
tar -C "$BUILD/dist" -czf "$TARBALL.partial" waterway-inspector
mv "$TARBALL.partial" "$TARBALL"
echo "folder:  $APP ($(du -sh "$APP" | cut -f1))"
echo "archive: $TARBALL ($(du -sh "$TARBALL" | cut -f1))"

if [ "$WANT_DEB" = 1 ]; then
    packaging/linux/make-deb.sh "$APP" "$VERSION" "$BUILD"
fi
