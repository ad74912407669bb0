#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Bad input to the brickcast command: each case must exit non-zero with one error line that names
# the culprit, and leave no output file behind. Also checks --help and a good render end to end.
set -u
BIN="$1"
HERE="$2"
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
fails=0; passes=0

scene() {  # scene NAME JSON
    printf '%s\n' "$2" > "$T/$1.json"
}
expect_error() {  # expect_error NAME PATTERN ARGS...
    local name="$1" pattern="$2"; shift 2
    rm -f "$T/out.exr" "$T/out.png"
    local err rc
    err=$("$BIN" "$@" 2>&1 >/dev/null); rc=$?
    local lines; lines=$(printf '%s\n' "$err" | grep -c .)
    if [ $rc -eq 0 ]; then echo "FAIL $name: exit 0"; fails=$((fails+1)); return; fi
    if ! printf '%s' "$err" | grep -qF -- "$pattern"; then echo "FAIL $name: '$err' lacks '$pattern'"; fails=$((fails+1)); return; fi
    if [ "$lines" -ne 1 ]; then echo "FAIL $name: expected one error line, got: $err"; fails=$((fails+1)); return; fi
    if ls "$T" | grep -qE '^(out\.(exr|png))$|tmp-'; then echo "FAIL $name: left output behind: $(ls "$T")"; fails=$((fails+1)); return; fi
    echo "ok   $name"; passes=$((passes+1))
}

TF='"transfer_function": {"points": [{"value": 0, "emission": [1,1,1], "absorption": 1}]}'
IMG='"image": {"width": 8, "height": 8}'

