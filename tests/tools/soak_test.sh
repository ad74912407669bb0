#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Stores under load: four processes render the same store over and over (each image checked
# against a reference: equal bit for bit) while a fifth verifies every brick, for SECONDS seconds;
# then the store is rewritten under a running render, which must stop with the "changed on disk"
# error (exit 1), not crash or show mixed data. Prints renders, bricks read, errors, peak RSS.
# Usage: soak_test.sh BIN [SECONDS]
set -u
BIN="$1"; SECS="${2:-20}"
# shellcheck source=test_lib.sh
. "$(dirname "$0")/test_lib.sh"
"$BIN" convert --generate ct-solid:96 -o "$T/s.bcs" --brick-size 16 --no-progress > /dev/null
bricks=$("$BIN" info "$T/s.bcs" --json | /usr/bin/python3 -c 'import json, sys; print(json.load(sys.stdin)["bricks"])')
cat > "$T/s.json" <<'JSON'
{"volume": {"store": "s.bcs"},
 "transfer_function": {"points": [{"value": 0.2}, {"value": 0.55, "emission": [2, 2, 2.4], "absorption": 6}, {"value": 1, "emission": [6, 3, 1], "absorption": 20}]},
 "image": {"width": 48, "height": 48}, "integrator": {"method": "fixed", "step": 0.004}, "effects": ["shading"]}
JSON
# --gpu-budget 1: a pool of a few dozen slots, so every render loads, evicts and resumes.
"$BIN" render "$T/s.json" --gpu-budget 1 -o "$T/ref.exr" --no-progress > /dev/null || bad reference-render
end=$((SECONDS + SECS))
for i in 1 2 3 4; do
    (
        n=0
        while [ $SECONDS -lt $end ]; do
            if ! /usr/bin/time -f %M -a -o "$T/rss$i" "$BIN" render "$T/s.json" --gpu-budget 1 -o "$T/o$i.exr" --no-progress > /dev/null 2>> "$T/err$i"; then
                echo "render failed" >> "$T/fail$i"
            elif ! "$BIN" compare "$T/o$i.exr" "$T/ref.exr" --json | grep -q '"eta_rel": 0.0,'; then
                echo "image differs" >> "$T/fail$i"
            fi
            n=$((n + 1))
        done
        echo $n > "$T/n$i"
    ) &
done
(
    n=0
    while [ $SECONDS -lt $end ]; do
        /usr/bin/time -f %M -a -o "$T/rss5" "$BIN" info "$T/s.bcs" --verify > /dev/null 2>> "$T/err5" || echo "verify failed" >> "$T/fail5"
        n=$((n + 1))
    done
    echo $n > "$T/n5"
) &
wait
renders=$(cat "$T"/n[1-4] | awk '{s += $1} END {print s}')
verifies=$(cat "$T/n5")
errors=$(cat "$T"/fail* 2> /dev/null | wc -l)
peak=$(cat "$T"/rss[1-4] | sort -n | tail -1); peakr=$(sort -n "$T/rss5" | tail -1)
echo "soak: $renders renders (4 processes), $((verifies * bricks)) bricks read and verified ($verifies passes of $bricks), $errors errors, peak RSS ${peak} KiB a render, ${peakr} KiB the reader"
if [ "$errors" -eq 0 ] && [ "$renders" -ge 8 ] && [ "$verifies" -ge 1 ]; then ok soak; else bad "soak: $(cat "$T"/fail* "$T"/err* 2> /dev/null | head -5)"; fi

# A rewrite under a running render: --repeat renders the store again and again; the new store
# (another volume) replaces it once the render's preview (its first pass) is written, so the
# render has the old store open. The repeats outlast the conversion however slow (a sanitizer
# build): the render stops at the first one after the rewrite.
"$BIN" render "$T/s.json" --gpu-budget 1 --repeat 1000 --preview "$T/first.png" -o "$T/long.exr" --no-progress > /dev/null 2> "$T/long.err" &
pid=$!
for _ in $(seq 600); do [ -s "$T/first.png" ] && break; sleep 0.05; done
"$BIN" convert --generate marschner-lobb:96 -o "$T/s.bcs" --brick-size 16 --force --no-progress > /dev/null || bad rewrite-convert
wait $pid; rc=$?
if [ -s "$T/first.png" ] && [ $rc -eq 1 ] && grep -q "the store changed on disk since it was opened" "$T/long.err" && [ ! -e "$T/long.exr" ]; then
    ok rewrite-under-render; else bad "rewrite-under-render: rc $rc, $(cat "$T/long.err")"; fi
finish
