#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# brickcast's GLSL ray caster beside VTK's two (tools/vtk_peer.py), same scenes, machine and run.
# For each scene: brickcast in core (seconds.raycast of the second of two renders, as VTK's frames
# follow a warm-up one; best of RUNS), a fine-step reference, then
# VTK's fixed-point and GPU mappers (best of RUNS frames after a warm-up); every image's true
# eta_rel against the reference where the models agree (unshaded scenes), and for those scenes
# brickcast's adaptive sampler (fem, --tol 1e-2: seconds of rays, reconstruction and bookkeeping,
# and its true eta_rel), and brickcast as VTK's GPU mapper works (rays ending at opacity
# 1 - 1/255, the texture unit filtering every format). The reference is the
# harness's protocol (docs/bench.md): one ray per pixel, brickcast's GLSL kernel in core, a fixed
# step of the scene's step / 8 (1/4096 for steps of 1/512) and no early termination.
# Every method reads the same voxels: a generated volume is written once as raw
# (`brickcast convert --generate ... -o NAME.raw`) and both brickcast and VTK render that file.
# Scenes with step doubling are rendered with a fixed step of their `step`.
#
# Without SCENE arguments, the default set (docs/bench.md, "VTK as a peer"), each unshaded and
# shaded: the CT-like solid 256^3 f32 (bench/ooc_ct1024.json at step 1/512), Marschner-Lobb 256^3
# f32 (bench/kernel_unshaded.json) and the Colin27 MRI head (bench/scenes/mri_head.json, from
# mricron-data's ch2.nii.gz, skipped when not installed) at a fixed step of 1/512.
# Writes OUT/peer.json and OUT/table.md (OUT default bench/results/peer) and prints the table.
# Needs python3-vtk9 (bash tools/setup.sh --peers) and xvfb.
# Usage: tools/bench_peer.sh [--build DIR] [--runs N] [--out DIR] [--keep-images DIR] [SCENE.json...]
set -euo pipefail
HERE="$(cd "$(dirname "$0")/.." && pwd)"
COMMAND="tools/bench_peer.sh${*:+ $*}"
BUILD="$HERE/build"
RUNS=3
OUT="$HERE/bench/results/peer"
KEEP=""
SCENES=()
while [ $# -gt 0 ]; do
    case "$1" in
        --build) BUILD="$2"; shift 2 ;;
        --runs) RUNS="$2"; shift 2 ;;
        --out) OUT="$2"; shift 2 ;;
        --keep-images) KEEP="$2"; shift 2 ;;
        -h|--help) sed -n '3,20p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
        -*) echo "bench_peer.sh: unknown option '$1' (known: --build, --runs, --out, --keep-images)" >&2; exit 1 ;;
        *) SCENES+=("$1"); shift ;;
    esac
done
BIN="$BUILD/bin/brickcast"
PY=/usr/bin/python3
[ -x "$BIN" ] || { echo "bench_peer.sh: no $BIN (build the brickcast target first)" >&2; exit 1; }
"$PY" -c 'import vtk' 2> /dev/null ||
    { echo "bench_peer.sh: no VTK for $PY (bash tools/setup.sh --peers installs python3-vtk9)" >&2; exit 1; }
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
mkdir -p "$OUT"
[ -z "$KEEP" ] || mkdir -p "$KEEP"
START=$(date +%s)
LOAD_BEFORE=$(cut -d' ' -f1-3 /proc/loadavg)

# 1. The scenes to run, each with a raw volume and a fixed step, and their references.
"$PY" - "$HERE" "$BIN" "$T" "${SCENES[@]}" <<'PY'
import hashlib, json, os, subprocess, sys
here, bin_, t, given = sys.argv[1], sys.argv[2], sys.argv[3], sys.argv[4:]
load = lambda f: json.load(open(os.path.join(here, f)))
MRI = "/usr/share/mricron/templates/ch2.nii.gz"
runs, skipped = [], []

def raw_volume(v, base):
    """The scene volume @p v as a raw volume every method reads."""
    if "raw" in v:
        return dict(v, raw=v["raw"] if os.path.isabs(v["raw"]) else os.path.join(base, v["raw"]))
    if "generator" in v:
        spec = v["generator"] + ("" if "dims" not in v else ":%dx%dx%d" % tuple(v["dims"])) + ":" + v.get("type", "f32")
        args = ["--generate", spec] + (["--spacing"] + [repr(float(s)) for s in v["spacing"]] if "spacing" in v else [])
    else:
        sys.exit("bench_peer.sh: %s: a store volume; give the scene a raw volume "
                 "(brickcast convert SOURCE -o NAME.raw --json prints it)" % base)
    return convert(args)

