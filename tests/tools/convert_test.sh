#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# brickcast convert / info from the command line: a good conversion and its info, and bad input:
# each must exit non-zero with one error line naming the culprit, leave no store behind, and never
# modify the input.
set -u
BIN="$1"
# shellcheck source=test_lib.sh
. "$(dirname "$0")/test_lib.sh"

expect_error() {  # NAME PATTERN ARGS...
    local name="$1" pattern="$2"; shift 2
    local err rc lines
    err=$("$BIN" "$@" 2>&1 >/dev/null); rc=$?
    lines=$(printf '%s\n' "$err" | grep -c .)
    if [ $rc -eq 0 ]; then bad "$name: exit 0"; return; fi
    if ! printf '%s' "$err" | grep -qF -- "$pattern"; then bad "$name: '$err' lacks '$pattern'"; return; fi
    if [ "$lines" -ne 1 ]; then bad "$name: expected one error line, got: $err"; return; fi
    if ls -a "$T" | grep -qE '^out\.bcs$|\.tmp-'; then bad "$name: left a store behind: $(ls -a "$T")"; return; fi
    ok "$name"
}

# A good conversion from a raw file, then info and verify; the input is untouched.
head -c $((16*12*10*2)) /dev/urandom > "$T/v.raw"
sum_before=$(md5sum < "$T/v.raw")
if "$BIN" convert "$T/v.raw" --dims 16 12 10 --type u16 --brick-size 8 -o "$T/good.bcs" --no-progress > /dev/null &&
   "$BIN" info "$T/good.bcs" --verify --json > "$T/info.json" && grep -q '"bricks"' "$T/info.json" &&
   grep -q '"ok": true' "$T/info.json" && [ "$(md5sum < "$T/v.raw")" = "$sum_before" ]; then
    ok good-convert-verify; else bad good-convert-verify; fi
if vdb_print "$T/good.bcs/bricks-0000.vdb" > /dev/null 2>&1 || ! command -v vdb_print > /dev/null; then
    ok vdb-print-lists-bricks; else bad vdb-print-lists-bricks; fi

# Slices wider than the memory budget: cut in bands of brick rows, reported, and verified.
if "$BIN" convert "$T/v.raw" --dims 16 12 10 --type u16 --brick-size 4 --memory 0.0001 -o "$T/band.bcs" --no-progress --json > "$T/band.json" &&
   "$BIN" info "$T/band.bcs" --verify --json | grep -q '"ok": true' &&
   /usr/bin/python3 -c "
import json,sys; d=json.load(open(sys.argv[1]))
sys.exit(0 if d['levels'][0]['bands'] == 3 and not d['source_copied'] else 1)" "$T/band.json"; then
    ok banded-raw; else bad banded-raw; fi
# A NRRD of raw data is read row by row like the raw file; one of gzip data (read front to back
# only) is copied to a temporary file first, which does not stay in the store.
gzip -c "$T/v.raw" > "$T/v.raw.gz"
printf 'NRRD0004\ntype: ushort\ndimension: 3\nsizes: 16 12 10\nendian: little\nencoding: raw\ndata file: v.raw\n' > "$T/v.nhdr"
printf 'NRRD0004\ntype: ushort\ndimension: 3\nsizes: 16 12 10\nendian: little\nencoding: gzip\ndata file: v.raw.gz\n' > "$T/vz.nhdr"
banded_nrrd=1
for n in v vz; do
    if ! "$BIN" convert "$T/$n.nhdr" --brick-size 4 --memory 0.0001 -o "$T/band-$n.bcs" --no-progress --json > "$T/band-$n.json" ||
       ! "$BIN" info "$T/band-$n.bcs" --verify --json | grep -q '"ok": true' ||
       ! /usr/bin/python3 -c "
import json,sys; d=json.load(open(sys.argv[1]))
sys.exit(0 if d['levels'][0]['bands'] == 3 and d['source_copied'] == (sys.argv[2] == 'vz') else 1)" "$T/band-$n.json" "$n" ||
       [ -n "$(ls -A "$T/band-$n.bcs" | grep -v -e '^bricks-' -e '^bricks.index$' -e '^manifest.json$' -e '^lod-error.f32$')" ]; then
        banded_nrrd=0; echo "banded conversion of $n.nhdr failed"
    fi
done
if [ $banded_nrrd -eq 1 ]; then ok banded-nrrd-rows-and-copied; else bad banded-nrrd-rows-and-copied; fi
# Raw data that arrive through a pipe cannot be read at an offset: copied too.
printf 'NRRD0004\ntype: ushort\ndimension: 3\nsizes: 16 12 10\nendian: little\nencoding: raw\ndata file: /dev/stdin\n' > "$T/pipe.nhdr"
if cat "$T/v.raw" | "$BIN" convert "$T/pipe.nhdr" --brick-size 4 --memory 0.0001 -o "$T/band-pipe.bcs" --no-progress --json > "$T/band-pipe.json" &&
   "$BIN" info "$T/band-pipe.bcs" --verify --json | grep -q '"ok": true' &&
   /usr/bin/python3 -c "
import json,sys; d=json.load(open(sys.argv[1])); sys.exit(0 if d['source_copied'] else 1)" "$T/band-pipe.json"; then
    ok banded-piped-data; else bad banded-piped-data; fi
expect_error memory-option "--memory: expected a positive number of MiB" convert "$T/v.raw" --dims 16 12 10 --type u16 --memory 0 -o "$T/out.bcs"

