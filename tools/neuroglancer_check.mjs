// SPDX-License-Identifier: MIT
// Decodes every fragment of a brickcast mesh folder with neuroglancer's own Draco decoder (its
// WebAssembly module, from the neuroglancer npm package), as neuroglancer's multi-resolution mesh
// source does: fragments of levels above 0 partitioned into their 8 octants. Checks each decode
// succeeds, positions lie in [0, 2^bits), the octant offsets cover every index, and the triangles
// per level equal brickcast.json's. Prints one JSON line; exits 1 on the first failure.
// Usage: node neuroglancer_check.mjs NEUROGLANCER_DRACO_WASM MESH_FOLDER
import fs from "node:fs";

const [wasmPath, folder] = process.argv.slice(2);
let result, partitions = 1, instance;
const env = {
  emscripten_notify_memory_growth() {},
  neuroglancer_draco_receive_decoded_mesh(numFaces, numVertices, indices, positions, offsets) {
    const m = instance.exports.memory.buffer;
    result = {
      numFaces, numVertices,
      positions: new Uint32Array(m, positions, 3 * numVertices).slice(),
      offsets: new Uint32Array(m, offsets, partitions + 1).slice(),
    };
  },
  proc_exit(code) { throw new Error(`proc exit ${code}`); },
};
({ instance } = await WebAssembly.instantiate(fs.readFileSync(wasmPath), { env, wasi_snapshot_preview1: env }));
instance.exports._initialize();

const fail = (msg) => { console.log(JSON.stringify({ ok: false, error: msg })); process.exit(1); };
const info = JSON.parse(fs.readFileSync(`${folder}/info`, "utf8"));
const details = JSON.parse(fs.readFileSync(`${folder}/brickcast.json`, "utf8"));
if (info["@type"] !== "neuroglancer_multilod_draco") fail(`@type ${info["@type"]}`);
const bits = info.vertex_quantization_bits;
const index = fs.readFileSync(`${folder}/1.index`);
const dv = new DataView(index.buffer, index.byteOffset, index.byteLength);
const lods = dv.getUint32(24, true);
let at = 28 + 4 * lods + 12 * lods;
const counts = [];
for (let k = 0; k < lods; ++k, at += 4) counts.push(dv.getUint32(at, true));
if (index.byteLength !== at + 16 * counts.reduce((a, b) => a + b, 0)) fail("manifest size");
const data = fs.readFileSync(`${folder}/1`);
let offset = 0, fragments = 0;
const triangles = [];
for (let k = 0; k < lods; ++k) {
  const n = counts[k], sizes = [];
  for (let i = 0; i < n; ++i) sizes.push(dv.getUint32(at + 12 * n + 4 * i, true));
  at += 16 * n;
  let faces = 0;
  for (let i = 0; i < n; ++i) {
    const size = sizes[i];
    if (size === 0) continue;
    partitions = k > 0 ? 8 : 1;
    const ptr = instance.exports.malloc(size);
    new Uint8Array(instance.exports.memory.buffer).set(data.subarray(offset, offset + size), ptr);
    result = undefined;
    // The decoder takes ownership of the input (frees it).
    const code = instance.exports.neuroglancer_draco_decode(ptr, size, k > 0, bits, true);
    offset += size;
    if (code !== 0 || !result) fail(`level ${k} fragment ${i}: decoder returned ${code}`);
    if (result.positions.some((v) => v >= 2 ** bits)) fail(`level ${k} fragment ${i}: a position beyond ${bits} bits`);
    const o = result.offsets;
    for (let p = 0; p < partitions; ++p) if (o[p] > o[p + 1]) fail(`level ${k} fragment ${i}: octant offsets decrease`);
    if (o[partitions] !== 3 * result.numFaces) fail(`level ${k} fragment ${i}: octants hold ${o[partitions]} of ${3 * result.numFaces} indices`);
    faces += result.numFaces;
    ++fragments;
  }
  triangles.push(faces);
  if (faces !== details.levels[k].triangles) fail(`level ${k}: ${faces} triangles decoded, brickcast.json says ${details.levels[k].triangles}`);
}
if (offset !== data.byteLength) fail(`the data file holds ${data.byteLength} bytes, the fragments ${offset}`);
console.log(JSON.stringify({ ok: true, levels: lods, fragments, triangles }));
