// SPDX-License-Identifier: MIT
#include "sampler/adaptive_sampler.h"

#include "core/error.h"
#include "core/stopwatch.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <climits>
#include <cmath>

namespace brickcast {

namespace {
/// Image versions, unique across samplers (a viewer that replaces its sampler never sees an old number again).
std::uint64_t nextVersion()
{
    static std::atomic<std::uint64_t> counter{0};
    return ++counter;
}

/// The part of the image a cell covers, in its local coordinates. The image is the union of the
/// pixels' unit squares, [-1/2, W - 1/2] x [-1/2, H - 1/2] in node coordinates: cells overhanging
/// the right and bottom borders are cut there, and cells on the left and top borders reach half a
/// pixel beyond their first nodes (their interpolant extended), so every pixel counts in full.
struct Clip {
    double x0, x1, y0, y1;
    bool empty() const { return !(x1 > x0 && y1 > y0); }
    double area() const { return (x1 - x0) * (y1 - y0); }
};

Clip clipToImage(const AdaptiveSampler::Leaf& c, int w, int h)
{
    double s = c.s;
    return {c.i0 == 0 ? -0.5 / s : 0.0, std::min(1.0, (w - 0.5 - c.i0) / s), c.j0 == 0 ? -0.5 / s : 0.0,
            std::min(1.0, (h - 0.5 - c.j0) / s)};
}
}  // namespace

Estimator parseEstimator(const std::string& name)
{
    if (name == "fem") return Estimator::Fem;
    if (name == "levoy") return Estimator::Levoy;
    if (name == "uniform") return Estimator::Uniform;
    throw OptionError("estimator", "unknown method '" + name + "' (expected fem, levoy or uniform)");
}

const char* estimatorName(Estimator e)
{
    switch (e) {
    case Estimator::Fem: return "fem";
    case Estimator::Levoy: return "levoy";
    case Estimator::Uniform: return "uniform";
    }
    return "?";
}

void SamplerOptions::validate() const
{
    if (initialCell != 0 && (initialCell < 2 || initialCell > 4096 || (initialCell & (initialCell - 1)) != 0))
        throw OptionError("initial_cell", "expected a power of two in [2, 4096], got " + std::to_string(initialCell));
    if (m < 1) throw OptionError("m", "expected at least 1 leaf per iteration");
    if (!(tolerance >= 0) || !std::isfinite(tolerance)) throw OptionError("tolerance", "expected a relative error bound >= 0");
    if (!(noiseFloor >= 0) || !std::isfinite(noiseFloor)) throw ValueError("noise floor must be >= 0");
}

int defaultInitialCell(int width, int height)
{
    int target = std::max(width, height) / 16;
    int s = 2;
    while (s * 2 <= target && s < 64) s *= 2;
    return s;
}

AdaptiveSampler::AdaptiveSampler(int width, int height, const SamplerOptions& options, PointEvaluator& evaluator)
    : mW(width), mH(height), mOpt(options), mEval(&evaluator)
{
    if (width < 1 || height < 1)
        throw ValueError("sampler: image size must be at least 1x1, got " + std::to_string(width) + "x" + std::to_string(height));
    mOpt.validate();
    mS0 = mOpt.initialCell ? mOpt.initialCell : defaultInitialCell(width, height);
    restart();
}

void AdaptiveSampler::restart(PointEvaluator* evaluator)
{
    if (evaluator) mEval = evaluator;
    mCost = {};
    mNodeIndex.clear();
    mNodeValues.clear();
    mNodeInfo.clear();
    mPendingKeys.clear();
    mCells.clear();
    mHeap = {};
    mLevelEta2.fill(0);
    mLevelParent2.fill(0);
    mLevelChildren2.fill(0);
    mLevelRefined.fill(0);
    mRay2 = mData2 = 0;
    mRayOrderRatio = 0;
    mRayScale = 1;
    mImage.assign(std::size_t(mW) * std::size_t(mH), glm::dvec4(0));
    mOwner.assign(mImage.size(), INT_MAX);
    mNorm2 = 0;
    mReconstructed = 0;
    mIteration = 0;
    mStarted = mDone = false;
    mLeafCount = 0;
    mLast = {};
    mPending = Pending{};
    mProvisional.clear();
    mProvisionalCount = 0;
    mProvisionalImage.clear();
    mProvisionalOwner.clear();
    mVersion = nextVersion();
}

q2::Nodes AdaptiveSampler::nodesOf(const Leaf& c) const
{
    q2::Nodes n;
    for (std::size_t b = 0; b < 3; ++b)
        for (std::size_t a = 0; a < 3; ++a) n[b][a] = mNodeValues[c.node[3 * b + a]];
    return n;
}

void AdaptiveSampler::requireNodes(Leaf& c, std::vector<glm::dvec2>& points)
{
    const int h = c.s / 2;
    for (int b = 0; b < 3; ++b)
        for (int a = 0; a < 3; ++a) {
            std::int64_t i = c.i0 + a * h, j = c.j0 + b * h;
            auto [it, inserted] = mNodeIndex.emplace(key(i, j), std::uint32_t(mNodeValues.size() + points.size()));
            if (inserted) points.emplace_back(double(i) + 0.5, double(j) + 0.5);
            c.node[std::size_t(3 * b + a)] = it->second;
        }
}

double AdaptiveSampler::estimate(const Leaf& c, const Leaf* parent, const q2::Nodes& n, const q2::Nodes* pn) const
{
    Clip clip = clipToImage(c, mW, mH);
    if (clip.empty()) return 0;
    const double s = c.s;
    if (mOpt.estimator == Estimator::Levoy) {
        // Levoy: variance of the four corner values, weighted by the cell's area over the image.
        glm::dvec3 mean = 0.25 * glm::dvec3(n[0][0] + n[0][2] + n[2][0] + n[2][2]);
        double var = 0;
        for (const glm::dvec4* v : {&n[0][0], &n[0][2], &n[2][0], &n[2][2]}) {
            glm::dvec3 d = glm::dvec3(*v) - mean;
            var += 0.25 * glm::dot(d, d);
        }
        return s * s * clip.area() * var;
    }
    // eta_T^2 = int_T |u_P - u_T|^2 over the clipped cell, 3x3 Gauss-Legendre (exact here).
    const auto& gp = q2::gaussPoints();
    const auto& gw = q2::gaussWeights();
    double sum = 0;
    for (int q = 0; q < 3; ++q)
        for (int p = 0; p < 3; ++p) {
            double x = clip.x0 + (clip.x1 - clip.x0) * gp[std::size_t(p)];
            double y = clip.y0 + (clip.y1 - clip.y0) * gp[std::size_t(q)];
            double w = gw[std::size_t(p)] * gw[std::size_t(q)] * (clip.x1 - clip.x0) * (clip.y1 - clip.y0);
            glm::dvec4 uT = q2::interpolate(n, x, y);
            glm::dvec4 uP;
            if (parent) {
                double px = (c.i0 + s * x - parent->i0) / parent->s;
                double py = (c.j0 + s * y - parent->j0) / parent->s;
                uP = q2::interpolate(*pn, px, py);
            } else {
                uP = q2::bilinear(n, x, y);  // initial leaves: Q2 against the corners' bilinear interpolant
            }
            sum += w * q2::colourDistance2(uP, uT);
        }
    return s * s * sum;
}

void AdaptiveSampler::measureRayOrder(const std::vector<glm::dvec2>& points)
{
    // A fixed-step ray estimates its error as |C - C3| / 8, the midpoint rule's second order
    // with one sign along the ray. Where the error gathers from corners or jumps at random
    // places between samples, e_h and e_3h = 3^p e_h have unrelated signs and |C - C3| is
    // (9^p + 1)^(1/2) e_h in the mean square: 9.06 e_h at p = 2, but 3.16 e_h at first order
    // (a sharp edge, a steep transfer function at this step). The same rays at 3 h estimate
    // from their 9h rule; the ratio of the two casts' rms estimates over the initial grid is
    // 3^p (with either sign), so e_h = |C - C3| / (ratio^2 + 1)^(1/2). The divisor is capped at
    // the rays' own 8 (second order) and kept at or above first order's 10^(1/2): the midpoint
    // rule errs at order 1 or 2 on a bounded integrand, and a lower ratio is rounding noise or
    // a step too coarse for the data at 9 h.
    if (points.empty() || mNodeInfo.size() < points.size()) return;
    // Within a ray budget, only where as many rays again remain to refine with.
    if (mOpt.maxRays && mCost.rays + 2 * points.size() > mOpt.maxRays) return;
    std::vector<PointInfo> coarse;
    if (!mEval->evaluateAtStepScale(points, 3.0, coarse, mCost) || coarse.size() != points.size()) return;
    double fine2 = 0, coarse2 = 0;
    for (std::size_t i = 0; i < points.size(); ++i) {
        fine2 += mNodeInfo[i].rayError * mNodeInfo[i].rayError;  // the initial grid's nodes come first
        coarse2 += coarse[i].rayError * coarse[i].rayError;
    }
    if (!(fine2 > 0) || !(coarse2 > 0) || !std::isfinite(fine2) || !std::isfinite(coarse2)) return;
    mRayOrderRatio = std::sqrt(coarse2 / fine2);
    mRayScale = 8.0 / std::clamp(std::sqrt(mRayOrderRatio * mRayOrderRatio + 1.0), std::sqrt(10.0), 8.0);
}

int AdaptiveSampler::levelOf(int s) const
{
    int k = 0;
    while (k + 1 < kLevels && (mS0 >> k) > s) ++k;
    return k;
}

double AdaptiveSampler::levelContraction(int k) const
{
    // eta_T = |u_P - u_T| on T: u_T interpolates the rays at T's nodes, where the parent's error
    // is known exactly, so eta_T measures the parent's error there, not T's own. Refining
    // contracts the error by beta = |u - u_T| / |u - u_P|, and the children's eta over a refined
    // leaf's own eta is that ratio one level up (both measure errors of the level above them),
    // summed over the leaves refined, as the image's norm weighs them. A leaf of level k needs
    // e_k / e_(k-1): what the refined leaves of level k show (children at k + 1); the finest
    // level has no children yet and takes the contraction into it. Capped at 1: a hierarchy that
    // has not contracted yet (a feature just found) keeps the paper's eta_T.
    if (mOpt.estimator == Estimator::Levoy) return 1.0;
    auto ratio = [&](int j) {
        const std::size_t i = std::size_t(j);
        return j < kLevels && mLevelRefined[i] >= kMinRefinedForContraction && mLevelParent2[i] > 0
                   ? std::min(1.0, std::sqrt(mLevelChildren2[i] / mLevelParent2[i]))
                   : -1.0;
    };
    double beta = ratio(k + 1);
    if (beta < 0) beta = ratio(k);
    return beta >= 0 ? beta : pooledContraction();
}

double AdaptiveSampler::pooledContraction() const
{
    double parent2 = 0, children2 = 0;
    std::uint32_t refined = 0;
    for (int j = 0; j < kLevels; ++j) {
        parent2 += mLevelParent2[std::size_t(j)];
        children2 += mLevelChildren2[std::size_t(j)];
        refined += mLevelRefined[std::size_t(j)];
    }
    if (mOpt.estimator == Estimator::Levoy || refined < kMinRefinedForContraction || !(parent2 > 0)) return 1.0;
    return std::min(1.0, std::sqrt(children2 / parent2));
}

std::array<double, AdaptiveSampler::kLevels> AdaptiveSampler::levelContractions() const
{
    std::array<double, kLevels> beta;
    beta[0] = 1.0;
    for (int k = 1; k < kLevels; ++k) beta[std::size_t(k)] = levelContraction(k);
    return beta;
}

double AdaptiveSampler::leafNorm2(const Leaf& c, const q2::Nodes& n) const
{
    // |u_T|^2 has degree 4 per axis: 3x3 Gauss-Legendre integrates it exactly.
    Clip clip = clipToImage(c, mW, mH);
    if (clip.empty()) return 0;
    const auto& gp = q2::gaussPoints();
    const auto& gw = q2::gaussWeights();
    double sum = 0;
    for (std::size_t q = 0; q < 3; ++q)
        for (std::size_t p = 0; p < 3; ++p) {
            glm::dvec3 u(q2::interpolate(n, clip.x0 + (clip.x1 - clip.x0) * gp[p], clip.y0 + (clip.y1 - clip.y0) * gp[q]));
            sum += gw[p] * gw[q] * glm::dot(u, u);
        }
    return double(c.s) * c.s * clip.area() * sum;
}

void AdaptiveSampler::leafErrors(Leaf& c) const
{
    const Clip clip = clipToImage(c, mW, mH);
    if (clip.empty()) {
        c.ray2 = c.data2 = 0;
        return;
    }
    const double area = double(c.s) * c.s * clip.area();
    // Simpson's rule over the 9 nodes: the mean of e^2 over the cell.
    static constexpr double w[3] = {1.0 / 6, 4.0 / 6, 1.0 / 6};
    double ray = 0, data = 0;
    for (std::size_t b = 0; b < 3; ++b)
        for (std::size_t a = 0; a < 3; ++a) {
            const PointInfo& in = mNodeInfo[c.node[3 * b + a]];
            ray += w[a] * w[b] * in.rayError * in.rayError;
            data += w[a] * w[b] * in.dataError * in.dataError;
        }
    c.data2 = area * data;
    c.ray2 = area * ray;
}

void AdaptiveSampler::addLeaf(const Leaf& c)
{
    mCells.push_back(c);
    ++mLeafCount;
    mNorm2 += c.norm2;
    mRay2 += c.ray2;
    mData2 += c.data2;
    if (c.s > 2 && c.eta2 > 0 && !clipToImage(c, mW, mH).empty()) {
        mHeap.push({c.eta2, mCells.size() - 1});
        mLevelEta2[std::size_t(levelOf(c.s))] += c.eta2;
    } else if (c.s > 2 && !clipToImage(c, mW, mH).empty()) {
        // eta_T = 0: still refinable (pixel accuracy needs it under tolerance 0), but adds nothing.
        mHeap.push({0.0, mCells.size() - 1});
    }
}

const std::vector<glm::dvec4>& AdaptiveSampler::image() const
{
    if (provisional()) {
        // The initial leaves from stand-in values, rebuilt when they change.
        if (mProvisionalBuilt != mVersion || mProvisionalImage.empty()) {
            mProvisionalImage.assign(std::size_t(mW) * std::size_t(mH), glm::dvec4(0));
            mProvisionalOwner.assign(mProvisionalImage.size(), INT_MAX);
            for (const auto& pc : mPending.children) {
                q2::Nodes n;
                for (std::size_t k = 0; k < 9; ++k) n[k / 3][k % 3] = mProvisional[pc.second.node[k]];
                reconstruct(pc.second, n, mProvisionalImage, mProvisionalOwner);
            }
            mProvisionalBuilt = mVersion;
        }
        return mProvisionalImage;
    }
    // Leaves in creation order: a child is always finer than what it replaces.
    for (; mReconstructed < mCells.size(); ++mReconstructed)
        if (mCells[mReconstructed].alive) reconstruct(mCells[mReconstructed], nodesOf(mCells[mReconstructed]), mImage, mOwner);
    return mImage;
}

void AdaptiveSampler::reconstruct(const Leaf& c, const q2::Nodes& n, std::vector<glm::dvec4>& image, std::vector<int>& owner) const
{
    const int x0 = std::max(0, c.i0), x1 = std::min(mW - 1, c.i0 + c.s);
    const int y0 = std::max(0, c.j0), y1 = std::min(mH - 1, c.j0 + c.s);
    const double inv = 1.0 / c.s;
    // Basis values per column and per row, then u = sum_b by_b (sum_a bx_a n_ba).
    std::vector<std::array<double, 3>> bx(std::size_t(x1 - x0 + 1));
    for (int x = x0; x <= x1; ++x) bx[std::size_t(x - x0)] = q2::basis((x - c.i0) * inv);
    for (int y = y0; y <= y1; ++y) {
        const auto by = q2::basis((y - c.j0) * inv);
        glm::dvec4 rowNodes[3];
        for (int a = 0; a < 3; ++a)
            rowNodes[a] = by[0] * n[0][std::size_t(a)] + by[1] * n[1][std::size_t(a)] + by[2] * n[2][std::size_t(a)];
        for (int x = x0; x <= x1; ++x) {
            std::size_t p = std::size_t(y) * std::size_t(mW) + std::size_t(x);
            if (c.s > owner[p]) continue;  // a finer leaf already owns this pixel (hanging nodes)
            const auto& b = bx[std::size_t(x - x0)];
            image[p] = b[0] * rowNodes[0] + b[1] * rowNodes[1] + b[2] * rowNodes[2];
            owner[p] = c.s;
        }
    }
}

void AdaptiveSampler::finishStats(IterationStats& st)
{
    st.iteration = mIteration;
    st.rays = mCost.rays;
    st.samples = mCost.samples;
    st.leaves = mLeafCount;
    mNorm2 = std::max(0.0, mNorm2);
    mRay2 = std::max(0.0, mRay2);
    mData2 = std::max(0.0, mData2);
    const std::array<double, kLevels> beta = levelContractions();
    double screen2 = 0;
    for (std::size_t k = 0; k < beta.size(); ++k) {
        mLevelEta2[k] = std::max(0.0, mLevelEta2[k]);
        screen2 += beta[k] * beta[k] * mLevelEta2[k];
    }
    st.contraction = pooledContraction();
    st.etaScreen = std::sqrt(screen2);
    st.etaRay = mRayScale * std::sqrt(mRay2);
    st.rayOrderRatio = mRayOrderRatio;
    st.rayScale = mRayScale;
    st.etaData = std::sqrt(mData2);
    // ||u - u_n|| <= ||u_h - u_n|| + ||u - u_h||: the triangle inequality adds the parts.
    st.eta = st.etaScreen + st.etaRay + st.etaData;
    st.norm = std::sqrt(mNorm2);
    st.etaRel = st.relative(st.eta);
    const double floorRel = st.relative(st.etaRay + st.etaData);
    const double floor2 = mOpt.noiseFloor * mOpt.noiseFloor * mNorm2;
    if (mOpt.tolerance > 0 && st.etaRel <= mOpt.tolerance) {
        st.stopReason = "tolerance";
    } else if (mOpt.tolerance > 0 && floorRel >= mOpt.tolerance && st.relative(st.etaScreen) <= mOpt.tolerance) {
        // More rays only reduce the screen part, which is within the tolerance already.
        st.stopReason = "error-floor";
        char buf[400];
        const bool ray = st.etaRay >= st.etaData;
        std::snprintf(buf, sizeof buf,
                      "the tolerance %.3g is below what the %s allows (estimated %.3g, of %.3g in all: screen %.3g, "
                      "integrator %.3g, data %.3g); %s",
                      mOpt.tolerance, ray ? "integrator" : "data", floorRel, st.etaRel,
                      st.relative(st.etaScreen), st.relative(st.etaRay), st.relative(st.etaData),
                      ray ? "a smaller step (or step-doubling tolerance) lowers it"
                          : "values nearer the source lower it (a lossless store or GPU codec, a finer "
                            "quantisation, lod full)");
        st.message = buf;
    } else if (mHeap.empty()) st.stopReason = "pixel-accuracy";
    else if (mOpt.maxRays && mCost.rays + 16 > mOpt.maxRays) st.stopReason = "max-rays";
    else if (mOpt.tolerance > 0 && mOpt.estimator != Estimator::Uniform && mHeap.top().eta2 <= floor2) st.stopReason = "noise-floor";
    st.done = mDone = !st.stopReason.empty();
    mLast = st;
    ++mIteration;
}

IterationStats AdaptiveSampler::step()
{
    while (!mDone && !advance(Clock::time_point::max())) {
    }
    return mLast;
}

void AdaptiveSampler::prepare()
{
    Pending& pd = mPending;
    pd = Pending{};
    pd.active = true;
    if (!mStarted) {
        mStarted = true;
        pd.initial = true;
        // Initial grid: cells of mS0 pixels whose node lattice covers every pixel centre.
        const int nx = std::max(1, (mW - 1 + mS0 - 1) / mS0), ny = std::max(1, (mH - 1 + mS0 - 1) / mS0);
        for (int cy = 0; cy < ny; ++cy)
            for (int cx = 0; cx < nx; ++cx) pd.children.push_back({0, Leaf{cx * mS0, cy * mS0, mS0, 0, true}});
        for (auto& pc : pd.children) requireNodes(pc.second, pd.points);
        return;
    }
    // Mark: the m leaves with the largest eta_T (all refinable leaves for uniform refinement).
    auto t0 = Clock::now();
    std::size_t limit = mOpt.estimator == Estimator::Uniform ? mHeap.size() : mOpt.m;
    if (mOpt.maxRays) limit = std::min<std::size_t>(limit, std::max<std::uint64_t>(1, (mOpt.maxRays - mCost.rays) / 16));
    const double floor2 = mOpt.noiseFloor * mOpt.noiseFloor * mNorm2;
    while (!mHeap.empty() && pd.marked.size() < limit) {
        HeapEntry top = mHeap.top();
        if (mOpt.tolerance > 0 && mOpt.estimator != Estimator::Uniform && top.eta2 <= floor2) break;
        mHeap.pop();
        pd.marked.push_back(top.cell);
    }
    pd.st.refined = pd.marked.size();
    pd.st.markSeconds = secondsSince(t0);
    // Refine: four children each; collect their new nodes to cast. The parents stay alive (and on
    // screen) until the children's values are in.
    for (std::size_t ci : pd.marked) {
        const Leaf& p = mCells[ci];
        const int h = p.s / 2;
        for (int q = 0; q < 4; ++q) {
            Leaf c{p.i0 + (q & 1) * h, p.j0 + (q >> 1) * h, h, 0, true};
            if (clipToImage(c, mW, mH).empty()) continue;  // wholly outside the image: never needed
            requireNodes(c, pd.points);
            pd.children.emplace_back(ci, c);
        }
    }
}

void AdaptiveSampler::finishIteration()
{
    Pending& pd = mPending;
    IterationStats& st = pd.st;
    st.newNodes = pd.points.size();
    for (std::size_t ci : pd.marked) {
        Leaf& p = mCells[ci];
        p.alive = false;
        const int k = levelOf(p.s);
        mLevelEta2[std::size_t(k)] -= p.eta2;  // marked leaves are refinable: addLeaf added them
        if (k > 0) {
            mLevelParent2[std::size_t(k + 1)] += p.eta2;
            ++mLevelRefined[std::size_t(k + 1)];
        }
        mNorm2 -= p.norm2;
        mRay2 -= p.ray2;
        mData2 -= p.data2;
        --mLeafCount;
    }
    if (pd.initial) {
        const auto tc = Clock::now();
        measureRayOrder(pd.points);
        st.raycastSeconds += secondsSince(tc);
    }
    auto t0 = Clock::now();
    for (auto& [pi, c] : pd.children) {
        q2::Nodes n = nodesOf(c);
        if (pd.initial) {
            c.eta2 = estimate(c, nullptr, n, nullptr);
        } else {
            q2::Nodes pn = nodesOf(mCells[pi]);
            c.eta2 = estimate(c, &mCells[pi], n, &pn);
        }
        c.norm2 = leafNorm2(c, n);
        leafErrors(c);
        if (!pd.initial && mCells[pi].s != mS0) mLevelChildren2[std::size_t(levelOf(c.s))] += c.eta2;
    }
    for (const auto& pc : pd.children) addLeaf(pc.second);
    st.estimateSeconds = secondsSince(t0);
    IterationStats done = st;
    pd = Pending{};
    std::vector<glm::dvec4>().swap(mProvisional);  // the first iteration is in: stand-ins no longer needed
    std::vector<glm::dvec4>().swap(mProvisionalImage);
    std::vector<int>().swap(mProvisionalOwner);
    mProvisionalCount = 0;
    mVersion = nextVersion();
    finishStats(done);
}

bool AdaptiveSampler::advance(Clock::time_point deadline)
{
    if (mDone) return false;
    if (!mPending.active) prepare();
    Pending& pd = mPending;
    const bool unlimited = deadline == Clock::time_point::max();
    do {
        const std::size_t remaining = pd.points.size() - pd.cast;
        if (remaining == 0) break;
        // A chunk that should end near the deadline, from the cost per ray measured so far.
        std::size_t chunk = remaining;
        if (!unlimited) {
            const double left = std::chrono::duration<double>(deadline - Clock::now()).count();
            const double perRay = mSecondsPerRay > 0 ? mSecondsPerRay : 1e-5;
            // The initial grid (about a thousand nodes at the default cell size) goes in one
            // chunk where it can: its stand-ins make the first image.
            const std::size_t least = pd.initial ? kInitialChunk : kMinChunk;
            chunk = std::clamp<std::size_t>(std::size_t(std::max(0.0, left) / perRay), std::min(least, remaining), remaining);
        }
        std::vector<glm::dvec2> points(pd.points.begin() + std::ptrdiff_t(pd.cast),
                                       pd.points.begin() + std::ptrdiff_t(pd.cast + chunk));
        std::vector<glm::dvec4> values;
        std::vector<PointInfo> info;
        auto t0 = Clock::now();
        const std::size_t exact = mEval->evaluateSome(points, values, info, mCost, deadline);
        const double seconds = secondsSince(t0);
        BC_CHECK(exact <= points.size() && (values.size() == exact || values.size() == points.size()));
        pd.st.raycastSeconds += seconds;
        if (exact > 0) {
            const double perRay = seconds / double(exact);
            mSecondsPerRay = mSecondsPerRay > 0 ? 0.5 * (mSecondsPerRay + perRay) : perRay;
        }
        mNodeValues.insert(mNodeValues.end(), values.begin(), values.begin() + std::ptrdiff_t(exact));
        if (info.size() >= exact) mNodeInfo.insert(mNodeInfo.end(), info.begin(), info.begin() + std::ptrdiff_t(exact));
        else mNodeInfo.resize(mNodeValues.size());  // an evaluator without estimates: exact values
        if (pd.initial) {
            // Stand-in values (a streaming evaluator's coarser levels) let the first image show
            // before its exact values are in.
            mProvisional.resize(pd.points.size());
            const auto at = mProvisional.begin() + std::ptrdiff_t(pd.cast);
            const bool changed = pd.cast + values.size() > mProvisionalCount || !std::equal(values.begin(), values.end(), at);
            std::copy(values.begin(), values.end(), at);
            mProvisionalCount = std::max(mProvisionalCount, pd.cast + values.size());
            if (changed && mProvisionalCount == pd.points.size()) mVersion = nextVersion();
        }
        pd.cast += exact;
        // Nothing (the evaluator is fetching data): try again in the next call. A part (the
        // evaluator's own chunk limit): go on while the slice lasts.
        if (exact == 0) return false;
    } while (Clock::now() < deadline);
    if (pd.cast < pd.points.size()) return false;
    finishIteration();
    return true;
}

std::pair<std::size_t, std::size_t> AdaptiveSampler::progress() const
{
    return {mPending.cast, mPending.points.size()};
}

bool AdaptiveSampler::provisional() const
{
    return mPending.active && mPending.initial && !mPending.points.empty() && mProvisionalCount == mPending.points.size();
}

std::vector<std::int32_t> AdaptiveSampler::owners() const
{
    // Each pixel's owning leaf: the finest alive leaf containing it.
    std::vector<std::int32_t> owner(mImage.size(), -1);
    std::vector<int> size(mImage.size(), INT_MAX);
    for (std::size_t k = 0; k < mCells.size(); ++k) {
        const Leaf& c = mCells[k];
        if (!c.alive) continue;
        for (int y = std::max(0, c.j0); y <= std::min(mH - 1, c.j0 + c.s); ++y)
            for (int x = std::max(0, c.i0); x <= std::min(mW - 1, c.i0 + c.s); ++x) {
                std::size_t p = std::size_t(y) * std::size_t(mW) + std::size_t(x);
                if (c.s <= size[p]) {
                    size[p] = c.s;
                    owner[p] = std::int32_t(k);
                }
            }
    }
    return owner;
}

std::vector<float> AdaptiveSampler::errorDensity() const
{
    return pixelErrors().density;
}

AdaptiveSampler::PixelErrors AdaptiveSampler::pixelErrors() const
{
    const std::size_t n = mImage.size();
    PixelErrors out;
    out.density.assign(n, 0.0f);
    out.screen.assign(n, 0.0f);
    out.ray.assign(n, 0.0f);
    out.data.assign(n, 0.0f);
    out.flags.assign(n, 0u);
    out.level.assign(n, -1);
    const std::vector<std::int32_t> owner = owners();
    const std::array<double, kLevels> beta = levelContractions();
    for (std::size_t p = 0; p < n; ++p) {
        if (owner[p] < 0) continue;
        const Leaf& c = mCells[std::size_t(owner[p])];
        const Clip clip = clipToImage(c, mW, mH);
        const double area = clip.empty() ? 0.0 : double(c.s) * c.s * clip.area();
        out.density[p] = c.s > 2 ? float(c.eta2 / (double(c.s) * c.s)) : 0.0f;
        if (area > 0) {
            const double b = beta[std::size_t(levelOf(c.s))];
            out.screen[p] = c.s > 2 ? float(b * std::sqrt(c.eta2 / (double(c.s) * c.s))) : 0.0f;
            out.ray[p] = float(mRayScale * std::sqrt(c.ray2 / area));
            out.data[p] = float(std::sqrt(c.data2 / area));
        }
        std::uint32_t flags = 0;
        int level = -1;
        for (std::uint32_t k : c.node) {
            const std::uint32_t f = mNodeInfo[k].flags;
            flags |= f;
            // Bits 16..19: 15 - the finest level the ray read, 20..23 the coarsest (both 0: no sample).
            const std::uint32_t code = (f >> 16) & 15u;
            if (code != 0 || ((f >> 20) & 15u) != 0) level = std::max(level, int(15 - code));
        }
        out.flags[p] = flags;
        out.level[p] = level;
    }
    return out;
}

std::vector<std::size_t> AdaptiveSampler::largest(const std::vector<double>& eta2, std::size_t m)
{
    std::priority_queue<HeapEntry> heap;
    for (std::size_t i = 0; i < eta2.size(); ++i) heap.push({eta2[i], i});
    std::vector<std::size_t> out;
    while (!heap.empty() && out.size() < m) {
        out.push_back(heap.top().cell);
        heap.pop();
    }
    return out;
}

}  // namespace brickcast