# The read benchmark for every codec (uncompressed buffers have no size field to read), with
# values of both signs.
bench_ok=1
for codec in blosc zip none; do
    if ! "$BIN" convert --generate marschner-lobb:20:f32 --brick-size 8 --codec "$codec" -o "$T/b-$codec.bcs" --no-progress > /dev/null ||
       ! "$BIN" info "$T/b-$codec.bcs" --bench --bench-bricks 20 --json > "$T/b-$codec.json" ||
       ! /usr/bin/python3 -c "
import json,sys; b=json.load(open(sys.argv[1]))['bench']
# Every figure is there and was measured (the floor's dense write and its own decompression too).
sys.exit(0 if b['raw_codec'] == sys.argv[2] and b['leaf_buffers_per_brick'] > 0 and b['raw_mb_per_second'] > 0
         and b['ms_per_brick_floor_write'] > 0 and b['ms_per_brick_floor_decompress'] > 0 and b['fraction_of_floor'] > 0
         else 1)" "$T/b-$codec.json" "$codec"; then
        bench_ok=0; echo "info --bench failed for --codec $codec"
    fi
done
if [ $bench_ok -eq 1 ]; then ok bench-every-codec; else bad bench-every-codec; fi

expect_error exists "already exists (pass --force" convert "$T/v.raw" --dims 16 12 10 --type u16 -o "$T/good.bcs"
# --force replaces brick stores (and raw outputs) only: naming the source itself, or any other
# file or folder, as the output is refused and leaves it as it was.
expect_error force-source-itself "v.raw: is the source itself" convert "$T/v.raw" --dims 16 12 10 --type u16 -o "$T/v.raw" --force
mkdir -p "$T/notes" && echo "keep" > "$T/notes/thesis.txt"
expect_error force-not-a-store "thesis.txt: exists and is not a brick store" convert "$T/v.raw" --dims 16 12 10 --type u16 -o "$T/notes/thesis.txt" --force
expect_error force-folder "notes: exists and is not a brick store" convert --generate ramp:8 -o "$T/notes" --force
if [ "$(md5sum < "$T/v.raw")" = "$sum_before" ] && [ -f "$T/notes/thesis.txt" ]; then
    ok force-kept-inputs; else bad force-kept-inputs; fi
expect_error too-large "needs about" convert --generate ramp:1000000x1000000x1 -o "$T/out.bcs"
# A trailing slash names the same store, written and replaced like any other.
if "$BIN" convert --generate ramp:8 -o "$T/slash.bcs/" --no-progress > /dev/null &&
   "$BIN" convert --generate ramp:9 -o "$T/slash.bcs/" --force --no-progress > /dev/null &&
   "$BIN" info "$T/slash.bcs" | grep -q '^9x9x9 ' && ! ls -a "$T" | grep -q '\.tmp-'; then
    ok trailing-slash; else bad "trailing-slash: $(ls -a "$T")"; fi
# A replaced store that cannot be removed entirely (a file in it the user may not delete: made
# immutable where the test runs as root, in a read-only folder otherwise) still gives way to the
# new store, and the warning says where the rest of the old one lies.
"$BIN" convert --generate ramp:9 -o "$T/stuck.bcs" --no-progress > /dev/null
mkdir -p "$T/stuck.bcs/keep" && touch "$T/stuck.bcs/keep/f"
if [ "$(id -u)" -eq 0 ]; then lock() { chattr "$1i" "$T/stuck.bcs/keep/f" 2> /dev/null; }
else lock() { if [ "$1" = + ]; then chmod 555 "$T/stuck.bcs/keep"; else chmod 755 "$T"/.stuck.bcs.tmp-*/keep; fi; }; fi
if lock +; then
    err=$("$BIN" convert --generate ramp:8 -o "$T/stuck.bcs" --force --no-progress 2>&1 > /dev/null); rc=$?
    left=$(ls -d "$T"/.stuck.bcs.tmp-* 2> /dev/null)
    if [ $rc -eq 0 ] && "$BIN" info "$T/stuck.bcs" | grep -q '^8x8x8 ' && [ -n "$left" ] &&
       printf '%s' "$err" | grep -qF "warning: $T/stuck.bcs: the replaced store could not be removed entirely" &&
       printf '%s' "$err" | grep -qF "what is left of it is at $left"; then
        ok replaced-store-left-reported; else bad "replaced-store-left-reported: rc $rc, '$err', left '$left'"; fi
    if [ "$(id -u)" -eq 0 ]; then chattr -i "$left/keep/f"; else lock -; fi
    rm -rf "$left"
else
    echo "skip replaced-store-left-reported (no file can be locked against removal here)"
