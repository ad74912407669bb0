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
    umount -R --lazy "$ROOT/proc" 2> /dev/null || true
    rm -rf --one-file-system "$T" 2> /dev/null || true
}
trap cleanup EXIT
trap 'exit 143' INT TERM  # (ctest's timeout: the EXIT trap still unmounts and removes)
# What the machine must allow, else skipped: mounting proc (a container may not), and the mirror.
mkdir -p "$T/probe"
if ! mount -t proc proc "$T/probe" 2> /dev/null; then echo "deb_clean_test: skipped: cannot mount proc here"; exit 77; fi
umount "$T/probe"
if ! timeout 20 bash -c 'exec 3<> /dev/tcp/deb.debian.org/80' 2> /dev/null; then
    echo "deb_clean_test: skipped: deb.debian.org unreachable"; exit 77
fi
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
    timeout 600 debootstrap --variant=minbase bookworm "$ROOT" http://deb.debian.org/debian > "$T/debootstrap.log" 2>&1 ||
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
in_root timeout 300 apt-get update -q > "$T/apt.log" 2>&1 || { tail -20 "$T/apt.log"; exit 1; }
in_root timeout 600 apt-get install -f -y -q --no-install-recommends >> "$T/apt.log" 2>&1 || { tail -20 "$T/apt.log"; exit 1; }
status=$(in_root dpkg-query -W -f '${Status}' brickcast)
[ "$status" = "install ok installed" ] || { echo "deb_clean_test: brickcast is '$status' after apt-get -f install" >&2; exit 1; }
added=$(( $(in_root dpkg-query -W -f '.\n' | wc -l) - base_packages ))
in_root brickcast --version || { echo "deb_clean_test: the installed brickcast --version failed" >&2; exit 1; }
mkdir -p "$ROOT/home/user"
in_root sh -c 'cd /home/user && brickcast demo --width 128 --height 128 -o demo.png --json --no-progress' > "$T/demo.json" 2>&1 ||
    { echo "deb_clean_test: brickcast demo failed:" >&2; tail -20 "$T/demo.json" >&2; exit 1; }
[ -s "$ROOT/home/user/demo.png" ] || { echo "deb_clean_test: brickcast demo wrote no image" >&2; cat "$T/demo.json"; exit 1; }
grep -o '"rays": *[0-9]*' "$T/demo.json" | head -1
echo "deb_clean_test: $name on a clean bookworm ($base_packages packages): dpkg -i stopped on its dependencies," \
     "apt-get -f install added $added packages, brickcast demo rendered; $((SECONDS - start)) s"
