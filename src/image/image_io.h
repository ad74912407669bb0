// SPDX-License-Identifier: MIT
// Image files. EXR: every channel as 32-bit float (R, G, B, A and extras), attributes as string
// metadata. PNG: 8-bit RGB, the sRGB encoding of the linear colour clamped to [0, 1] (the colour
// already includes the background, so no alpha is written). Both are written atomically.
#pragma once

#include "image/image.h"

#include <cstdint>
#include <string>
#include <vector>

namespace brickcast {

/// @throw IoError naming the file if it cannot be written.
void writeExr(const Image& image, const std::string& path);
/// Reads every channel of a float or half EXR as float. @throw IoError / FormatError naming the
/// file.
Image readExr(const std::string& path);

/// The sRGB transfer function (IEC 61966-2-1) of a linear value clamped to [0, 1], as 0..255.
std::uint8_t srgbEncode(float linear);

/// @throw IoError naming the file if it cannot be written.
void writePng(const Image& image, const std::string& path);

struct Rgb8Image {
    int width = 0, height = 0;
    std::vector<std::uint8_t> rgb;  ///< 3 bytes per pixel, rows from the top
};
/// @throw IoError / FormatError naming the file.
Rgb8Image readPng(const std::string& path);

}  // namespace brickcast
