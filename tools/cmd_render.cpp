// SPDX-License-Identifier: MIT
#include "tools/cli_common.h"
#include "tools/commands.h"

namespace brickcast::tools {

int runRender(const std::vector<std::string>& args)
{
    CLI::App app{"Render a scene file headless (EGL surfaceless or OSMesa) to EXR and/or PNG.",
                 "brickcast render"};
    std::string scenePath;
    CommonFlags flags;
    app.add_option("scene", scenePath, "scene file (JSON, see docs/scenes.md)")->required();
    addCommonFlags(app, flags);
    if (int rc = parseArgs(app, args); rc >= 0) return rc;
    Scene scene = Scene::load(scenePath);
    app::RenderOptions options = applyCommonFlags(flags, scene);
    return renderAndReport(scene, options, flags.json);
}

}  // namespace brickcast::tools
