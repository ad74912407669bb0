#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Builds the libFuzzer targets with clang (ASan + UBSan) and runs each briefly from a small seed
# corpus. Usage: run_fuzzers.sh SOURCE_DIR BUILD_DIR [SECONDS_EACH]
set -euo pipefail
SRC="$1"; OUT="$2/fuzz"; SECS="${3:-8}"
CXX=$(command -v clang++ || command -v clang++-14 || true)
if [ -z "$CXX" ]; then echo "clang++ not found (tools/setup.sh installs it)"; exit 1; fi
mkdir -p "$OUT"
common=(core/error.cpp core/interrupt.cpp core/json_reader.cpp core/atomic_file.cpp core/parallel.cpp)
bricking=(sources/volume.cpp sources/generators.cpp sources/raw_reader.cpp sources/slice_source.cpp sources/source_common.cpp sources/nrrd_source.cpp sources/nifti_source.cpp sources/tiff_page.cpp sources/tiff_source.cpp sources/tiff_description.cpp sources/tiff_pixels.cpp sources/tiff_stack.cpp store/store_layout.cpp store/gpu_codec.cpp store/vdb_grid_decoder.cpp)
srcs=()
for f in "${common[@]}"; do srcs+=("$SRC/src/$f"); done
for f in "${bricking[@]}"; do srcs+=("$SRC/bricking/$f"); done
flags=(-std=c++17 -O1 -g -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined
       -I"$SRC/src" -I"$SRC/bricking" -isystem /usr/include/nifti)
libs=(-lopenvdb -lImath-3_1 -lblosc -ltbb -lteem -lnifti2 -ltiff -lexpat -lz -lxxhash -lzfp -lpthread)
# The library part once, as an object archive, then each target.
# Rebuilt when a source, a header or this script (its list of sources) changed since.
if [ ! -f "$OUT/libfuzzcommon.a" ] || [ "$0" -nt "$OUT/libfuzzcommon.a" ] || [ -n "$(find "$SRC/bricking" "$SRC/src/core" -newer "$OUT/libfuzzcommon.a" -name '*.cpp' -o -newer "$OUT/libfuzzcommon.a" -name '*.h' | head -1)" ]; then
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
rm -rf "$OUT/seedstore-gpu"
"$2/bin/brickcast" convert --generate marschner-lobb:12 --brick-size 8 --gpu-codec zfp:8 -o "$OUT/seedstore-gpu" --no-progress > /dev/null
cp "$OUT/seedstore-gpu/gpu-zfp8.index" "$OUT/seeds/index/gpu-zfp8"
printf '{"format": "brickcast-store", "format_version": 2, "dims": [4,4,4]}' > "$OUT/seeds/manifest/partial"
printf 'NRRD0004\ntype: uint8\ndimension: 3\nsizes: 2 2 2\nencoding: raw\n\n\0\1\2\3\4\5\6\7' > "$OUT/seeds/nrrd/raw"
# gzip data behind a byte skip, data split over detached parts (a LIST of /dev/null, which
# always opens and is empty), and a file-name format (whose files do not exist).
{ printf 'NRRD0004\ntype: uint16\ndimension: 3\nsizes: 2 2 2\nencoding: gzip\nendian: big\nbyte skip: 2\n\n'
  printf 'XX\0\1\2\3\4\5\6\7\0\1\2\3\4\5\6\7' | gzip -c; } > "$OUT/seeds/nrrd/gzip-skip"
printf 'NRRD0004\ntype: uint8\ndimension: 3\nsizes: 2 2 2\nencoding: raw\nbyte skip: 1\ndata file: LIST 2\n/dev/null\n/dev/null\n' > "$OUT/seeds/nrrd/parts"
printf 'NRRD0004\ntype: uint8\ndimension: 3\nsizes: 2 2 2\nencoding: raw\ndata file: p%%03d.raw 1 2 1 2\n' > "$OUT/seeds/nrrd/format"
# Vector components interleaved and time points last (5D, the last byte choosing component 1 at
# time point 1), and a list axis between y and z, gzipped, told apart by space directions.
printf 'NRRD0004\ntype: uint8\ndimension: 5\nsizes: 2 2 2 2 2\nkinds: vector domain domain domain time\nencoding: raw\n\n\0\1\2\3\4\5\6\7\10\11\12\13\14\15\16\17\20\21\22\23\24\25\26\27\30\31\32\33\34\35\36\21' > "$OUT/seeds/nrrd/vector-time"
{ printf 'NRRD0004\ntype: int16\ndimension: 4\nsizes: 2 2 3 2\nspace: left-posterior-superior\nspace directions: (1,0,0) (0,1,0) none (0,0,2)\nkinds: space space list space\nencoding: gzip\nendian: little\n\n'
  head -c 48 /dev/zero | gzip -c; } > "$OUT/seeds/nrrd/list-between"
