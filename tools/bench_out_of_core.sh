#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Out-of-core benchmark (issue: out-of-core ray casting): a generated 1024^3 f32 CT-like store
# (4 GiB of voxels) rendered at 512x512 with --gpu-budget 256 --host-budget 512, cold (first
# render of the process) and warm (second render, same caches), under /usr/bin/time -v for the
# peak RSS; then `--bench-loader 200` in the same run reads 200 of the bricks it loaded again on one
# thread and times raw Blosc decompression of the same values. The in-core kernel cannot hold 1024^3 f32 on llvmpipe (no
# 4 GiB 3D texture), so the kernel comparison runs the same scene on the 256^3 version of the
# volume: in core, and as a store whose warm pool holds the working set.
# Usage: tools/bench_out_of_core.sh [build/bin/brickcast] [work folder, default /tmp/brickcast-ooc]
set -euo pipefail
BIN="${1:-build/bin/brickcast}"
WORK="${2:-/tmp/brickcast-ooc}"
HERE="$(cd "$(dirname "$0")/.." && pwd)"
mkdir -p "$WORK"
STORE="$WORK/ct1024.bcs"
if [ ! -f "$STORE/manifest.json" ]; then
    /usr/bin/time -v "$BIN" convert --generate ct-solid:1024:f32 -o "$STORE" --no-progress --json \
        > "$WORK/convert.json" 2> "$WORK/convert.time"
fi
scene() {  # scene VOLUME_JSON > file: the bench scene (bench/ooc_ct1024.json) with another volume
    /usr/bin/python3 -c '
import json, sys
s = json.load(open(sys.argv[1])); s["volume"] = json.loads(sys.argv[2]); print(json.dumps(s))' \
        "$HERE/bench/ooc_ct1024.json" "$1"
}
scene "{\"store\": \"$STORE\", \"lod\": \"full\"}" > "$WORK/store.json"
SMALL="$WORK/ct256.bcs"
[ -f "$SMALL/manifest.json" ] || "$BIN" convert --generate ct-solid:256:f32 -o "$SMALL" --no-progress > /dev/null
scene "{\"store\": \"$SMALL\", \"lod\": \"full\"}" | /usr/bin/python3 -c '
import json, sys; s = json.load(sys.stdin); s["integrator"]["step"] = 1 / 512; print(json.dumps(s))' > "$WORK/small_store.json"
scene '{"generator": "ct-solid", "dims": [256, 256, 256], "type": "f32"}' | /usr/bin/python3 -c '
import json, sys; s = json.load(sys.stdin); s["integrator"]["step"] = 1 / 512; print(json.dumps(s))' > "$WORK/small_dense.json"

/usr/bin/time -v "$BIN" render "$WORK/store.json" -o "$WORK/ooc.exr" --gpu-budget 256 --host-budget 512 \
    --repeat 2 --bench-loader 200 --json --no-progress > "$WORK/ooc.json" 2> "$WORK/ooc.time"
"$BIN" render "$WORK/small_store.json" -o "$WORK/small_ooc.exr" --repeat 3 --json --no-progress > "$WORK/small_ooc.json"
"$BIN" render "$WORK/small_dense.json" -o "$WORK/small_incore.exr" --json --no-progress > "$WORK/small_incore.json"
"$BIN" compare "$WORK/small_ooc.exr" "$WORK/small_incore.exr" --json > "$WORK/compare.json"

/usr/bin/python3 - "$WORK" <<'PY'
import json, re, sys
w = sys.argv[1]
def rss(name):
    t = open(f"{w}/{name}.time").read()
    return int(re.search(r"Maximum resident set size \(kbytes\): (\d+)", t).group(1))
o = json.load(open(f"{w}/ooc.json"))
so = json.load(open(f"{w}/small_ooc.json")); si = json.load(open(f"{w}/small_incore.json"))
c = json.load(open(f"{w}/compare.json"))
cold, warm = o["out_of_core"]["repeats"]
samples = o["samples"]
print(f"1024^3 f32 store, 512^2, --gpu-budget 256 --host-budget 512: peak RSS {rss('ooc')} KB, "
      f"{samples} samples, {o['out_of_core']['gpu_slots']} slots")
for name, r in (("cold", cold), ("warm", warm)):
    print(f"  {name}: {r['seconds_total']:.2f} s to the complete image ({samples / r['seconds_total'] / 1e6:.1f} M samples/s): "
          f"kernel {r['seconds_kernel']:.2f} s, loading {r['seconds_loading']:.2f} s, upload {r['seconds_upload']:.2f} s; "
          f"bricks used {r['bricks_used']} ({r['constant_bricks_used']} constant, in no slot), loaded {r['bricks_loaded']}, "
          f"evicted {r['bricks_evicted']}, passes {r['passes']}; GPU hit rate {r['gpu_hit_rate']:.3f}, "
          f"host hit rate {r['host_hit_rate']:.3f}; loader {r['loader_mb_per_second']:.0f} MB/s decompressed")
b = o["out_of_core"]["loader_bench"]
print(f"  the render's own bricks read again (--bench-loader, 1 thread, {b['bricks']} bricks): {b['ms_per_brick']:.3f} ms per brick, {b['store_mb_per_second']:.0f} MB/s "
      f"against raw {b['raw_codec']} {b['raw_mb_per_second']:.0f} MB/s of the same stored bytes ({100 * b['fraction_of_raw']:.0f} %; "
      f"plain Blosc of the dense values {b['blosc_dense_mb_per_second']:.0f} MB/s, {100 * b['fraction_of_blosc_dense']:.0f} %; "
      f"the floor of any reader, {b['ms_per_brick_floor']:.3f} ms, runs at {100 * b['floor_fraction_of_raw']:.0f} % of raw's rate and the read at {100 * b['fraction_of_floor']:.0f} % of the floor's)")
warm256 = min(r["seconds_kernel"] for r in so["out_of_core"]["repeats"][1:])
print(f"256^3 f32, same scene at step 1/512: in core {si['seconds']['raycast']:.2f} s ({si['samples_per_second'] / 1e6:.1f} M samples/s); "
      f"store, warm pool holding the working set: {warm256:.2f} s ({so['samples'] / warm256 / 1e6:.1f} M samples/s), "
      f"{warm256 / si['seconds']['raycast']:.2f}x in core; images differ by at most {c['max_abs']:.2g}")
PY
