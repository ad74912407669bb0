// SPDX-License-Identifier: MIT
#include "image/image.h"

#include "core/error.h"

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
