// SPDX-License-Identifier: MIT
// Decodes bricks of a GPU codec (store/gpu_codec.h) from the compressed tier into slots of the
// decoded tier on the GPU: zfp through ZfpGpuDecoder (equal to libzfp bit for bit), q8/q16
// through shaders/quant_decode_bricks.comp. Times each batch with a GL timer query.
#pragma once

#include "store/gpu_codec.h"
#include "gl/objects.h"
#include "gl/shader.h"
#include "render/zfp_gpu.h"

#include <array>
#include <cstdint>
#include <memory>
#include <vector>

namespace brickcast {

class BrickDecoder {
public:
    /// Needs a current GL context. @throw ValueError for the raw codec (nothing to decode).
    BrickDecoder(const GpuCodec& codec, int edge);
    ~BrickDecoder();

    struct Job {
        std::uint32_t wordOffset = 0;      ///< the payload's first word in the tier's buffer
        std::array<int, 3> origin{};       ///< the slot's first texel in the atlas
        float qMin = 0, qStep = 0;         ///< q8/q16 only
    };
    struct Seconds {
        double wall = 0;  ///< from the dispatch to its completion (glFinish): what a render waits
        double gpu = 0;   ///< the GL timer query's (llvmpipe reports about 0)
    };
    /// Decodes @p jobs from @p words into the R32F @p atlas and waits for it.
    Seconds decode(GLuint words, GLuint atlas, const std::vector<Job>& jobs);
    /// Dispatches the decoding program once over no bricks, bound to @p words and @p atlas as
    /// decode() binds it, so a driver that compiles at the first dispatch does it now.
    void compile(GLuint words, GLuint atlas);

private:
    /// Uses the q8/q16 program with the words, jobs and atlas bound, for @p jobs bricks.
    void bindQuant(GLuint words, GLuint atlas, std::size_t jobs);

    GpuCodec mCodec;
    int mEdge = 0;
    std::unique_ptr<ZfpGpuDecoder> mZfp;
    gl::Program mQuant;
    gl::Buffer mJobs;
    GLuint mQuery = 0;
};

}  // namespace brickcast
