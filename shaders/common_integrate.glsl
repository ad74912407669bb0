// SPDX-License-Identifier: MIT
// Exact emission-absorption over one segment of constant E, A and length h:
// colour E (1 - e^{-Ah}) / A and transmittance e^{-Ah}, stable as A -> 0.

/// (1 - exp(-a h)) / a; below x = a h = 1e-2 a 4-term series (relative error < x^4/120).
float segmentFactor(float a, float h)
{
    float x = a * h;
    if (x < 1e-2) return h * (1.0 - x * (0.5 - x * (1.0 / 6.0 - x * (1.0 / 24.0))));
    return (1.0 - exp(-x)) / a;
}

/// rgb: segment colour (not yet weighted by the ray's transmittance), a: segment transmittance.
vec4 segment(vec4 ea, float h)
{
    return vec4(ea.rgb * segmentFactor(ea.a, h), exp(-ea.a * h));
}
