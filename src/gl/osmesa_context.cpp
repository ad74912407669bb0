// SPDX-License-Identifier: MIT
// OSMesa: Mesa's off-screen API. GL functions are resolved through OSMesaGetProcAddress.
#include "gl/gl.h"

#include "gl/context.h"

#include "core/error.h"

#include <GL/osmesa.h>

#include <vector>

namespace brickcast::gl {

namespace {

void* osmesaLoader(const char* name)
{
    return reinterpret_cast<void*>(OSMesaGetProcAddress(name));
}

class OsMesaContext final : public Context {
public:
    explicit OsMesaContext(bool debug)
    {
        (void)debug;  // OSMesa has no debug-context attribute; KHR_debug output is still installed.
        const int attribs[] = {OSMESA_FORMAT,
                               OSMESA_RGBA,
                               OSMESA_DEPTH_BITS,
                               0,
                               OSMESA_STENCIL_BITS,
                               0,
                               OSMESA_ACCUM_BITS,
                               0,
                               OSMESA_PROFILE,
                               OSMESA_CORE_PROFILE,
                               OSMESA_CONTEXT_MAJOR_VERSION,
                               4,
                               OSMESA_CONTEXT_MINOR_VERSION,
                               5,
                               0};
        mContext = OSMesaCreateContextAttribs(attribs, nullptr);
        if (!mContext) throw GlError("OSMesaCreateContextAttribs gave no OpenGL 4.5 core context");
        makeCurrent();
    }

    ~OsMesaContext() override { OSMesaDestroyContext(mContext); }

    void makeCurrent() override
    {
        if (!OSMesaMakeCurrent(mContext, mBuffer.data(), GL_UNSIGNED_BYTE, 1, 1))
            throw GlError("OSMesaMakeCurrent failed");
        loadFunctions(osmesaLoader);
    }

    const char* api() const override { return "osmesa"; }

private:
    OSMesaContext mContext = nullptr;
    std::vector<unsigned char> mBuffer = std::vector<unsigned char>(4);
};

}  // namespace

std::unique_ptr<Context> createOsMesaContext(bool debug)
{
    return std::make_unique<OsMesaContext>(debug);
}

}  // namespace brickcast::gl
