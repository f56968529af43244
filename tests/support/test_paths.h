// Where tests find things: the third-party data (never in the repo), small fixtures, scratch
// folders, and the meshfuse binary for end-to-end runs.
#pragma once

#include <string>
#include <vector>

namespace meshfuse::testing {

// The data folder: $MESHFUSE_DATA, else ../shared/data next to the source tree or above the
// working directory. Empty if none holds stanford-bunny/.
std::string dataDir();
// dataDir() + "/stanford-bunny", or "" after recording a test failure that says where to get
// the data. Tests that need it: `const auto dir = bunnyDir(); if (dir.empty()) return;`.
std::string bunnyDir();
// A file under tests/data/.
std::string fixture(const std::string& relative);
// A fresh empty folder for the current test.
std::string scratchDir();

struct CommandResult {
  int exit_code = -1;
  std::string out, err;
};
// Runs the meshfuse CLI built with the tests, with the given arguments.
CommandResult runMeshfuse(const std::vector<std::string>& args);

}  // namespace meshfuse::testing
