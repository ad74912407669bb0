#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Samples per second of the GLSL kernel (512x512, 256^3 f32 Marschner-Lobb, fixed step, 512
# samples per ray), unshaded and shaded, and of the CPU reference (256x256, same scenes).
# Best of N runs each. Usage: tools/bench_kernel.sh [build/bin/brickcast] [runs]
set -euo pipefail
BIN="${1:-build/bin/brickcast}"
RUNS="${2:-3}"
HERE="$(cd "$(dirname "$0")/.." && pwd)"
best() {  # best LABEL ARGS...: prints the best samples/s over RUNS runs
    local label="$1"; shift
    local bestv=0
    for _ in $(seq "$RUNS"); do
        v=$("$BIN" render "$@" --json --no-progress | /usr/bin/python3 -c \
            'import json,sys; d=json.load(sys.stdin); print(d["samples_per_second"], d["samples"]/d["rays"], d["seconds"]["raycast"], (d["gl"] or {}).get("renderer","cpu"))')
        read -r sps spr secs rend <<<"$v"
        if /usr/bin/python3 -c "import sys; sys.exit(0 if $sps > $bestv else 1)"; then bestv=$sps; line="$spr samples/ray, $secs s"; fi
    done
    printf '%-24s %7.1f M samples/s  (%s)\n' "$label" "$(/usr/bin/python3 -c "print($bestv/1e6)")" "$line"
}
best "glsl unshaded 512^2" "$HERE/bench/kernel_unshaded.json"
best "glsl shaded 512^2" "$HERE/bench/kernel_shaded.json"
best "cpu unshaded 256^2" "$HERE/bench/kernel_unshaded.json" --cpu --width 256 --height 256
best "cpu shaded 256^2" "$HERE/bench/kernel_shaded.json" --cpu --width 256 --height 256