expect_error missing-scene "$T/none.json: cannot open" render "$T/none.json" -o "$T/out.exr"
printf '{ "volume": ' > "$T/broken.json"
expect_error malformed-json "broken.json:1:" render "$T/broken.json" -o "$T/out.exr"
scene unknown-key "{\"volume\": {\"generator\": \"ramp\"}, $TF, \"colour\": 1}"
expect_error unknown-key "/colour: unknown key" render "$T/unknown-key.json" -o "$T/out.exr"
head -c 100 /dev/zero > "$T/vol.raw"
scene raw-size "{\"volume\": {\"raw\": \"vol.raw\", \"dims\": [4,4,4], \"type\": \"u16\"}, $TF, $IMG}"
expect_error raw-size "expected 128 bytes" render "$T/raw-size.json" -o "$T/out.exr"
scene raw-missing "{\"volume\": {\"raw\": \"nope.raw\", \"dims\": [4,4,4]}, $TF, $IMG}"
expect_error raw-missing "nope.raw: cannot open raw volume" render "$T/raw-missing.json" -o "$T/out.exr"
scene dims-zero "{\"volume\": {\"generator\": \"ramp\", \"dims\": [0,4,4]}, $TF, $IMG}"
expect_error dims-zero "/volume/dims: expected an array of 3 positive integers" render "$T/dims-zero.json" -o "$T/out.exr"
scene dims-overflow "{\"volume\": {\"generator\": \"ramp\", \"dims\": [4294967296,4294967296,4096]}, $TF, $IMG}"
expect_error dims-overflow "overflow" render "$T/dims-overflow.json" -o "$T/out.exr"
scene image-zero "{\"volume\": {\"generator\": \"ramp\"}, $TF, \"image\": {\"width\": 0, \"height\": 8}}"
expect_error image-zero "/image/width: expected an integer in [1, 16384]" render "$T/image-zero.json" -o "$T/out.exr"
scene image-big "{\"volume\": {\"generator\": \"ramp\"}, $TF, \"image\": {\"width\": 20000, \"height\": 8}}"
expect_error image-big "/image/width: expected an integer in [1, 16384], got 20000" render "$T/image-big.json" -o "$T/out.exr"
scene tf-empty "{\"volume\": {\"generator\": \"ramp\"}, \"transfer_function\": {\"points\": []}, $IMG}"
expect_error tf-empty "needs at least one control point" render "$T/tf-empty.json" -o "$T/out.exr"
scene tf-unsorted "{\"volume\": {\"generator\": \"ramp\"}, \"transfer_function\": {\"points\": [{\"value\": 1}, {\"value\": 0.5}]}, $IMG}"
expect_error tf-unsorted "strictly increasing" render "$T/tf-unsorted.json" -o "$T/out.exr"
scene effect "{\"volume\": {\"generator\": \"ramp\"}, $TF, $IMG, \"effects\": [\"shadows\"]}"
expect_error unknown-effect "unknown effect 'shadows'" render "$T/effect.json" -o "$T/out.exr"
scene filter "{\"volume\": {\"generator\": \"ramp\"}, $TF, $IMG, \"filter\": \"cubic\"}"
expect_error unknown-filter "/filter: expected auto, texture or exact, got 'cubic'" render "$T/filter.json" -o "$T/out.exr"
scene cam-nowhere "{\"volume\": {\"generator\": \"ramp\"}, $TF, $IMG, \"camera\": {\"position\": [1,1,1], \"look_at\": [1,1,1]}}"
expect_error camera-nowhere "looks nowhere" render "$T/cam-nowhere.json" -o "$T/out.exr"
scene cam-up "{\"volume\": {\"generator\": \"ramp\"}, $TF, $IMG, \"camera\": {\"position\": [0,3,0], \"look_at\": [0,0,0], \"up\": [0,1,0]}}"
expect_error camera-up-parallel "up is parallel" render "$T/cam-up.json" -o "$T/out.exr"
scene good "{\"volume\": {\"generator\": \"ramp\", \"dims\": [8,8,8]}, $TF, $IMG}"
expect_error bad-extension "expected a name ending in .exr or .png" render "$T/good.json" -o "$T/out.tiff"
expect_error bad-filter-flag "--filter: expected auto, texture or exact, got 'linear'" render "$T/good.json" -o "$T/out.exr" --filter linear
expect_error bad-width "--width: expected an image size in [1, 16384]" render "$T/good.json" --width 0 -o "$T/out.exr"
expect_error bad-gl "unknown context kind 'metal'" render "$T/good.json" --gl metal -o "$T/out.exr"
expect_error unknown-flag "brickcast render: error: The following argument was not expected: --bogus" render "$T/good.json" --bogus -o "$T/out.exr"
if "$BIN" render --bogus > /dev/null 2>&1; [ $? -eq 1 ]; then echo "ok   unknown-flag-exit-1"; passes=$((passes+1)); else echo "FAIL unknown-flag: exit other than 1"; fails=$((fails+1)); fi
expect_error unwritable "/nonexistent-dir/out.exr: cannot write EXR" render "$T/good.json" -o /nonexistent-dir/out.exr
# A full disk (/dev/full behind names of the right kind) is reported with its cause, and a JSON
# summary that cannot reach standard output fails the run rather than vanishing.
if [ -w /dev/full ]; then
    ln -s /dev/full "$T/full.exr"; ln -s /dev/full "$T/full.png"
    expect_error full-exr "full.exr: cannot write EXR (No space left on device)" render "$T/good.json" -o "$T/full.exr"
    expect_error full-png "full.png: cannot write PNG (No space left on device)" render "$T/good.json" -o "$T/full.png"
    rm -f "$T/full.exr" "$T/full.png"
    err=$("$BIN" render "$T/good.json" --json -o "$T/out.exr" 2>&1 >/dev/full); rc=$?
    if [ $rc -ne 0 ] && [ "$err" = "brickcast render: error: cannot write to standard output (No space left on device)" ]; then
        echo "ok   full-stdout"; passes=$((passes+1))
    else echo "FAIL full-stdout: exit $rc, '$err'"; fails=$((fails+1)); fi
fi

# No OpenGL 4.5 (Mesa reports 3.3 when told to): one line naming every context kind tried.
export MESA_GL_VERSION_OVERRIDE=3.3
expect_error no-gl45 "no OpenGL 4.5 core context could be created (tried EGL surfaceless:" render "$T/good.json" -o "$T/out.exr"
expect_error no-gl45-osmesa "(tried OSMesa:" render "$T/good.json" --gl osmesa -o "$T/out.exr"
unset MESA_GL_VERSION_OVERRIDE

