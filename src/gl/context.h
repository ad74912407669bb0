// SPDX-License-Identifier: MIT
// OpenGL 4.5 core contexts. Headless rendering uses EGL surfaceless (default) or OSMesa; the viewer
// uses a GLFW window. Making a context current also points the glad function table at it, resolved
// through that API's own GetProcAddress (epoxy cannot resolve functions under OSMesa).
#pragma once

#include <memory>
#include <string>

namespace brickcast::gl {

enum class ContextKind { Auto, Egl, OsMesa };

/// "auto", "egl" or "osmesa". @throw ValueError listing the choices.
ContextKind parseContextKind(const std::string& name);
const char* contextKindName(ContextKind kind);

/// Whether the current context's texture unit filters 16- and 32-bit texels with float weights:
/// llvmpipe does (and R8 with 8-bit ones); GPUs commonly filter every format with 8-bit weights.
bool filtersWithFloatWeights();

class Context {
public:
    virtual ~Context();
    Context(const Context&) = delete;
    Context& operator=(const Context&) = delete;

    /// Makes this context current on the calling thread and loads the GL functions for it.
    virtual void makeCurrent() = 0;
    /// "egl-device" (a GPU's own EGL device), "egl-surfaceless", "osmesa" or "glfw".
    virtual const char* api() const = 0;

    std::string version() const;
    std::string renderer() const;

protected:
    Context() = default;
    /// Loads the glad table through @p loader unless it is already loaded for this context.
    void loadFunctions(void* (*loader)(const char*));
};

/// Creates a headless OpenGL 4.5 core context and makes it current. Auto tries EGL surfaceless,
/// then OSMesa. With @p debug, a KHR_debug context whose errors are reported to stderr.
/// @throw GlError one line naming everything that was tried and why each failed.
std::unique_ptr<Context> createHeadlessContext(ContextKind kind, bool debug = false);

std::unique_ptr<Context> createEglContext(bool debug);
std::unique_ptr<Context> createOsMesaContext(bool debug);

/// Installs the KHR_debug message callback on the current context (errors and warnings to stderr).
void installDebugOutput();

}  // namespace brickcast::gl
