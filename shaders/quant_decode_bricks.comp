#version 450
// SPDX-License-Identifier: MIT
// Decodes q8/q16 bricks of a compressed tier (store/gpu_codec.h: value = qMin + q * qStep, q a
// byte or a 16-bit word, little endian, x fastest) into an r32f 3D image, one invocation per
// value. Driven by src/render/brick_decoder.cpp.
//   SSBO binding 0   uint words[]      the tier
//   SSBO binding 1   uvec4 jobs[2 * n]  per brick: (word offset of its payload, destination
//                                       texel origin x, y, z), then (qMin, qStep as float bits, 0, 0)
//   image binding 0  r32f writeonly image3D   the destination
//   uniform location 1  int uEdge       brick edge in voxels
//   uniform location 2  uint uJobCount  bricks
//   uniform location 3  uint uBits      8 or 16
// Dispatch (ceil(edge^3 / 64), jobCount, 1).

layout(local_size_x = 64) in;

layout(std430, binding = 0) readonly buffer WordsBlock { uint words[]; };
layout(std430, binding = 1) readonly buffer JobsBlock { uvec4 jobs[]; };
layout(r32f, binding = 0) uniform writeonly image3D uImage;
layout(location = 1) uniform int uEdge;
layout(location = 2) uniform uint uJobCount;
layout(location = 3) uniform uint uBits;

void main()
{
    uint job = gl_WorkGroupID.y;
    uint e = uint(uEdge);
    uint i = gl_GlobalInvocationID.x;
    if (job >= uJobCount || i >= e * e * e) return;
    uvec4 where = jobs[2u * job];
    vec2 q = uintBitsToFloat(jobs[2u * job + 1u].xy);
    uint perWord = 32u / uBits;
    uint word = words[where.x + i / perWord];
    uint code = bitfieldExtract(word, int((i % perWord) * uBits), int(uBits));
    // precise: no fused multiply-add, so the value is the CPU's qMin + float(q) * qStep.
    precise float v = q.x + float(code) * q.y;
    ivec3 at = ivec3(where.yzw) + ivec3(i % e, (i / e) % e, i / (e * e));
    imageStore(uImage, at, vec4(v));
}
