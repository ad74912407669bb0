// SPDX-License-Identifier: MIT
// A float image with named channels (R, G, B, A first, then extras such as "samples"), stored
// row by row from the top, and string attributes that travel as EXR header metadata.
#pragma once

#include <map>
#include <string>
#include <vector>

namespace brickcast {

class Image {
public:
    Image() = default;
    /// @throw ValueError for a size below 1x1.
    Image(int width, int height);

    int width() const { return mWidth; }
    int height() const { return mHeight; }
    std::size_t pixelCount() const { return std::size_t(mWidth) * std::size_t(mHeight); }

    /// The channel called @p name, created (zero-filled) if absent.
    std::vector<float>& channel(const std::string& name);
    /// @throw ValueError if absent.
    const std::vector<float>& channel(const std::string& name) const;
    bool hasChannel(const std::string& name) const;
    /// Channel names in the order they were created.
    const std::vector<std::string>& channelNames() const { return mOrder; }

    std::map<std::string, std::string>& attributes() { return mAttributes; }
    const std::map<std::string, std::string>& attributes() const { return mAttributes; }

private:
    int mWidth = 0, mHeight = 0;
    std::map<std::string, std::vector<float>> mChannels;
    std::vector<std::string> mOrder;
    std::map<std::string, std::string> mAttributes;
};

/// The paper's error of @p image against @p reference: eta_rel = ||u - u_ref|| / ||u_ref|| over the
/// R, G, B of all pixels (1 when the reference is black and the image is not), with the largest
/// absolute difference and the PSNR (peak 1).
struct ImageError {
    double etaRel = 0, maxAbs = 0, psnrDb = 0;
};
/// @throw FormatError when the sizes differ or either image lacks R, G or B.
ImageError imageError(const Image& image, const Image& reference);

/// How an image's own error estimate (its error_total channel, per pixel: docs/error.md) compares
/// with its true error against @p reference (the RGB norm of the difference per pixel).
struct EstimateCheck {
    double etaEstimated = 0;  ///< ||error_total|| / ||u_ref||
    double etaTrue = 0;       ///< ||u - u_ref|| / ||u_ref||
    double effectivity = 0;   ///< etaEstimated / etaTrue (0 when the image is exact)
    std::size_t exceeded = 0; ///< pixels whose true error is above their estimate
    double exceededTrue = 0;  ///< ||u - u_ref|| over those pixels / ||u_ref||: how much error hides there
};
/// @throw FormatError when the sizes differ, RGB is missing, or @p image has no error_total channel.
EstimateCheck checkEstimate(const Image& image, const Image& reference);

/// Largest |a - b| over the channels both images have in common, or +inf if sizes differ.
double maxAbsDifference(const Image& a, const Image& b, const std::vector<std::string>& channels);

}  // namespace brickcast
