#!/usr/bin/env bash
# Draws the README's picture of one planar cage edit with each coordinate type: replays
# ../shared/scenarios/woody-2d-cage-bend.json with mvc, harmonic, wachspress and barycentric
# against a fresh deformd on a free loopback port (scripts/loopback_server.sh), and renders the
# rest pose and the four results (with the bent cage) into docs/woody-2d-cage-bend.svg
# (scripts/render_svg.py).
#
#   scripts/ffd_pictures.sh [SHARED_DIR]     (default: ../shared)
set -euo pipefail
cd "$(dirname "$0")/.."
shared=${1:-../shared}
scenario=$shared/scenarios/woody-2d-cage-bend.json
[[ -f $scenario ]] || { echo "ffd_pictures: $scenario not found" >&2; exit 2; }
./scripts/build.sh deformd deformctl >&2
work=$(mktemp -d)
source scripts/loopback_server.sh
trap 'stop_loopback_server; rm -rf "$work"' EXIT
start_loopback_server
panels=(--panel rest "$shared/meshes/woody-2d.obj" --cage "$shared/meshes/cages/woody-2d-cage.obj")
for method in mvc harmonic wachspress barycentric; do
  ./build/bin/deformctl --server "$LOOPBACK_SERVER" replay "$scenario" --method "$method" --quiet \
    --out "$work/$method.obj" --controls-out "$work/cage.obj"
  panels+=(--panel "$method" "$work/$method.obj" --cage "$work/cage.obj")
done
python3 scripts/render_svg.py --out docs/woody-2d-cage-bend.svg "${panels[@]}"
echo "wrote docs/woody-2d-cage-bend.svg"
