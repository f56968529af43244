#include "support/test_paths.h"

#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "experiments/bunny_split.h"

namespace meshfuse::testing {

namespace fs = std::filesystem;

std::string dataDir() {
  if (const char* env = std::getenv("MESHFUSE_DATA"); env && *env)
    return fs::exists(fs::path(env) / "stanford-bunny") ? std::string(env) : std::string();
  const fs::path beside_source =
      fs::path(MESHFUSE_TEST_DATA_DIR) / ".." / ".." / ".." / "shared" / "data";
  std::error_code ec;
  if (fs::exists(beside_source / "stanford-bunny", ec))
    return fs::weakly_canonical(beside_source, ec).string();
  return experiments::findDataDir();
}

std::string bunnyDir() {
  const std::string d = dataDir();
  if (d.empty()) {
    ADD_FAILURE() << "the Stanford bunny data is missing: put the folder stanford-bunny/ (with "
                     "data/ and reconstruction/ from bunny.tar.gz, The Stanford 3D Scanning "
                     "Repository, http://graphics.stanford.edu/data/3Dscanrep/) in ../shared/data "
                     "or in the folder named by MESHFUSE_DATA";
    return "";
  }
  return d + "/stanford-bunny";
}

std::string fixture(const std::string& relative) {
  return (fs::path(MESHFUSE_TEST_DATA_DIR) / relative).string();
}

std::string scratchDir() {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  std::string name = info ? std::string(info->test_suite_name()) + "." + info->name() : "test";
  for (char& c : name)
    if (c == '/') c = '_';
  const fs::path dir =
      fs::temp_directory_path() / ("meshfuse-test-" + std::to_string(::getpid())) / name;
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir.string();
}

namespace {
std::string readAll(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}
std::string shellQuote(const std::string& s) {
  std::string out = "'";
  for (char c : s) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}
}  // namespace

CommandResult runMeshfuse(const std::vector<std::string>& args) {
  const fs::path dir = fs::temp_directory_path() / ("meshfuse-run-" + std::to_string(::getpid()));
  fs::create_directories(dir);
  static int counter = 0;
  const fs::path out = dir / ("out" + std::to_string(counter) + ".txt");
  const fs::path err = dir / ("err" + std::to_string(counter++) + ".txt");
  std::string cmd = shellQuote(MESHFUSE_CLI_PATH);
  for (const auto& a : args) cmd += " " + shellQuote(a);
  cmd += " >" + shellQuote(out.string()) + " 2>" + shellQuote(err.string()) + " </dev/null";
  const int status = std::system(cmd.c_str());
  CommandResult r;
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  r.out = readAll(out);
  r.err = readAll(err);
  return r;
}

}  // namespace meshfuse::testing
