#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Installs a brickcast .deb on a clean Debian 12 and renders the demo there: a minimal bookworm
# made by debootstrap in a scratch folder (nothing of this machine's packages), then `dpkg -i`,
# which stops on the missing dependencies, `apt-get -f install`, which brings exactly those the
# package's Depends name, and `brickcast demo` from another folder. Needs root and network.
# Usage: bash tools/deb_clean_test.sh PACKAGE.deb|BUILD [BASE.tar]  (BUILD: a build folder, whose
# package cpack makes first; BASE: a debootstrapped bookworm kept from an earlier run, to skip the
# download). Exit status 77 (ctest: skipped) where it cannot run: not root, or no debootstrap.
set -euo pipefail
BASE="${2:-}"
[ "$(id -u)" = 0 ] || { echo "deb_clean_test: skipped: needs root (chroot)"; exit 77; }
command -v debootstrap > /dev/null || { echo "deb_clean_test: skipped: needs debootstrap (tools/setup.sh installs it)"; exit 77; }
T="$(mktemp -d /tmp/brickcast-deb.XXXXXX)"
ROOT="$T/root"
cleanup() {
    umount "$ROOT/proc" 2> /dev/null || true
    rm -rf "$T"
}
trap cleanup EXIT
start=$SECONDS
if [ -d "$1" ]; then
    mkdir -p "$T/pkg"
    (cd "$T/pkg" && cpack -G DEB --config "$(realpath "$1")/CPackConfig.cmake" > "$T/cpack.log" 2>&1) ||
        { tail -5 "$T/cpack.log"; exit 1; }
    DEB="$(ls "$T"/pkg/*.deb | head -1)"
else
    DEB="$(realpath "$1")"
fi
mkdir -p "$ROOT"
if [ -n "$BASE" ] && [ -f "$BASE" ]; then
    tar -xf "$BASE" -C "$ROOT"
else
    debootstrap --variant=minbase bookworm "$ROOT" http://deb.debian.org/debian > "$T/debootstrap.log" 2>&1 ||
        { tail -5 "$T/debootstrap.log"; exit 1; }
fi
base_packages=$(chroot "$ROOT" dpkg-query -W -f '.\n' | wc -l)
mount -t proc proc "$ROOT/proc"
cp "$DEB" "$ROOT/tmp/"
name="$(basename "$DEB")"
in_root() { chroot "$ROOT" env -i PATH=/usr/sbin:/usr/bin:/sbin:/bin HOME=/root DEBIAN_FRONTEND=noninteractive "$@"; }
if in_root dpkg -i "/tmp/$name" > "$T/dpkg.log" 2>&1; then
    echo "deb_clean_test: dpkg -i succeeded on a minimal system: the package declares no dependencies?" >&2
    exit 1
fi
in_root apt-get update -q > "$T/apt.log" 2>&1
in_root apt-get install -f -y -q --no-install-recommends >> "$T/apt.log" 2>&1 || { tail -20 "$T/apt.log"; exit 1; }
status=$(in_root dpkg-query -W -f '${Status}' brickcast)
[ "$status" = "install ok installed" ] || { echo "deb_clean_test: brickcast is '$status' after apt-get -f install" >&2; exit 1; }
added=$(( $(in_root dpkg-query -W -f '.\n' | wc -l) - base_packages ))
in_root brickcast --version
mkdir -p "$ROOT/home/user"
in_root sh -c 'cd /home/user && brickcast demo --width 128 --height 128 -o demo.png --json --no-progress' > "$T/demo.json"
[ -s "$ROOT/home/user/demo.png" ] || { echo "deb_clean_test: brickcast demo wrote no image" >&2; cat "$T/demo.json"; exit 1; }
grep -o '"rays": *[0-9]*' "$T/demo.json" | head -1
echo "deb_clean_test: $name on a clean bookworm ($base_packages packages): dpkg -i stopped on its dependencies," \
     "apt-get -f install added $added packages, brickcast demo rendered; $((SECONDS - start)) s"
