// `meshfuse convert`: one input as meshfuse sees it, written as PLY.
#pragma once

#include <CLI/CLI.hpp>

namespace meshfuse::cli {
void addConvertCommand(CLI::App& app, int& exit_code);
}  // namespace meshfuse::cli
