// SPDX-License-Identifier: MIT
// The piecewise-linear transfer function (src/render/transfer_function.cpp): emission rgb and
// absorption per world unit; the end values hold outside the control points.
// Needs the uniform array tfPoints[] and P.counts.y points.
//
// The segment is found by counting the points below v: the same trip count and the same
// (uniform) indices for every invocation, so the loads are broadcasts and no lane diverges (an
// early-exit search diverged across the SIMD lanes of llvmpipe and returned wrong segments there).
// The variant compiles the number of compares (BC_TF_COMPARES, 4 or 8, at least the points the
// function has; ShaderVariant::forTransferPoints): llvmpipe runs both sides of every branch, so
// choosing between counts at run time paid for both, a third of an unshaded sample. Without it
// (more than 8 points) the points are counted eight a loop iteration, because llvmpipe counts
// every loop iteration of a work group against one budget and silently ends the loop when it is
// spent: a loop over the points one at a time cut rays short after about 900 samples with 7
// points (BC_FLAG_TRUNCATED reports what is still cut short).

vec4 evaluateTf(float v)
{
    int n = P.counts.y;
    int below = 0;  // the number of points below v (positions increase strictly)
#define BC_TF_BELOW(k) below += (c + k < n && tfPoints[c + k].position.x < v) ? 1 : 0;
#ifdef BC_TF_COMPARES
    const int c = 0;
    BC_TF_BELOW(0) BC_TF_BELOW(1) BC_TF_BELOW(2) BC_TF_BELOW(3)
#if BC_TF_COMPARES > 4
    BC_TF_BELOW(4) BC_TF_BELOW(5) BC_TF_BELOW(6) BC_TF_BELOW(7)
#endif
#else
    for (int c = 0; c < n; c += 8) {  // c + 7 <= 255: n <= BC_MAX_TF_POINTS
        // Written out: an inner loop would count against the budget again.
        BC_TF_BELOW(0) BC_TF_BELOW(1) BC_TF_BELOW(2) BC_TF_BELOW(3)
        BC_TF_BELOW(4) BC_TF_BELOW(5) BC_TF_BELOW(6) BC_TF_BELOW(7)
    }
#endif
#undef BC_TF_BELOW
    int i0 = clamp(below - 1, 0, n - 1);
    int i1 = clamp(below, 0, n - 1);
    vec4 ea0 = tfPoints[i0].emissionAbsorption;
    if (i0 == i1) return ea0;
    float a = tfPoints[i0].position.x, b = tfPoints[i1].position.x;
    float w = (v - a) / (b - a);
    return ea0 + w * (tfPoints[i1].emissionAbsorption - ea0);
}
