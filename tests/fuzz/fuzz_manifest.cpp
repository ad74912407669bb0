// SPDX-License-Identifier: MIT
// libFuzzer: manifest.json parsing (JSON syntax, then every field's type and range).
#include "store/store_layout.h"
#include "core/error.h"
#include "core/json_reader.h"

#include <cstddef>
#include <cstdint>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size)
{
    try {
        auto doc = brickcast::parseJson(std::string(reinterpret_cast<const char*>(data), size), "manifest.json");
        brickcast::store::parseManifest(doc, "manifest.json");
    } catch (const brickcast::Error&) {
    }
    return 0;
}
