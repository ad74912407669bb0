// SPDX-License-Identifier: MIT
#include "render/zfp_gpu.h"

#include "core/error.h"

#include <string>

namespace brickcast {

namespace {

// shaders/zfp_decode_bricks.comp
constexpr GLuint kWordsBinding = 0, kJobsBinding = 1, kImageUnit = 0;
constexpr GLint kMaxBitsLocation = 0, kEdgeLocation = 1, kJobCountLocation = 2;
constexpr std::uint64_t kLocalSize = 64;

}  // namespace

ZfpGpuDecoder::ZfpGpuDecoder() : mProgram(gl::Program::compute("zfp_decode_bricks.comp", {})) {}

void ZfpGpuDecoder::bind(GLuint wordsBuffer, GLuint image, std::uint32_t maxBits, int edge, std::size_t jobs)
{
    mProgram.use();
    glBindBufferBase(GL_SHADER_STORAGE_BUFFER, kWordsBinding, wordsBuffer);
    mJobs.bindBase(GL_SHADER_STORAGE_BUFFER, kJobsBinding);
    glBindImageTexture(kImageUnit, image, 0, GL_TRUE, 0, GL_WRITE_ONLY, GL_R32F);
    glUniform1ui(kMaxBitsLocation, maxBits);
    glUniform1i(kEdgeLocation, edge);
    glUniform1ui(kJobCountLocation, GLuint(jobs));
}

void ZfpGpuDecoder::compile(GLuint wordsBuffer, GLuint image)
{
    if (mJobs.size() == 0) mJobs = gl::Buffer::create(sizeof(Job));
    bind(wordsBuffer, image, 64, 4, 0);  // no bricks: every invocation returns at once
    glDispatchCompute(1, 1, 1);
    glFinish();
    gl::checkErrors("compiling the zfp brick decoder");
}

void ZfpGpuDecoder::decode(GLuint wordsBuffer, GLuint image, const std::vector<Job>& jobs,
                           unsigned rate, int edge)
{
    if (rate < 1 || rate > 64)
        throw ValueError("zfp rate " + std::to_string(rate) + ": expected 1 to 64 bits a value");
    if (edge < 1) throw ValueError("zfp brick edge " + std::to_string(edge) + ": expected >= 1");
    if (jobs.empty()) return;
    GLint maxGroupsY = 0;
    glGetIntegeri_v(GL_MAX_COMPUTE_WORK_GROUP_COUNT, 1, &maxGroupsY);
    if (jobs.size() > std::size_t(maxGroupsY))
        throw ValueError("zfp decode: " + std::to_string(jobs.size()) +
                         " bricks in one call; at most " + std::to_string(maxGroupsY));
    const std::uint64_t blocksPerAxis = std::uint64_t(edge + 3) / 4;
    const std::uint64_t blocks = blocksPerAxis * blocksPerAxis * blocksPerAxis;
    const std::uint32_t maxBits = 64 * rate;
    // Block b starts at bit b * maxBits of its payload, computed in 32 bits by the shader.
    if (blocks * maxBits > 0xFFFFFFFFull)
        throw ValueError("zfp brick edge " + std::to_string(edge) + " at rate " +
                         std::to_string(rate) + ": its bit offsets exceed 32 bits");

    const std::size_t bytes = jobs.size() * sizeof(Job);
    if (mJobs.size() < bytes) mJobs = gl::Buffer::create(bytes);
    mJobs.upload(0, bytes, jobs.data());

    bind(wordsBuffer, image, maxBits, edge, jobs.size());
    glDispatchCompute(GLuint((blocks + kLocalSize - 1) / kLocalSize), GLuint(jobs.size()), 1);
    glMemoryBarrier(GL_TEXTURE_FETCH_BARRIER_BIT | GL_SHADER_IMAGE_ACCESS_BARRIER_BIT |
                    GL_TEXTURE_UPDATE_BARRIER_BIT);
    gl::checkErrors("zfp brick decode");
}

}  // namespace brickcast
