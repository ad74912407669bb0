// SPDX-License-Identifier: MIT
// Exact emission-absorption over one segment of constant E, A and length h:
// colour E (1 - e^{-Ah}) / A and transmittance e^{-Ah}, stable as A -> 0.

/// rgb: segment colour (not yet weighted by the ray's transmittance), a: segment transmittance.
/// (1 - e^{-x}) / A uses a 4-term series below x = A h = 1e-2 (relative error < x^4/120), so
/// there is no 0/0 as A -> 0; one exp per segment.
vec4 segment(vec4 ea, float h)
{
    float x = ea.a * h;
    float tr = exp(-x);
    float f = x < 1e-2 ? h * (1.0 - x * (0.5 - x * (1.0 / 6.0 - x * (1.0 / 24.0)))) : (1.0 - tr) / ea.a;
    return vec4(ea.rgb * f, tr);
}
