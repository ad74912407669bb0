// SPDX-License-Identifier: MIT
// libFuzzer: the nrrd reader on arbitrary file contents: a clear error or a volume, never a crash.
#include "fuzz_file_source.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size)
{
    return fuzzFileSource(data, size, ".nrrd", [](const std::string& p) { return brickcast::openNrrdSource(p); });
}
