// SPDX-License-Identifier: MIT
// The level-of-detail display: which pyramid level the rays of a brick store read, as colours.
#pragma once

#include "scene/scene.h"

#include <glm/glm.hpp>

#include <vector>

namespace brickcast {
class BrickedRaycaster;
}

namespace brickcast::tools {

/// Level-of-detail map of @p scene's image: one preview ray per 8 x 8 pixel block (the pyramid
/// level each reads now, whether a coarser level stood in, whether data was missing), as RGB in
/// rows top down. Level 0 is blue, the coarsest of @p levels yellow, a stand-in hatched, missing
/// data magenta, no sample black. In core (@p raycaster null) every ray reads level 0.
/// @p verbose prints the map's shares of its rays (scripts and tests read them).
std::vector<glm::vec3> lodMap(BrickedRaycaster* raycaster, const Scene& scene, int levels,
                              bool verbose);

}  // namespace brickcast::tools
