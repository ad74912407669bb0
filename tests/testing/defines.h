// SPDX-License-Identifier: MIT
#pragma once
// Whether a shader variant's define list names a macro (the effect and variant tests).
#include <algorithm>
#include <string>
#include <vector>

#include "gl/shader.h"

namespace brickcast::testing {

inline bool hasDefine(const std::vector<gl::Define>& d, const std::string& name)
{
    return std::any_of(d.begin(), d.end(), [&](const gl::Define& x) { return x.first == name; });
}

}  // namespace brickcast::testing
