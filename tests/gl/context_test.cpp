// SPDX-License-Identifier: MIT
#include "gl/gl.h"

#include "gl/context.h"
#include "gl/glfw_context.h"

#include "core/error.h"

#include <gtest/gtest.h>

#include <cstdlib>

namespace brickcast {
namespace {

void requireOrSkip(const std::function<std::unique_ptr<gl::Context>()>& make, const char* what)
{
    try {
        auto ctx = make();
        GLint major = 0, minor = 0;
        glGetIntegerv(GL_MAJOR_VERSION, &major);
        glGetIntegerv(GL_MINOR_VERSION, &minor);
        EXPECT_GE(major * 10 + minor, 45) << what;
        EXPECT_FALSE(ctx->renderer().empty());
        GLint profile = 0;
        glGetIntegerv(GL_CONTEXT_PROFILE_MASK, &profile);
        EXPECT_TRUE(profile & GL_CONTEXT_CORE_PROFILE_BIT) << what << " must be a core profile";
    } catch (const GlError& e) {
        const char* ci = std::getenv("CI");
        if (ci && std::string(ci) == "true") FAIL() << what << ": " << e.what();
        GTEST_SKIP() << e.what();
    }
}

TEST(Context, EglSurfacelessGivesOpenGl45Core)
{
    requireOrSkip([] { return gl::createHeadlessContext(gl::ContextKind::Egl); }, "EGL");
}

TEST(Context, OsMesaGivesOpenGl45CoreWithItsOwnLoader)
{
    requireOrSkip([] { return gl::createHeadlessContext(gl::ContextKind::OsMesa); }, "OSMesa");
}

TEST(Context, AnEglContextOutlivesAnotherOneEndingOnTheSameDisplay)
{
    // The harness and the viewer make and end contexts of their own while one is in use.
    std::unique_ptr<gl::Context> first;
    try {
        first = gl::createHeadlessContext(gl::ContextKind::Egl);
    } catch (const GlError& e) {
        GTEST_SKIP() << e.what();
    }
    gl::createHeadlessContext(gl::ContextKind::Egl).reset();
    ASSERT_NO_THROW(first->makeCurrent());
    GLint major = 0;
    glGetIntegerv(GL_MAJOR_VERSION, &major);
    EXPECT_GE(major, 4);
    EXPECT_EQ(glGetError(), GLenum(GL_NO_ERROR));
}

TEST(Context, KindNamesAreParsed)
{
    EXPECT_EQ(gl::parseContextKind("osmesa"), gl::ContextKind::OsMesa);
    EXPECT_THROW(gl::parseContextKind("vulkan"), ValueError);
}

TEST(Context, WindowWithoutDisplaySaysToUseRender)
{
    std::string saved = std::getenv("DISPLAY") ? std::getenv("DISPLAY") : "";
    unsetenv("DISPLAY");
    try {
        gl::WindowContext w(64, 64, "test", false);
        ADD_FAILURE() << "a window context without a display must fail";
    } catch (const GlError& e) {
        EXPECT_NE(std::string(e.what()).find("brickcast render"), std::string::npos) << e.what();
    }
    if (!saved.empty()) setenv("DISPLAY", saved.c_str(), 1);
}

}  // namespace
}  // namespace brickcast