# Adaptive sampling: bad options, then a run that writes every output.
expect_error bad-sampler "--sampler: unknown method 'random' (expected fem, levoy or uniform)" render "$T/good.json" --sampler random -o "$T/out.exr"
expect_error bad-cell "--initial-cell: expected a power of two in [2, 4096], got 6" render "$T/good.json" --sampler fem --initial-cell 6 -o "$T/out.exr"
expect_error quadtree-alone "--quadtree and --strict-data-bound need --sampler" render "$T/good.json" --quadtree "$T/q.png" -o "$T/out.exr"
expect_error strict-alone "--strict-data-bound need --sampler" render "$T/good.json" --strict-data-bound -o "$T/out.exr"
expect_error bad-integrator "--integrator: expected fixed or step-doubling" render "$T/good.json" --integrator rk4 -o "$T/out.exr"
scene wave "{\"volume\": {\"generator\": \"marschner-lobb\", \"dims\": [24,24,24]}, \"transfer_function\": {\"points\": [{\"value\": 0}, {\"value\": 1, \"emission\": [2,1,0.5], \"absorption\": 10}]}, \"image\": {\"width\": 40, \"height\": 24}}"
if "$BIN" render "$T/wave.json" --sampler fem --tol 0 --m 20 --initial-cell 8 -o "$T/ad.exr" --quadtree "$T/q.png" \
     --every-iteration "$T/iters" --integrator-tol 1e-3 --json > "$T/ad.json" &&
   [ -s "$T/ad.exr" ] && [ -s "$T/q.png" ] && [ -s "$T/iters/iteration_0000.exr" ] && [ -s "$T/iters/iteration_0001.png" ] &&
   /usr/bin/python3 - "$T/ad.json" <<'PY'
import json, sys
d = json.load(open(sys.argv[1]))
its = d["sampler"]["iterations"]
assert d["sampler"]["stop_reason"] == "pixel-accuracy", d["sampler"]["stop_reason"]
assert sum(i["new_nodes"] for i in its) == d["rays"], "new nodes per iteration sum to the rays"
assert d["integrator"] == "step-doubling"
for k in ("rays", "samples", "eta", "eta_rel", "seconds"):
    assert k in its[0], k
PY
then
    "$BIN" render "$T/wave.json" --integrator-tol 1e-3 -o "$T/full.exr" > /dev/null
    if [ "$("$BIN" compare "$T/ad.exr" "$T/full.exr" --json | /usr/bin/python3 -c 'import json,sys; print(json.load(sys.stdin)["max_abs"])')" = "0.0" ]; then
        echo "ok   sampler-outputs-and-pixel-accuracy"; passes=$((passes+1))
    else echo "FAIL sampler: pixel accuracy differs from the full render"; fails=$((fails+1)); fi
else
    echo "FAIL sampler-outputs"; fails=$((fails+1))
fi

# A tolerance below what the integrator allows: the run stops, says so and why, and its EXR
# carries the estimate per pixel, which compare checks against a finer reference.
scene iso "{\"volume\": {\"generator\": \"sdf\", \"dims\": [48,48,48]}, \"transfer_function\": {\"points\": [{\"value\": 0}]}, \"image\": {\"width\": 48, \"height\": 48}, \"integrator\": {\"method\": \"fixed\", \"step\": 0.01}, \"effects\": [\"iso-surface\"], \"iso_surface\": {\"value\": 0}}"
scene isofine "{\"volume\": {\"generator\": \"sdf\", \"dims\": [48,48,48]}, \"transfer_function\": {\"points\": [{\"value\": 0}]}, \"image\": {\"width\": 48, \"height\": 48}, \"integrator\": {\"method\": \"fixed\", \"step\": 0.000625}, \"effects\": [\"iso-surface\"], \"iso_surface\": {\"value\": 0}}"
if "$BIN" render "$T/iso.json" --sampler fem --tol 1e-4 -o "$T/iso.exr" --json > "$T/iso.out" 2> "$T/iso.err" &&
   grep -q "render: the tolerance 0.0001 is below what the integrator allows" "$T/iso.err" &&
   "$BIN" render "$T/isofine.json" -o "$T/isofine.exr" > /dev/null 2>&1 &&
   "$BIN" compare "$T/iso.exr" "$T/isofine.exr" --json > "$T/iso.cmp" &&
   /usr/bin/python3 - "$T/iso.out" "$T/iso.cmp" <<'PY'
