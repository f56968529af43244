// `meshfuse fuse`: in-core fusion of registered scans into one PLY.
#pragma once

#include <CLI/CLI.hpp>

namespace meshfuse::cli {

// Adds the subcommand; `exit_code` receives the result when it runs.
void addFuseCommand(CLI::App& app, int& exit_code);

}  // namespace meshfuse::cli
