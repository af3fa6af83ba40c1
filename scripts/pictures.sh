#!/usr/bin/env bash
# Draws the README's rest/deformed pair of armadillo-wave with deform-view's headless mode: the
# scenario replayed by deformctl against a fresh deformd on a free loopback port, then both
# poses rendered offscreen (EGL, Mesa) with the feet (fixed, blue) and hands (handles, orange)
# highlighted, into docs/images/armadillo-wave-{rest,deformed}.png. With xvfb-run, also the
# editor's window during a scripted drag of the same scenario (docs/images/deform-view-window.png).
#
#   scripts/pictures.sh [SHARED_DIR]     (default: ../shared, else /work/shared)
set -euo pipefail
cd "$(dirname "$0")/.."
shared=${1:-../shared}
[[ -d $shared/scenarios || ! -d /work/shared/scenarios ]] || shared=/work/shared
scenario=$shared/scenarios/armadillo-wave.json
[[ -f $scenario ]] || { echo "pictures: $scenario not found" >&2; exit 2; }
DEFORM_JOBS=${DEFORM_JOBS:-1} ./scripts/build.sh deformd deformctl deform-view >&2
work=$(mktemp -d)
source scripts/loopback_server.sh
trap 'stop_loopback_server; rm -rf "$work"' EXIT
start_loopback_server
./build/bin/deformctl --server "$LOOPBACK_SERVER" replay "$scenario" --quiet --out "$work/deformed.obj"
mkdir -p docs/images
# Both framed on the rest pose's bounds, so that the pair lines up.
view=(--headless --size 480x480 --groups-from "$scenario" --fit "$shared/meshes/armadillo.obj")
./build/bin/deform-view "${view[@]}" --screenshot docs/images/armadillo-wave-rest.png \
  "$shared/meshes/armadillo.obj"
./build/bin/deform-view "${view[@]}" --screenshot docs/images/armadillo-wave-deformed.png \
  "$work/deformed.obj"
ls -l docs/images/armadillo-wave-rest.png docs/images/armadillo-wave-deformed.png
if command -v xvfb-run >/dev/null; then
  printf '%s\n' "load $scenario" "connect $LOOPBACK_SERVER" "drag 30 -40" "wait frames 1" \
    "wait 1500" "screenshot-window docs/images/deform-view-window.png" >"$work/window.txt"
  LIBGL_ALWAYS_SOFTWARE=1 xvfb-run -a -s "-screen 0 1280x1024x24" \
    ./build/bin/deform-view --size 1040x600 --script "$work/window.txt" 2>/dev/null
  ls -l docs/images/deform-view-window.png
fi
