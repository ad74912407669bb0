#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Builds the libFuzzer targets with clang (ASan + UBSan) and runs each briefly from a small seed
# corpus. Usage: run_fuzzers.sh SOURCE_DIR BUILD_DIR [SECONDS_EACH]
set -euo pipefail
SRC="$1"; OUT="$2/fuzz"; SECS="${3:-8}"
CXX=$(command -v clang++ || command -v clang++-14 || true)
if [ -z "$CXX" ]; then echo "clang++ not found (tools/setup.sh installs it)"; exit 1; fi
mkdir -p "$OUT"
common=(core/error.cpp core/json_reader.cpp)
bricking=(volume.cpp generators.cpp raw_reader.cpp slice_source.cpp source_common.cpp nrrd_source.cpp nifti_source.cpp tiff_source.cpp store_layout.cpp vdb_grid_decoder.cpp)
srcs=()
for f in "${common[@]}"; do srcs+=("$SRC/src/$f"); done
for f in "${bricking[@]}"; do srcs+=("$SRC/bricking/$f"); done
flags=(-std=c++17 -O1 -g -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined
       -I"$SRC/src" -I"$SRC" -isystem /usr/include/nifti)
libs=(-lopenvdb -lImath-3_1 -lblosc -ltbb -lteem -lnifti2 -ltiff -lz -lxxhash -lpthread)
# The library part once, as an object archive, then each target.
if [ ! -f "$OUT/libfuzzcommon.a" ] || [ -n "$(find "$SRC/bricking" "$SRC/src/core" -newer "$OUT/libfuzzcommon.a" -name '*.cpp' -o -newer "$OUT/libfuzzcommon.a" -name '*.h' | head -1)" ]; then
    rm -f "$OUT"/*.o
    for s in "${srcs[@]}"; do
        "$CXX" "${flags[@]/-fsanitize=fuzzer,/-fsanitize=fuzzer-no-link,}" -c "$s" -o "$OUT/$(basename "$s" .cpp).o" &
        while [ "$(jobs -r | wc -l)" -ge 2 ]; do wait -n; done
    done
    wait
    ar rcs "$OUT/libfuzzcommon.a" "$OUT"/*.o
fi
mkdir -p "$OUT/seeds/index" "$OUT/seeds/manifest" "$OUT/seeds/nrrd" "$OUT/seeds/nifti" "$OUT/seeds/tiff" "$OUT/seeds/vdb_grid"
# Grid seeds: the bricks of small stores (8^3 bricks: Blosc, zip, half, u8), cut out of their
# files with the offsets and lengths the index records.
for variant in "blosc:f32:" "zip:f32:" "blosc:f32:--half" "blosc:u8:"; do
    IFS=: read -r codec type extra <<< "$variant"
    store="$OUT/seedstore-$codec-$type${extra:+-half}"
    rm -rf "$store"
    "$2/bin/brickcast" convert --generate "marschner-lobb:12:$type" --brick-size 8 --codec "$codec" $extra \
        -o "$store" --no-progress > /dev/null
    /usr/bin/python3 - "$store" "$OUT/seeds/vdb_grid/$(basename "$store")" <<'PY'
import json, struct, sys
store, prefix = sys.argv[1], sys.argv[2]
files = json.load(open(store + "/manifest.json"))["files"]
index = open(store + "/bricks.index", "rb").read()
count = struct.unpack_from("<Q", index, 16)[0]
for i in range(count):
    rec = index[24 + 72 * i: 24 + 72 * (i + 1)]
    flags, file_index = struct.unpack_from("<I", rec, 4)[0], struct.unpack_from("<I", rec, 20)[0]
    offset, length = struct.unpack_from("<QQ", rec, 48)
    if flags & 1:
        continue  # constant: never decoded
    with open(store + "/" + files[file_index], "rb") as f:
        f.seek(offset)
        open(f"{prefix}-{i}", "wb").write(f.read(length))
PY
done
printf 'BCBRIDX1\2\0\0\0\0\0\0\0\0\0\0\0\0\0\0\0\0\0\0\0' > "$OUT/seeds/index/empty"
printf '{"format": "brickcast-store", "format_version": 2, "dims": [4,4,4]}' > "$OUT/seeds/manifest/partial"
printf 'NRRD0004\ntype: uint8\ndimension: 3\nsizes: 2 2 2\nencoding: raw\n\n\0\1\2\3\4\5\6\7' > "$OUT/seeds/nrrd/raw"
printf 'II*\0' > "$OUT/seeds/tiff/magic"
head -c 352 /dev/zero > "$OUT/seeds/nifti/zero"
status=0
for t in index manifest nrrd nifti tiff vdb_grid; do
    "$CXX" "${flags[@]}" "$SRC/tests/fuzz/fuzz_$t.cpp" "$OUT/libfuzzcommon.a" "${libs[@]}" -o "$OUT/fuzz_$t"
    mkdir -p "$OUT/corpus/$t"
    if ASAN_OPTIONS=detect_leaks=0 "$OUT/fuzz_$t" -seed=1 -max_total_time="$SECS" -rss_limit_mb=1024 \
         -artifact_prefix="$OUT/crash_$t-" "$OUT/corpus/$t" "$OUT/seeds/$t" > "$OUT/fuzz_$t.log" 2>&1; then
        echo "ok   fuzz_$t ($(grep -o 'Done [0-9]* runs' "$OUT/fuzz_$t.log" || echo 'ran'))"
    else
        echo "FAIL fuzz_$t: see $OUT/fuzz_$t.log"; tail -30 "$OUT/fuzz_$t.log"; status=1
    fi
done
exit $status
