// SPDX-License-Identifier: MIT
#include "image/image_io.h"

#include "core/atomic_file.h"
#include "core/error.h"

#include <png.h>

#include <cmath>

namespace brickcast {

std::uint8_t srgbEncode(float linear)
{
    double c = std::isnan(linear) ? 0.0 : std::fmin(1.0, std::fmax(0.0, double(linear)));
    double s = c <= 0.0031308 ? 12.92 * c : 1.055 * std::pow(c, 1.0 / 2.4) - 0.055;
    return std::uint8_t(std::lround(s * 255.0));
}

void writePng(const Image& image, const std::string& path)
{
    const auto& r = image.channel("R");
    const auto& g = image.channel("G");
    const auto& b = image.channel("B");
    std::vector<std::uint8_t> rgb(image.pixelCount() * 3);
    for (std::size_t i = 0; i < image.pixelCount(); ++i) {
        rgb[3 * i] = srgbEncode(r[i]);
        rgb[3 * i + 1] = srgbEncode(g[i]);
        rgb[3 * i + 2] = srgbEncode(b[i]);
    }
    writeAtomically(path, [&](const std::string& tmp) {
        png_image img{};
        img.version = PNG_IMAGE_VERSION;
        img.width = png_uint_32(image.width());
        img.height = png_uint_32(image.height());
        img.format = PNG_FORMAT_RGB;
        if (!png_image_write_to_file(&img, tmp.c_str(), 0, rgb.data(), 0, nullptr))
            throw IoError(path + ": cannot write PNG (" + img.message + ")");
    });
}

Rgb8Image readPng(const std::string& path)
{
    png_image img{};
    img.version = PNG_IMAGE_VERSION;
    if (!png_image_begin_read_from_file(&img, path.c_str()))
        throw IoError(path + ": cannot read PNG (" + img.message + ")");
    img.format = PNG_FORMAT_RGB;
    Rgb8Image out;
    out.width = int(img.width);
    out.height = int(img.height);
    out.rgb.resize(PNG_IMAGE_SIZE(img));
    if (!png_image_finish_read(&img, nullptr, out.rgb.data(), 0, nullptr))
        throw FormatError(path + ": cannot decode PNG (" + img.message + ")");
    return out;
}

}  // namespace brickcast
