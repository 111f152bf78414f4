#!/usr/bin/env sh
# Register the unpacked Waterway Inspector with the desktop of the current user: menu entry,
# icons and the .wwi project file type. Run from anywhere: ./install-desktop.sh [--uninstall]
set -eu
HERE="$(cd "$(dirname "$0")" && pwd)"
DATA="${XDG_DATA_HOME:-$HOME/.local/share}"
if [ "${1:-}" = "--uninstall" ]; then
    rm -f "$DATA/applications/waterway-inspector.desktop" "$DATA/mime/packages/waterway-inspector.xml"
    find "$DATA/icons/hicolor" -name 'waterway-inspector.*' -delete 2>/dev/null || true
else
    mkdir -p "$DATA/applications" "$DATA/mime/packages" "$DATA/icons/hicolor/scalable/apps"
    sed -e "s|^Exec=waterway-gui|Exec=\"$HERE/waterway-gui\"|" -e "s|^TryExec=waterway-gui|TryExec=$HERE/waterway-gui|" \
        "$HERE/share/applications/waterway-inspector.desktop" > "$DATA/applications/waterway-inspector.desktop"
    cp "$HERE/share/mime/packages/waterway-inspector.xml" "$DATA/mime/packages/"
    cp -r "$HERE/share/icons-hicolor/." "$DATA/icons/hicolor/"
    cp "$HERE/share/waterway-inspector.svg" "$DATA/icons/hicolor/scalable/apps/"
fi
command -v update-mime-database >/dev/null 2>&1 && update-mime-database "$DATA/mime" || true
command -v update-desktop-database >/dev/null 2>&1 && update-desktop-database "$DATA/applications" || true
command -v gtk-update-icon-cache >/dev/null 2>&1 && gtk-update-icon-cache -q -t "$DATA/icons/hicolor" || true
echo "done: $DATA/applications/waterway-inspector.desktop"
