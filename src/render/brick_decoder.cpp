// SPDX-License-Identifier: MIT
#include "render/brick_decoder.h"

#include "core/error.h"

#include <chrono>
#include <cstring>

namespace brickcast {

BrickDecoder::BrickDecoder(const GpuCodec& codec, int edge) : mCodec(codec), mEdge(edge)
{
    if (codec.raw()) throw ValueError("the raw GPU codec has nothing to decode");
    if (codec.kind == GpuCodec::Kind::Zfp)
        mZfp = std::make_unique<ZfpGpuDecoder>();
    else
        mQuant = gl::Program::compute("quant_decode_bricks.comp", {});
    glCreateQueries(GL_TIME_ELAPSED, 1, &mQuery);
}

BrickDecoder::~BrickDecoder()
{
    if (mQuery) glDeleteQueries(1, &mQuery);
}

void BrickDecoder::bindQuant(GLuint words, GLuint atlas, std::size_t jobs)
{
    mQuant.use();
    glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 0, words);
    mJobs.bindBase(GL_SHADER_STORAGE_BUFFER, 1);
    glBindImageTexture(0, atlas, 0, GL_TRUE, 0, GL_WRITE_ONLY, GL_R32F);
    glUniform1i(1, mEdge);
    glUniform1ui(2, std::uint32_t(jobs));
    glUniform1ui(3, mCodec.kind == GpuCodec::Kind::Q8 ? 8u : 16u);
}

void BrickDecoder::compile(GLuint words, GLuint atlas)
{
    if (mZfp) {
        mZfp->compile(words, atlas);
        return;
    }
    if (mJobs.size() == 0) mJobs = gl::Buffer::create(8 * 4);
    bindQuant(words, atlas, 0);  // no bricks: every invocation returns at once
    glDispatchCompute(1, 1, 1);
    glFinish();
    gl::checkErrors("compiling the brick decoder");
}

BrickDecoder::Seconds BrickDecoder::decode(GLuint words, GLuint atlas, const std::vector<Job>& jobs)
{
    if (jobs.empty()) return {};
    const auto t0 = std::chrono::steady_clock::now();
    glBeginQuery(GL_TIME_ELAPSED, mQuery);
    if (mZfp) {
        std::vector<ZfpGpuDecoder::Job> z(jobs.size());
        for (std::size_t i = 0; i < jobs.size(); ++i)
            z[i] = {jobs[i].wordOffset, std::uint32_t(jobs[i].origin[0]), std::uint32_t(jobs[i].origin[1]),
                    std::uint32_t(jobs[i].origin[2])};
        mZfp->decode(words, atlas, z, unsigned(mCodec.rate), mEdge);
    } else {
        std::vector<std::uint32_t> packed(jobs.size() * 8, 0);
        for (std::size_t i = 0; i < jobs.size(); ++i) {
            std::uint32_t* p = &packed[i * 8];
            p[0] = jobs[i].wordOffset;
            for (int a = 0; a < 3; ++a) p[1 + a] = std::uint32_t(jobs[i].origin[std::size_t(a)]);
            std::memcpy(&p[4], &jobs[i].qMin, 4);
            std::memcpy(&p[5], &jobs[i].qStep, 4);
        }
        const std::size_t bytes = packed.size() * 4;
        if (mJobs.size() < bytes) mJobs = gl::Buffer::create(bytes);
        mJobs.upload(0, bytes, packed.data());
        bindQuant(words, atlas, jobs.size());
        const std::uint32_t values = std::uint32_t(mEdge) * std::uint32_t(mEdge) * std::uint32_t(mEdge);
        glDispatchCompute((values + 63) / 64, GLuint(jobs.size()), 1);
        glMemoryBarrier(GL_TEXTURE_FETCH_BARRIER_BIT | GL_SHADER_IMAGE_ACCESS_BARRIER_BIT | GL_TEXTURE_UPDATE_BARRIER_BIT);
    }
    glEndQuery(GL_TIME_ELAPSED);
    glFinish();
    Seconds s;
    s.wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    GLuint64 ns = 0;
    glGetQueryObjectui64v(mQuery, GL_QUERY_RESULT, &ns);
    s.gpu = double(ns) * 1e-9;
    gl::checkErrors("decoding GPU codec bricks");
    return s;
}

}  // namespace brickcast
