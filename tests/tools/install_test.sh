#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# cmake --install into a scratch prefix: the installed binary renders from another folder (its
# shaders are built in), the man page covers every command, the bash completion completes flags;
# programs outside the project link the store reader and the renderer through find_package(brickcast)
# and through pkg-config, read a brick of a store the installed binary wrote and render a volume;
# cpack -G DEB: the package lists the Debian libraries it links and, unpacked, renders too.
set -u
BUILD="$1"
CONSUMER="$(cd "$(dirname "$0")" && pwd)/consumer"
# shellcheck source=test_lib.sh
. "$(dirname "$0")/test_lib.sh"
if cmake --install "$BUILD" --prefix "$T/p" > "$T/install.log" 2>&1 && [ -x "$T/p/bin/brickcast" ]; then
    ok install; else bad "install: $(tail -3 "$T/install.log")"; fi
mkdir -p "$T/elsewhere"
if (cd "$T/elsewhere" && env -u BRICKCAST_SHADER_DIR "$T/p/bin/brickcast" demo --width 16 --height 16 -o d.png --no-progress > /dev/null) &&
   [ -s "$T/elsewhere/d.png" ]; then ok installed-binary-renders; else bad installed-binary-renders; fi
man="$T/p/share/man/man1/brickcast.1"
missing=""
for c in $("$T/p/bin/brickcast" --help | sed -n 's/^  \([a-z]\+\)  .*/\1/p'); do
    grep -q "^\.SS brickcast $c$" "$man" || missing="$missing $c"
done
if [ -s "$man" ] && [ -z "$missing" ] && grep -q -- '--iso' "$man"; then ok man-page; else bad "man-page: missing$missing"; fi
got=$(bash -c ". '$T/p/share/bash-completion/completions/brickcast'; COMP_WORDS=(brickcast mesh --quant); COMP_CWORD=2; _brickcast; echo \"\${COMPREPLY[*]}\"
COMP_WORDS=(brickcast me); COMP_CWORD=1; _brickcast; echo \"\${COMPREPLY[*]}\"")
if [ "$got" = "$(printf -- '--quantization-bits\nmesh')" ]; then ok bash-completion; else bad "bash-completion: $got"; fi
if [ -f "$T/p/share/doc/brickcast/README.md" ] && [ -f "$T/p/share/doc/brickcast/docs/meshes.md" ]; then ok docs-installed; else bad docs-installed; fi
"$T/p/bin/brickcast" convert --generate ramp:20 -o "$T/r.bcs" --brick-size 8 --no-progress > /dev/null
want="levels 3 bricks 36 values 1000"  # 20^3 in bricks of 8: 27 + 8 + 1, each (8 + 2 * 1)^3 values
if cmake -S "$CONSUMER" -B "$T/consumer" -DCMAKE_PREFIX_PATH="$T/p" > "$T/consumer.log" 2>&1 &&
   cmake --build "$T/consumer" >> "$T/consumer.log" 2>&1 &&
   "$T/consumer/read_brick" "$T/r.bcs" | grep -q "^$want "; then
    ok find-package-consumer; else bad "find-package-consumer: $(grep -iE 'error' "$T/consumer.log" | head -3)"; fi
# The renderer library: GLSL against the CPU reference on a headless context, within the kernel
# tests' 2e-3 (float arithmetic and float trilinear weights on O(1) values), and something drawn.
check_render() {  # NAME BINARY
    local out
    out=$("$2" 2>&1)
    if printf '%s' "$out" | awk '/^rays / { found = 1; ok = ($2 == 256 && $4 > 0.05 && $6 <= 2e-3) } END { exit !(found && ok) }'; then
        ok "$1"; else bad "$1: $out"; fi
}
check_render find-package-renderer "$T/consumer/render_rays"
if g++ -std=c++17 "$CONSUMER/read_brick.cpp" $(PKG_CONFIG_PATH="$T/p/lib/pkgconfig" pkg-config --cflags --libs brickcast) \
       -o "$T/read_brick_pc" > "$T/pc.log" 2>&1 && "$T/read_brick_pc" "$T/r.bcs" | grep -q "^$want "; then
    ok pkg-config-consumer; else bad "pkg-config-consumer: $(head -3 "$T/pc.log")"; fi
if g++ -std=c++17 "$CONSUMER/render_rays.cpp" $(PKG_CONFIG_PATH="$T/p/lib/pkgconfig" pkg-config --cflags --libs brickcast-render) \
       -o "$T/render_rays_pc" > "$T/pc-render.log" 2>&1; then
    check_render pkg-config-renderer "$T/render_rays_pc"; else bad "pkg-config-renderer: $(head -3 "$T/pc-render.log")"; fi
mkdir -p "$T/pkg"
if (cd "$T/pkg" && cpack -G DEB --config "$BUILD/CPackConfig.cmake" > "$T/cpack.log" 2>&1); then
    deb=$(ls "$T"/pkg/*.deb 2> /dev/null | head -1)
    deps=$(dpkg-deb -f "$deb" Depends)
    mkdir -p "$T/x"
    dpkg-deb -x "$deb" "$T/x"
    if printf '%s' "$deps" | grep -q libopenvdb && printf '%s' "$deps" | grep -q libdraco && printf '%s' "$deps" | grep -q libgl1-mesa-dri &&
       (cd "$T/elsewhere" && "$T/x/usr/bin/brickcast" demo --width 16 --height 16 -o e.png --no-progress > /dev/null) && [ -s "$T/elsewhere/e.png" ]; then
        ok "deb ($(basename "$deb"))"; else bad "deb: depends '$deps'"; fi
else
    bad "cpack: $(tail -5 "$T/cpack.log")"
fi
finish
