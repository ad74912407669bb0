// SPDX-License-Identifier: MIT
// libFuzzer: the tiff reader on arbitrary file contents: a clear error or a volume, never a crash.
#include "fuzz_file_source.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size)
{
    // As a file is opened with no choice of planes, then (a file of several series, channels or
    // frames is refused without one) with the series, channel and frame the input's last byte
    // picks (0 to 3 each), then with the first of each.
    const std::uint8_t last = size ? data[size - 1] : 0;
    return fuzzFileSource(data, size, ".tif", [last](const std::string& p) {
        try {
            return brickcast::openTiffSource(p);
        } catch (const brickcast::Error&) {
        }
        try {
            return brickcast::openTiffSource(
                p, brickcast::VolumeChoice{last & 3u, (last >> 2) & 3u, (last >> 4) & 3u});
        } catch (const brickcast::Error&) {
        }
        return brickcast::openTiffSource(p, brickcast::VolumeChoice{0, 0, 0});
    });
}
