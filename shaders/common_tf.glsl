// SPDX-License-Identifier: MIT
// The piecewise-linear transfer function (src/render/transfer_function.cpp): emission rgb and
// absorption per world unit; the end values hold outside the control points.
// Needs the uniform array tfPoints[] and P.counts.y points.
//
// The segment is found by counting the points below v over all n points: a loop whose trip count
// is the same for every invocation. (An early-exit search diverges across the SIMD lanes of
// llvmpipe and returned wrong segments there.)

vec4 evaluateTf(float v)
{
    int n = P.counts.y;
    int below = 0;
    for (int i = 0; i < n; ++i) below += tfPoints[i].position.x < v ? 1 : 0;
    int i0 = clamp(below - 1, 0, n - 1);
    int i1 = clamp(below, 0, n - 1);
    vec4 ea0 = tfPoints[i0].emissionAbsorption;
    if (i0 == i1) return ea0;
    float a = tfPoints[i0].position.x, b = tfPoints[i1].position.x;
    float w = (v - a) / (b - a);
    return ea0 + w * (tfPoints[i1].emissionAbsorption - ea0);
}
