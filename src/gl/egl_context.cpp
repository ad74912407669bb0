// SPDX-License-Identifier: MIT
// Headless EGL: no window, no pbuffer, compute work only (EGL_KHR_no_config_context). A GPU's own
// EGL device (EGL_EXT_platform_device, e.g. NVIDIA's driver) when one is not Mesa's software
// device; else Mesa's surfaceless platform (EGL_MESA_platform_surfaceless: llvmpipe, or Mesa's
// GPU drivers).
#include "gl/gl.h"

#include "gl/context.h"

#include "core/error.h"

#include <EGL/egl.h>
#include <EGL/eglext.h>

#include <cstring>
#include <map>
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

/// A platform display is one per process: eglGetPlatformDisplayEXT hands every context the same
/// handle, and eglTerminate ends it for all of them. So contexts count their display's users,
/// and the last one terminates it.
std::mutex gDisplayMutex;
std::map<EGLDisplay, int> gDisplayUsers;

void releaseDisplay(EGLDisplay display)
{
    std::lock_guard<std::mutex> lock(gDisplayMutex);
    if (--gDisplayUsers[display] == 0) {
        gDisplayUsers.erase(display);
        eglTerminate(display);
    }
}

/// The display of the first EGL device that is not Mesa's software renderer, or EGL_NO_DISPLAY.
EGLDisplay gpuDeviceDisplay(const char* clientExt, PFNEGLGETPLATFORMDISPLAYEXTPROC getPlatformDisplay)
{
    if (!std::strstr(clientExt, "EGL_EXT_platform_device") || !std::strstr(clientExt, "EGL_EXT_device_query"))
        return EGL_NO_DISPLAY;
    auto queryDevices = reinterpret_cast<PFNEGLQUERYDEVICESEXTPROC>(eglGetProcAddress("eglQueryDevicesEXT"));
    auto queryDeviceString =
        reinterpret_cast<PFNEGLQUERYDEVICESTRINGEXTPROC>(eglGetProcAddress("eglQueryDeviceStringEXT"));
    if (!queryDevices || !queryDeviceString) return EGL_NO_DISPLAY;
    EGLDeviceEXT devices[16];
    EGLint count = 0;
    if (!queryDevices(16, devices, &count)) return EGL_NO_DISPLAY;
    for (EGLint i = 0; i < count; ++i) {
        const char* ext = queryDeviceString(devices[i], EGL_EXTENSIONS);
        if (ext && std::strstr(ext, "EGL_MESA_device_software")) continue;
        EGLDisplay d = getPlatformDisplay(EGL_PLATFORM_DEVICE_EXT, devices[i], nullptr);
        if (d != EGL_NO_DISPLAY) return d;
    }
    return EGL_NO_DISPLAY;
}

class EglContext final : public Context {
public:
    explicit EglContext(bool debug)
    {
        const char* clientExt = eglQueryString(EGL_NO_DISPLAY, EGL_EXTENSIONS);
        if (!clientExt) throw GlError("EGL has no client extensions (EGL 1.5 or EGL_EXT_client_extensions needed)");
        auto getPlatformDisplay = reinterpret_cast<PFNEGLGETPLATFORMDISPLAYEXTPROC>(
            eglGetProcAddress("eglGetPlatformDisplayEXT"));
        if (!getPlatformDisplay) throw GlError("eglGetPlatformDisplayEXT is not available");
        EGLint major = 0, minor = 0;
        std::unique_lock<std::mutex> lock(gDisplayMutex);
        mDisplay = gpuDeviceDisplay(clientExt, getPlatformDisplay);
        if (mDisplay != EGL_NO_DISPLAY && !eglInitialize(mDisplay, &major, &minor)) mDisplay = EGL_NO_DISPLAY;
        mApi = "egl-device";
        if (mDisplay == EGL_NO_DISPLAY) {
            mApi = "egl-surfaceless";
            if (!std::strstr(clientExt, "EGL_MESA_platform_surfaceless"))
                throw GlError("neither a GPU's EGL device nor EGL_MESA_platform_surfaceless is available");
            mDisplay = getPlatformDisplay(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY, nullptr);
            if (mDisplay == EGL_NO_DISPLAY) throw GlError(eglErrorText("no surfaceless display"));
            if (!eglInitialize(mDisplay, &major, &minor)) throw GlError(eglErrorText("eglInitialize failed"));
        }
        ++gDisplayUsers[mDisplay];
        lock.unlock();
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

    const char* api() const override { return mApi; }

private:
    const char* mApi = "egl-surfaceless";  ///< or "egl-device": a GPU's own EGL device
    EGLDisplay mDisplay = EGL_NO_DISPLAY;
    EGLContext mContext = EGL_NO_CONTEXT;
};

}  // namespace

std::unique_ptr<Context> createEglContext(bool debug)
{
    return std::make_unique<EglContext>(debug);
}

}  // namespace brickcast::gl
