// SPDX-License-Identifier: MIT
// Which renderer casts a job's rays, chosen in one place for full images, the progressive session
// and the harness, and the name reports give it.
#pragma once

#include "scene/scene.h"

namespace brickcast::app {

enum class Backend {
    CpuReference,   ///< the double-precision CPU ray caster, on the volume in core
    Glsl,           ///< the GLSL kernel on the volume in one 3D texture
    GlslOutOfCore,  ///< the GLSL kernel on a brick store through the GPU brick pool
};

/// The CPU reference when @p cpu; a brick store out of core unless @p storesInCore (its level 0 is
/// then read in core); any other volume in core.
Backend chooseBackend(const VolumeSource& volume, bool cpu, bool storesInCore = false);

/// "cpu-reference", "glsl" or "glsl-out-of-core": the renderer in summaries and EXR attributes.
const char* backendName(Backend b);

}  // namespace brickcast::app