fi
expect_error truncated-raw "expected 7680 bytes (header 0 + 16x12x10 voxels x 4 bytes), file has 3840" convert "$T/v.raw" --dims 16 12 10 --type f32 -o "$T/out.bcs"
expect_error raw-needs-dims "needs --dims X Y Z" convert "$T/v.raw" -o "$T/out.bcs"
# Options that would be ignored are refused: the file's header, or the generator, decides.
printf 'NRRD0004\ntype: ushort\ndimension: 3\nsizes: 16 12 10\nencoding: raw\nendian: little\ndata file: v.raw\n' > "$T/v.nhdr"
expect_error raw-flags-for-nrrd "--type, --offset: apply to raw files only; $T/v.nhdr is a NRRD file, which gives" convert "$T/v.nhdr" --type f32 --offset 4 -o "$T/out.bcs"
expect_error raw-flags-for-generator "--dims: applies to raw files only, not to --generate" convert --generate ramp:8 --dims 8 8 8 -o "$T/out.bcs"
expect_error grid-for-raw "--grid: applies to .vdb sources only" convert "$T/v.raw" --dims 16 12 10 --type u16 --grid density -o "$T/out.bcs"
expect_error channel-for-3d-nrrd "$T/v.nhdr: the file holds 1 component, so no component 1 (--channel counts from 0)" convert "$T/v.nhdr" --channel 1 --frame 0 -o "$T/out.bcs"
expect_error channel-for-raw "--channel: applies to TIFF, NIfTI and NRRD files only; $T/v.raw is a raw file" convert "$T/v.raw" --dims 16 12 10 --type u16 --channel 0 -o "$T/out.bcs"
expect_error series-for-generator "--series: applies to TIFF, NIfTI and NRRD files only" convert --generate ramp:8 --series 1 -o "$T/out.bcs"
mkdir -p "$T/slices"
expect_error frame-for-folder "--frame: applies to TIFF, NIfTI and NRRD files only; $T/slices is a folder of TIFF slices, whose files are its slices" convert "$T/slices" --frame 0 -o "$T/out.bcs"
# RGB slices: --channel converts one sample of the pixels (red 10 + x, green 100 + y, blue
# 200 + z), of a multi-page file and of a folder of slices.
mkdir -p "$T/rgb"
/usr/bin/python3 - "$T" <<'PY'
import struct, sys
def rgb(path, pages, first):
    w, h = 12, 9
    body = bytearray(b"II*\0") + struct.pack("<I", 0)
    bits_at = len(body)
    body += struct.pack("<3H", 8, 8, 8)
    ifds = []
    for p in range(pages):
        strip = len(body)
        body += bytes(v for y in range(h) for x in range(w) for v in (10 + x, 100 + y, 200 + first + p))
        body += b"\0" * (len(body) % 2)
        e = [(256, 3, 1, w), (257, 3, 1, h), (258, 3, 3, bits_at), (259, 3, 1, 1), (262, 3, 1, 2),
             (273, 4, 1, strip), (277, 3, 1, 3), (278, 3, 1, h), (279, 4, 1, w * h * 3)]
        ifds.append((len(body), len(e)))
        body += struct.pack("<H", len(e)) + b"".join(struct.pack("<HHII", *t) for t in e) + b"\0" * 4
    struct.pack_into("<I", body, 4, ifds[0][0])
    for (a, n), (b, _) in zip(ifds, ifds[1:]):
        struct.pack_into("<I", body, a + 2 + 12 * n, b)
    open(path, "wb").write(body)
rgb(sys.argv[1] + "/rgb.tif", 4, 0)
for z in range(4):
    rgb(sys.argv[1] + "/rgb/s%d.tif" % z, 1, z)
PY
expect_error rgb-needs-channel "rgb.tif: the file (of 3 samples a pixel) holds 3 channels; choose one with --channel (0 to 2)" convert "$T/rgb.tif" -o "$T/out.bcs"
for src in rgb.tif rgb; do
    if "$BIN" convert "$T/$src" --channel 1 -o "$T/green.bcs" --force --no-progress > /dev/null &&
       "$BIN" info "$T/green.bcs" --json | /usr/bin/python3 -c "
import json, sys
d = json.load(sys.stdin)
assert d['value_range'] == [100.0, 108.0], d['value_range']
assert d['source'].endswith('(channel 1 of 3)'), d['source']"; then
        ok "rgb-channel-$src"; else bad "rgb-channel-$src"; fi
done
# A NRRD vector field over time: components interleaved, time points last (value 10 c + 100 t
# + x); --channel and --frame convert one volume.
/usr/bin/python3 - "$T" <<'PY'
import sys
c_n, x_n, y_n, z_n, t_n = 3, 6, 5, 4, 2
data = bytes(10 * c + 100 * t + x for t in range(t_n) for z in range(z_n) for y in range(y_n)
             for x in range(x_n) for c in range(c_n))
head = ("NRRD0004\ntype: uint8\ndimension: 5\nsizes: %d %d %d %d %d\n"
        "kinds: 3-vector domain domain domain time\nencoding: raw\n\n" % (c_n, x_n, y_n, z_n, t_n))
open(sys.argv[1] + "/flow.nrrd", "wb").write(head.encode() + data)
PY
expect_error nrrd-needs-choice "flow.nrrd: the file holds 3 components and 2 time points; choose one of each with --channel (0 to 2) and --frame (0 to 1)" convert "$T/flow.nrrd" -o "$T/out.bcs"
if "$BIN" convert "$T/flow.nrrd" --channel 2 --frame 1 -o "$T/flow.bcs" --force --no-progress > /dev/null &&
   "$BIN" info "$T/flow.bcs" --json | /usr/bin/python3 -c "
import json, sys
d = json.load(sys.stdin)
assert d['value_range'] == [120.0, 125.0], d['value_range']
assert d['dims'] == [6, 5, 4], d['dims']
assert d['source'].endswith('(component 2 of 3, time point 1 of 2)'), d['source']"; then
    ok nrrd-vector-time-point; else bad nrrd-vector-time-point; fi
