// SPDX-License-Identifier: MIT
#include "image/image.h"

#include "core/error.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace brickcast {

Image::Image(int width, int height) : mWidth(width), mHeight(height)
{
    if (width < 1 || height < 1)
        throw ValueError("image size must be at least 1x1, got " + std::to_string(width) + "x" +
                         std::to_string(height));
}

std::vector<float>& Image::channel(const std::string& name)
{
    auto it = mChannels.find(name);
    if (it != mChannels.end()) return it->second;
    mOrder.push_back(name);
    return mChannels[name] = std::vector<float>(pixelCount(), 0.0f);
}

const std::vector<float>& Image::channel(const std::string& name) const
{
    auto it = mChannels.find(name);
    if (it == mChannels.end()) throw ValueError("image has no channel '" + name + "'");
    return it->second;
}

bool Image::hasChannel(const std::string& name) const
{
    return mChannels.count(name) != 0;
}

ImageError imageError(const Image& a, const Image& b)
{
    if (a.width() != b.width() || a.height() != b.height())
        throw FormatError("image is " + std::to_string(a.width()) + "x" + std::to_string(a.height()) + ", the reference is " +
                          std::to_string(b.width()) + "x" + std::to_string(b.height()));
    double err2 = 0, ref2 = 0, maxAbs = 0;
    for (const char* c : {"R", "G", "B"}) {
        if (!a.hasChannel(c) || !b.hasChannel(c)) throw FormatError(std::string("both images need channel ") + c);
        const auto& x = a.channel(c);
        const auto& y = b.channel(c);
        for (std::size_t i = 0; i < x.size(); ++i) {
            double d = double(x[i]) - double(y[i]);
            err2 += d * d;
            ref2 += double(y[i]) * double(y[i]);
            maxAbs = std::max(maxAbs, std::fabs(d));
        }
    }
    ImageError e;
    e.etaRel = ref2 > 0 ? std::sqrt(err2 / ref2) : (err2 > 0 ? 1.0 : 0.0);
    e.maxAbs = maxAbs;
    const double mse = err2 / (3.0 * double(a.pixelCount()));
    e.psnrDb = mse > 0 ? 10 * std::log10(1.0 / mse) : 999.0;
    return e;
}

EstimateCheck checkEstimate(const Image& a, const Image& b)
{
    const ImageError e = imageError(a, b);  // checks sizes and RGB
    if (!a.hasChannel("error_total"))
        throw FormatError("the image has no error_total channel (adaptive renders write it: render --sampler)");
    const auto& est = a.channel("error_total");
    double ref2 = 0, est2 = 0, hidden2 = 0;
    EstimateCheck c;
    for (std::size_t i = 0; i < a.pixelCount(); ++i) {
        double d2 = 0;
        for (const char* ch : {"R", "G", "B"}) {
            const double d = double(a.channel(ch)[i]) - double(b.channel(ch)[i]);
            d2 += d * d;
            ref2 += double(b.channel(ch)[i]) * double(b.channel(ch)[i]);
        }
        est2 += double(est[i]) * double(est[i]);
        if (std::sqrt(d2) > double(est[i])) {
            ++c.exceeded;
            hidden2 += d2;
        }
    }
    const double norm = std::sqrt(ref2);
    c.etaTrue = e.etaRel;
    c.etaEstimated = norm > 0 ? std::sqrt(est2) / norm : 0.0;
    c.exceededTrue = norm > 0 ? std::sqrt(hidden2) / norm : 0.0;
    c.effectivity = c.etaTrue > 0 ? c.etaEstimated / c.etaTrue : 0.0;
    return c;
}

double maxAbsDifference(const Image& a, const Image& b, const std::vector<std::string>& channels)
{
    if (a.width() != b.width() || a.height() != b.height())
        return std::numeric_limits<double>::infinity();
    double m = 0;
    for (const auto& c : channels) {
        const auto& x = a.channel(c);
        const auto& y = b.channel(c);
        for (std::size_t i = 0; i < x.size(); ++i)
            m = std::fmax(m, std::fabs(double(x[i]) - double(y[i])));
    }
    return m;
}

}  // namespace brickcast