import json, sys
d = json.load(open(sys.argv[1]))
c = json.load(open(sys.argv[2]))
assert d["sampler"]["stop_reason"] == "error-floor", d["sampler"]["stop_reason"]
assert "integrator" in d["sampler"]["message"], d["sampler"]["message"]
e = d["eta"]
assert e["ray_rel"] > 1e-4 and abs(e["total_rel"] - (e["screen_rel"] + e["ray_rel"] + e["data_rel"])) < 1e-12, e
est = c["estimate"]
assert est is not None and est["eta_rel"] > 0 and est["pixels_exceeded"] >= 0, c
PY
then echo "ok   error-floor-and-estimate-channels"; passes=$((passes+1))
else echo "FAIL error-floor-and-estimate-channels"; cat "$T/iso.err"; fails=$((fails+1)); fi

# Help lists every flag with defaults; a good render writes both files.
if "$BIN" render --help | grep -q -- "--gl" && "$BIN" demo --help | grep -q -- "--write-scene"; then
    echo "ok   help"; passes=$((passes+1)); else echo "FAIL help"; fails=$((fails+1)); fi
if "$BIN" render "$T/good.json" -o "$T/good.exr" -o "$T/good.png" --json > "$T/summary.json" &&
   [ -s "$T/good.exr" ] && [ -s "$T/good.png" ] && grep -q '"samples"' "$T/summary.json" && grep -q '"renderer"' "$T/summary.json"; then
    echo "ok   good-render"; passes=$((passes+1)); else echo "FAIL good-render"; fails=$((fails+1)); fi

# The binary carries its shaders: a copy elsewhere renders from another folder; a shader folder
# given in BRICKCAST_SHADER_DIR that lacks the kernel is an error naming the file.
mkdir -p "$T/copy/bin" "$T/elsewhere"
cp "$BIN" "$T/copy/bin/brickcast"
if (cd "$T/elsewhere" && env -u BRICKCAST_SHADER_DIR "$T/copy/bin/brickcast" demo --width 16 --height 16 -o d.png --no-progress > /dev/null) &&
   [ -s "$T/elsewhere/d.png" ]; then
    echo "ok   copied-binary-renders"; passes=$((passes+1)); else echo "FAIL copied-binary-renders"; fails=$((fails+1)); fi
mkdir -p "$T/noshaders"
err=$(BRICKCAST_SHADER_DIR="$T/noshaders" "$BIN" demo --width 8 --height 8 -o "$T/x.png" 2>&1 >/dev/null); rc=$?
if [ $rc -ne 0 ] && printf '%s' "$err" | grep -qF "$T/noshaders/raycast_points.comp: cannot open shader file"; then
    echo "ok   shader-dir-override"; passes=$((passes+1)); else echo "FAIL shader-dir-override: rc $rc, $err"; fails=$((fails+1)); fi
# --version: the version, the commit built and the renderer.
if "$BIN" --version | head -1 | grep -qE '^brickcast [0-9]+\.[0-9]+\.[0-9]+ \(commit ([0-9a-f]+(-dirty)?|unknown)\)$' &&
   "$BIN" --version | grep -q '^OpenGL: '; then
    echo "ok   version"; passes=$((passes+1)); else echo "FAIL version: $("$BIN" --version 2>&1)"; fails=$((fails+1)); fi

echo "$passes passed, $fails failed"
[ $fails -eq 0 ]
