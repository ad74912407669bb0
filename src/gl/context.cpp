// SPDX-License-Identifier: MIT
#include "gl/context.h"

#include "gl/gl.h"

#include "core/error.h"

#include <cstdio>
#include <cstring>

namespace brickcast::gl {

namespace {
const Context* gLoadedFor = nullptr;

std::string glString(GLenum name)
{
    const GLubyte* s = glGetString(name);
    return s ? reinterpret_cast<const char*>(s) : "";
}

void GLAPIENTRY debugCallback(GLenum source, GLenum type, GLuint id, GLenum severity,
                              GLsizei length, const GLchar* message, const void* user)
{
    (void)source, (void)id, (void)length, (void)user;
    if (severity == GL_DEBUG_SEVERITY_NOTIFICATION) return;
    std::fprintf(stderr, "brickcast: GL %s: %s\n", type == GL_DEBUG_TYPE_ERROR ? "error" : "debug",
                 message);
}
}  // namespace

ContextKind parseContextKind(const std::string& name)
{
    if (name == "auto") return ContextKind::Auto;
    if (name == "egl") return ContextKind::Egl;
    if (name == "osmesa") return ContextKind::OsMesa;
    throw OptionError("gl", "unknown context kind '" + name + "' (expected auto, egl or osmesa)");
}

const char* contextKindName(ContextKind kind)
{
    switch (kind) {
        case ContextKind::Auto:
            return "auto";
        case ContextKind::Egl:
            return "egl";
        case ContextKind::OsMesa:
            return "osmesa";
    }
    return "?";
}

Context::~Context()
{
    if (gLoadedFor == this) gLoadedFor = nullptr;
}

bool filtersWithFloatWeights()
{
    const auto* r = reinterpret_cast<const char*>(glGetString(GL_RENDERER));
    return r && std::strstr(r, "llvmpipe") != nullptr;
}

std::string Context::version() const
{
    return glString(GL_VERSION);
}

std::string Context::renderer() const
{
    return glString(GL_RENDERER);
}

void Context::loadFunctions(void* (*loader)(const char*))
{
    if (gLoadedFor == this) return;
    int version = gladLoadGL(reinterpret_cast<GLADloadfunc>(loader));
    if (version == 0) throw GlError(std::string(api()) + ": could not load the OpenGL functions");
    if (GLAD_VERSION_MAJOR(version) * 10 + GLAD_VERSION_MINOR(version) < 45)
        throw GlError(std::string(api()) + ": OpenGL 4.5 core is required, found " +
                      glString(GL_VERSION));
    gLoadedFor = this;
}

void installDebugOutput()
{
    if (!GLAD_GL_KHR_debug && !glDebugMessageCallback) return;
    glEnable(GL_DEBUG_OUTPUT);
    glEnable(GL_DEBUG_OUTPUT_SYNCHRONOUS);
    glDebugMessageCallback(debugCallback, nullptr);
}

void checkErrors(const char* where)
{
    GLenum e = glGetError();
    if (e == GL_NO_ERROR) return;
    std::string codes;
    for (int guard = 0; e != GL_NO_ERROR && guard < 8; ++guard, e = glGetError()) {
        char buf[16];
        std::snprintf(buf, sizeof buf, "0x%04x", e);
        codes += (codes.empty() ? "" : ", ") + std::string(buf);
    }
    throw GlError(std::string("OpenGL error in ") + where + ": " + codes);
}

std::unique_ptr<Context> createHeadlessContext(ContextKind kind, bool debug)
{
    std::string tried;
    auto attempt = [&](const char* name, auto make) -> std::unique_ptr<Context> {
        try {
            return make(debug);
        } catch (const GlError& e) {
            tried += (tried.empty() ? "" : "; ") + std::string(name) + ": " + e.what();
            return nullptr;
        }
    };
    std::unique_ptr<Context> ctx;
    if (kind == ContextKind::Auto || kind == ContextKind::Egl)
        ctx = attempt("EGL surfaceless", createEglContext);
    if (!ctx && (kind == ContextKind::Auto || kind == ContextKind::OsMesa))
        ctx = attempt("OSMesa", createOsMesaContext);
    if (!ctx) throw GlError("no OpenGL 4.5 core context could be created (tried " + tried + ")");
    if (debug) installDebugOutput();
    return ctx;
}

}  // namespace brickcast::gl
