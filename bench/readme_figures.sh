#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Every figure of the README's "Performance" tables, measured again (a few minutes on 2 cores):
#   1. rendering: the demo scene, and the kernel benchmark scenes bench/kernel_{unshaded,shaded}.json;
#   2. in core against out of core: the scene of tools/bench_out_of_core.sh on the 256^3 CT-like
#      solid (step 1/512), rendered from the in-core volume and from a store whose warm pool holds
#      the working set;
#   3. the adaptive sampler: rays to reach true eta_rel <= 1e-2 on the quick suite, and rays at
#      --tol 1e-2 on the demo scene with their true eta_rel against the per-pixel image.
# Timed renders run RUNS times (default 3); each line gives the best and, in brackets, the range.
# Usage: bench/readme_figures.sh [build dir, default build] [runs, default 3]
set -euo pipefail
BUILD="${1:-build}"
RUNS="${2:-3}"
BIN="$BUILD/bin/brickcast"
HERE="$(cd "$(dirname "$0")/.." && pwd)"
PY=/usr/bin/python3
[ -x "$BIN" ] || { echo "readme_figures.sh: no $BIN (build the brickcast target first)" >&2; exit 1; }
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT

# json FILE EXPR: evaluates EXPR with d = the JSON document in FILE
json() { "$PY" -c "import json,sys; d=json.load(open(sys.argv[1])); print($2)" "$1"; }

# timed LABEL ARGS...: runs `brickcast render ARGS --json` RUNS times; prints the best raycast
# seconds and samples/s, with the range over the runs
timed() {
    local label="$1"; shift
    for i in $(seq "$RUNS"); do "$BIN" "$@" --json --no-progress > "$T/run$i.json"; done
    "$PY" - "$label" "$T" "$RUNS" <<'PY'
import json, sys
label, t, n = sys.argv[1], sys.argv[2], int(sys.argv[3])
runs = [json.load(open(f"{t}/run{i}.json")) for i in range(1, n + 1)]
secs = [r["seconds"]["raycast"] for r in runs]
d = runs[secs.index(min(secs))]
print(f"{label:34s} {d['image']['width']}x{d['image']['height']}  {d['samples'] / d['rays']:6.1f} samples/ray  "
      f"raycast {min(secs):.2f} s ({min(secs):.2f}-{max(secs):.2f})  "
      f"{d['samples'] / min(secs) / 1e6:6.1f} M samples/s ({d['samples'] / max(secs) / 1e6:.1f}-{d['samples'] / min(secs) / 1e6:.1f})")
PY
}

echo "brickcast README figures: $(date -u '+%Y-%m-%d %H:%M UTC'), $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //'), commit $(git -C "$HERE" rev-parse --short HEAD 2>/dev/null || echo unknown)"

echo "== 1. rendering (GLSL kernel, every pixel)"
timed "demo (ML 64^3, shaded, step dbl)" demo
timed "kernel_unshaded.json (ML 256^3)" render "$HERE/bench/kernel_unshaded.json"
timed "kernel_shaded.json (ML 256^3)" render "$HERE/bench/kernel_shaded.json"
json "$T/run1.json" 'd["gl"]["renderer"] + ", " + d["gl"]["version"]'

echo "== 2. in core against out of core (CT-like solid 256^3 f32, 512^2, fixed step 1/512)"
"$BIN" convert --generate ct-solid:256:f32 -o "$T/ct256.bcs" --no-progress > /dev/null
scene() {  # scene VOLUME_JSON > file: bench/ooc_ct1024.json with this volume and step 1/512
    "$PY" -c '
import json, sys
s = json.load(open(sys.argv[1])); s["volume"] = json.loads(sys.argv[2]); s["integrator"]["step"] = 1 / 512
print(json.dumps(s))' "$HERE/bench/ooc_ct1024.json" "$1"
}
scene '{"generator": "ct-solid", "dims": [256, 256, 256], "type": "f32"}' > "$T/incore.json"
scene "{\"store\": \"$T/ct256.bcs\", \"lod\": \"full\"}" > "$T/store.json"
for i in $(seq "$RUNS"); do
    "$BIN" render "$T/incore.json" -o "$T/incore.exr" --json --no-progress > "$T/incore$i.json"
    "$BIN" render "$T/store.json" -o "$T/store.exr" --repeat 3 --json --no-progress > "$T/store$i.json"
done
"$BIN" compare "$T/store.exr" "$T/incore.exr" --json > "$T/compare.json"
"$PY" - "$T" "$RUNS" <<'PY'
import json, sys
t, n = sys.argv[1], int(sys.argv[2])
inc = [json.load(open(f"{t}/incore{i}.json")) for i in range(1, n + 1)]
sto = [json.load(open(f"{t}/store{i}.json")) for i in range(1, n + 1)]
c = json.load(open(f"{t}/compare.json"))
k_in = [r["seconds"]["raycast"] for r in inc]
k_warm = [min(x["seconds_kernel"] for x in r["out_of_core"]["repeats"][1:]) for r in sto]
cold = [r["out_of_core"]["repeats"][0]["seconds_total"] for r in sto]
rng = lambda v: f"{min(v):.2f} s ({min(v):.2f}-{max(v):.2f})"
o = sto[0]["out_of_core"]["repeats"][0]
print(f"samples {inc[0]['samples']}, {inc[0]['samples'] / inc[0]['rays']:.1f} per ray; store: bricks used {o['bricks_used']} "
      f"({o['constant_bricks_used']} constant), loaded cold {o['bricks_loaded']}")
print(f"in core, kernel                    {rng(k_in)}")
print(f"store, warm pool, kernel           {rng(k_warm)}")
print(f"store, cold, to the complete image {rng(cold)}")
print(f"warm store / in core (best)        {min(k_warm) / min(k_in):.2f}x; images differ by at most {c['max_abs']:.2g}")
PY

echo "== 3. adaptive sampler"
"$BIN" bench "$HERE/bench/suites/quick.json" --out "$T/quick" --cache "$T/cache" --no-plots --no-progress --json > "$T/quick.json"
"$PY" - "$T/quick.json" <<'PY'
import json, sys
d = json.load(open(sys.argv[1]))
for r in d["cost"]:
    if r["target"] == 0.01:
        print(f"quick suite (48x48 = 2304 pixels), {r['method']:8s} rays to true eta_rel <= 1e-2: "
              + (f"{r['rays']} ({r['rays'] / 2304:.2f} per pixel, true {r['eta_true']:.2g})" if r["reached"] else "not reached"))
PY
"$BIN" demo --write-scene "$T/demo.json" -o "$T/ref.exr" --no-progress > /dev/null
for method in fem levoy uniform; do
    "$BIN" render "$T/demo.json" --sampler "$method" --tol 1e-2 -o "$T/$method.exr" --json --no-progress > "$T/$method.json"
    "$BIN" compare "$T/$method.exr" "$T/ref.exr" --json > "$T/$method.cmp.json"
    "$PY" - "$T/$method.json" "$T/$method.cmp.json" "$method" <<'PY'
import json, sys
d = json.load(open(sys.argv[1])); c = json.load(open(sys.argv[2]))
print(f"demo scene 512x512, {sys.argv[3]:8s} --tol 1e-2: {d['rays']} rays ({d['rays'] / 512**2:.3f} per pixel), "
      f"estimated eta_rel {d['eta_rel']:.2g}, true {c['eta_rel']:.2g}")
PY
done
