// SPDX-License-Identifier: MIT
// 1D transfer function: piecewise-linear control points from a scalar (data units) to RGB emission
// and a scalar absorption, both per world unit of path length. Below the first and above the last
// point the end values hold. The GLSL kernel evaluates the same rule (common_tf.glsl).
#pragma once

#include <array>
#include <vector>

namespace brickcast {

struct TfPoint {
    double value = 0;
    std::array<double, 3> emission{0, 0, 0};
    double absorption = 0;
};

struct TfSample {
    std::array<double, 3> emission{0, 0, 0};
    double absorption = 0;
};

class TransferFunction {
public:
    TransferFunction() = default;
    /// @throw ValueError for no points, positions not strictly increasing, or values that are
    /// negative, non-finite or above kMaxCoefficient (naming the point index).
    explicit TransferFunction(std::vector<TfPoint> points);

    const std::vector<TfPoint>& points() const { return mPoints; }
    TfSample evaluate(double v) const;
    /// Component-wise maximum of emission and absorption over values in [lo, hi].
    TfSample maxOver(double lo, double hi) const;

    /// Emission and absorption are at most this, so sums of them stay finite in float.
    static constexpr double kMaxCoefficient = 1e12;
    /// At most this many control points (the kernel keeps them in a small storage buffer).
    static constexpr std::size_t kMaxPoints = 256;

private:
    std::vector<TfPoint> mPoints;
};

}  // namespace brickcast
