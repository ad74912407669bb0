// SPDX-License-Identifier: MIT
// Biquadratic (Q2) elements on square cells: the 9 Lagrange basis functions on nodes at local
// coordinates {0, 1/2, 1}^2, the 3-point Gauss-Legendre rule on [0, 1] (exact to degree 5, so
// exact for the square of a difference of biquadratics), and the element estimators.
#pragma once

#include <glm/glm.hpp>

#include <array>
#include <cmath>

namespace brickcast::q2 {

/// Node values of one cell: [b][a] = node at local (a/2, b/2), a along x, b along y.
using Nodes = std::array<std::array<glm::dvec4, 3>, 3>;

/// 1D quadratic Lagrange basis on nodes 0, 1/2, 1.
inline std::array<double, 3> basis(double t)
{
    return {2 * (t - 0.5) * (t - 1), -4 * t * (t - 1), 2 * t * (t - 0.5)};
}

/// The Q2 interpolant of @p n at local (x, y) in [0, 1]^2.
inline glm::dvec4 interpolate(const Nodes& n, double x, double y)
{
    auto bx = basis(x), by = basis(y);
    glm::dvec4 r(0);
    for (int b = 0; b < 3; ++b)
        for (int a = 0; a < 3; ++a) r += (bx[std::size_t(a)] * by[std::size_t(b)]) * n[std::size_t(b)][std::size_t(a)];
    return r;
}

/// The bilinear interpolant of the four corners of @p n.
inline glm::dvec4 bilinear(const Nodes& n, double x, double y)
{
    return (1 - x) * (1 - y) * n[0][0] + x * (1 - y) * n[0][2] + (1 - x) * y * n[2][0] + x * y * n[2][2];
}

/// Gauss-Legendre points and weights on [0, 1].
inline const std::array<double, 3>& gaussPoints()
{
    static const std::array<double, 3> p{0.5 - 0.5 * std::sqrt(0.6), 0.5, 0.5 + 0.5 * std::sqrt(0.6)};
    return p;
}
inline const std::array<double, 3>& gaussWeights()
{
    static const std::array<double, 3> w{5.0 / 18, 8.0 / 18, 5.0 / 18};
    return w;
}

/// Squared colour distance summed over rgb (alpha is not part of the image the user sees).
inline double colourDistance2(const glm::dvec4& a, const glm::dvec4& b)
{
    glm::dvec3 d = glm::dvec3(a) - glm::dvec3(b);
    return glm::dot(d, d);
}

}  // namespace brickcast::q2
