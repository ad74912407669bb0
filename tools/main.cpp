// SPDX-License-Identifier: MIT
// brickcast: one executable, one subcommand per job. main catches every brickcast::Error, prints
// one line and exits non-zero.
#include "tools/commands.h"
#include "tools/option_flags.h"
#include "tools/version.h"

#include "gl/context.h"

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/interrupt.h"

#include <cerrno>
#include <cstdio>
#include <exception>
#include <functional>
#include <map>

namespace {

struct Command {
    std::function<int(const std::vector<std::string>&)> run;
    const char* summary;
};

const std::map<std::string, Command>& commands()
{
    static const std::map<std::string, Command> c = {
        {"render", {brickcast::tools::runRender, "render a scene file to EXR/PNG (headless)"}},
        {"demo",
         {brickcast::tools::runDemo, "render the built-in default scene and report what it cost"}},
        {"convert",
         {brickcast::tools::runConvert, "convert a volume into a bricked multiresolution OpenVDB store"}},
        {"mesh", {brickcast::tools::runMesh, "extract an iso-surface of a store as Draco meshes per brick and level"}},
        {"info", {brickcast::tools::runInfo, "describe (and with --verify, check) a brick store"}},
        {"compare", {brickcast::tools::runCompare, "relative error of an image against a reference (EXR)"}},
        {"view", {brickcast::tools::runView, "interactive viewer: refines while you look (needs a display)"}},
        {"bench", {brickcast::tools::runBench, "run a benchmark suite: error against rays, samples, bricks and time"}},
    };
    return c;
}

void usage(std::FILE* out)
{
    std::fprintf(out,
                 "usage: brickcast <command> [options]   (brickcast <command> --help for its "
                 "flags; brickcast --version)\n\ncommands:\n");
    for (const auto& [name, cmd] : commands())
        std::fprintf(out, "  %-8s %s\n", name.c_str(), cmd.summary);
}

/// @p rc, or 1 when what went to standard output did not all arrive (a full disk, /dev/full): a
/// JSON summary that is silently lost would pass for a run that printed nothing.
int checkedStdout(int rc, const char* name)
{
    errno = 0;
    if (std::fflush(stdout) == 0 && !std::ferror(stdout)) return rc;
    std::fprintf(stderr, "brickcast%s%s: error: cannot write to standard output%s\n",
                 *name ? " " : "", name, brickcast::writeFailureReason(errno).c_str());
    return rc ? rc : 1;
}

/// The version, the commit built, and the OpenGL renderer a headless render would use (or why
/// none can be made): what a bug report needs.
int printVersion()
{
    std::printf("brickcast %s (commit %s)\n", brickcast::tools::brickcastVersion(), brickcast::tools::brickcastCommit());
    try {
        auto ctx = brickcast::gl::createHeadlessContext(brickcast::gl::ContextKind::Auto);
        std::printf("OpenGL: %s, %s (%s)\n", ctx->renderer().c_str(), ctx->version().c_str(), ctx->api());
    } catch (const brickcast::Error& e) {
        std::printf("OpenGL: none (%s)\n", e.what());
    }
    return 0;
}

}  // namespace

int main(int argc, char** argv)
{
    if (argc < 2) {
        usage(stderr);
        return 2;
    }
    std::string name = argv[1];
    if (name == "--help" || name == "-h" || name == "help") {
        usage(stdout);
        return checkedStdout(0, "");
    }
    if (name == "--version") return checkedStdout(printVersion(), "");
    auto it = commands().find(name);
    if (it == commands().end()) {
        std::fprintf(stderr, "brickcast: unknown command '%s'\n", name.c_str());
        usage(stderr);
        return 2;
    }
    std::vector<std::string> args(argv + 2, argv + argc);
    brickcast::installInterruptHandler();
    try {
        return checkedStdout(it->second.run(args), name.c_str());
    } catch (const brickcast::Interrupted&) {
        std::fprintf(stderr, "brickcast %s: interrupted; unfinished outputs were not written\n", name.c_str());
        return 130;
    } catch (const brickcast::OptionError& e) {
        std::fprintf(stderr, "brickcast %s: error: %s\n", name.c_str(), brickcast::tools::optionMessage(name, e).c_str());
        return 1;
    } catch (const brickcast::Error& e) {
        std::fprintf(stderr, "brickcast %s: error: %s\n", name.c_str(), e.what());
        return 1;
    } catch (const std::exception& e) {
        std::fprintf(stderr, "brickcast %s: internal error: %s\n", name.c_str(), e.what());
        return 3;
    }
}
