// SPDX-License-Identifier: MIT
// libFuzzer: the brick index decoder must reject any byte string with a FormatError, never crash.
#include "store/store_layout.h"
#include "core/error.h"

#include <cstddef>
#include <cstdint>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size)
{
    try {
        brickcast::store::decodeIndex(std::vector<std::uint8_t>(data, data + size), "fuzz.index");
    } catch (const brickcast::Error&) {
    }
    return 0;
}
