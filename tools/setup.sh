#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Installs every Debian 12 package brickcast needs to build, test and run headless.
# Idempotent: when everything is already installed it returns after one dpkg query.
# Usage: tools/setup.sh [--peers]
#   --peers  also the optional peer renderers of tools/bench_peer.sh (VTK's Python bindings)
set -euo pipefail

PACKAGES=(
    build-essential cmake pkg-config file dpkg-dev time
    libglm-dev libepoxy-dev libegl-dev libegl1-mesa-dev libgl1-mesa-dri libgl-dev
    libosmesa6-dev libglfw3-dev
    nlohmann-json3-dev libcli11-dev
    libopenexr-dev libimath-dev libpng-dev
    libgtest-dev python3-glad
    libopenvdb-dev libopenvdb-tools libboost-dev libboost-iostreams-dev libtbb-dev libblosc-dev
    libteem-dev libnifti2-dev libtiff-dev libexpat1-dev zlib1g-dev libxxhash-dev libzfp-dev libdraco-dev
    clang libclang-rt-14-dev
    mricron-data libvolpack1-dev
    python3-matplotlib xvfb xauth libimgui-dev
    debootstrap
)
# Optional: not needed to build or test brickcast, only to compare it with other renderers.
PEER_PACKAGES=(python3-vtk9)

for arg in "$@"; do
    case "$arg" in
        --peers) PACKAGES+=("${PEER_PACKAGES[@]}") ;;
        -h|--help) sed -n '3,6p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
        *) echo "setup: unknown option '$arg' (known: --peers)" >&2; exit 1 ;;
    esac
done

missing=()
for p in "${PACKAGES[@]}"; do
    if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
        missing+=("$p")
    fi
done

if [ ${#missing[@]} -eq 0 ]; then
    echo "setup: all ${#PACKAGES[@]} packages already installed"
    exit 0
fi

echo "setup: installing ${missing[*]}"
SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -q
$SUDO apt-get install -y -q --no-install-recommends "${missing[@]}"
