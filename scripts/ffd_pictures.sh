#!/usr/bin/env bash
# Draws the README's picture of one planar cage edit with each coordinate type: replays
# ../shared/scenarios/woody-2d-cage-bend.json with mvc, harmonic, wachspress and barycentric
# against a fresh deformd on a free loopback port, and renders the rest pose and the four
# results (with the bent cage) into docs/woody-2d-cage-bend.svg (scripts/render_svg.py).
#
#   scripts/ffd_pictures.sh [SHARED_DIR]     (default: ../shared)
set -euo pipefail
cd "$(dirname "$0")/.."
shared=${1:-../shared}
scenario=$shared/scenarios/woody-2d-cage-bend.json
[[ -f $scenario ]] || { echo "ffd_pictures: $scenario not found" >&2; exit 2; }
./scripts/build.sh deformd deformctl >&2
work=$(mktemp -d)
port=$((50300 + RANDOM % 500))
./build/bin/deformd --address "127.0.0.1:$port" --metrics-address "" --log-level warn &
server=$!
trap 'kill $server 2>/dev/null; wait $server 2>/dev/null; rm -rf "$work"' EXIT
for _ in $(seq 50); do
  ./build/bin/deformctl --server "127.0.0.1:$port" health >/dev/null 2>&1 && break
  sleep 0.1
done
panels=(--panel rest "$shared/meshes/woody-2d.obj" --cage "$shared/meshes/cages/woody-2d-cage.obj")
for method in mvc harmonic wachspress barycentric; do
  ./build/bin/deformctl --server "127.0.0.1:$port" replay "$scenario" --method "$method" --quiet \
    --out "$work/$method.obj" --controls-out "$work/cage.obj"
  panels+=(--panel "$method" "$work/$method.obj" --cage "$work/cage.obj")
done
python3 scripts/render_svg.py --out docs/woody-2d-cage-bend.svg "${panels[@]}"
echo "wrote docs/woody-2d-cage-bend.svg"
