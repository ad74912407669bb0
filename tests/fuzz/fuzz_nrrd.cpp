// SPDX-License-Identifier: MIT
// libFuzzer: the nrrd reader on arbitrary file contents: a clear error or a volume, never a crash.
#include "fuzz_file_source.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size)
{
    // As a file is opened with no choice (a file of several components or time points is refused
    // without one), then with the component and time point the input's last byte picks (0 to 15
    // each).
    const std::uint8_t last = size ? data[size - 1] : 0;
    return fuzzFileSource(data, size, ".nrrd", [last](const std::string& p) {
        try {
            return brickcast::openNrrdSource(p);
        } catch (const brickcast::Error&) {
        }
        return brickcast::openNrrdSource(
            p, brickcast::VolumeChoice{{}, last & 15u, (last >> 4) & 15u});
    });
}