expect_error negative-channel "--channel: expected a whole number (0 or more), got '-1'" convert "$T/v.nhdr" --channel -1 -o "$T/out.bcs"
if "$BIN" convert "$T/v.nhdr" -o "$T/nhdr.bcs" --no-progress > /dev/null && "$BIN" info "$T/nhdr.bcs" | grep -q '^16x12x10 u16'; then
    ok nrrd-without-raw-flags; else bad nrrd-without-raw-flags; fi
# Counts are whole numbers: CLI11 alone would read -7 as 2^64 - 7 and blame the voxel count.
expect_error negative-dims "--dims: expected a whole number of at least 1, got '-7'" convert "$T/v.raw" --dims -7 12 10 -o "$T/out.bcs"
expect_error negative-offset "--offset: expected a whole number (0 or more), got '-1'" convert "$T/v.raw" --dims 16 12 10 --offset -1 -o "$T/out.bcs"
# A leading zero is decimal (CLI11 alone reads 016 as octal 14, and the size check fails).
if "$BIN" convert "$T/v.raw" --dims 016 012 010 --type u16 -o "$T/zeros.bcs" --no-progress > /dev/null &&
   "$BIN" info "$T/zeros.bcs" | grep -q '^16x12x10 u16'; then ok leading-zeros-decimal; else bad leading-zeros-decimal; fi
expect_error fraction-dims "--dims: expected a whole number of at least 1, got '1.5'" convert "$T/v.raw" --dims 16 12 1.5 -o "$T/out.bcs"
expect_error zero-bench-bricks "--bench-bricks: expected a whole number of at least 1, got '0'" info "$T/good.bcs" --bench --bench-bricks 0
# A NIfTI scl_slope of 1e38 takes the voxel 5 beyond f32 (and 1 to 1e38, a float): the warning
# counts it apart from rounding, in the singular.
/usr/bin/python3 - "$T/ov.nii" <<'PY'
import struct, sys
h = bytearray(348)
struct.pack_into('<i', h, 0, 348)
struct.pack_into('<8h', h, 40, 3, 3, 1, 1, 1, 1, 1, 1)
struct.pack_into('<hh', h, 70, 4, 16)  # INT16, 16 bits
struct.pack_into('<8f', h, 76, 1, 1, 1, 1, 1, 1, 1, 1)
struct.pack_into('<ff', h, 108, 352.0, 1e38)  # vox_offset, scl_slope
h[344:348] = b'n+1\0'
open(sys.argv[1], 'wb').write(bytes(h) + b'\0' * 4 + struct.pack('<3h', 0, 1, 5))
PY
err=$("$BIN" convert "$T/ov.nii" -o "$T/ov.bcs" --no-progress 2>&1 > /dev/null)
if printf '%s' "$err" | grep -qF "warning: 1 voxel of nifti $T/ov.nii lies beyond the range of f32" &&
   ! printf '%s' "$err" | grep -q "rounded"; then ok overflow-warning; else bad "overflow-warning: $err"; fi
# A header value the reader cannot use is named in a warning and in the JSON summary. One about
# the spacing alone is dropped where --spacing gives it; one about an axis's direction is not.
head -c 60 /dev/zero > "$T/flat.raw"
printf 'NRRD0004\ntype: uint8\ndimension: 3\nsizes: 3 4 5\nspace: RAS\nspace directions: (0,0,0) (0,2,0) (0,0,3)\nencoding: raw\ndata file: flat.raw\n' > "$T/flat.nhdr"
dir_warning="brickcast convert: warning: $T/flat.nhdr: the space direction of axis 0 is (0,0,0) (expected a vector of positive length); the axis is made perpendicular to the others, with spacing 1"
if err=$("$BIN" convert "$T/flat.nhdr" -o "$T/flat.bcs" --no-progress --json 2>&1 > "$T/flat.json") &&
   printf '%s' "$err" | grep -qxF "$dir_warning" &&
   /usr/bin/python3 -c "
import json,sys; d=json.load(open(sys.argv[1])); w=d['source_warnings']
sys.exit(0 if len(w) == 1 and 'axis 0 is (0,0,0)' in w[0] else 1)" "$T/flat.json" &&
   err2=$("$BIN" convert "$T/flat.nhdr" -o "$T/flat2.bcs" --spacing 1 2 3 --no-progress 2>&1 > /dev/null) &&
   printf '%s' "$err2" | grep -qxF "$dir_warning"; then
    ok source-warnings; else bad "source-warnings: $err ${err2:-}"; fi
/usr/bin/python3 - "$T/pixnan.nii" <<'PY'
import struct, sys
h = bytearray(348)
struct.pack_into('<i', h, 0, 348)
struct.pack_into('<8h', h, 40, 3, 2, 1, 1, 1, 1, 1, 1)
struct.pack_into('<hh', h, 70, 2, 8)  # UINT8
struct.pack_into('<8f', h, 76, 1, float('nan'), 1, 1, 1, 1, 1, 1)
struct.pack_into('<f', h, 108, 352.0)  # vox_offset
h[344:348] = b'n+1\0'
open(sys.argv[1], 'wb').write(bytes(h) + b'\0' * 4 + bytes([3, 4]))
PY
if err=$("$BIN" convert "$T/pixnan.nii" -o "$T/pixnan.bcs" --no-progress 2>&1 > /dev/null) &&
   printf '%s' "$err" | grep -qF "warning: $T/pixnan.nii: pixdim[1] is nan (expected a voxel size); spacing 1 taken along axis 0" &&
   err2=$("$BIN" convert "$T/pixnan.nii" -o "$T/pixnan2.bcs" --spacing 2 1 1 --no-progress --json 2>&1 > "$T/pixnan2.json") &&
   [ -z "$err2" ] &&
   /usr/bin/python3 -c "import json,sys; sys.exit(0 if json.load(open(sys.argv[1]))['source_warnings'] == [] else 1)" "$T/pixnan2.json"; then
    ok spacing-warning-dropped-by-spacing; else bad "spacing-warning-dropped-by-spacing: $err ${err2:-}"; fi
