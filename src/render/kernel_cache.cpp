// SPDX-License-Identifier: MIT
#include "render/kernel_cache.h"

namespace brickcast {

const gl::Program& KernelCache::program(const ShaderVariant& variant)
{
    const std::string key = variant.key();
    auto it = mPrograms.find(key);
    if (it == mPrograms.end())
        it = mPrograms
                 .emplace(key, gl::Program::compute(ShaderVariant::kernelFile(), variant.defines()))
                 .first;
    return it->second;
}

}  // namespace brickcast
