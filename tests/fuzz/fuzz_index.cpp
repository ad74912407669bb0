// SPDX-License-Identifier: MIT
// libFuzzer: the brick index and GPU payload index decoders must reject any byte string with a
// FormatError, never crash.
#include "store/gpu_codec.h"
#include "store/store_layout.h"
#include "core/error.h"

#include <cstddef>
#include <cstdint>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size)
{
    const std::vector<std::uint8_t> bytes(data, data + size);
    try {
        brickcast::store::decodeIndex(bytes, "fuzz.index");
    } catch (const brickcast::Error&) {
    }
    try {
        brickcast::gpucodec::decodeIndex(bytes, brickcast::GpuCodec::parse("zfp:8"), "fuzz.index");
    } catch (const brickcast::Error&) {
    }
    return 0;
}
