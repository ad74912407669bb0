// SPDX-License-Identifier: MIT
#include "testing/gl_fixture.h"

#include "core/error.h"

#include <memory>

namespace brickcast::testing {

gl::Context* sharedContext(std::string& reason)
{
    static std::unique_ptr<gl::Context> ctx;
    static std::string error;
    static bool tried = false;
    if (!tried) {
        tried = true;
        try {
            ctx = gl::createHeadlessContext(gl::ContextKind::Auto, true);
        } catch (const GlError& e) {
            error = e.what();
        }
    }
    if (ctx) ctx->makeCurrent();
    reason = error;
    return ctx.get();
}

}  // namespace brickcast::testing
