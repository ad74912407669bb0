// SPDX-License-Identifier: MIT
#include "tools/option_flags.h"

#include <map>
#include <utility>

namespace brickcast::tools {

namespace {
using FlagTable = std::map<std::string, std::string>;

/// The rendering commands share their flags (tools/cli_common.h).
const FlagTable& renderFlags()
{
    static const FlagTable t = {
        {"gl", "--gl"},
        {"estimator", "--sampler"},
        {"initial_cell", "--initial-cell"},
        {"m", "--m"},
        {"tolerance", "--tol"},
        {"gpu_budget", "--gpu-budget"},
        {"host_budget", "--host-budget"},
    };
    return t;
}

const FlagTable& convertFlags()
{
    static const FlagTable t = {
        {"generate", "--generate"},
        {"dims", "--dims"},
        {"type", "--type"},
        {"endian", "--endian"},
        {"offset", "--offset"},
        {"grid", "--grid"},
        {"series", "--series"},
        {"channel", "--channel"},
        {"frame", "--frame"},
        {"spacing", "--spacing"},
        {"memory", "--memory"},
        {"brick_size", "--brick-size"},
        {"apron", "--apron"},
        {"codec", "--codec"},
        {"bricks_per_file", "--bricks-per-file"},
        {"half", "--half"},
        {"quantize", "--quantize"},
        {"gpu_codec", "--gpu-codec"},
    };
    return t;
}

const FlagTable& meshFlags()
{
    static const FlagTable t = {
        {"iso", "--iso"},
        {"quantization_bits", "--quantization-bits"},
        {"compression_level", "--compression-level"},
        {"glb_level", "--level"},
    };
    return t;
}

/// The harness's values come from its suite file: the keys that set them.
const FlagTable& benchKeys()
{
    static const FlagTable t = {
        {"gpu_budget", "gpu_budget_mib"},
        {"host_budget", "host_budget_mib"},
    };
    return t;
}

const FlagTable* tableOf(const std::string& command)
{
    if (command == "render" || command == "demo" || command == "view") return &renderFlags();
    if (command == "convert") return &convertFlags();
    if (command == "bench") return &benchKeys();
    if (command == "mesh") return &meshFlags();
    return nullptr;
}
}  // namespace

std::string flagFor(const std::string& command, const std::string& field)
{
    const FlagTable* t = tableOf(command);
    if (!t) return {};
    auto it = t->find(field);
    return it == t->end() ? std::string() : it->second;
}

std::string optionMessage(const std::string& command, const OptionError& e)
{
    const std::string flag = flagFor(command, e.field());
    return flag.empty() ? std::string(e.what()) : flag + ": " + e.detail();
}

}  // namespace brickcast::tools
