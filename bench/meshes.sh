#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Meshes on this machine: `brickcast mesh` of the CT-like solid's steel liners (iso 0.8, with
# normals, a glTF file of level 2) and a render of the translucent block with and without them
# (footprint level of detail for both). Prints one table; leaves the JSON in OUT.
# Usage: bench/meshes.sh [BIN] [N] [OUT] [SIZE] [MIB]
# (N: the solid's size, default 1024; OUT: a scratch folder, default /tmp/bc_meshes; SIZE: the
# image side, default 512; MIB: the GPU budget, default 256).
set -euo pipefail
BIN="${1:-build/bin/brickcast}"; N="${2:-1024}"; OUT="${3:-/tmp/bc_meshes}"; SIZE="${4:-512}"; MIB="${5:-256}"
mkdir -p "$OUT"
[ -f "$OUT/ct.bcs/manifest.json" ] && [ "$(cat "$OUT/n" 2> /dev/null)" = "$N" ] ||
    { "$BIN" convert --generate "ct-solid:$N" -o "$OUT/ct.bcs" --force --no-progress > /dev/null; echo "$N" > "$OUT/n"; }
"$BIN" mesh "$OUT/ct.bcs" --iso 0.8 -o "$OUT/liners.mesh" --normals --glb "$OUT/liners.glb" --level 2 --force --no-progress --json > "$OUT/mesh.json"
/usr/bin/python3 - "$OUT" "$SIZE" <<'PY'
import json, sys
out, size = sys.argv[1], int(sys.argv[2])
tf = {"points": [{"value": 0.3}, {"value": 0.55, "emission": [0.35, 0.45, 0.7], "absorption": 1.2},
                 {"value": 0.7, "emission": [0.35, 0.45, 0.7], "absorption": 1.2}, {"value": 0.8}]}
scene = {"volume": {"store": "ct.bcs", "lod": "footprint"}, "transfer_function": tf,
         "camera": {"position": [1.3, 0.9, 1.6], "look_at": [0, 0, 0], "fov_y": 35},
         "image": {"width": size, "height": size}, "integrator": {"method": "fixed", "step": 0.002},
         "background": [0.05, 0.05, 0.08]}
json.dump(scene, open(out + "/volume.json", "w"))
scene["meshes"] = [{"source": "liners.mesh", "color": [0.95, 0.7, 0.4], "opacity": 1, "level": "footprint"}]
json.dump(scene, open(out + "/with_mesh.json", "w"))
PY
for s in volume with_mesh; do
    "$BIN" render "$OUT/$s.json" --gpu-budget "$MIB" -o "$OUT/$s.png" --no-progress --json > "$OUT/render-$s.json"
done
/usr/bin/python3 - "$OUT" <<'PY'
import json, sys
out = sys.argv[1]
m = json.load(open(out + "/mesh.json"))
print("| level | bricks meshed | fragments | triangles | Draco bytes | ratio |\n|---|---|---|---|---|---|")
for l in m["levels"]:
    print(f"| {l['level']} | {l['bricks_meshed']} of {l['bricks']} | {l['fragments']} | {l['triangles']:,} | {l['bytes']:,} | {l['ratio']:.1f} |")
print(f"\n{m['triangles']:,} triangles, {m['bytes']:,} bytes (ratio {m['ratio']:.1f}) in {m['seconds']:.2f} s, "
      f"peak RSS {m['peak_rss_bytes'] / 1e6:.0f} MB; glTF level {m['glb']['level']}: {m['glb']['triangles']:,} triangles, {m['glb']['bytes']:,} bytes\n")
print("| render | ray casting (s) | mesh pass (s) | triangles drawn | rays meeting a surface | passes |\n|---|---|---|---|---|---|")
for s in ("volume", "with_mesh"):
    r = json.load(open(f"{out}/render-{s}.json"))
    mm = r.get("meshes") or {}
    print(f"| {s} | {r['seconds']['raycast']:.2f} | {r['seconds'].get('mesh_pass', 0):.2f} | {mm.get('triangles_drawn', 0):,} | "
          f"{mm.get('rays_meeting_a_surface', 0):,} | {r['out_of_core']['passes']} |")
PY
