// SPDX-License-Identifier: MIT
#include "sources/raw_reader.h"

#include "sources/slice_source.h"
#include "core/error.h"


namespace brickcast {

RawType parseRawType(const std::string& name)
{
    if (name == "u8") return RawType::U8;
    if (name == "u16") return RawType::U16;
    if (name == "i16") return RawType::I16;
    if (name == "f32") return RawType::F32;
    throw ValueError("unknown raw type '" + name + "' (expected u8, u16, i16 or f32)");
}

Volume readRaw(const RawSpec& spec)
{
    // One reader for raw files: the streaming source that conversion uses, read whole.
    auto source = openRawSource(spec);
    return readWholeSource(*source);
}

}  // namespace brickcast
