// SPDX-License-Identifier: MIT
// The brickcast subcommands: one `int run...(args)` each, in its own file. args excludes the
// program and subcommand names. Each returns the process exit code; errors are thrown to main.
#pragma once

#include <string>
#include <vector>

namespace brickcast::tools {

int runRender(const std::vector<std::string>& args);
int runDemo(const std::vector<std::string>& args);
int runConvert(const std::vector<std::string>& args);
int runInfo(const std::vector<std::string>& args);
int runMesh(const std::vector<std::string>& args);
int runCompare(const std::vector<std::string>& args);
int runBench(const std::vector<std::string>& args);
int runView(const std::vector<std::string>& args);

}  // namespace brickcast::tools