# A store of NaN only: no finite range to show and no brick to time, both said in words.
/usr/bin/python3 -c "import struct,sys; open(sys.argv[1],'wb').write(struct.pack('<f', float('nan')) * 512)" "$T/nan.raw"
if "$BIN" convert "$T/nan.raw" --dims 8 8 8 --type f32 -o "$T/nan.bcs" --no-progress > /dev/null &&
   out=$("$BIN" info "$T/nan.bcs" --bench) && printf '%s' "$out" | grep -q "no finite values, 512 non-finite voxels" &&
   printf '%s' "$out" | grep -q "bench: no brick holds voxel data (its one brick is constant)" &&
   "$BIN" info "$T/nan.bcs" --bench --json | /usr/bin/python3 -c "import json,sys; sys.exit(0 if json.load(sys.stdin)['bench']['bricks'] == 0 else 1)"; then
    ok all-nan-store-info; else bad "all-nan-store-info: $out"; fi
expect_error overflow "overflow" convert --generate ramp:4294967296x4294967296x4096 -o "$T/out.bcs"
expect_error brick-size "--brick-size: expected a power of two in [4, 256], got 24" convert --generate ramp:8 --brick-size 24 -o "$T/out.bcs"
expect_error apron "--apron: expected 1 or 2, got 3" convert --generate ramp:8 --apron 3 -o "$T/out.bcs"
expect_error half-u8 "--half: only f32" convert --generate ramp:8:u8 --half -o "$T/out.bcs"
expect_error codec "unknown codec 'lzma'" convert --generate ramp:8 --codec lzma -o "$T/out.bcs"
expect_error quantize-zero "--quantize: expected an absolute error bound > 0, got 0" convert --generate ramp:8 --quantize 0 -o "$T/out.bcs"
expect_error offset-overflow "header offset 18446744073709551000 plus 3840 bytes of voxels overflows" convert "$T/v.raw" --dims 16 12 10 --type u16 --offset 18446744073709551000 -o "$T/out.bcs"
expect_error unwritable "/nonexistent-dir/out.bcs: the folder /nonexistent-dir does not exist" convert --generate ramp:8 -o /nonexistent-dir/out.bcs
expect_error missing "$T/none.nii: no such file" convert "$T/none.nii" -o "$T/out.bcs"
printf 'NRRD0004\ntype: uint8\ndimension: 3\nsizes: 2 2 2\nencoding: hex\n\n0001020304050607\n' > "$T/h.nrrd"
expect_error nrrd-encoding "unsupported NRRD encoding 'hex'" convert "$T/h.nrrd" -o "$T/out.bcs"
head -c 400 /dev/zero > "$T/z.nii"
expect_error nifti-junk "z.nii: not a readable NIfTI file" convert "$T/z.nii" -o "$T/out.bcs"
expect_error vdb-needs-grid "needs --grid NAME" convert "$T/good.bcs/bricks-0000.vdb" -o "$T/out.bcs"
expect_error vdb-missing-grid "no grid named 'density' (the file has: L0_0_0_0" convert "$T/good.bcs/bricks-0000.vdb" --grid density -o "$T/out.bcs"

# Out-of-core render of a store equals the in-core render of the same volume; a too small budget
# is one clear error naming the minimum.
"$BIN" convert --generate marschner-lobb:24 --brick-size 8 -o "$T/ml.bcs" --no-progress > /dev/null
TFJ='"transfer_function": {"points": [{"value": 0}, {"value": 1, "emission": [2,1,0.5], "absorption": 8}]}, "image": {"width": 24, "height": 20}'
printf '{"volume": {"store": "ml.bcs"}, %s}\n' "$TFJ" > "$T/store.json"
printf '{"volume": {"generator": "marschner-lobb", "dims": [24,24,24]}, %s}\n' "$TFJ" > "$T/dense.json"
if "$BIN" render "$T/store.json" -o "$T/ooc.exr" --gpu-budget 1 --json > "$T/ooc.json" &&
   "$BIN" render "$T/dense.json" -o "$T/inc.exr" > /dev/null &&
   grep -q '"bricks_loaded"' "$T/ooc.json" &&
   [ "$(/usr/bin/python3 -c "import json,subprocess,sys; print(json.loads(subprocess.run([sys.argv[1],'compare',sys.argv[2],sys.argv[3],'--json'],capture_output=True,text=True).stdout)['max_abs'] <= 1e-5)" "$BIN" "$T/ooc.exr" "$T/inc.exr")" = "True" ]; then
    ok out-of-core-render-equals-in-core; else bad out-of-core-render-equals-in-core; fi
expect_error tiny-budget "needs at least 24 slots" render "$T/store.json" --gpu-budget 0 -o "$T/out.exr"
expect_error store-only-flags "apply to brick stores" render "$T/dense.json" --preview "$T/p.exr" -o "$T/out.exr"

