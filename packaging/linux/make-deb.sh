#!/usr/bin/env bash
# Wrap the one-folder build in a Debian package: packaging/linux/make-deb.sh APP_DIR VERSION OUT_DIR
# Installs to /opt/waterway-inspector, with /usr/bin links, menu entry, icons and the .wwi type.
set -euo pipefail
APP="$1"; VERSION="$2"; OUT="$3"
cd "$(dirname "$0")/../.."
ARCH="$(dpkg --print-architecture)"
STAGE="$(mktemp -d)/waterway-inspector_${VERSION}_${ARCH}"
mkdir -p "$STAGE/DEBIAN" "$STAGE/opt" "$STAGE/usr/bin" "$STAGE/usr/share/applications" \
    "$STAGE/usr/share/mime/packages" "$STAGE/usr/share/icons/hicolor/scalable/apps"
cp -a "$APP" "$STAGE/opt/waterway-inspector"
rm -rf "$STAGE/opt/waterway-inspector/share" "$STAGE/opt/waterway-inspector/install-desktop.sh"
ln -s /opt/waterway-inspector/waterway-gui "$STAGE/usr/bin/waterway-gui"
ln -s /opt/waterway-inspector/waterway-inspect "$STAGE/usr/bin/waterway-inspect"
cp resources/linux/waterway-inspector.desktop "$STAGE/usr/share/applications/"
cp resources/linux/waterway-inspector-mime.xml "$STAGE/usr/share/mime/packages/waterway-inspector.xml"
cp -r resources/icons/hicolor/. "$STAGE/usr/share/icons/hicolor/"
cp waterway_gui/resources/icons/waterway-inspector.svg "$STAGE/usr/share/icons/hicolor/scalable/apps/"
SIZE_KB="$(du -sk "$STAGE" | cut -f1)"
# Qt's xcb platform plugin and OpenGL come from the system, as on every desktop.
cat > "$STAGE/DEBIAN/control" <<CONTROL
Package: waterway-inspector
Version: $VERSION
Section: science
Priority: optional
Architecture: $ARCH
Installed-Size: $SIZE_KB
Depends: libc6 (>= 2.28), libegl1, libgl1, libfontconfig1, libfreetype6, libxkbcommon0, libxkbcommon-x11-0, libdbus-1-3, libxcb-cursor0, libxcb-icccm4, libxcb-keysyms1, libxcb-image0, libxcb-render-util0, libxcb-shape0, libxcb-randr0, libxcb-xkb1
Maintainer: Waterway Inspector developers <waterway-inspector@users.noreply.github.com>
Description: UAV waterway inspection: POS refinement, orthophotos, change detection
 Refines low-precision drone POS with an extended Kalman filter using the few
 tie points of a 10 % overlap survey, builds orthophoto mosaics (GeoTIFF) and
 detects changes between two epochs by multi-band difference, with a desktop
 application for review and PDF change reports.
CONTROL
cat > "$STAGE/DEBIAN/postinst" <<'POSTINST'
#!/bin/sh
set -e
command -v update-mime-database >/dev/null 2>&1 && update-mime-database /usr/share/mime || true
command -v update-desktop-database >/dev/null 2>&1 && update-desktop-database -q /usr/share/applications || true
command -v gtk-update-icon-cache >/dev/null 2>&1 && gtk-update-icon-cache -q -t /usr/share/icons/hicolor || true
POSTINST
cp "$STAGE/DEBIAN/postinst" "$STAGE/DEBIAN/postrm"
chmod 0755 "$STAGE/DEBIAN/postinst" "$STAGE/DEBIAN/postrm"
DEB="$OUT/waterway-inspector_${VERSION}_${ARCH}.deb"
dpkg-deb --build --root-owner-group -Zxz "$STAGE" "$DEB.partial" >/dev/null
mv "$DEB.partial" "$DEB"
rm -rf "$(dirname "$STAGE")"
echo "deb:     $DEB ($(du -sh "$DEB" | cut -f1))"