# Valid small NIfTI-1 files (single .nii: 348-byte header, 4 bytes of extension flag, data) of
# each datatype read, one with an sform and scaling, and minimal TIFFs (one and two pages, 8 and
# 16 bits, uncompressed strips), so that the fuzzers start inside the readers' parsing rather than
# at their first check.
/usr/bin/python3 - "$OUT/seeds" <<'PY'
import struct, sys
out = sys.argv[1]
def nifti(name, datatype, bitpix, dims, sform=False, slope=0.0, volumes=(1, 1)):
    # volumes: dim[4] (time points) and dim[5] (vector components)
    h = bytearray(348)
    struct.pack_into("<i", h, 0, 348)
    ndim = 5 if volumes[1] > 1 else 4 if volumes[0] > 1 else 3
    struct.pack_into("<8h", h, 40, ndim, *dims, *volumes, 1, 1)
    struct.pack_into("<hh", h, 70, datatype, bitpix)
    struct.pack_into("<8f", h, 76, 1, 0.8, 0.9, 1.5, 0, 0, 0, 0)
    struct.pack_into("<fff", h, 108, 352, slope, 0.5)
    if sform:
        struct.pack_into("<h", h, 254, 1)
        struct.pack_into("<12f", h, 280, 0, -3, 0, 5, 2, 0, 0, 6, 0, 0, 4, 7)
    h[344:348] = b"n+1\0"
    n = dims[0] * dims[1] * dims[2] * volumes[0] * volumes[1]
    data = bytes((i * 37) % 251 for i in range(n * bitpix // 8))
    open(f"{out}/nifti/{name}", "wb").write(bytes(h) + b"\0\0\0\0" + data)
for name, dt, bits in [("u8", 2, 8), ("i16", 4, 16), ("i32", 8, 32), ("f32", 16, 32), ("f64", 64, 64),
                       ("i8", 256, 8), ("u16", 512, 16), ("u32", 768, 32)]:
    nifti(name, dt, bits, (4, 3, 2))
nifti("sform-scaled", 2, 8, (3, 3, 3), sform=True, slope=2.0)
nifti("time-points", 4, 16, (4, 3, 2), volumes=(3, 1))
nifti("vector", 16, 32, (3, 2, 2), volumes=(2, 3))
def tiff(name, pages, bits, description="", samples=1, planar=1):
    # Pages of `samples` samples a pixel (RGB where 3), interleaved (planar 1) or a strip a
    # sample (planar 2).
    w, h = 5, 3
    body = bytearray(b"II*\0") + struct.pack("<I", 0)
    text_at = len(body)
    text = description.encode() + b"\0"
    if description:
        body += text + (b"\0" if len(text) % 2 else b"")
    bits_at = len(body)
    if samples > 2:
        body += struct.pack("<%dH" % samples, *([bits] * samples))
    plane = w * h * bits // 8 * (1 if planar == 2 else samples)
    strips = samples if planar == 2 else 1
    ifd_at = []
    for p in range(pages):
        strip = len(body)
        body += bytes((p * 31 + i) % 256 for i in range(plane * strips))
        if len(body) % 2:
            body += b"\0"
        offsets, counts = strip, plane
        if strips > 1:
            offsets, counts = len(body), len(body) + 4 * strips
            body += struct.pack("<%dI" % strips, *[strip + plane * k for k in range(strips)])
            body += struct.pack("<%dI" % strips, *([plane] * strips))
        entries = [(256, 3, 1, w), (257, 3, 1, h),
                   (258, 3, samples, bits_at if samples > 2 else bits | (bits << 16)),
                   (259, 3, 1, 1), (262, 3, 1, 2 if samples == 3 else 1)]
        if description and p == 0:
            entries.append((270, 2, len(text), text_at))
        entries += [(273, 4, strips, offsets), (277, 3, 1, samples), (278, 3, 1, h),
                    (279, 4, strips, counts), (284, 3, 1, planar)]
        ifd_at.append((len(body), len(entries)))
        body += struct.pack("<H", len(entries))
        for tag, typ, count, value in entries:
            body += struct.pack("<HHII", tag, typ, count, value)
        body += struct.pack("<I", 0)
    struct.pack_into("<I", body, 4, ifd_at[0][0])
    for (a, n), (b, _) in zip(ifd_at, ifd_at[1:]):
        struct.pack_into("<I", body, a + 2 + 12 * n, b)  # next-IFD offset of page a
    open(f"{out}/tiff/{name}", "wb").write(bytes(body))
tiff("one-u8", 1, 8)
tiff("two-u16", 2, 16)
def one_directory(name, images, description):
    # A stack of one directory, its images after the first (as ImageJ writes over 4 GiB), with a
    # resolution and a description.
    w, h = 4, 3
    text = description.encode() + b"\0"
    entries = 12
    text_at = 8 + 2 + 12 * entries + 4
    res_at = text_at + len(text)
    data_at = res_at + 16
    body = bytearray(b"II*\0") + struct.pack("<IH", 8, entries)
    for tag, typ, count, value in [(256, 4, 1, w), (257, 4, 1, h), (258, 3, 1, 16), (259, 3, 1, 1),
                                   (262, 3, 1, 1), (270, 2, len(text), text_at), (273, 4, 1, data_at),
                                   (277, 3, 1, 1), (278, 4, 1, h), (279, 4, 1, w * h * 2),
                                   (282, 5, 1, res_at), (283, 5, 1, res_at + 8)]:
        body += struct.pack("<HHII", tag, typ, count, value)
    body += struct.pack("<I", 0) + text + struct.pack("<IIII", 4, 1, 2, 1)
    body += bytes((i * 29) % 256 for i in range(w * h * 2 * images))
    open(f"{out}/tiff/{name}", "wb").write(bytes(body))
def tiled(name, w, h, tile):
    # One 8-bit page in tiles of tile x tile (uncompressed), cut by the page's right and bottom.
    across, down = -(-w // tile), -(-h // tile)
    n = across * down
    data_at = 8 + 2 + 12 * 11 + 4 + 8 * n
    body = bytearray(b"II*\0") + struct.pack("<IH", 8, 11)
    for tag, typ, count, value in [(256, 3, 1, w), (257, 3, 1, h), (258, 3, 1, 8), (259, 3, 1, 1),
                                   (262, 3, 1, 1), (277, 3, 1, 1), (284, 3, 1, 1), (322, 3, 1, tile),
                                   (323, 3, 1, tile), (324, 4, n, data_at - 8 * n),
                                   (325, 4, n, data_at - 4 * n)]:
        body += struct.pack("<HHII", tag, typ, count, value)
    body += struct.pack("<I", 0)
    body += b"".join(struct.pack("<I", data_at + i * tile * tile) for i in range(n))
    body += b"".join(struct.pack("<I", tile * tile) for i in range(n))
    body += bytes((i * 13) % 256 for i in range(n * tile * tile))
    open(f"{out}/tiff/{name}", "wb").write(bytes(body))
tiled("tiled", 20, 18, 16)
imagej = "ImageJ=1.54f\nimages={0}\nslices={0}\nunit=micron\nspacing=2.5\n"
one_directory("imagej-one-directory", 3, imagej.format(3) + "cf=0\nc0=-32768.0\nc1=1.0\n")
one_directory("imagej-hyperstack", 4, imagej.format(4).replace("slices=4", "slices=2") +
              "channels=2\nhyperstack=true\n")
tiff("imagej-hyperstack-pages", 4, 8, "ImageJ=1.54f\nimages=4\nchannels=2\nframes=2\nhyperstack=true\n")
tiff("ome-series-channels", 6, 16,
     '<OME xmlns="http://www.openmicroscopy.org/Schemas/OME/2016-06"><Image><Pixels '
     'DimensionOrder="XYCZT" SizeZ="1" SizeC="2"><TiffData IFD="0" PlaneCount="2"/></Pixels></Image>'
     '<Image><Pixels DimensionOrder="XYZCT" SizeZ="2" SizeC="2"><TiffData IFD="2" FirstC="0" '
     'PlaneCount="2"/><TiffData IFD="4" FirstC="1" PlaneCount="2"><UUID FileName="x.ome.tif">'
     'urn:uuid:2</UUID></TiffData></Pixels></Image></OME>')
tiff("ome-second-pixels", 4, 8,
     '<OME xmlns="http://www.openmicroscopy.org/Schemas/OME/2016-06"><Image><Pixels SizeZ="4">'
     '<TiffData/></Pixels><Pixels SizeZ="1"/></Image></OME>')
tiff("ome-unnamed-uuids", 2, 8,
     '<OME xmlns="http://www.openmicroscopy.org/Schemas/OME/2016-06"><Image><Pixels SizeZ="1" '
     'SizeC="2"><TiffData IFD="0" FirstC="0"><UUID>urn:uuid:A</UUID></TiffData><TiffData '
     'FirstC="1"><UUID FileName="b.ome.tif">urn:uuid:B</UUID></TiffData></Pixels></Image></OME>')
tiff("rgb", 2, 8, samples=3)
tiff("rgb-planes", 2, 16, samples=3, planar=2)
tiff("ome-rgb", 4, 8,
     '<OME xmlns="http://www.openmicroscopy.org/Schemas/OME/2016-06"><Image><Pixels SizeZ="2" '
     'SizeC="6"><Channel SamplesPerPixel="3"/><TiffData/></Pixels></Image></OME>', samples=3)
one_directory("ome", 1, '<?xml version="1.0"?><OME xmlns="http://www.openmicroscopy.org/Schemas/OME/2016-06">'
              '<Image ID="Image:0"><Pixels SizeZ="1" SizeC="1" SizeT="1" PhysicalSizeX="0.5" '
              'PhysicalSizeXUnit="nm" PhysicalSizeZ="2"><TiffData IFD="0" PlaneCount="1">'
              '<UUID>urn:uuid:1</UUID></TiffData></Pixels></Image></OME>')
PY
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
