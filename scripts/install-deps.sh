#!/usr/bin/env bash
# Installs everything deformd, deformctl and the test suite need, from Debian 12's packages.
# Idempotent and non-interactive: packages already present are left alone, and apt is only
# contacted when something is missing. Used by the README commands, .ci/run and docker/Dockerfile.
set -euo pipefail

# Build tools and libraries. Why each non-obvious one is here:
#   libsuitesparse-dev  CHOLMOD supernodal Cholesky (the sparse solver, see core/linalg)
#   libopenblas-dev     fast BLAS for CHOLMOD's supernodal kernels (reference BLAS is ~5x slower)
#   nlohmann-json3-dev  scenario files and JSON reports (client, tests)
#   libcli11-dev        sub-command command lines with --help everywhere (deformd, deformctl)
#   prometheus-cpp-dev  the /metrics endpoint
#   libseccomp-dev      system-call filter of the sandboxed Draco decoder child (server/draco_sandbox.cpp)
#   libtomlplusplus-dev deformd --config FILE (TOML; server/config.cpp)
#   libssl-dev          SHA-256 and CRYPTO_memcmp: constant-time bearer token checks (server/auth.cpp)
#   pybind11-dev        deformclient._codec, the frame decoder of the Python client (client/python/ext)
#   python3-dev         Python headers for that extension
#   python3-numpy       the Python client's positions and grid states are numpy arrays
#   python3-pip         installs client/python (offline: --no-index --no-build-isolation)
#   python3-setuptools  the build backend of client/python/pyproject.toml
#   python3-wheel       setuptools 66 needs it to build the wheel that pip installs
#   libglfw3-dev        deform-view's window and input (client/viewer)
#   libimgui-dev        deform-view's panels (Dear ImGui; its GLFW/OpenGL 3 backends are in its docs)
#   libegl-dev          deform-view --headless: an OpenGL context without a display (EGL surfaceless)
#   libegl-mesa0 libgl1-mesa-dri  Mesa's software OpenGL (llvmpipe) behind EGL and GLX, no GPU needed
#   libpng-dev          deform-view's screenshots (PNG files written and read back by its tests)
#   xvfb xauth          a virtual X display for deform-view's scripted-session test (xvfb-run)
#   libhiredis-dev      deformd --redis: session snapshots and leases in Redis (server/redis_store.cpp)
#   redis-server        the Redis that the replica tests start on loopback
#   nginx-light         the gRPC load balancer in front of replicas (deploy/, tests/cluster)
packages=(
  build-essential cmake ninja-build ccache pkg-config git
  libeigen3-dev libsuitesparse-dev libopenblas-dev
  libgrpc++-dev libprotobuf-dev protobuf-compiler protobuf-compiler-grpc
  libdraco-dev libspdlog-dev libfmt-dev
  nlohmann-json3-dev libcli11-dev libtomlplusplus-dev prometheus-cpp-dev libssl-dev libseccomp-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  python3 python3-grpcio python3-protobuf openssl
  pybind11-dev python3-dev python3-numpy python3-pip python3-setuptools python3-wheel
  libglfw3-dev libimgui-dev libegl-dev libegl-mesa0 libgl1-mesa-dri libpng-dev xvfb xauth
  libhiredis-dev redis-server nginx-light
)
if [[ -n "${DEFORM_EXTRA_PACKAGES:-}" ]]; then
  read -r -a extra <<<"${DEFORM_EXTRA_PACKAGES}"
  packages+=("${extra[@]}")
fi

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [[ ${#missing[@]} -eq 0 ]]; then
  exit 0
fi

echo "install-deps: installing ${missing[*]}" >&2
sudo=()
if [[ $(id -u) -ne 0 ]]; then
  sudo=(sudo)
fi
export DEBIAN_FRONTEND=noninteractive
"${sudo[@]}" apt-get update -qq
"${sudo[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
echo "install-deps: done" >&2
