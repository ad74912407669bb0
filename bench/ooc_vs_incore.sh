#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# The out-of-core kernel against the in-core one on the same volume, camera and step (issue 25's
# aims), for the 256^3 CT-like solid and Marschner-Lobb (f32) and the Colin27 MRI (u8), unshaded
# and shaded, fixed step 1/512, 512^2:
#   in core       the in-core render's kernel seconds;
#   warm          the store with a pool that holds the working set, second render of --repeat 2;
#   quarter       a pool of a quarter of the working set's bricks (at least the 24-slot minimum),
#                 second render (host cache warm): time to the complete image, all passes;
#   max |diff|    the warm store image against the in-core one (per channel).
# Each figure is the best of RUNS runs (in core and store alternating). Scenes and stores are made
# in a temporary folder. Usage: bench/ooc_vs_incore.sh [build/bin/brickcast] [runs, default 2]
set -euo pipefail
BIN="${1:-build/bin/brickcast}"
RUNS="${2:-2}"
HERE="$(cd "$(dirname "$0")/.." && pwd)"
PY=/usr/bin/python3
MRI=/usr/share/mricron/templates/ch2.nii.gz
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT

"$BIN" convert --generate ct-solid:256:f32 -o "$T/ct.bcs" --no-progress > /dev/null
"$BIN" convert --generate marschner-lobb:256:f32 -o "$T/ml.bcs" --no-progress > /dev/null
"$BIN" convert "$MRI" -o "$T/mri.bcs" --no-progress > /dev/null
# The MRI in core: its voxels as a raw file (u8, after the 352-byte NIfTI-1 header).
"$PY" -c "import gzip,sys; open(sys.argv[2],'wb').write(gzip.open(sys.argv[1]).read()[352:])" "$MRI" "$T/mri.raw"

# scene BASE VOLUME_JSON SHADED > file: BASE with that volume, fixed step 1/512, shading on or off
scene() {
    "$PY" -c '
import json, sys
s = json.load(open(sys.argv[1])); s["volume"] = json.loads(sys.argv[2])
s["integrator"] = {"method": "fixed", "step": 1 / 512}
s["effects"] = ["shading"] if sys.argv[3] == "1" else []
print(json.dumps(s))' "$@"
}
declare -A BASE=([ct]="$HERE/bench/ooc_ct1024.json" [ml]="$HERE/bench/kernel_shaded.json" [mri]="$HERE/bench/scenes/mri_head.json")
declare -A INCORE=([ct]='{"generator": "ct-solid", "dims": [256, 256, 256], "type": "f32"}'
                   [ml]='{"generator": "marschner-lobb", "dims": [256, 256, 256], "type": "f32"}'
                   [mri]="{\"raw\": \"$T/mri.raw\", \"dims\": [181, 217, 181], \"type\": \"u8\"}")
echo "brickcast out of core against in core: $(date -u '+%Y-%m-%d %H:%M UTC'), $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //'), commit $(git -C "$HERE" rev-parse --short HEAD 2>/dev/null || echo unknown), best of $RUNS"
echo "| scene | samples | in core | warm | ratio | quarter pool | ratio | max diff |"
echo "|---|---|---|---|---|---|---|---|"
for v in ct ml mri; do
    for sh in 0 1; do
        scene "${BASE[$v]}" "${INCORE[$v]}" $sh > "$T/in.json"
        scene "${BASE[$v]}" "{\"store\": \"$T/$v.bcs\", \"lod\": \"full\"}" $sh > "$T/st.json"
        for i in $(seq "$RUNS"); do
            "$BIN" render "$T/in.json" -o "$T/in.exr" --json --no-progress > "$T/in$i.json"
            "$BIN" render "$T/st.json" -o "$T/st.exr" --repeat 2 --json --no-progress > "$T/st$i.json"
        done
        # A quarter of the working set's slots, in MiB (each slot holds E^3 texels of the store's type).
        mib=$("$PY" - "$T/st1.json" "$T/$v.bcs" "$BIN" <<'PY'
import json, subprocess, sys
r = json.load(open(sys.argv[1]))["out_of_core"]["repeats"][1]
info = json.loads(subprocess.run([sys.argv[3], "info", sys.argv[2], "--json"], capture_output=True, text=True).stdout)
edge = info["brick_size"] + 2 * info["apron"]
# Under the default filter (auto) u8 slots hold 16-bit texels.
texel = 2 if info["half"] else {"u8": 2, "u16": 2}.get(info["value_type"], 4)
slots = max(24, (r["bricks_used"] - r["constant_bricks_used"]) // 4)
print(max(1, -(-slots * edge ** 3 * texel // (1 << 20))))
PY
)
        for i in $(seq "$RUNS"); do
            "$BIN" render "$T/st.json" -o "$T/q.exr" --repeat 2 --gpu-budget "$mib" --json --no-progress > "$T/q$i.json"
        done
        diff=$("$BIN" compare "$T/st.exr" "$T/in.exr" --json | "$PY" -c "import json,sys; print(json.load(sys.stdin)['max_abs'])")
        "$PY" - "$T" "$RUNS" "$v" "$sh" "$diff" "$mib" <<'PY'
import json, sys
t, n, v, sh, diff, mib = sys.argv[1], int(sys.argv[2]), sys.argv[3], sys.argv[4], float(sys.argv[5]), sys.argv[6]
load = lambda f: json.load(open(f"{t}/{f}"))
inc = min(load(f"in{i}.json")["seconds"]["raycast"] for i in range(1, n + 1))
warm = min(load(f"st{i}.json")["out_of_core"]["repeats"][1]["seconds_kernel"] for i in range(1, n + 1))
q = [load(f"q{i}.json")["out_of_core"]["repeats"][1] for i in range(1, n + 1)]
quarter = min(x["seconds_total"] for x in q)
names = {"ct": "CT-like 256³ f32", "ml": "Marschner–Lobb 256³ f32", "mri": "Colin27 MRI 181×217×181 u8"}
print(f"| {names[v]}{', shaded' if sh == '1' else ''} | {load('in1.json')['samples'] / 1e6:.1f} M | {inc:.2f} s | {warm:.2f} s | "
      f"**{warm / inc:.2f}×** | {quarter:.2f} s ({mib} MiB, {q[0]['passes']} passes) | **{quarter / inc:.2f}×** | {diff:.1e} |")
PY
    done
done
