#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# brickcast bench end to end on the quick suite (a 24^3 store, 48x48): rows for every method and
# iteration, the cost tables, cached references reused (same numbers) and rebuilt with --refresh,
# plots when matplotlib is there, and bad suites as one clear error.
set -u
BIN="$1"; SRC="$2"
# shellcheck source=test_lib.sh
. "$(dirname "$0")/test_lib.sh"

if "$BIN" bench "$SRC/bench/suites/quick.json" --out "$T/a" --cache "$T/cache" --json --no-progress > "$T/a.json"; then
    ok bench-runs; else bad bench-runs; fi
if /usr/bin/python3 - "$T/a" <<'PY'
import csv, json, math, os, sys
out = sys.argv[1]
rows = list(csv.DictReader(open(os.path.join(out, "rows.csv"))))
methods = {r["method"] for r in rows}
assert methods == {"fem", "levoy", "uniform"}, methods
for m in methods:
    run = [r for r in rows if r["method"] == m]
    assert [int(r["iteration"]) for r in run] == list(range(len(run))), "one row per iteration"
    rays = [int(r["rays"]) for r in run]
    assert rays == sorted(rays) and rays[-1] <= 49 * 49, rays
    assert float(run[-1]["eta_true"]) <= 0.01 or int(run[-1]["rays"]) >= 48 * 48, "runs go on to the last target"
    assert int(run[-1]["bricks_decompressed"]) > 0 and int(run[-1]["bytes_decompressed"]) > 0
    for r in run:
        assert math.isfinite(float(r["eta_true"])) and float(r["seconds"]) >= 0
table = list(csv.DictReader(open(os.path.join(out, "summary.csv"))))
assert len(table) == 3 * 3, len(table)
uni = [t for t in table if t["method"] == "uniform" and t["reached"] == "true"]
assert uni and all(abs(float(t["rays_vs_uniform"]) - 1) < 1e-12 for t in uni)
assert "What accuracy costs" in open(os.path.join(out, "summary.md")).read()
sweep = list(csv.DictReader(open(os.path.join(out, "sweep.csv"))))
assert len(sweep) == 2 and int(sweep[0]["samples"]) < int(sweep[1]["samples"]), "a finer tolerance takes more samples"
meta = json.load(open(os.path.join(out, "meta.json")))
assert meta["scenes"][0]["reference"]["cached"] is False
PY
then ok rows-and-tables; else bad rows-and-tables; fi
if /usr/bin/python3 -c "import matplotlib" 2>/dev/null; then
    if [ -s "$T/a/plot_ml-store.png" ] && [ -s "$T/a/equal_rays_ml-store.png" ] && [ -s "$T/a/step_doubling.png" ]; then
        ok plots; else bad plots; fi
fi
# A second run reuses the reference and reproduces every error; --refresh rebuilds it.
"$BIN" bench "$SRC/bench/suites/quick.json" --out "$T/b" --cache "$T/cache" --no-plots --no-progress > /dev/null
if /usr/bin/python3 - "$T/a" "$T/b" <<'PY'
import csv, json, sys
a = list(csv.DictReader(open(sys.argv[1] + "/rows.csv"))); b = list(csv.DictReader(open(sys.argv[2] + "/rows.csv")))
assert [(r["rays"], r["eta_true"]) for r in a] == [(r["rays"], r["eta_true"]) for r in b]
assert json.load(open(sys.argv[2] + "/meta.json"))["scenes"][0]["reference"]["cached"] is True
PY
then ok cached-reference; else bad cached-reference; fi
"$BIN" bench "$SRC/bench/suites/quick.json" --out "$T/c" --cache "$T/cache" --no-plots --no-progress --refresh > /dev/null
if grep -q '"cached": false' "$T/c/meta.json"; then ok refresh; else bad refresh; fi

expect_error() {  # NAME PATTERN ARGS...
    local name="$1" pattern="$2"; shift 2
    local err rc
    err=$("$BIN" "$@" 2>&1 >/dev/null); rc=$?
    if [ $rc -eq 0 ]; then bad "$name: exit 0"; return; fi
    if ! printf '%s' "$err" | grep -qF -- "$pattern"; then bad "$name: '$err' lacks '$pattern'"; return; fi
    ok "$name"
}
printf '{"scenes": [{"name": "a", "scene": "x.json"}], "methods": [{"method": "fem", "mm": [1]}]}\n' > "$T/bad1.json"
expect_error unknown-key "/methods/0/mm" bench "$T/bad1.json" --out "$T/x" --cache "$T/cache"
printf '{"scenes": [], "methods": [{"method": "fem"}]}\n' > "$T/bad2.json"
expect_error no-scenes "expected at least one scene" bench "$T/bad2.json" --out "$T/x" --cache "$T/cache"
printf '{"scenes": [{"name": "a", "scene": "x.json"}], "methods": [{"method": "best"}]}\n' > "$T/bad3.json"
expect_error bad-method "fem, levoy, uniform" bench "$T/bad3.json" --out "$T/x" --cache "$T/cache"
expect_error no-suite "no such suite file" bench "$T/none.json"

finish
