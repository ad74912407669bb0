#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Rays (and samples) each sampler needs to reach an estimated eta_rel of 1e-2 on the generated
# scenes, the true eta_rel against the per-pixel image from the same kernel, and the sampler's
# per-iteration overhead (everything but ray casting) relative to ray casting.
# Usage: tools/bench_sampler.sh [build/bin/brickcast] [size] [tol]
set -euo pipefail
BIN="${1:-build/bin/brickcast}"
SIZE="${2:-512}"
TOL="${3:-1e-2}"
HERE="$(cd "$(dirname "$0")/.." && pwd)"
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
"$BIN" demo --write-scene "$T/ml.json" --width 8 --height 8 --no-progress > /dev/null
printf '%-16s %-8s %9s %9s %12s %10s %10s %9s\n' scene method rays "rays/px" samples est_eta true_eta overhead
for scene in "$T/ml.json" "$HERE/docs/examples/ct_solid.json" "$HERE/docs/examples/sdf_iso.json"; do
    name=$(basename "$scene" .json)
    "$BIN" render "$scene" --width "$SIZE" --height "$SIZE" -o "$T/ref.exr" --no-progress > /dev/null
    for method in fem levoy uniform; do
        "$BIN" render "$scene" --width "$SIZE" --height "$SIZE" --sampler "$method" --tol "$TOL" -o "$T/a.exr" --json > "$T/a.json"
        true_eta=$("$BIN" compare "$T/a.exr" "$T/ref.exr" --json | /usr/bin/python3 -c 'import json,sys; print(json.load(sys.stdin)["eta_rel"])')
        /usr/bin/python3 - "$T/a.json" "$name" "$method" "$true_eta" "$SIZE" <<'PY'
import json, sys
d = json.load(open(sys.argv[1])); n = int(sys.argv[5]) ** 2
print(f"{sys.argv[2]:16s} {sys.argv[3]:8s} {d['rays']:9d} {d['rays']/n:9.3f} {d['samples']:12d} {d['eta_rel']:10.3g} {float(sys.argv[4]):10.3g} {100*d['overhead_fraction']:8.1f}%")
PY
    done
done
