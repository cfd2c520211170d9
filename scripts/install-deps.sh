#!/usr/bin/env bash
# Install every Debian package robus needs to build, run its tools and run its tests.
# Idempotent: packages already installed are left alone and apt is not touched at all when
# nothing is missing. Run as root on Debian 12 (bookworm). Nothing is downloaded but
# Debian packages.
set -euo pipefail

PACKAGES=(
  # toolchain
  build-essential cmake pkg-config git
  # libraries
  libeigen3-dev libcli11-dev nlohmann-json3-dev libvalijson-dev
  libhdf5-dev hdf5-tools zlib1g-dev libopencv-dev
  # PLUS configuration XML
  libtinyxml2-dev
  # meshing (screened Poisson with densities) and exact geodesics for the tests
  libopen3d-dev libcgal-dev libgmp-dev libmpfr-dev
  # PCD reading and writing (every kind PCL reads)
  libpcl-dev
  # the arm: MuJoCo plant and model functions, KDL as the second dynamics implementation
  libmujoco-dev libqhull-dev liborocos-kdl-dev libkdl-parser-dev liburdfdom-dev
  # recording: OpenIGTLink (PLUS / Slicer), hiredis (SAI keys), a Redis server for the tests
  libopenigtlink-dev libhiredis-dev redis-server redis-tools
  # the test runner's process checks (pgrep: scripts/with-test-redis.sh, not in a minimal image)
  procps
  # tests and benchmarks; clang builds the libFuzzer harnesses (fuzz/, ROBUS_BUILD_FUZZERS)
  libgtest-dev libgmock-dev libbenchmark-dev clang
  # reference implementations and fixture scripts (Debian's python3, not a virtualenv's)
  python3 python3-numpy python3-pil python3-h5py
  # scan-report's page test and screenshots (headless)
  chromium
  # Open3D's own Python pipeline, the reference of bench/cloud2mesh_bench.sh
  python3-open3d
)

missing=()
for p in "${PACKAGES[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#PACKAGES[@]} packages already installed"
  exit 0
fi

SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
echo "install-deps: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