def convert(args):
    out = os.path.join(t, "vol-" + hashlib.sha1(repr(args).encode()).hexdigest()[:12] + ".raw")
    if not os.path.exists(out):
        r = subprocess.run([bin_, "convert"] + args + ["-o", out, "--json", "--no-progress"],
                           check=True, capture_output=True, text=True)
        json.dump(json.loads(r.stdout)["volume"], open(out + ".json", "w"))
    return json.load(open(out + ".json"))

def add(name, scene, volume, shaded=None, step=None):
    s = json.loads(json.dumps(scene))
    s["volume"] = volume
    integ = s.get("integrator", {})
    if step is not None or integ.get("method", "fixed") != "fixed":
        integ = {"method": "fixed", "step": step or integ.get("step", 1 / 256),
                 **({"termination": integ["termination"]} if "termination" in integ else {})}
    s["integrator"] = integ
    if shaded is not None:
        s["effects"] = [e for e in s.get("effects", []) if e != "shading"] + (["shading"] if shaded else [])
    json.dump(s, open(os.path.join(t, name + ".json"), "w"), indent=1)
    ref = dict(s, integrator={"method": "fixed", "step": integ["step"] / 8, "termination": 0})
    json.dump(ref, open(os.path.join(t, name + ".ref.json"), "w"), indent=1)
    runs.append({"name": name, "shaded": "shading" in s.get("effects", []), "step": integ["step"]})

if given:
    for f in given:
        name = os.path.splitext(os.path.basename(f))[0]
        s = json.load(open(f))
        add(name, s, raw_volume(s["volume"], os.path.dirname(os.path.abspath(f))))
else:
    ct = load("bench/ooc_ct1024.json")
    ctv = raw_volume({"generator": "ct-solid", "dims": [256, 256, 256], "type": "f32"}, here)
    ml = load("bench/kernel_unshaded.json")
    mlv = raw_volume(ml["volume"], here)
    for shaded in (False, True):
        suffix = "-shaded" if shaded else ""
        add("ct-solid" + suffix, ct, ctv, shaded, 1 / 512)
        add("marschner-lobb" + suffix, ml, mlv, shaded)
    if os.path.exists(MRI):
        mri = load("bench/scenes/mri_head.json")
        mriv = convert([MRI])
        for shaded in (False, True):
            add("mri-head" + ("-shaded" if shaded else ""), mri, mriv, shaded, 1 / 512)
    else:
        skipped.append("mri-head: %s is not installed (Debian's mricron-data)" % MRI)
json.dump({"runs": runs, "skipped": skipped}, open(os.path.join(t, "plan.json"), "w"))
PY

# 2. Each scene: brickcast RUNS times, the reference (unshaded only), VTK's two mappers.
for name in $("$PY" -c 'import json,sys; print(" ".join(r["name"] for r in json.load(open(sys.argv[1]))["runs"]))' "$T/plan.json"); do
    echo "bench_peer.sh: $name" >&2
    for i in $(seq "$RUNS"); do
        "$BIN" render "$T/$name.json" -o "$T/$name.exr" --repeat 2 --json --no-progress > "$T/$name.bc$i.json"
    done
    # brickcast as VTK's GPU mapper works: rays end at opacity 1 - 1/255, the texture unit filters.
    "$PY" -c '