# GPU codecs: payloads written beside the grids (apron 2 by default with zfp), verified, rendered
# through the GPU decoder; a store without the codec, or a rate zfp lacks, is one clear error.
if "$BIN" convert --generate marschner-lobb:24 --brick-size 8 --gpu-codec zfp:8 q8 -o "$T/gpu.bcs" --no-progress --json > "$T/gpu.json" &&
   "$BIN" info "$T/gpu.bcs" --verify --json > "$T/gpuinfo.json" &&
   printf '{"volume": {"store": "gpu.bcs", "gpu_codec": "zfp:8"}, %s}\n' "$TFJ" > "$T/gpustore.json" &&
   "$BIN" render "$T/gpustore.json" -o "$T/gpu.exr" --json > "$T/gpurender.json" &&
   "$BIN" render "$T/gpustore.json" --gpu-codec raw -o "$T/gpuraw.exr" > /dev/null &&
   /usr/bin/python3 -c "
import json,subprocess,sys
c=json.load(open(sys.argv[1])); i=json.load(open(sys.argv[2])); r=json.load(open(sys.argv[3]))
codecs=[g['codec'] for g in c['gpu_codecs']]
cmp=json.loads(subprocess.run([sys.argv[4],'compare',sys.argv[5],sys.argv[6],'--json'],capture_output=True,text=True).stdout)
o=r['out_of_core']
sys.exit(0 if codecs == ['zfp:8', 'q8'] and i['apron'] == 2 and i['verify']['payloads'] > 0
         and abs(i['gpu_codecs'][0]['ratio'] - 4) < 1e-9 and o['bricks_decoded'] > 0 and o['compressed_bytes_uploaded'] > 0
         and r['volume']['gpu_codec'] == 'zfp:8' and 0 < cmp['max_abs'] < 0.1 else 1)" "$T/gpu.json" "$T/gpuinfo.json" "$T/gpurender.json" "$BIN" "$T/gpu.exr" "$T/gpuraw.exr"; then
    ok gpu-codec-convert-verify-render; else bad gpu-codec-convert-verify-render; fi
expect_error gpu-codec-missing "holds no zfp:4 GPU payloads (it has: raw, zfp:8, q8)" render "$T/gpustore.json" --gpu-codec zfp:4 -o "$T/out.exr"
expect_error gpu-codec-none "holds no q16 GPU payloads (it has: raw)" render "$T/store.json" --gpu-codec q16 -o "$T/out.exr"
expect_error gpu-codec-rate "GPU codec 'zfp:64': the zfp rate is bits per value, an integer in [1, 32]" convert --generate ramp:8 --gpu-codec zfp:64 -o "$T/out.bcs"
expect_error gpu-codec-raw-output "--gpu-codec: applies to brick stores only" convert --generate ramp:8 --gpu-codec q8 -o "$T/out.raw"
# Decoded by the ray caster (zfp blocks, q8 codes as texels): the cached image, no decoded tier.
for c in zfp:8 q8; do
    if "$BIN" render "$T/gpustore.json" --gpu-codec "$c" -o "$T/gpuc.exr" --filter exact --no-progress > /dev/null &&
       "$BIN" render "$T/gpustore.json" --gpu-codec "$c" --gpu-decode direct -o "$T/gpud.exr" --filter exact --json --no-progress > "$T/gpud.json" &&
       /usr/bin/python3 -c "
import json,subprocess,sys
r=json.load(open(sys.argv[1])); o=r['out_of_core']
cmp=json.loads(subprocess.run([sys.argv[2],'compare',sys.argv[3],sys.argv[4],'--json'],capture_output=True,text=True).stdout)
sys.exit(0 if r['volume']['gpu_decode'] == 'direct' and o['bricks_decoded'] == 0 and cmp['max_abs'] <= 1e-5
         and (o['blocks_decoded'] > 0) == sys.argv[5].startswith('zfp') else 1)" "$T/gpud.json" "$BIN" "$T/gpuc.exr" "$T/gpud.exr" "$c"; then
        ok "gpu-decode-direct-$c"; else bad "gpu-decode-direct-$c"; fi
done
expect_error gpu-decoded-share "--gpu-decoded-share: 1.500000 is not a share of the GPU budget in (0, 1)" render "$T/gpustore.json" --gpu-decoded-share 1.5 -o "$T/out.exr"
expect_error gpu-decode-raw "gpu_decode direct: decodes a GPU codec's payloads in the ray caster" render "$T/gpustore.json" --gpu-codec raw --gpu-decode direct -o "$T/out.exr"

# A preview first (coarser levels stand in, so it is incomplete), then the complete image; warm
# repeats load nothing when the pool holds the working set.
if "$BIN" render "$T/store.json" -o "$T/final.exr" --preview "$T/preview.exr" --repeat 2 --bench-loader 5 --json > "$T/pv.json" &&
   [ -s "$T/preview.exr" ] && [ -s "$T/final.exr" ] &&
   /usr/bin/python3 -c "
