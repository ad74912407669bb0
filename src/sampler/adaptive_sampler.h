// SPDX-License-Identifier: MIT
// Error-controlled adaptive screen-space sampling (the paper in shared/paper, §3-6; our reading in
// docs/sampler.md). A quadtree of square cells whose 9 Q2 nodes sit at pixel centres; each
// iteration refines the m leaves with the largest estimated error into four children, casts all
// their new nodes in one batch (never a node twice), estimates the new leaves and updates the
// reconstruction, until the relative error estimate is below the tolerance, every leaf is at pixel
// accuracy, or the ray budget is spent. Levoy's estimator and uniform refinement share the loop.
// The error it stops on (docs/error.md) is eta_total = eta_screen + eta_ray + eta_data: the
// interpolation error the estimator sees, the integrator's error along the rays and the bound of
// what lossy values cost them; only the first is reduced by more rays.
#pragma once

#include "sampler/point_evaluator.h"
#include "core/stopwatch.h"
#include "sampler/q2.h"

#include <glm/glm.hpp>

#include <array>
#include <cstdint>
#include <queue>
#include <string>
#include <unordered_map>
#include <utility>
#include <vector>

namespace brickcast {

enum class Estimator { Fem, Levoy, Uniform };
/// "fem", "levoy", "uniform". @throw ValueError listing the choices.
Estimator parseEstimator(const std::string& name);
const char* estimatorName(Estimator e);

struct SamplerOptions {
    Estimator estimator = Estimator::Fem;
    int initialCell = 0;          ///< initial cell size in pixels, a power of two >= 2; 0: from the image size
    std::size_t m = 1000;         ///< leaves refined per iteration (fem, levoy)
    double tolerance = 1e-2;      ///< stop when eta_rel <= tolerance; 0 runs to pixel accuracy
    std::uint64_t maxRays = 0;    ///< stop once this many rays were cast; 0: no limit
    double noiseFloor = 1e-6;     ///< leaves with eta_T <= noiseFloor * ||u_n|| are not refined (tolerance > 0)

    /// @throw ValueError naming the option.
    void validate() const;
};

/// The default initial cell size for an image: the largest power of two <= max(W, H) / 16, in [2, 64].
int defaultInitialCell(int width, int height);

struct IterationStats {
    int iteration = 0;
    std::uint64_t rays = 0, samples = 0;  ///< totals so far
    std::uint64_t newNodes = 0;           ///< cast in this iteration
    std::uint64_t leaves = 0, refined = 0;
    double eta = 0, etaRel = 0, norm = 0; ///< eta_total, eta_total / ||u_n||, ||u_n||
    double etaScreen = 0, etaRay = 0, etaData = 0;  ///< its parts (absolute; / norm for relative)
    /// The hierarchy's contraction beta per refinement, pooled over every level (1 before any is
    /// measured, and for Levoy's estimator); eta_screen applies each level's own (docs/error.md).
    double contraction = 1;
    /// The integrator's order, measured on the initial grid (docs/error.md): the rms of the
    /// rays' error estimates at 3 h over theirs at h (0: not measured), and the factor eta_ray
    /// applies to the rays' estimates for it (1 where not measured).
    double rayOrderRatio = 0, rayScale = 1;
    double raycastSeconds = 0, estimateSeconds = 0, markSeconds = 0;
    bool done = false;
    /// "tolerance", "error-floor" (the ray and data errors alone exceed the tolerance, and the
    /// screen error is within it: more rays cannot help; see message), "pixel-accuracy",
    /// "max-rays", "noise-floor"
    std::string stopReason;
    std::string message;  ///< error-floor: what limits the error, for the user
    double relative(double e) const { return norm > 0 ? e / norm : (e > 0 ? 1.0 : 0.0); }
};

class AdaptiveSampler {
public:
    /// @throw ValueError for a bad size or options.
    AdaptiveSampler(int width, int height, const SamplerOptions& options, PointEvaluator& evaluator);

