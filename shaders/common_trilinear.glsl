// SPDX-License-Identifier: MIT
// Trilinear reconstruction from 8 texel fetches with float weights. The in-core path uses it under
// Filter::Exact (llvmpipe filters R8 with 8-bit weights, many GPUs every format) and the brick
// pool's general lookups always, so both give the same value to float precision.

/// Interpolates @p tex at texel @p i (lower corner) with weights @p w; @p hi clamps the upper corner.
float trilinearFetch(sampler3D tex, ivec3 i, vec3 w, ivec3 hi)
{
    ivec3 j = min(i + 1, hi);
    float c000 = texelFetch(tex, i, 0).r, c100 = texelFetch(tex, ivec3(j.x, i.y, i.z), 0).r;
    float c010 = texelFetch(tex, ivec3(i.x, j.y, i.z), 0).r, c110 = texelFetch(tex, ivec3(j.x, j.y, i.z), 0).r;
    float c001 = texelFetch(tex, ivec3(i.x, i.y, j.z), 0).r, c101 = texelFetch(tex, ivec3(j.x, i.y, j.z), 0).r;
    float c011 = texelFetch(tex, ivec3(i.x, j.y, j.z), 0).r, c111 = texelFetch(tex, j, 0).r;
    float c00 = mix(c000, c100, w.x), c10 = mix(c010, c110, w.x), c01 = mix(c001, c101, w.x), c11 = mix(c011, c111, w.x);
    return mix(mix(c00, c10, w.y), mix(c01, c11, w.y), w.z);
}
