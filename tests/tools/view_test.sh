#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# brickcast view under Xvfb (started here with xvfb-run): scripted camera moves, refinement and
# screenshots; a screenshot equals `brickcast render` of its scene file with the same sampler
# settings; a camera move mid-refinement restarts the loop; a store opens directly; no display and
# bad scripts are clear errors; time-sliced iterations abandoned by a camera move leave no stale
# cells; a cold store streams with coarser levels standing in; the editor adds and removes points.
set -u
BIN="$1"
# shellcheck source=test_lib.sh
. "$(dirname "$0")/test_lib.sh"
if ! command -v xvfb-run > /dev/null; then echo "FAIL xvfb-run is not installed (tools/setup.sh installs xvfb)"; exit 1; fi
X() { timeout 300 xvfb-run -a -s "-screen 0 640x480x24" "$BIN" "$@"; }
# like_render CHECK SHOT SAMPLER_ARGS...: SHOT.exr equals `brickcast render SHOT.json` with those
# sampler settings. Same sampler, settings and kernel: only float rounding may differ (so no
# stale cells either).
like_render() {
    local name="$1" shot="$2" d
    shift 2
    "$BIN" render "$shot.json" "$@" -o "$shot.render.exr" --no-progress > /dev/null
    d=$("$BIN" compare "$shot.exr" "$shot.render.exr" --json | /usr/bin/python3 -c 'import json,sys; print(json.load(sys.stdin)["max_abs"])')
    if /usr/bin/python3 -c "import sys; sys.exit(0 if float('$d') <= 1e-5 else 1)"; then ok "$name"; else bad "$name: max abs $d"; fi
}

"$BIN" demo --write-scene "$T/s.json" --width 96 --height 80 --no-progress -o "$T/d.png" > /dev/null
# A camera move in the middle of a time-sliced iteration: frames of half a millisecond cast one
# small chunk each, so the orbit lands on a partly cast iteration.
cat > "$T/slice.txt" <<SCRIPT
budget 0.5
steps 1
frames 2
orbit 10 0
budget 33
refine
screenshot $T/g
tf-add 0
tf-remove 2
resize 80 60
refine
screenshot $T/h
quit
SCRIPT
if X view "$T/s.json" --script "$T/slice.txt" --tol 0.001 --m 200 > "$T/slice.out" 2>&1; then ok sliced-run; else bad "sliced-run: $(tail -3 "$T/slice.out")"; fi
if /usr/bin/python3 - "$T/slice.out" <<'PY'
import re, sys
text = open(sys.argv[1]).read()
m = re.search(r"restart: iteration counter reset \(iteration 1 abandoned at (\d+) of (\d+) nodes\)", text)
assert m and 0 < int(m.group(1)) < int(m.group(2)), "no restart of a partly cast iteration"
after = text[m.end():]
# the loop starts again from the initial grid
assert re.search(r"^iteration 0:", after, re.M), "no fresh iteration 0"
# frames of a partly cast iteration show how far it got
assert re.search(r"^frame \d+: .*iteration 1, \d+ of \d+ rays cast", text, re.M)
PY
then ok mid-iteration-move-restarts; else bad mid-iteration-move-restarts; fi
for shot in g h; do like_render "screenshot-$shot-equals-render" "$T/$shot" --sampler fem --m 200 --tol 0.001; done
# The image followed the window to 80x60.
if /usr/bin/python3 -c "
import json; i = json.load(open('$T/h.json'))['image']; assert (i['width'], i['height']) == (80, 60), i" &&
   grep -q "^resize: 80x60" "$T/slice.out"; then ok resize-follows-window; else bad resize-follows-window; fi