    /// Drops every node and leaf: the next step() starts again from the initial grid (a camera or
    /// transfer-function change). @p evaluator replaces the current one when given.
    void restart(PointEvaluator* evaluator = nullptr);
    /// One iteration (the first casts the initial grid). Does nothing once done().
    IterationStats step();
    /// Time-sliced iterations for interactive use: casts the new nodes of the iteration in
    /// progress (starting one when none is) in chunks until @p deadline, sized from the cost per
    /// ray measured so far so the last one ends near it, and finishes the iteration once all are
    /// in. At least one chunk is cast per call; when the evaluator returns no value (it is
    /// fetching data) the call ends there. Returns true when an iteration completed (its
    /// stats in last()); the image shows the last completed iteration until then. The result is
    /// the same as step()'s, however the iterations are sliced.
    bool advance(Clock::time_point deadline);
    /// The number of the iteration in progress, or of the next one.
    int iteration() const { return mIteration; }
    /// Nodes cast so far and in all, of the iteration in progress ({0, 0} when none is).
    std::pair<std::size_t, std::size_t> progress() const;
    /// True while the first iteration is in progress and every one of its nodes has a value, some
    /// of them stand-ins (a streaming evaluator's coarser levels): image() then shows the initial
    /// leaves with those values.
    bool provisional() const;
    /// Changes whenever image() would show something else (an iteration completed, new stand-in
    /// values, a restart).
    std::uint64_t version() const { return mVersion; }
    bool done() const { return mDone; }
    const IterationStats& last() const { return mLast; }

    int width() const { return mW; }
    int height() const { return mH; }
    int initialCell() const { return mS0; }
    /// Reconstruction u_n, RGBA per pixel, rows from the top. Brought up to date on demand: only
    /// the leaves made since the last call are evaluated, so iterating costs nothing per pixel.
    const std::vector<glm::dvec4>& image() const;
    /// eta_T^2 / area of the leaf each pixel takes its value from (0 for leaves at pixel accuracy).
    std::vector<float> errorDensity() const;
    /// Per pixel, from the leaf it takes its value from: errorDensity(), the estimated error (rgb
    /// norm) of the screen interpolation (its square root), of the integrator and of the data, each the
    /// leaf's root mean square; the flags of its nodes ORed (stand-in, missing); and the coarsest
    /// of the finest levels its nodes read (-1 where none took a sample).
    struct PixelErrors {
        std::vector<float> density, screen, ray, data;
        std::vector<std::uint32_t> flags;
        std::vector<int> level;
    };
    PixelErrors pixelErrors() const;
    /// What each node's ray reported beside its colour.
    const std::vector<PointInfo>& nodeInfo() const { return mNodeInfo; }
    /// Size in pixels of the leaf each pixel takes its value from.
    const std::vector<int>& leafSize() const
    {
        image();
        return provisional() ? mProvisionalOwner : mOwner;
    }

    struct Leaf {
        std::int32_t i0, j0, s;  ///< node-lattice origin and size (nodes i0..i0+s)
        double eta2 = 0;
        bool alive = true;
        std::array<std::uint32_t, 9> node{};  ///< indices of its 9 nodes, [3 * b + a]
        double norm2 = 0;                     ///< int_T |u_T|^2 over the part of T on the image
        double ray2 = 0, data2 = 0;           ///< int_T e^2 of the integrator's and the data's error
    };
    const std::vector<Leaf>& cells() const { return mCells; }
    std::uint64_t nodeCount() const { return mNodeValues.size(); }
    /// The leaves with the largest eta_T, at most @p m, ties by lower index: what marking picks.
    /// Exposed for tests; marking uses the same heap order.
    static std::vector<std::size_t> largest(const std::vector<double>& eta2, std::size_t m);

private:
    static std::uint64_t key(std::int64_t i, std::int64_t j) { return (std::uint64_t(std::uint32_t(i)) << 32) | std::uint32_t(j); }
    q2::Nodes nodesOf(const Leaf& c) const;
    double estimate(const Leaf& child, const Leaf* parent, const q2::Nodes& childNodes, const q2::Nodes* parentNodes) const;
    void requireNodes(Leaf& c, std::vector<glm::dvec2>& points);
    /// Starts an iteration: marks leaves and lists their children's new nodes (or the initial grid's).
    void prepare();
    /// Retires the marked leaves and adds their children, once every new node has its value.
    void finishIteration();
    void addLeaf(const Leaf& c);
    void reconstruct(const Leaf& c, const q2::Nodes& n, std::vector<glm::dvec4>& image, std::vector<int>& owner) const;
    double leafNorm2(const Leaf& c, const q2::Nodes& n) const;
    /// ray2 and data2 of @p c from its nodes' estimates (Simpson's rule over the 9 nodes).
    void leafErrors(Leaf& c) const;
    /// Index of the leaf each pixel takes its value from (-1 for none).
    std::vector<std::int32_t> owners() const;
    void finishStats(IterationStats& st);

