#version 450
// SPDX-License-Identifier: MIT
// Decodes bricks of a zfp-compressed tier into an r32f 3D image, one invocation per 4x4x4 block
// (as zfp's CUDA decoder does). Driven by src/render/zfp_gpu.cpp.
//   SSBO binding 0   uint words[]   the tier: each brick's payload is a zfp fixed-rate stream of
//                                   an edge^3 float field (x fastest, 3D, rate = maxBits / 64, no
//                                   word alignment), block b at bit b * maxBits of its payload
//   SSBO binding 1   uvec4 jobs[]   (word offset of the payload in words[], destination texel
//                                   origin x, y, z of the brick in the image)
//   image binding 0  r32f writeonly image3D   the destination
//   uniform location 0  uint uMaxBits   bits per block, 64 * rate
//   uniform location 1  int uEdge       brick edge in voxels (any; partial blocks are padded)
//   uniform location 2  uint uJobCount  entries of jobs[]
// Dispatch (ceil(blocksPerBrick / 64), jobCount, 1), blocksPerBrick = ceil(edge / 4)^3, blocks
// x fastest over the block grid (zfp's order). Only texels inside the brick's edge^3 are written.

layout(local_size_x = 64) in;

layout(std430, binding = 0) readonly buffer WordsBlock { uint words[]; };
layout(std430, binding = 1) readonly buffer JobsBlock { uvec4 jobs[]; };
layout(r32f, binding = 0) uniform writeonly image3D uImage;
layout(location = 0) uniform uint uMaxBits;
layout(location = 1) uniform int uEdge;
layout(location = 2) uniform uint uJobCount;

uint gPayload = 0u;  // the current job's word offset
#define BC_ZFP_WORD(i) words[gPayload + (i)]
#include "zfp_decode.glsl"

void main()
{
    uint job = gl_WorkGroupID.y;
    int nb = (uEdge + 3) / 4;
    uint block = gl_GlobalInvocationID.x;
    if (job >= uJobCount || block >= uint(nb * nb * nb)) return;
    uvec4 j = jobs[job];
    gPayload = j.x;

    float v[64];
    zfpDecodeBlock(block * uMaxBits, uMaxBits, v);

    int b = int(block);
    ivec3 origin = 4 * ivec3(b % nb, (b / nb) % nb, b / (nb * nb));
    ivec3 count = min(ivec3(4), ivec3(uEdge) - origin);
    ivec3 dst = ivec3(j.yzw) + origin;
    for (int z = 0; z < count.z; ++z)
        for (int y = 0; y < count.y; ++y)
            for (int x = 0; x < count.x; ++x)
                imageStore(uImage, dst + ivec3(x, y, z), vec4(v[x + 4 * y + 16 * z], 0.0, 0.0, 0.0));
}