import json,sys; d=json.load(open(sys.argv[1])); p=d['preview']; r=d['out_of_core']['repeats']
b=d['out_of_core']['loader_bench']
sys.exit(0 if not p['complete'] and p['rays_with_stand_in'] > 0 and d['complete'] and r[1]['bricks_loaded'] == 0 and r[1]['gpu_hit_rate'] == 1
         and b['bricks'] == 5 and b['store_mb_per_second'] > 0 and b['raw_mb_per_second'] > 0 and b['blosc_dense_mb_per_second'] > 0 and b['leaf_buffers_per_brick'] > 0
         and b['ms_per_brick_stages']['decode'] > 0 and min(b['ms_per_brick_stages'].values()) >= 0 else 1)" "$T/pv.json"; then
    ok preview-then-complete; else bad preview-then-complete; fi

# An unreadable brick file: a clear error naming the brick, or with --tolerate-missing a complete
# run that says the image is incomplete and which bricks were lost.
cp -r "$T/ml.bcs" "$T/broken.bcs"
truncate -s $(( $(stat -c %s "$T/broken.bcs/bricks-0000.vdb") / 2 )) "$T/broken.bcs/bricks-0000.vdb"
printf '{"volume": {"store": "broken.bcs"}, %s}\n' "$TFJ" > "$T/broken.json"
expect_error unreadable-brick "brick L" render "$T/broken.json" -o "$T/out.exr" --no-progress
if "$BIN" render "$T/broken.json" -o "$T/tolerated.exr" --tolerate-missing --json > "$T/tol.json" &&
   /usr/bin/python3 -c "
import json,sys; d=json.load(open(sys.argv[1])); m=d['out_of_core']['missing_bricks']
sys.exit(0 if not d['complete'] and m and m[0]['brick'].startswith('L') else 1)" "$T/tol.json"; then
    ok tolerate-missing; else bad tolerate-missing; fi

# Ctrl-C during a long render: exit status 130, loader threads stopped, no output written.
"$BIN" convert --generate ct-solid:96 --brick-size 16 -o "$T/ct.bcs" --no-progress > /dev/null
printf '{"volume": {"store": "ct.bcs"}, "transfer_function": {"points": [{"value": 0, "absorption": 0.5, "emission": [1,1,1]}, {"value": 1, "emission": [2,1,0.5], "absorption": 8}]}, "image": {"width": 1024, "height": 1024}, "integrator": {"method": "fixed", "step": 0.0002}, "effects": ["shading"]}\n' > "$T/long.json"
timeout --preserve-status -s INT 3 "$BIN" render "$T/long.json" -o "$T/long.exr" --gpu-budget 8 --no-progress 2> "$T/int.err" > /dev/null; rc=$?
if [ $rc -eq 130 ] && grep -q "interrupted" "$T/int.err" && [ ! -e "$T/long.exr" ]; then
    ok ctrl-c; else bad "ctrl-c: rc $rc, $(cat "$T/int.err")"; fi

# Ctrl-C during a conversion: exit status 130, and neither the store nor its temporary is left.
# The signal goes once the temporary store exists (the conversion has begun: a signal before the
# handler is installed, as a slow sanitizer build's start-up can take a second, kills at once).
"$BIN" convert --generate marschner-lobb:256 --brick-size 4 -o "$T/out.bcs" --no-progress 2> "$T/cint.err" > /dev/null &
pid=$!
for _ in $(seq 600); do ls -a "$T" | grep -q '\.tmp-' && break; sleep 0.05; done
kill -INT $pid
wait $pid; rc=$?
if [ $rc -eq 130 ] && grep -q "interrupted" "$T/cint.err" && ! ls -a "$T" | grep -qE '^out\.bcs$|\.tmp-'; then
    ok convert-ctrl-c; else bad "convert-ctrl-c: rc $rc, $(cat "$T/cint.err"), $(ls -a "$T")"; fi