    int mW, mH, mS0;
    SamplerOptions mOpt;
    PointEvaluator* mEval;
    EvaluationCost mCost;
    std::unordered_map<std::uint64_t, std::uint32_t> mNodeIndex;
    std::vector<glm::dvec4> mNodeValues;
    std::vector<PointInfo> mNodeInfo;
    std::vector<std::uint64_t> mPendingKeys;
    std::vector<Leaf> mCells;
    struct HeapEntry {
        double eta2;
        std::size_t cell;
        bool operator<(const HeapEntry& o) const { return eta2 < o.eta2 || (eta2 == o.eta2 && cell > o.cell); }
    };
    std::priority_queue<HeapEntry> mHeap;  ///< refinable leaves (s > 2), largest eta first
    /// Per level k (leaves of size mS0 >> k; initialCell <= 4096 = 2^12): the sum of eta_T^2 over
    /// its refinable leaves, and over the leaves of level k - 1 >= 1 refined so far, the sum of
    /// their eta_T^2 (parent2) and of their children's (children2, at level k). Level 0 (the
    /// initial leaves) is never a parent here: its eta_T compares Q2 with bilinear, not two levels.
    static constexpr int kLevels = 13;
    std::array<double, kLevels> mLevelEta2{}, mLevelParent2{}, mLevelChildren2{};
    std::array<std::uint32_t, kLevels> mLevelRefined{};  ///< leaves counted in mLevelParent2
    /// A contraction is taken from at least this many refined leaves (one leaf whose children
    /// happen to be exact would zero a whole level's estimate).
    static constexpr std::uint32_t kMinRefinedForContraction = 16;
    int levelOf(int s) const;
    /// beta_k, the contraction the leaves of level k >= 1 take: |u - u_T| is about beta_k eta_T
    /// (eta_T measures the parent's error at T's nodes, not T's own). Measured where level k's
    /// own leaves were refined (children at k + 1), else one level up, else pooled; capped at 1.
    double levelContraction(int k) const;
    /// The contraction over every level's refined leaves (1 before kMinRefinedForContraction).
    double pooledContraction() const;
    /// beta_k of every level (1 for level 0, the initial leaves: their eta_T compares Q2 with
    /// bilinear): a leaf's own interpolation error is about beta_k^2 eta_T^2.
    std::array<double, kLevels> levelContractions() const;
    double mRay2 = 0, mData2 = 0;          ///< sums of ray2 and data2 over alive leaves
    double mRayOrderRatio = 0, mRayScale = 1;  ///< IterationStats::rayOrderRatio, rayScale
    /// Casts the initial grid's @p points again at 3 h, where the evaluator can, and sets the
    /// two above from what both casts' rays estimate.
    void measureRayOrder(const std::vector<glm::dvec2>& points);
    mutable std::vector<glm::dvec4> mImage;
    mutable std::vector<int> mOwner;
    mutable std::size_t mReconstructed = 0;  ///< cells [0, mReconstructed) are in mImage
    double mNorm2 = 0;                       ///< ||u_n||^2 = sum of the leaves' norm2 (rgb)
    int mIteration = 0;
    bool mStarted = false, mDone = false;
    std::uint64_t mLeafCount = 0;
    IterationStats mLast;
    /// The iteration in progress: marked leaves, their children (for the initial grid, parent
    /// index 0 and unused), the new nodes and how many of them are cast.
    struct Pending {
        bool active = false, initial = false;
        std::vector<std::size_t> marked;
        std::vector<std::pair<std::size_t, Leaf>> children;
        std::vector<glm::dvec2> points;
        std::size_t cast = 0;
        IterationStats st;
    } mPending;
    static constexpr std::size_t kMinChunk = 64, kInitialChunk = 4096;
    double mSecondsPerRay = 0;                ///< measured over chunks, for their size
    std::vector<glm::dvec4> mProvisional;     ///< the first iteration's node values, stand-ins included
    std::size_t mProvisionalCount = 0;        ///< leading nodes of it that have a value
    std::uint64_t mVersion = 0;
    mutable std::uint64_t mProvisionalBuilt = ~std::uint64_t(0);  ///< mVersion the provisional image was built at
    mutable std::vector<glm::dvec4> mProvisionalImage;
    mutable std::vector<int> mProvisionalOwner;
};

}  // namespace brickcast
