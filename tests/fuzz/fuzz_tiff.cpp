// SPDX-License-Identifier: MIT
// libFuzzer: the tiff reader on arbitrary file contents: a clear error or a volume, never a crash.
#include "fuzz_file_source.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size)
{
    // As a file is opened with no choice of planes, then (a file of several series, channels or
    // frames is refused without one) with the second of each, then with the first.
    return fuzzFileSource(data, size, ".tif", [](const std::string& p) {
        try {
            return brickcast::openTiffSource(p);
        } catch (const brickcast::Error&) {
        }
        brickcast::TiffPlanes second{1, 1, 1};
        try {
            return brickcast::openTiffSource(p, second);
        } catch (const brickcast::Error&) {
        }
        return brickcast::openTiffSource(p, brickcast::TiffPlanes{0, 0, 0});
    });
}