# Corrupt stores given to info.
cp -r "$T/good.bcs" "$T/corrupt.bcs"
f="$T/corrupt.bcs/bricks-0000.vdb"
size=$(stat -c %s "$f")
printf '\x5a%.0s' $(seq 1 200) | dd of="$f" bs=1 seek=$((size / 2)) conv=notrunc status=none
expect_error corrupt-brick "bricks are bad; the first: brick L" info "$T/corrupt.bcs" --verify
# Two bricks corrupted, found through the index: verify counts both and names them.
cp -r "$T/good.bcs" "$T/two.bcs"
/usr/bin/python3 - "$T/two.bcs" <<'PY'
import json, struct, sys
store = sys.argv[1]
files = json.load(open(store + "/manifest.json"))["files"]
index = open(store + "/bricks.index", "rb").read()
hit = 0
for i in range(struct.unpack_from("<Q", index, 16)[0]):
    rec = index[24 + 72 * i: 24 + 72 * (i + 1)]
    if struct.unpack_from("<I", rec, 4)[0] & 1 or hit == 2:
        continue  # constant bricks have no bytes
    offset, length = struct.unpack_from("<QQ", rec, 48)
    with open(store + "/" + files[struct.unpack_from("<I", rec, 20)[0]], "r+b") as f:
        f.seek(offset + length // 2)
        f.write(b"\x5a" * 8)
    hit += 1
PY
expect_error verify-counts "verify failed: 2 of 9 bricks are bad; the first: brick L0 (0, 0, 0)" info "$T/two.bcs" --verify
if "$BIN" info "$T/two.bcs" --verify 2>&1 | grep -q "; also L0 (1, 0, 0)$"; then ok verify-names-the-rest; else bad "verify-names-the-rest: $("$BIN" info "$T/two.bcs" --verify 2>&1)"; fi
truncate -s -7 "$T/corrupt.bcs/bricks.index"
expect_error truncated-index "bricks.index: truncated or oversized index" info "$T/corrupt.bcs"
rm "$T/corrupt.bcs/manifest.json"
expect_error no-manifest "incomplete brick store (no manifest.json)" info "$T/corrupt.bcs"
expect_error no-store "no such brick store" info "$T/nothing.bcs"

# A raw output: the voxels of level 0 as one file, and the scene volume that reads it; a scene
# rendering that file gives the generator's image (CPU reference: no GL needed).
if "$BIN" convert --generate marschner-lobb:12x10x8:u16 -o "$T/ml.raw" --no-progress --json > "$T/ml.json" &&
   [ "$(stat -c %s "$T/ml.raw")" -eq $((12 * 10 * 8 * 2)) ] &&
   /usr/bin/python3 - "$T" <<'PY' &&
import json, sys
t = sys.argv[1]
tf = {"points": [{"value": 0}, {"value": 65535, "emission": [1, 0.5, 0.2], "absorption": 4}]}
gen = {"generator": "marschner-lobb", "dims": [12, 10, 8], "type": "u16"}
for name, vol in (("from-raw", json.load(open(t + "/ml.json"))["volume"]), ("from-gen", gen)):
    json.dump({"volume": vol, "transfer_function": tf, "image": {"width": 16, "height": 12}},
              open(f"{t}/{name}.json", "w"))
PY
   "$BIN" render "$T/from-raw.json" --cpu -o "$T/from-raw.exr" > /dev/null &&
   "$BIN" render "$T/from-gen.json" --cpu -o "$T/from-gen.exr" > /dev/null &&
   "$BIN" compare "$T/from-raw.exr" "$T/from-gen.exr" --json | grep -q '"eta_rel": 0.0'; then
    ok raw-output-renders-as-the-generator; else bad raw-output-renders-as-the-generator; fi
expect_error raw-exists "ml.raw: already exists (pass --force to replace it)" convert --generate ramp:4 -o "$T/ml.raw"
expect_error raw-store-options "--brick-size, --codec: apply to brick stores only" convert --generate ramp:4 -o "$T/r.raw" --brick-size 8 --codec zip
if [ ! -e "$T/r.raw" ]; then ok raw-refused-leaves-nothing; else bad raw-refused-leaves-nothing; fi

# brickcast mesh: a mesh folder and a glTF file from a store, the JSON summary, a scene that
# shows the mesh with the volume (CPU reference: no GL needed), and refusals.
"$BIN" convert --generate sdf:24 -o "$T/sdf.bcs" --brick-size 8 --no-progress > /dev/null
if "$BIN" mesh "$T/sdf.bcs" --iso 0 -o "$T/sdf.mesh" --glb "$T/sdf.glb" --level 1 --json > "$T/mesh.json" &&
   /usr/bin/python3 - "$T" <<'PY' &&
import json, os, sys
t = sys.argv[1]
d = json.load(open(t + "/mesh.json"))
assert d["triangles"] > 0 and d["bytes"] == os.path.getsize(t + "/sdf.mesh/1"), d
assert len(d["levels"]) == 3 and d["ratio"] > 1 and d["peak_rss_bytes"] > 0, d
assert d["glb"]["triangles"] == d["levels"][1]["triangles"] and d["glb"]["bytes"] == os.path.getsize(t + "/sdf.glb"), d
info = json.load(open(t + "/sdf.mesh/info"))
assert info["@type"] == "neuroglancer_multilod_draco" and info["vertex_quantization_bits"] == 16, info
assert open(t + "/sdf.glb", "rb").read(4) == b"glTF"
json.dump({"volume": {"store": "sdf.bcs"},
           "transfer_function": {"points": [{"value": -0.1, "emission": [1, 2, 4], "absorption": 4}, {"value": 0}]},
           "image": {"width": 24, "height": 20},
           "meshes": [{"source": "sdf.mesh", "color": [0.9, 0.6, 0.3], "opacity": 0.6}]},
          open(t + "/withmesh.json", "w"))
PY
   "$BIN" render "$T/withmesh.json" --cpu -o "$T/withmesh.exr" --json | grep -q '"meshes"' &&
   ls "$T" | grep -qv '\.tmp-'; then
    ok mesh-folder-glb-and-scene; else bad "mesh-folder-glb-and-scene: $(cat "$T/mesh.json" 2>&1 | head -5)"; fi
expect_error mesh-exists "sdf.mesh: already exists (pass --force to replace it)" mesh "$T/sdf.bcs" --iso 0 -o "$T/sdf.mesh"
expect_error mesh-bits "--quantization-bits: must be 10 or 16" mesh "$T/sdf.bcs" --iso 0 -o "$T/m2" --quantization-bits 12
expect_error mesh-level "--level: must be a level of the store, 0 to 2, not 5" mesh "$T/sdf.bcs" --iso 0 -o "$T/m2" --glb "$T/x.glb" --level 5
expect_error mesh-no-store "no such brick store" mesh "$T/nothing.bcs" --iso 0 -o "$T/m2"
expect_error mesh-not-a-folder "notes: exists and is not a mesh folder" mesh "$T/sdf.bcs" --iso 0 -o "$T/notes" --force
if [ ! -e "$T/m2" ] && [ ! -e "$T/x.glb" ]; then ok mesh-refused-leaves-nothing; else bad mesh-refused-leaves-nothing; fi

finish
