#!/usr/bin/env bash
# Draws the README's pictures of the planar scenarios, replayed against a fresh deformd on a free
# loopback port (scripts/loopback_server.sh) and rendered by scripts/render_svg.py:
#   docs/woody-2d-cage-bend.svg   woody-2d-cage-bend with mvc, harmonic, wachspress and
#                                 barycentric coordinates (rest pose and results, with the cage);
#   docs/woody-2d-drag-rigidity.svg  woody-2d-drag's last frame with laplacian, arap2d and
#                                 arap2d refits=100, each triangle coloured by its distance to a
#                                 rotated copy of its rest shape, the handles marked.
#
#   scripts/planar_pictures.sh [SHARED_DIR]     (default: ../shared)
set -euo pipefail
cd "$(dirname "$0")/.."
shared=${1:-../shared}
cage_scenario=$shared/scenarios/woody-2d-cage-bend.json
drag_scenario=$shared/scenarios/woody-2d-drag.json
for f in "$cage_scenario" "$drag_scenario"; do
  [[ -f $f ]] || { echo "planar_pictures: $f not found" >&2; exit 2; }
done
./scripts/build.sh deformd deformctl >&2
work=$(mktemp -d)
source scripts/loopback_server.sh
trap 'stop_loopback_server; rm -rf "$work"' EXIT
start_loopback_server
replay() { ./build/bin/deformctl --server "$LOOPBACK_SERVER" replay "$@" --quiet; }

panels=(--panel rest "$shared/meshes/woody-2d.obj" --cage "$shared/meshes/cages/woody-2d-cage.obj")
for method in mvc harmonic wachspress barycentric; do
  replay "$cage_scenario" --method "$method" --out "$work/$method.obj" --controls-out "$work/cage.obj"
  panels+=(--panel "$method" "$work/$method.obj" --cage "$work/cage.obj")
done
python3 scripts/render_svg.py --out docs/woody-2d-cage-bend.svg "${panels[@]}"
echo "wrote docs/woody-2d-cage-bend.svg"

rest=$shared/meshes/woody-2d.obj
replay "$drag_scenario" --method laplacian --out "$work/laplacian.obj"
replay "$drag_scenario" --method arap2d --out "$work/arap2d.obj"
replay "$drag_scenario" --method arap2d --opt refits=100 --out "$work/arap2d-refits.obj"
python3 scripts/render_svg.py --out docs/woody-2d-drag-rigidity.svg --width 260 \
  --panel laplacian "$work/laplacian.obj" --rest "$rest" --handles "$drag_scenario" \
  --panel arap2d "$work/arap2d.obj" --rest "$rest" --handles "$drag_scenario" \
  --panel "arap2d refits=100" "$work/arap2d-refits.obj" --rest "$rest" --handles "$drag_scenario"
echo "wrote docs/woody-2d-drag-rigidity.svg"
