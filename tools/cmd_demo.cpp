// SPDX-License-Identifier: MIT
#include "tools/cli_common.h"
#include "tools/commands.h"

#include "core/atomic_file.h"
#include "core/error.h"

#include <cstdio>

namespace brickcast::tools {

int runDemo(const std::vector<std::string>& args)
{
    CLI::App app{
        "Render the built-in default scene (Marschner-Lobb 64^3, shaded, step doubling, 512x512) "
        "and report what it cost.",
        "brickcast demo"};
    CommonFlags flags;
    std::string sceneOut;
    addCommonFlags(app, flags);
    app.add_option("--write-scene", sceneOut,
                   "also write the default scene as a scene file to edit and render");
    if (int rc = parseArgs(app, args); rc >= 0) return rc;
    Scene scene = defaultScene();
    app::RenderOptions options = applyCommonFlags(flags, scene);
    if (!sceneOut.empty()) {
        writeTextAtomically(sceneOut, scene.toJson().dump(2) + "\n", "the scene file");
    }
    return renderAndReport(scene, options, flags.json);
}

}  // namespace brickcast::tools
