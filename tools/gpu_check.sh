#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# The GPU check: on a machine with a GPU (or any, llvmpipe included), from a built tree. Prints the
# GL renderer the headless context gets, runs the tests of the GLSL decoders and the GPU codecs
# (zfp equal to libzfp bit for bit, cached and direct decoding equal to the CPU reference), then
# bench/gpu_codecs.sh: ratios and errors per codec, and raw / zfp:8 / q8, cached and direct, per
# sample on the CT-like solid. Everything goes to OUT (default /tmp/bc_gpu_check) and the tables
# to stdout. Usage: tools/gpu_check.sh [BUILD] [OUT] [N] [MIB] [SIZE]
# (BUILD: the build folder, default build; N: the solid's size, default 256; MIB: the GPU budget,
# default 64; SIZE: the image side of the per-sample comparison, default 256).
# Needs the Debian runtime the binaries link (tools/setup.sh); the GPU's driver must provide EGL
# with EGL_MESA_platform_surfaceless or OSMesa, or the check runs on llvmpipe, as it says.
set -euo pipefail
HERE="$(cd "$(dirname "$0")/.." && pwd)"
BUILD="${1:-$HERE/build}"; OUT="${2:-/tmp/bc_gpu_check}"; N="${3:-256}"; MIB="${4:-64}"; SIZE="${5:-256}"
BIN="$BUILD/bin/brickcast"
for f in "$BIN" "$BUILD/bin/render_tests"; do
    [ -x "$f" ] || { echo "gpu_check: $f is missing: build first (cmake --build $BUILD)" >&2; exit 2; }
done
mkdir -p "$OUT"
cd "$HERE"
"$BIN" demo --width 64 --height 64 -o "$OUT/demo.exr" --json --no-progress > "$OUT/demo.json"
/usr/bin/python3 -c 'import json,sys; d=json.load(open(sys.argv[1])); g=d.get("gl") or {}; print("GL:", g.get("renderer", "none"), "|", g.get("version", ""))' "$OUT/demo.json"
set +e
"$BUILD/bin/render_tests" --gtest_filter='ZfpGpuDecoder.*:GpuCodecs.*' > "$OUT/tests.log" 2>&1
tests=$?
set -e
grep -E '^\[  (PASSED|FAILED) ' "$OUT/tests.log" || true
echo "GPU codec tests: $([ $tests = 0 ] && echo passed || echo "FAILED (rc $tests, $OUT/tests.log)")"
bash bench/gpu_codecs.sh "$BIN" "$N" "$MIB" "$OUT/bench" "$SIZE" | tee "$OUT/gpu_codecs.md"
exit $tests