# tf-add 0 put a point halfway between points 0 and 1; tf-remove 2 took out the old point 1.
if /usr/bin/python3 -c "
import json, sys
g = json.load(open('$T/g.json'))['transfer_function']['points']
h = json.load(open('$T/h.json'))['transfer_function']['points']
assert len(h) == len(g), (len(g), len(h))
assert abs(h[1]['value'] - 0.5 * (g[0]['value'] + g[1]['value'])) < 1e-9
assert [p['value'] for p in h[2:]] == [p['value'] for p in g[2:]]"; then ok tf-add-remove; else bad tf-add-remove; fi
# Removing points one by one stops, with an error on the line that would leave one.
n=$(/usr/bin/python3 -c "import json; print(len(json.load(open('$T/s.json'))['transfer_function']['points']))")
for _ in $(seq "$n"); do echo "tf-remove 0"; done > "$T/tfmin.txt"
err=$(X view "$T/s.json" --script "$T/tfmin.txt" 2>&1); rc=$?
if [ $rc -ne 0 ] && printf '%s' "$err" | grep -qF "tfmin.txt:$((n - 1)): tf-remove: a transfer function keeps at least two points"; then ok tf-keeps-two; else bad "tf-keeps-two: rc $rc, $err"; fi
cat > "$T/script.txt" <<SCRIPT
# one iteration, then a camera move mid-refinement
steps 1
orbit 30 10
steps 1
refine
screenshot $T/a
zoom 0.8
pan 0.1 0
refine
screenshot $T/b
display error
display quadtree
display image
tf 1 0.45 0.2 0.8 0.3 4
method levoy
m 150
refine
screenshot $T/e
quit
SCRIPT
if X view "$T/s.json" --script "$T/script.txt" --tol 0.001 --m 200 > "$T/out.txt" 2>&1; then ok scripted-run; else bad "scripted-run: $(tail -3 "$T/out.txt")"; fi
# After the orbit the next iteration is 0 again (the loop restarted from the initial grid).
if /usr/bin/python3 - "$T/out.txt" <<'PY'
import re, sys
lines = [l.strip() for l in open(sys.argv[1]) if l.startswith(("iteration", "restart"))]
# restart (the first begin), iteration 0 not yet done, restart after the orbit, iteration 0 again
assert lines[0].startswith("restart") and lines[1].startswith("iteration 0:") and "(" not in lines[1], lines[:4]
assert lines[2].startswith("restart") and lines[3].startswith("iteration 0:"), lines[:4]
PY
then ok camera-move-restarts; else bad camera-move-restarts; fi
for shot in a b; do like_render "screenshot-$shot-equals-render" "$T/$shot" --sampler fem --m 200 --tol 0.001; done
like_render screenshot-e-equals-render "$T/e" --sampler levoy --m 150 --tol 0.001  # after the live edits
if [ -s "$T/a.png" ] && [ -s "$T/b.png" ]; then ok screenshot-png; else bad screenshot-png; fi
# The edited transfer function is in the screenshot's scene file, and it changed the image.
if /usr/bin/python3 -c "
import json, sys; p = json.load(open('$T/e.json'))['transfer_function']['points'][1]
sys.exit(0 if abs(p['value'] - 0.45) < 1e-9 and abs(p['absorption'] - 4) < 1e-9 else 1)" &&
   [ "$("$BIN" compare "$T/e.exr" "$T/b.exr" --json | /usr/bin/python3 -c 'import json,sys; print(json.load(sys.stdin)["max_abs"] > 0.01)')" = True ]; then
    ok tf-edit; else bad tf-edit; fi
printf 'tf 9 0.5 1 1 1 1\n' > "$T/badtf.txt"
err=$(X view "$T/s.json" --script "$T/badtf.txt" 2>&1); rc=$?
if [ $rc -ne 0 ] && printf '%s' "$err" | grep -qF "badtf.txt:1: tf: no point 9"; then ok bad-tf; else bad "bad-tf: rc $rc, $err"; fi

# A store opened directly gets a transfer function from its range and histogram.
"$BIN" convert --generate ct-solid:32 --brick-size 8 -o "$T/ct.bcs" --no-progress > /dev/null
# Cold, the first image comes from coarser levels while the bricks stream; the refined one is exact.
printf 'display lod\nrefine\nscreenshot %s/c\ndisplay image\nquit\n' "$T" > "$T/store.txt"
if X view "$T/ct.bcs" --width 64 --height 64 --script "$T/store.txt" > "$T/store.out" 2>&1 && [ -s "$T/c.exr" ] &&
   grep -q '"store"' "$T/c.json"; then ok store-directly; else bad "store-directly: $(tail -3 "$T/store.out")"; fi
if grep -q "^frame 0: .*coarser levels stand in" "$T/store.out"; then ok store-streams-with-stand-ins; else bad store-streams-with-stand-ins; fi
like_render store-screenshot-equals-render "$T/c" --sampler fem --m 1000 --tol 0.001

# The level-of-detail map: a store opened directly uses footprint LOD, so zoomed out 4x (about 3.4
# voxels a pixel) its rays read level 1; with --lod full they read level 0 wherever they sample.
printf 'display lod\nzoom 4\nrefine\ndisplay image\ndisplay lod\nquit\n' > "$T/lod.txt"
X view "$T/ct.bcs" --width 64 --height 64 --script "$T/lod.txt" > "$T/lod.out" 2>&1
X view "$T/ct.bcs" --width 64 --height 64 --lod full --script "$T/lod.txt" > "$T/lodfull.out" 2>&1
if /usr/bin/python3 - "$T/lod.out" "$T/lodfull.out" <<'PY'
import re, sys
def last(path):
    maps = [l for l in open(path) if l.startswith("lod map:")]
    return {int(a): float(b) for a, b in re.findall(r"level (\d+) ([\d.]+)%", maps[-1])}
