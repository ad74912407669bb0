// SPDX-License-Identifier: MIT
// The image on the window: what the chosen display shows (image, error density, quadtree, level of
// detail) encoded to sRGB in a texture, blitted to the window's framebuffer each frame.
#pragma once

#include "gl/gl.h"

#include "tools/view/view_state.h"

#include <algorithm>
#include <cstdint>
#include <vector>

namespace brickcast::tools {

/// A texture and the framebuffer that blits it to the window, remade when the window's size
/// changes: the image follows the window's size in screen coordinates (on a high-density display
/// the blit scales it to the framebuffer). The texture is rebuilt only when what it shows changed.
class Display {
public:
    /// A texture of @p width x @p height (in the current GL context).
    Display(int width, int height);
    ~Display();
    Display(const Display&) = delete;
    Display& operator=(const Display&) = delete;

    /// Remakes the texture at @p width x @p height; the next update() redraws it.
    void resize(int width, int height);
    /// Brings the texture up to date with @p state's display, when what it shows changed (the
    /// level-of-detail map, which casts its own rays: at most twice a second while refining).
    void update(ViewState& state);
    /// Draws the texture's @p width x @p height to the window's default framebuffer of
    /// @p framebufferWidth x @p framebufferHeight.
    void blit(int width, int height, int framebufferWidth, int framebufferHeight) const;

private:
    void make(int width, int height);
    void release();
    /// Display only: sRGB by table, a per-pixel pow() would cost more than the frame.
    std::uint8_t encode(double c) const
    {
        return mSrgb[std::size_t(std::clamp(c, 0.0, 1.0) * 16384.0 + 0.5)];
    }
    /// Writes pixel (@p x, @p y) of a @p w x @p h image (rows top down) to the upload buffer
    /// (GL rows bottom up).
    void put(int w, int h, int x, int y, double r, double g, double b)
    {
        std::uint8_t* p = &mRgba[(std::size_t(h - 1 - y) * w + x) * 4];
        p[0] = encode(r), p[1] = encode(g), p[2] = encode(b), p[3] = 255;
    }
    void fillImage(const ViewState& state);
    void fillLod(ViewState& state);
    /// Error density (log scale over six decades below its maximum) or the quadtree.
    void fillErrorOrQuadtree(const ViewState& state);

    GLuint mTex = 0, mFbo = 0;
    std::vector<std::uint8_t> mRgba;  ///< the upload buffer
    /// Linear [0, 1] in 16384 steps (under a quarter of a level near black) to sRGB.
    std::vector<std::uint8_t> mSrgb;
    /// The sampler's image version the texture shows.
    std::uint64_t mShownVersion = ~std::uint64_t(0);
    int mShownDisplay = -1;        ///< the display the texture shows
    Clock::time_point mLodTime{};  ///< when the level-of-detail map was last cast
};

}  // namespace brickcast::tools