import json, sys
s = json.load(open(sys.argv[1])); s["integrator"]["termination"] = 1 / 255; s["filter"] = "texture"
json.dump(s, open(sys.argv[2], "w"))' "$T/$name.json" "$T/$name.like.json"
    for i in $(seq "$RUNS"); do
        "$BIN" render "$T/$name.like.json" -o "$T/$name.like.exr" --repeat 2 --json --no-progress > "$T/$name.like$i.json"
    done
    ref=()
    if "$PY" -c 'import json,sys; sys.exit("shading" in json.load(open(sys.argv[1])).get("effects", []))' "$T/$name.json"; then
        "$BIN" render "$T/$name.ref.json" -o "$T/$name.ref.exr" --json --no-progress > "$T/$name.ref.out.json"
        "$BIN" compare "$T/$name.exr" "$T/$name.ref.exr" --json > "$T/$name.cmp.json"
        ref=(--reference "$T/$name.ref.exr")
        # The adaptive sampler to --tol 1e-2: its time (rays, reconstruction, bookkeeping) and true error.
        for i in $(seq "$RUNS"); do
            "$BIN" render "$T/$name.json" -o "$T/$name.fem.exr" --sampler fem --tol 1e-2 --json --no-progress > "$T/$name.fem$i.json"
        done
        "$BIN" compare "$T/$name.fem.exr" "$T/$name.ref.exr" --json > "$T/$name.femcmp.json"
        "$BIN" compare "$T/$name.like.exr" "$T/$name.ref.exr" --json > "$T/$name.likecmp.json"
    fi
    images="${KEEP:+$KEEP/$name}"
    "$PY" "$HERE/tools/vtk_peer.py" "$T/$name.json" --runs "$RUNS" --json --brickcast "$BIN" \
        --out "${images:-$T/$name.vtk}" "${ref[@]}" > "$T/$name.vtk.json"
    if [ -n "$KEEP" ]; then cp "$T/$name.exr" "$KEEP/$name/brickcast.exr"; [ ${#ref[@]} -eq 0 ] || cp "$T/$name.ref.exr" "$KEEP/$name/reference.exr"; fi
done

# 3. The table and the JSON.
"$PY" - "$T" "$RUNS" "$OUT" "$HERE" "$START" "$LOAD_BEFORE" "$COMMAND" <<'PY'
import json, os, platform, subprocess, sys, time
t, runs, out, here, start, load_before, argv = sys.argv[1:8]
runs, start = int(runs), int(start)
plan = json.load(open(os.path.join(t, "plan.json")))
rows, gl = [], None
def rng(v):
    return {"best": min(v), "min": min(v), "max": max(v), "runs": v}
for r in plan["runs"]:
    n = r["name"]
    bc = [json.load(open(os.path.join(t, "%s.bc%d.json" % (n, i)))) for i in range(1, runs + 1)]
    gl = gl or bc[0].get("gl")
    cmp_path = os.path.join(t, n + ".cmp.json")
    cmp = json.load(open(cmp_path)) if os.path.exists(cmp_path) else None
    vtk = json.load(open(os.path.join(t, n + ".vtk.json")))
    d = bc[0]
    notes = ["termination %g" % json.load(open(os.path.join(t, n + ".json")))["integrator"].get("termination", 1e-4),
             "%.1f samples/ray" % (d["samples"] / d["rays"])]
    if r["shaded"]:
        notes.append("shaded: times only (the models differ)")
    base = {"scene": n, "shaded": r["shaded"], "width": d["image"]["width"], "height": d["image"]["height"],
            "sample_distance": r["step"]}
    ref = None
    if cmp:
        ro = json.load(open(os.path.join(t, n + ".ref.out.json")))
        ref = {"step": r["step"] / 8, "termination": 0, "seconds_raycast": ro["seconds"]["raycast"],
               "samples": ro["samples"]}
    rows.append(dict(base, method="brickcast-glsl", seconds=rng([x["seconds"]["raycast"] for x in bc]),
                     samples=d["samples"], rays=d["rays"], eta_rel=cmp["eta_rel"] if cmp else None,
                     models_agree=not r["shaded"], notes=notes, reference=ref))
    like = [json.load(open(os.path.join(t, "%s.like%d.json" % (n, i)))) for i in range(1, runs + 1)]
    likecmp = json.load(open(os.path.join(t, n + ".likecmp.json"))) if cmp else None
    rows.append(dict(base, method="brickcast-like-vtk", seconds=rng([x["seconds"]["raycast"] for x in like]),
                     samples=like[0]["samples"], rays=like[0]["rays"], eta_rel=likecmp["eta_rel"] if likecmp else None,
                     models_agree=not r["shaded"],
                     notes=["rays end at opacity 1 − 1/255 and the texture unit filters, as VTK's GPU mapper",
                            "%.1f samples/ray" % (like[0]["samples"] / like[0]["rays"])]))
    if cmp:
        fem = [json.load(open(os.path.join(t, "%s.fem%d.json" % (n, i)))) for i in range(1, runs + 1)]
        fs = [x["seconds"]["raycast"] + x["seconds"]["reconstruct"] + x["seconds"]["sampler_overhead"] for x in fem]
        rows.append(dict(base, method="brickcast-fem", seconds=rng(fs), samples=fem[0]["samples"], rays=fem[0]["rays"],
                         eta_rel=json.load(open(os.path.join(t, n + ".femcmp.json")))["eta_rel"], models_agree=True,
                         notes=["adaptive sampler, --tol 1e-2 (stops on its estimate)",
                                "%d rays (%.2f per pixel)" % (fem[0]["rays"], fem[0]["rays"] / d["rays"])]))
    for v in vtk["results"]:
        vn = v["notes"] + (["the reference rounded to 8 bits: eta_rel %.2g" % vtk["eta_rel_8bit_floor"]]
                           if vtk.get("eta_rel_8bit_floor") is not None else [])
        rows.append(dict(base, method=v["method"], seconds=v["seconds"], eta_rel=v["eta_rel"] if cmp else None,
                         models_agree=v["models_agree"], notes=vn, eta_rel_8bit_floor=vtk.get("eta_rel_8bit_floor"),
                         gl=v["gl"], vtk=vtk["vtk"]))
commit = subprocess.run(["git", "-C", here, "rev-parse", "--short", "HEAD"], capture_output=True, text=True).stdout.strip()
cpu = next((l.split(":", 1)[1].strip() for l in open("/proc/cpuinfo") if l.startswith("model name")), platform.processor())
meta = {"date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()), "commit": commit or "unknown",
        "machine": {"cpu": cpu, "cores": os.cpu_count(), "gl": gl}, "runs": runs,
        "command": argv, "wall_seconds": int(time.time()) - start,
        "load_average_before": load_before, "load_average_after": " ".join(open("/proc/loadavg").read().split()[:3]),
        "reference": "one ray per pixel, brickcast GLSL in core, fixed step = the scene's step / 8, termination 0",
        "skipped": plan["skipped"]}
json.dump({"meta": meta, "rows": rows}, open(os.path.join(out, "peer.json"), "w"), indent=1)

def secs(s):
    return "%.3f (%.3f–%.3f)" % (s["best"], s["min"], s["max"]) if len(s["runs"]) > 1 else "%.3f (1 run)" % s["best"]
def eta(x):
    if x["shaded"]:
        return "—"
    e = "%.2g" % x["eta_rel"] if x["eta_rel"] is not None else "—"
    return e if x["models_agree"] else e + " (models differ)"
def note(x):
    if x["method"] in ("brickcast-glsl", "brickcast-fem", "brickcast-like-vtk"):
        return ", ".join(x["notes"])
    short = {"vtk-fixed": "15-bit fixed point, stops at opacity 0.992", "vtk-gpu": "stops at opacity 1 − 1/255"}
    floor = x.get("eta_rel_8bit_floor")
    return short[x["method"]] + ", 8-bit readback" + (" (floor %.2g)" % floor if floor is not None else "")
lines = ["| scene | method | image | sample distance | seconds, best (range of %d) | true η_rel | notes |" % runs,
         "|---|---|---|---|---|---|---|"]
for x in rows:
    lines.append("| %s | %s | %d×%d | 1/%g | %s | %s | %s |" % (x["scene"], x["method"], x["width"], x["height"],
                 1 / x["sample_distance"], secs(x["seconds"]), eta(x), note(x)))
    ref = x.get("reference")
    if ref and x["method"] == "brickcast-glsl":
        lines.append("| %s | reference | %d×%d | 1/%g | %s | 0 | no termination, %.1f samples/ray |" % (
            x["scene"], x["width"], x["height"], 1 / ref["step"], secs({"best": ref["seconds_raycast"], "runs": [0]}),
            ref["samples"] / x["rays"]))
head = "VTK as a peer: %s, %s cores, %s, %s, commit %s, %d s, load average %s before, %s after" % (
    meta["date"], os.cpu_count(), cpu, (gl or {}).get("renderer", "?"), meta["commit"], meta["wall_seconds"],
    meta["load_average_before"], meta["load_average_after"])
text = head + "\n\n" + "\n".join(lines) + "\n" + "".join("\nskipped: " + s for s in plan["skipped"])
open(os.path.join(out, "table.md"), "w").write(text + "\n")
print(text)
PY
