// SPDX-License-Identifier: MIT
// The image on the window: the displays encoded to sRGB, uploaded and blitted.
#include "gl/gl.h"

#include "tools/view/display.h"

#include "tools/view/lod_map.h"
#include "app/render_job.h"
#include "image/image_io.h"

#include <algorithm>
#include <cmath>

namespace brickcast::tools {

Display::Display(int width, int height) : mSrgb(16385)
{
    for (std::size_t i = 0; i < mSrgb.size(); ++i)
        mSrgb[i] = srgbEncode(float(double(i) / 16384.0));
    make(width, height);
}

Display::~Display()
{
    release();
}

void Display::make(int w, int h)
{
    release();
    glCreateTextures(GL_TEXTURE_2D, 1, &mTex);
    glTextureStorage2D(mTex, 1, GL_RGBA8, w, h);
    glCreateFramebuffers(1, &mFbo);
    glNamedFramebufferTexture(mFbo, GL_COLOR_ATTACHMENT0, mTex, 0);
}

void Display::release()
{
    if (mFbo) glDeleteFramebuffers(1, &mFbo);
    if (mTex) glDeleteTextures(1, &mTex);
    mTex = mFbo = 0;
}

void Display::resize(int width, int height)
{
    make(width, height);
    mShownVersion = ~std::uint64_t(0);
    mShownDisplay = -1;
}

void Display::update(ViewState& v)
{
    const int w = v.scene.width, h = v.scene.height;
    const std::uint64_t version = v.render->sampler().version();
    const bool lodDue =
        v.display == kDisplayLod && (mShownDisplay != kDisplayLod ||
                                     (version != mShownVersion && secondsSince(mLodTime) > 0.5));
    if (v.display == kDisplayLod ? !lodDue : version == mShownVersion && v.display == mShownDisplay)
        return;
    mRgba.resize(std::size_t(w) * h * 4);
    if (v.display == kDisplayImage)
        fillImage(v);
    else if (v.display == kDisplayLod)
        fillLod(v);
    else
        fillErrorOrQuadtree(v);
    glTextureSubImage2D(mTex, 0, 0, 0, w, h, GL_RGBA, GL_UNSIGNED_BYTE, mRgba.data());
    mShownVersion = version;
    mShownDisplay = v.display;
}

void Display::blit(int width, int height, int framebufferWidth, int framebufferHeight) const
{
    glBlitNamedFramebuffer(mFbo, 0, 0, 0, width, height, 0, 0, framebufferWidth, framebufferHeight,
                           GL_COLOR_BUFFER_BIT, GL_LINEAR);
}

void Display::fillImage(const ViewState& v)
{
    const int w = v.scene.width, h = v.scene.height;
    const auto& img = v.render->sampler().image();
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const glm::dvec4& c = img[std::size_t(y) * w + x];
            put(w, h, x, y, c.r, c.g, c.b);
        }
}

void Display::fillLod(ViewState& v)
{
    const int w = v.scene.width, h = v.scene.height;
    const std::vector<glm::vec3> map = lodMap(v.render->outOfCore(), v.scene, v.levels, v.verbose);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const glm::vec3& c = map[std::size_t(y) * w + x];
            put(w, h, x, y, c.r, c.g, c.b);
        }
    mLodTime = Clock::now();
}

void Display::fillErrorOrQuadtree(const ViewState& v)
{
    const int w = v.scene.width, h = v.scene.height;
    const bool error = v.display == kDisplayError;
    Image img =
        error ? app::samplerImage(v.render->sampler()) : app::quadtreeOverlay(v.render->sampler());
    const auto& ed = img.channel("error_density");
    const float top = ed.empty() ? 1.0f : *std::max_element(ed.begin(), ed.end());
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const std::size_t q = std::size_t(y) * w + x;
            if (error) {
                const double t =
                    top > 0 && ed[q] > 0
                        ? std::clamp(1.0 + std::log10(double(ed[q]) / double(top)) / 6.0, 0.0, 1.0)
                        : 0.0;
                put(w, h, x, y, t, t * t, 0.2 * t);
            } else {
                put(w, h, x, y, img.channel("R")[q], img.channel("G")[q], img.channel("B")[q]);
            }
        }
}

}  // namespace brickcast::tools
