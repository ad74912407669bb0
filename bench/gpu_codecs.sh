#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# GPU codecs on this machine: compression ratio and largest error per codec, GLSL decode time per
# brick, raw against zfp:8 and q8 cached at a GPU budget below the working set (passes, bricks
# the budget holds, time to the complete image), and raw, zfp:8 and q8 cached and decoded in the
# ray caster (direct) at a smaller image (cost per sample, samples per decoded block).
# Usage: bench/gpu_codecs.sh [BIN] [N] [MIB] [OUT] [DIRECT_SIZE]
# (N: the CT-like solid's size, default 256; MIB: the GPU budget, default 16; OUT: a scratch
# folder, default /tmp/bc_gpu_codecs; DIRECT_SIZE: the image side of the direct comparison,
# default 128: on llvmpipe a 512^2 direct image takes tens of minutes).
set -euo pipefail
BIN="${1:-build/bin/brickcast}"; N="${2:-256}"; MIB="${3:-16}"; OUT="${4:-/tmp/bc_gpu_codecs}"; DS="${5:-128}"
mkdir -p "$OUT"
CODECS=(zfp:2 zfp:4 zfp:8 zfp:16 q8 q16)
MRI=/usr/share/mricron/templates/ch2.nii.gz
"$BIN" convert --generate "ct-solid:$N" -o "$OUT/ct.bcs" --gpu-codec "${CODECS[@]}" --force --no-progress --json > "$OUT/ct-convert.json"
[ -f "$MRI" ] && "$BIN" convert "$MRI" -o "$OUT/mri.bcs" --gpu-codec "${CODECS[@]}" --force --no-progress --json > "$OUT/mri-convert.json"
TF='"transfer_function": {"points": [{"value": 0.2}, {"value": 0.5, "emission": [12, 12, 14], "absorption": 15}, {"value": 0.6, "emission": [12, 12, 14], "absorption": 15}, {"value": 0.9, "emission": [60, 30, 10], "absorption": 60}]}'
CAM='"camera": {"position": [1.2, 1.3, 1.4], "look_at": [0, 0, 0], "fov_y": 38}, "image": {"width": 512, "height": 512}'
printf '{"volume": {"store": "ct.bcs"}, %s, %s, "integrator": {"method": "fixed", "step": 0.001953125}, "effects": ["shading"]}\n' "$TF" "$CAM" > "$OUT/ct.json"
for codec in raw zfp:8 q8; do
    "$BIN" render "$OUT/ct.json" --gpu-codec "$codec" --gpu-budget "$MIB" -o "$OUT/ct-${codec/:/}.exr" --no-progress --json > "$OUT/ct-render-${codec/:/}.json"
done
for run in raw zfp:8/cached zfp:8/direct q8/cached q8/direct; do
    codec=${run%/*}; mode=${run#*/}; tag=${run//[:\/]/}
    # --repeat 2: the second render's kernel time, the shader compiled and the pool warm
    "$BIN" render "$OUT/ct.json" --gpu-codec "$codec" $([ "$run" = raw ] || echo --gpu-decode "$mode") --gpu-budget "$MIB" \
        --width "$DS" --height "$DS" --repeat 2 -o "$OUT/ct-small-$tag.exr" --no-progress --json > "$OUT/ct-small-$tag.json"
done
/usr/bin/python3 - "$OUT" "$BIN" "$MIB" "$DS" <<'PY'
import json, os, subprocess, sys
out, binary, mib, ds = sys.argv[1], sys.argv[2], sys.argv[3], sys.argv[4]
for name in ("ct", "mri"):
    path = f"{out}/{name}-convert.json"
    if not os.path.exists(path): continue
    c = json.load(open(path))
    print(f"{name}: {c['source']}, {c['dims']}, range {c['value_range']}, store ratio {c['ratio']:.2f}")
    print("| codec | bits/value | ratio vs f32 bricks | max error | coded / constant / kept grid |")
    print("|---|---|---|---|---|")
    for g in c["gpu_codecs"]:
        print(f"| {g['codec']} | {g['bits_per_value']:.2f} | {g['ratio']:.2f} | {g['max_error']:.3g} | {g['coded_bricks']} / {g['constant_bricks']} / {g['grid_bricks']} |")
print(f"\nct at --gpu-budget {mib}, 512^2, fixed step 1/512, shaded")
print("| codec | slots (decoded) | compressed slots | passes | bricks loaded | decoded | compressed hits | MB uploaded | decode ms/brick | kernel s | total s | eta_rel vs raw |")
print("|---|---|---|---|---|---|---|---|---|---|---|---|")
for codec in ("raw", "zfp8", "q8"):
    r = json.load(open(f"{out}/ct-render-{codec}.json")); o = r["out_of_core"]
    cmp = json.loads(subprocess.run([binary, "compare", f"{out}/ct-raw.exr", f"{out}/ct-{codec}.exr", "--json"], capture_output=True, text=True).stdout)
    dec = o["bricks_decoded"]
    ms = 1000 * o["seconds_decode"] / dec if dec else 0
    up = (o["compressed_bytes_uploaded"] if dec else o["bricks_loaded"] * 0) / 1e6
    print(f"| {codec} | {o['gpu_slots']} | {o['compressed_slots']} | {o['passes']} | {o['bricks_loaded']} | {dec} | {o['compressed_hits']} | {up:.1f} | {ms:.2f} | {r['seconds']['raycast']:.2f} | {r['seconds']['total']:.2f} | {cmp['eta_rel']:.3g} |")
print(f"\nct at --gpu-budget {mib}, {ds}^2, fixed step 1/512, shaded, against raw; second of two renders (warm)")
print("| codec, decoding | slots | passes | bricks loaded | decoded bricks | decoded 4^3 blocks | samples per decoded block | samples | kernel s | ns per sample | eta_rel vs raw |")
print("|---|---|---|---|---|---|---|---|---|---|---|")
for mode in ("raw", "zfp8cached", "zfp8direct", "q8cached", "q8direct"):
    r = json.load(open(f"{out}/ct-small-{mode}.json")); o = r["out_of_core"]; w = o["repeats"][-1]  # the warm render
    cmp = json.loads(subprocess.run([binary, "compare", f"{out}/ct-small-raw.exr", f"{out}/ct-small-{mode}.exr", "--json"], capture_output=True, text=True).stdout)
    blocks = w.get("blocks_decoded", 0)
    spb = f"{r['samples'] / blocks:.1f}" if blocks else "-"
    print(f"| {mode} | {o['gpu_slots']} | {w['passes']} | {w['bricks_loaded']} | {w['bricks_decoded']} | {blocks} | {spb} | {r['samples']} | {r['seconds']['raycast']:.2f} | {1e9 * r['seconds']['raycast'] / r['samples']:.0f} | {cmp['eta_rel']:.3g} |")
PY
