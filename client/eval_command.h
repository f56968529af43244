// `meshfuse eval`: a mesh against the analytic ground truth of a simulated scene.
#pragma once

#include <CLI/CLI.hpp>

namespace meshfuse::cli {
void addEvalCommand(CLI::App& app, int& exit_code);
}  // namespace meshfuse::cli
