// SPDX-License-Identifier: MIT
#include "app/backend.h"

namespace brickcast::app {

Backend chooseBackend(const VolumeSource& volume, bool cpu, bool storesInCore)
{
    if (cpu) return Backend::CpuReference;
    if (volume.kind == VolumeSource::Kind::Store && !storesInCore) return Backend::GlslOutOfCore;
    return Backend::Glsl;
}

const char* backendName(Backend b)
{
    switch (b) {
        case Backend::CpuReference:
            return "cpu-reference";
        case Backend::Glsl:
            return "glsl";
        case Backend::GlslOutOfCore:
            return "glsl-out-of-core";
    }
    return "";
}

}  // namespace brickcast::app
