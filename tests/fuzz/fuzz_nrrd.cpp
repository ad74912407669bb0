// SPDX-License-Identifier: MIT
// libFuzzer: the nrrd reader on arbitrary file contents: a clear error or a volume, never a crash.
#include "fuzz_file_source.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size)
{
    const std::uint8_t last = size ? data[size - 1] : 0;
    return fuzzFileSource(data, size, ".nrrd", [last](const std::string& p) {
        return openPicking(p, last, [](const std::string& f, const brickcast::VolumeChoice& c) {
            return brickcast::openNrrdSource(f, c);
        });
    });
}
