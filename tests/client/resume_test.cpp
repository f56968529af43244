// `meshfuse fuse --store` killed with SIGKILL at random points (issue 4 section 5): the same
// command on the same store finishes without redoing the tiles finished before, and writes an
// output byte-identical to an uninterrupted run's. Also: the out-of-core output is the in-core
// mesh, per-tile files, and refusals of a store made with other options.
#include <gtest/gtest.h>
#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>
#include <thread>

#include "meshfuse/io/ply_reader.h"
#include "support/cli_expectations.h"
#include "support/test_paths.h"

extern char** environ;

namespace meshfuse {
namespace {

namespace fs = std::filesystem;
using testing::CommandResult;
using testing::runMeshfuse;

using testing::slurp;

// Starts meshfuse with args (stdout and stderr to /dev/null); returns its pid.
pid_t spawnMeshfuse(const std::vector<std::string>& args) {
  std::vector<std::string> all = {MESHFUSE_CLI_PATH};
  all.insert(all.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (auto& a : all) argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 1, "/dev/null", O_WRONLY, 0);
  posix_spawn_file_actions_addopen(&actions, 2, "/dev/null", O_WRONLY, 0);
  pid_t pid = -1;
  const int rc = posix_spawn(&pid, argv[0], &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  EXPECT_EQ(rc, 0) << "cannot start " << argv[0];
  return rc == 0 ? pid : -1;
}

// Two bunny scans, registered by the .conf: a run of about a second with many tiles.
std::vector<std::string> fuseArgs(const std::string& bunny, const std::string& out,
                                  const std::string& store, const std::string& stats) {
  return {"fuse",          "-q",        bunny + "/data/bun000.ply", bunny + "/data/bun045.ply",
          "--conf",        bunny + "/data/bun.conf",  "--preset", "bunny",
          "--tile-size",   "0.015",     "--threads",  "2",
          "--store",       store,       "-o",         out,
          "--stats-json",  stats};
}

nlohmann::json readJson(const std::string& path) {
  return nlohmann::json::parse(slurp(path), nullptr, /*allow_exceptions=*/false);
}

TEST(Resume, SigkilledRunsResumeWithoutRedoingTilesAndWriteTheSameBytes) {
  const std::string bunny = testing::bunnyDir();
  if (bunny.empty()) return;  // bunnyDir() has recorded the failure
  const std::string dir = testing::scratchDir();
  const auto t0 = std::chrono::steady_clock::now();
  const auto whole_args = fuseArgs(bunny, dir + "/whole.ply", dir + "/whole.store", dir + "/w.json");
  const CommandResult whole = runMeshfuse(whole_args);
  ASSERT_EQ(whole.exit_code, 0) << whole.err;
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const nlohmann::json w = readJson(dir + "/w.json");
  const uint64_t tiles = w["tiles"]["tiles"].get<uint64_t>();
  ASSERT_GT(tiles, 20u);

  const std::string out = dir + "/resumed.ply", store = dir + "/resumed.store";
  std::mt19937_64 rng(20261213);
  // Each restart gets a fraction of an uninterrupted run's time, so the kills land in ingest,
  // tiles or output writing, and together they leave part of the work for the last run.
  // The uninterrupted run is timed under whatever else the machine runs then (ctest runs tests
  // side by side); if a restart finishes before its kill, that time was too long for these
  // minutes: the store and output are wiped and the three kills start again on half the time.
  std::uniform_real_distribution<double> when(0.1, 0.45);
  int killed = 0;
  double scale = 1;
  for (int round = 0; round < 4; ++round, scale /= 2) {
    killed = 0;
    bool finished = false;
    for (int attempt = 0; attempt < 3 && !finished; ++attempt) {
      const pid_t pid = spawnMeshfuse(fuseArgs(bunny, out, store, dir + "/r.json"));
      ASSERT_GT(pid, 0);
      std::this_thread::sleep_for(std::chrono::duration<double>(when(rng) * seconds * scale));
      const bool sent = ::kill(pid, SIGKILL) == 0;
      int status = 0;
      ASSERT_EQ(::waitpid(pid, &status, 0), pid);
      if (sent && WIFSIGNALED(status) && !fs::exists(out)) {
        ++killed;
      } else if (sent && WIFSIGNALED(status)) {
        // Killed after its output was renamed into place (writing the stats, say): the
        // output is whole, never a part of one. The kill came too late: as if finished.
        EXPECT_TRUE(slurp(out) == slurp(dir + "/whole.ply"))
            << "a killed run left a partial output";
        finished = true;
      } else {
        finished = true;
      }
    }
    if (!finished) break;
    fs::remove_all(store);
    fs::remove(out);
  }
  EXPECT_EQ(killed, 3) << "every restart killed, in one of the rounds";
  // The same command, to the end.
  const CommandResult last = runMeshfuse(fuseArgs(bunny, out, store, dir + "/r.json"));
  ASSERT_EQ(last.exit_code, 0) << last.err;
  const nlohmann::json r = readJson(dir + "/r.json");
  const uint64_t resumed = r["store"]["tiles_resumed"].get<uint64_t>();
  const uint64_t fused = r["store"]["tiles_fused"].get<uint64_t>();
  EXPECT_EQ(resumed + fused, tiles);
  EXPECT_GT(resumed, 0u) << "the kills came late enough for tiles to be done";
  EXPECT_EQ(r["store"]["files_resumed"].get<int>(), 2);
  EXPECT_TRUE(slurp(out) == slurp(dir + "/whole.ply")) << "resumed output differs";
  EXPECT_EQ(r["tiles"]["runs"], w["tiles"]["runs"]);
  // The reasons for extra runs count the tiles a process fused: all of them without a kill.
  auto extra = [](const nlohmann::json& j) {
    const nlohmann::json& by = j["tiles"]["widened_by"];
    return by["reduce"].get<uint64_t>() + by["merge_edge"].get<uint64_t>() +
           by["blind_gap"].get<uint64_t>();
  };
  EXPECT_EQ(extra(w), w["tiles"]["runs"].get<uint64_t>() - tiles);
  EXPECT_LE(extra(r), extra(w));
  // Out of core, writing the tiles' results takes time too.
  EXPECT_GT(w["tiles"]["thread_seconds"]["store"].get<double>(), 0);
  EXPECT_GT(w["tiles"]["thread_seconds"]["load"].get<double>(), 0);
}

TEST(Resume, StoredRunWritesTheInCoreMeshAndRefusesAStoreOfOtherOptions) {
  const std::string bunny = testing::bunnyDir();
  if (bunny.empty()) return;
  const std::string dir = testing::scratchDir();
  const CommandResult in_core = runMeshfuse(
      {"fuse", "-q", bunny + "/data/bun000.ply", bunny + "/data/bun045.ply", "--conf",
       bunny + "/data/bun.conf", "--preset", "bunny", "-o", dir + "/in_core.ply"});
  ASSERT_EQ(in_core.exit_code, 0) << in_core.err;
  auto args = fuseArgs(bunny, dir + "/stored.ply", dir + "/s.store", dir + "/s.json");
  args.insert(args.end(), {"--tiles-dir", dir + "/tiles"});
  const CommandResult stored = runMeshfuse(args);
  ASSERT_EQ(stored.exit_code, 0) << stored.err;
  auto a = readPly(dir + "/in_core.ply");
  auto b = readPly(dir + "/stored.ply");
  ASSERT_TRUE(a.isOk() && b.isOk());
  EXPECT_EQ(a->positions.size(), b->positions.size());
  EXPECT_TRUE(a->positions == b->positions) << "vertices in the same order, same values";
  EXPECT_EQ(a->triangles.size(), b->triangles.size());
  EXPECT_TRUE(fs::is_directory(dir + "/tiles"));
  const nlohmann::json s = readJson(dir + "/s.json");
  EXPECT_EQ(s["output"]["tile_files"].get<size_t>(),
            static_cast<size_t>(std::distance(fs::directory_iterator(dir + "/tiles"),
                                              fs::directory_iterator())));
  EXPECT_TRUE(s["store"]["kept"].get<bool>());

  // Same store, other options: refused, one line, nothing written.
  auto other = fuseArgs(bunny, dir + "/other.ply", dir + "/s.store", dir + "/o.json");
  other.insert(other.end(), {"--min-gap", "0.002"});
  const CommandResult refused = runMeshfuse(other);
  EXPECT_EQ(refused.exit_code, 2);
  EXPECT_NE(refused.err.find("store was made with other inputs or options"), std::string::npos)
      << refused.err;
  EXPECT_EQ(std::count(refused.err.begin(), refused.err.end(), '\n'), 1) << refused.err;
  EXPECT_FALSE(fs::exists(dir + "/other.ply"));
  // --tiles-dir without a store is refused.
  const CommandResult no_store = runMeshfuse({"fuse", "-q", bunny + "/data/bun000.ply",
                                              bunny + "/data/bun045.ply", "-o", dir + "/x.ply",
                                              "--tiles-dir", dir + "/t2"});
  EXPECT_EQ(no_store.exit_code, 2);
  EXPECT_NE(no_store.err.find("--tiles-dir needs --store"), std::string::npos) << no_store.err;
}

TEST(Resume, LargeInputsGoOutOfCoreThroughATemporaryStore) {
  const std::string dir = testing::scratchDir();
  const std::string a = testing::fixture("good/grid_a.ply"), b = testing::fixture("good/grid_b.ply");
  const CommandResult in_core = runMeshfuse({"fuse", "-q", a, b, "-o", dir + "/in_core.ply"});
  ASSERT_EQ(in_core.exit_code, 0) << in_core.err;
  // Any input is "large" above 1 kB: the run uses OUT.store and removes it when done.
  const CommandResult auto_store =
      runMeshfuse({"fuse", "-q", a, b, "-o", dir + "/auto.ply", "--store-above", "0.000001",
                   "--stats-json", dir + "/auto.json"});
  ASSERT_EQ(auto_store.exit_code, 0) << auto_store.err;
  const nlohmann::json s = readJson(dir + "/auto.json");
  ASSERT_TRUE(s.contains("store")) << s.dump();
  EXPECT_FALSE(s["store"]["kept"].get<bool>());
  EXPECT_FALSE(fs::exists(dir + "/auto.ply.store"));
  auto x = readPly(dir + "/in_core.ply");
  auto y = readPly(dir + "/auto.ply");
  ASSERT_TRUE(x.isOk() && y.isOk());
  EXPECT_TRUE(x->positions == y->positions);
  EXPECT_EQ(x->triangles.size(), y->triangles.size());
  // Below the threshold (the default): in memory, no store.
  const CommandResult small =
      runMeshfuse({"fuse", "-q", a, b, "-o", dir + "/small.ply", "--stats-json", dir + "/small.json"});
  ASSERT_EQ(small.exit_code, 0) << small.err;
  EXPECT_FALSE(readJson(dir + "/small.json").contains("store"));
}

TEST(Resume, StoreCompressionChangesTheStoreNotTheOutput) {
  const std::string dir = testing::scratchDir();
  const std::string a = testing::fixture("good/grid_a.ply"),
                    b = testing::fixture("good/grid_b.ply");
  std::string first;
  for (const char* codec : {"lz4", "zstd", "none"}) {
    SCOPED_TRACE(codec);
    const std::string name = dir + "/" + codec;
    std::vector<std::string> args = {"fuse",         "-q",          a,         b,
                                     "-o",           name + ".ply", "--store", name + ".store",
                                     "--stats-json", name + ".json"};
    if (std::string(codec) != "lz4") {  // lz4 is the default
      args.push_back("--store-compression");
      args.push_back(codec);
    }
    const CommandResult r = runMeshfuse(args);
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_EQ(readJson(name + ".json")["store"]["compression"], codec);
    const std::string bytes = slurp(name + ".ply");
    ASSERT_FALSE(bytes.empty());
    if (first.empty()) first = bytes;
    EXPECT_TRUE(bytes == first) << "output differs from lz4's";
  }
}

}  // namespace
}  // namespace meshfuse