fp, full = last(sys.argv[1]), last(sys.argv[2])
assert fp[1] > 0 and fp[0] == 0, fp
assert full[0] > 0 and all(v == 0 for k, v in full.items() if k > 0), full
PY
then ok lod-map; else bad "lod-map: $(grep 'lod map' "$T/lod.out" "$T/lodfull.out" | tail -2)"; fi
err=$(X view "$T/s.json" --lod full --script "$T/lod.txt" 2>&1); rc=$?
if [ $rc -ne 0 ] && printf '%s' "$err" | grep -qF -- "--lod applies to brick stores"; then ok lod-needs-store; else bad "lod-needs-store: rc $rc, $err"; fi

# A store that fails mid-session: the viewer reports it and keeps running.
cp -r "$T/ct.bcs" "$T/broken.bcs"
truncate -s $(( $(stat -c %s "$T/broken.bcs/bricks-0000.vdb") / 2 )) "$T/broken.bcs/bricks-0000.vdb"
printf 'refine\nscreenshot %s/f\nquit\n' "$T" > "$T/broken.txt"
if X view "$T/broken.bcs" --width 64 --height 64 --script "$T/broken.txt" > "$T/broken.out" 2>&1 && [ -s "$T/f.exr" ] &&
   grep -q "bricks failed to load" "$T/broken.out"; then ok failing-store-keeps-running; else bad "failing-store-keeps-running: $(tail -3 "$T/broken.out")"; fi

printf 'orbit 10\n' > "$T/bad.txt"
err=$(X view "$T/s.json" --script "$T/bad.txt" 2>&1); rc=$?
if [ $rc -ne 0 ] && printf '%s' "$err" | grep -qF "bad.txt:1: 'orbit' expects a number"; then ok bad-script; else bad "bad-script: rc $rc, $err"; fi
# No OpenGL 4.5 (Mesa told to offer 3.3): the message says what was found.
err=$(MESA_GL_VERSION_OVERRIDE=3.3 X view "$T/s.json" --script "$T/bad.txt" 2>&1); rc=$?
if [ $rc -ne 0 ] && printf '%s' "$err" | grep -qF "no OpenGL 4.5 core window context" && printf '%s' "$err" | grep -qF "found OpenGL 3.3"; then
    ok no-gl45; else bad "no-gl45: rc $rc, $err"; fi
err=$(env -u DISPLAY "$BIN" view "$T/s.json" 2>&1); rc=$?
if [ $rc -ne 0 ] && printf '%s' "$err" | grep -qF "use 'brickcast render' for headless work"; then ok no-display; else bad "no-display: rc $rc, $err"; fi

# Meshes: a scene with a mesh folder; hiding the mesh in the viewer gives what `render` gives for
# the scene with it hidden, and a different image than with it shown.
"$BIN" convert --generate sdf:24 -o "$T/sdf.bcs" --brick-size 8 --no-progress > /dev/null
"$BIN" mesh "$T/sdf.bcs" --iso 0 -o "$T/sdf.mesh" --no-progress > /dev/null
/usr/bin/python3 - "$T" <<'PY'
import json, sys
t = sys.argv[1]
json.dump({"volume": {"store": "sdf.bcs"},
           "transfer_function": {"points": [{"value": -0.1, "emission": [1, 2, 4], "absorption": 4}, {"value": 0}]},
           "image": {"width": 48, "height": 40},
           "meshes": [{"source": "sdf.mesh", "color": [0.9, 0.6, 0.3], "opacity": 0.7}]},
          open(t + "/meshes.json", "w"))
PY
printf 'refine\nscreenshot %s/ms\nmesh 0 off\nrefine\nscreenshot %s/mh\nmesh 3 on\nquit\n' "$T" "$T" > "$T/mesh.txt"
X view "$T/meshes.json" --script "$T/mesh.txt" --tol 0.001 --m 200 > "$T/mesh.out" 2>&1
if grep -q "mesh: no mesh 3 (the scene has 1)" "$T/mesh.out"; then ok view-mesh-bad-index; else bad "view-mesh-bad-index: $(tail -2 "$T/mesh.out")"; fi
for shot in ms mh; do like_render "view-mesh-$shot-equals-render" "$T/$shot" --sampler fem --m 200 --tol 0.001; done
if /usr/bin/python3 -c "
import json; assert json.load(open('$T/mh.json'))['meshes'][0]['visible'] is False" &&
   ! "$BIN" compare "$T/ms.exr" "$T/mh.exr" --json | grep -q '"eta_rel": 0.0,'; then ok view-mesh-toggle; else bad view-mesh-toggle; fi

finish
