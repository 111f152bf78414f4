#!/usr/bin/env bash
# Smoke test of the frozen application: build it (skip with --no-build), then, in a clean
# environment (no venv, no PYTHONPATH, a fresh HOME, offscreen Qt), run the frozen CLI's demo
# and the frozen GUI's --demo --screenshot, check the outputs and print start-up times.
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD="${WATERWAY_BUILD_DIR:-$(pwd)/build/packaging}"
if [ "${1:-}" != "--no-build" ]; then
    packaging/build.sh
fi
APP="$BUILD/dist/waterway-inspector"
CHECK_PY="$BUILD/venv/bin/python"
TMP="$(mktemp -d)"
# Removed on exit (a CI machine keeps every run's otherwise); WATERWAY_SMOKE_KEEP=1 keeps them.
if [ -z "${WATERWAY_SMOKE_KEEP:-}" ]; then
    trap 'rm -rf "$TMP"' EXIT
fi
mkdir -p "$TMP/home"
clean() {
    env -i HOME="$TMP/home" PATH=/usr/bin:/bin LANG=C.UTF-8 QT_QPA_PLATFORM=offscreen \
        WATERWAY_DEMO_DIR="$TMP/gui-demo" "$@"
}
elapsed() { awk -v a="$1" -v b="$EPOCHREALTIME" 'BEGIN { printf "%.2f", b - a }'; }

echo "== bundle: $APP ($(du -sh "$APP" | cut -f1))"
# Bundled libraries find each other by soname once loaded; give ldd the same view, so that
# what it still cannot find is what the bundle expects from the system.
libdirs="$(find "$APP/_internal" -name '*.so*' -printf '%h\n' | sort -u | paste -sd:)"
missing="$(find "$APP/_internal" -name '*.so*' -exec env LD_LIBRARY_PATH="$libdirs" ldd {} + 2>/dev/null \
    | grep 'not found' | awk '{print $1}' | sort -u || true)"
if [ -n "$missing" ]; then
    echo "system libraries the bundle expects from the desktop (not bundled, as with any Qt app):"
    echo "$missing" | sed 's/^/    /'
fi

t0=$EPOCHREALTIME
clean "$APP/waterway-inspect" --version
echo "== frozen CLI start-up (--version): $(elapsed "$t0") s"

t0=$EPOCHREALTIME
clean timeout 1200 "$APP/waterway-inspect" demo "$TMP/cli-demo" | tee "$TMP/cli-demo.log"
echo "== frozen CLI demo: $(elapsed "$t0") s"

# The executor's worker processes are spawned from the frozen executable itself (the demo's DOMs
# are small enough to be built in process): a DOM with two workers asked for.
t0=$EPOCHREALTIME
clean timeout 600 "$APP/waterway-inspect" ortho "$TMP/cli-demo/survey/before" --workers 2 \
    --pos "$TMP/cli-demo/before_pos_refined.csv" --out "$TMP/workers-dom.tif"
"$CHECK_PY" -c "
import sys, rasterio
with rasterio.open(sys.argv[1]) as ds:
    cover = (ds.read_masks(1, out_shape=(ds.height // 8, ds.width // 8)) > 0).mean()
assert cover > 0.3, cover
print(f'DOM from 2 frozen worker processes: {cover:.0%} covered')" "$TMP/workers-dom.tif"
echo "== frozen CLI ortho with 2 worker processes: $(elapsed "$t0") s"

# The GUI opens the run folder the frozen CLI demo wrote (simulating and running the demo a
# second time inside the GUI would double the smoke test's time; pytest covers that path).
t0=$EPOCHREALTIME
clean timeout 300 "$APP/waterway-gui" "$TMP/cli-demo" --screenshot "$TMP/gui-demo.png" --size 1366x768
echo "== frozen GUI start-up with the CLI demo's run folder (+0.4 s screenshot delay): $(elapsed "$t0") s"

t0=$EPOCHREALTIME
clean timeout 300 "$APP/waterway-gui" --screenshot "$TMP/gui-empty.png" --size 1366x768
echo "== frozen GUI start-up to an empty main window (+0.4 s screenshot delay): $(elapsed "$t0") s"

t0=$EPOCHREALTIME
clean timeout 300 "$APP/waterway-gui" "$TMP/cli-demo" --mode swipe --screenshot "$TMP/gui-open.png" --size 1366x768
echo "== frozen GUI start-up with the demo run in swipe mode (+0.4 s screenshot delay): $(elapsed "$t0") s"

"$CHECK_PY" packaging/check_frozen.py "$TMP/cli-demo" "$TMP/gui-demo.png" "$TMP/gui-open.png"
if command -v desktop-file-validate >/dev/null 2>&1; then
    desktop-file-validate resources/linux/waterway-inspector.desktop && echo "desktop file valid"
fi
if [ -n "${WATERWAY_SMOKE_KEEP:-}" ]; then
    echo "smoke outputs kept in $TMP"
else
    echo "smoke outputs in $TMP (removed on exit; WATERWAY_SMOKE_KEEP=1 keeps them)"
fi
