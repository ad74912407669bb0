// SPDX-License-Identifier: MIT
// EGL surfaceless (EGL_MESA_platform_surfaceless + EGL_KHR_no_config_context): no display, no
// window, no pbuffer; compute work only.
#include "gl/gl.h"

#include "gl/context.h"

#include "core/error.h"

#include <EGL/egl.h>
#include <EGL/eglext.h>

#include <cstring>
#include <mutex>

namespace brickcast::gl {

namespace {

void* eglLoader(const char* name)
{
    return reinterpret_cast<void*>(eglGetProcAddress(name));
}

std::string eglErrorText(const char* what)
{
    char buf[64];
    std::snprintf(buf, sizeof buf, " (EGL error 0x%04x)", eglGetError());
    return std::string(what) + buf;
}

/// The surfaceless display is one per process: eglGetPlatformDisplayEXT hands every context the
/// same handle, and eglTerminate ends it for all of them. So contexts count their display's
/// users, and the last one terminates it.
std::mutex gDisplayMutex;
int gDisplayUsers = 0;

void releaseDisplay(EGLDisplay display)
{
    std::lock_guard<std::mutex> lock(gDisplayMutex);
    if (--gDisplayUsers == 0) eglTerminate(display);
}

class EglContext final : public Context {
public:
    explicit EglContext(bool debug)
    {
        const char* clientExt = eglQueryString(EGL_NO_DISPLAY, EGL_EXTENSIONS);
        if (!clientExt || !std::strstr(clientExt, "EGL_MESA_platform_surfaceless"))
            throw GlError("EGL_MESA_platform_surfaceless is not available");
        auto getPlatformDisplay = reinterpret_cast<PFNEGLGETPLATFORMDISPLAYEXTPROC>(
            eglGetProcAddress("eglGetPlatformDisplayEXT"));
        if (!getPlatformDisplay) throw GlError("eglGetPlatformDisplayEXT is not available");
        mDisplay = getPlatformDisplay(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY, nullptr);
        if (mDisplay == EGL_NO_DISPLAY) throw GlError(eglErrorText("no surfaceless display"));
        EGLint major = 0, minor = 0;
        {
            std::lock_guard<std::mutex> lock(gDisplayMutex);
            if (!eglInitialize(mDisplay, &major, &minor))
                throw GlError(eglErrorText("eglInitialize failed"));
            ++gDisplayUsers;
        }
        if (!eglBindAPI(EGL_OPENGL_API)) {
            std::string msg = eglErrorText("desktop OpenGL is not supported");
            releaseDisplay(mDisplay);
            throw GlError(msg);
        }
        const EGLint attribs[] = {EGL_CONTEXT_MAJOR_VERSION,
                                  4,
                                  EGL_CONTEXT_MINOR_VERSION,
                                  5,
                                  EGL_CONTEXT_OPENGL_PROFILE_MASK,
                                  EGL_CONTEXT_OPENGL_CORE_PROFILE_BIT,
                                  EGL_CONTEXT_OPENGL_DEBUG,
                                  debug ? EGL_TRUE : EGL_FALSE,
                                  EGL_NONE};
        mContext = eglCreateContext(mDisplay, EGL_NO_CONFIG_KHR, EGL_NO_CONTEXT, attribs);
        if (mContext == EGL_NO_CONTEXT) {
            std::string msg = eglErrorText("no OpenGL 4.5 core context");
            releaseDisplay(mDisplay);
            throw GlError(msg);
        }
        makeCurrent();
    }

    ~EglContext() override
    {
        eglMakeCurrent(mDisplay, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
        eglDestroyContext(mDisplay, mContext);
        releaseDisplay(mDisplay);
    }

    void makeCurrent() override
    {
        if (!eglMakeCurrent(mDisplay, EGL_NO_SURFACE, EGL_NO_SURFACE, mContext))
            throw GlError(eglErrorText("eglMakeCurrent failed"));
        loadFunctions(eglLoader);
    }

    const char* api() const override { return "egl-surfaceless"; }

private:
    EGLDisplay mDisplay = EGL_NO_DISPLAY;
    EGLContext mContext = EGL_NO_CONTEXT;
};

}  // namespace

std::unique_ptr<Context> createEglContext(bool debug)
{
    return std::make_unique<EglContext>(debug);
}

}  // namespace brickcast::gl
