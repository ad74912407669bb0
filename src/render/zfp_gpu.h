// SPDX-License-Identifier: MIT
// Decodes zfp fixed-rate bricks on the GPU (shaders/zfp_decode_bricks.comp): the payloads stay
// compressed in a buffer and are expanded straight into an r32f 3D image, equal bit for bit to
// libzfp's zfp_decompress of the same streams.
#pragma once

#include "gl/objects.h"
#include "gl/shader.h"

#include <array>
#include <cstdint>
#include <vector>

namespace brickcast {

class ZfpGpuDecoder {
public:
    /// Compiles the decoder. Needs a current OpenGL 4.5 context.
    /// @throw GlError (compile errors name file and line).
    ZfpGpuDecoder();

    /// One brick to decode: {word offset of its payload in the words buffer, destination texel
    /// origin x, y, z in the image}.
    using Job = std::array<std::uint32_t, 4>;

    /// Decodes every job's brick, an @p edge^3 float field compressed with
    /// zfp_stream_set_rate(stream, rate, zfp_type_float, 3, zfp_false), from @p wordsBuffer into
    /// @p image (a GL_R32F 3D texture; only the edge^3 texels at each destination are written),
    /// then issues the barriers for texture fetches, image access and texture reads back.
    /// @throw ValueError for a rate outside [1, 64], an edge below 1, more jobs than one dispatch
    /// holds or a brick whose bit offsets exceed 32 bits; GlError on a GL error.
    void decode(GLuint wordsBuffer, GLuint image, const std::vector<Job>& jobs, unsigned rate,
                int edge);
    /// Dispatches the decoder once over no bricks, bound as decode() binds it to @p wordsBuffer
    /// and @p image, so a driver that compiles at the first dispatch (llvmpipe) does it now.
    void compile(GLuint wordsBuffer, GLuint image);

private:
    /// Uses the program with the words, jobs and image bound and the uniforms of one call.
    void bind(GLuint wordsBuffer, GLuint image, std::uint32_t maxBits, int edge, std::size_t jobs);

    gl::Program mProgram;
    gl::Buffer mJobs;  ///< grown to the largest job list seen
};

}  // namespace brickcast
