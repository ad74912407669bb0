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
/usr/bin/python3 -c 'import json,sys; d=json.load(open(sys.argv[1])); g=d.get("gl") or {}; print("GL:", g.get("api", "none"), "|", g.get("renderer", "none"), "|", g.get("version", ""))' "$OUT/demo.json"
set +e
"$BUILD/bin/render_tests" --gtest_filter='ZfpGpuDecoder.*:GpuCodecs.*' > "$OUT/tests.log" 2>&1
tests=$?
set -e
grep -E '^\[  (PASSED|FAILED) ' "$OUT/tests.log" || true
echo "GPU codec tests: $([ $tests = 0 ] && echo passed || echo "FAILED (rc $tests, $OUT/tests.log)")"
bash bench/gpu_codecs.sh "$BIN" "$N" "$MIB" "$OUT/bench" "$SIZE" | tee "$OUT/gpu_codecs.md"
# The same figures as one JSON file: the context, the tests, decode throughput, and per render
# slots, passes, bricks, decodes and seconds.
/usr/bin/python3 - "$OUT" "$tests" "$N" "$MIB" "$SIZE" <<'PY'
import json, os, re, sys
out, rc, n, mib, size = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4]), int(sys.argv[5])
bench = os.path.join(out, "bench")
log = open(os.path.join(out, "tests.log")).read()
def counts(word):
    m = re.search(r"\[  " + word + r"  \] (\d+) test", log)
    return int(m.group(1)) if m else 0
summary = {"gl": json.load(open(os.path.join(out, "demo.json"))).get("gl"),
           "tests": {"rc": rc, "passed": counts("PASSED"), "failed": counts("FAILED")},
           "store": {"generator": f"ct-solid:{n}", "gpu_budget_mib": mib}, "renders": {}}
convert = json.load(open(os.path.join(bench, "ct-convert.json")))
summary["store"]["codecs"] = convert.get("gpu_codecs")
for name in sorted(os.listdir(bench)):
    m = re.match(r"ct-(render|small)-(.+)\.json$", name)
    if not m: continue
    r = json.load(open(os.path.join(bench, name)))
    o = r["out_of_core"]
    w = o["repeats"][-1] if "repeats" in o else o
    e = {"image": r["image"], "samples": r["samples"], "seconds_raycast": r["seconds"]["raycast"],
         "gpu_slots": o["gpu_slots"], "compressed_slots": o.get("compressed_slots", 0), "passes": w["passes"],
         "bricks_loaded": w["bricks_loaded"], "bricks_decoded": w.get("bricks_decoded", 0),
         "blocks_decoded": w.get("blocks_decoded", 0)}
    if "zfp" in m.group(2) and o.get("bricks_decoded") and o.get("seconds_decode"):  # the cached decode pass
        man = json.load(open(os.path.join(bench, "ct.bcs", "manifest.json")))
        edge = man["brick_size"] + 2 * man["apron"]
        e["decode_blocks_per_second"] = o["bricks_decoded"] * ((edge + 3) // 4) ** 3 / o["seconds_decode"]
    summary["renders"][("" if m.group(1) == "render" else f"{size}px ") + m.group(2)] = e
with open(os.path.join(out, "gpu_check.json"), "w") as f:
    json.dump(summary, f, indent=1)
print(f"summary: {os.path.join(out, 'gpu_check.json')}")
PY
exit $tests
