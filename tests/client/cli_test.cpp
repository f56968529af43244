// The meshfuse command line, end to end: help, exit codes and one-line errors for every bad
// input and bad option, no output (and no temporary file) after a failure, and a real run on
// two small overlapping grids with its PLY columns, its --stats-json and its --ascii twin.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "meshfuse/io/ply_reader.h"
#include "support/cli_expectations.h"
#include "support/test_paths.h"

namespace meshfuse {
namespace {

namespace fs = std::filesystem;
using testing::CommandResult;
using testing::describe;
using testing::expectOneLineFailure;
using testing::fixture;
using testing::provenanceFaces;
using testing::folderListing;
using testing::runMeshfuse;
using testing::scratchDir;
using testing::slurp;

std::string gridA() { return fixture("good/grid_a.ply"); }
std::string gridB() { return fixture("good/grid_b.ply"); }

TEST(Cli, HelpListsEveryOption) {
  const CommandResult top = runMeshfuse({"--help"});
  EXPECT_EQ(top.exit_code, 0) << top.err;
  EXPECT_NE(top.out.find("fuse"), std::string::npos) << top.out;

  const CommandResult fuse = runMeshfuse({"fuse", "--help"});
  EXPECT_EQ(fuse.exit_code, 0) << fuse.err;
  for (const char* option : {"--output",
                             "--conf",
                             "--min-gap",
                             "--max-gap",
                             "--preset",
                             "--weights",
                             "--reduce-rule",
                             "--stats-json",
                             "--ascii",
                             "--quiet",
                             "--tile-size",
                             "--tile-origin",
                             "--halo",
                             "--threads",
                             "--store",
                             "--store-above",
                             "--store-compression",
                             "--tiles-dir",
                             "--stream-ptx",
                             "--stream-ply",
                             "--in-flight",
                             "--quality-rings",
                             "--mesh-max-edge"})
    EXPECT_NE(fuse.out.find(option), std::string::npos) << option << " missing from\n" << fuse.out;
  EXPECT_TRUE(fuse.err.empty()) << fuse.err;

  const CommandResult version = runMeshfuse({"--version"});
  EXPECT_EQ(version.exit_code, 0);
  EXPECT_NE(version.out.find("meshfuse"), std::string::npos);
}

TEST(Cli, EveryBadInputFailsWithOneLineNamingIt) {
  const std::string dir = scratchDir();
  const std::string out = dir + "/out.ply";
  size_t files = 0;
  for (const auto& entry : fs::directory_iterator(fixture("bad"))) {
    if (entry.path().extension() != ".ply") continue;
    ++files;
    const std::string bad = entry.path().string();
    const std::string name = entry.path().filename().string();
    SCOPED_TRACE(name);
    // The bad file first, and after a good one (so it fails after a successful read).
    expectOneLineFailure({"fuse", "-o", out, bad, gridA()}, 2, {name}, dir);
    expectOneLineFailure({"fuse", "-o", out, gridA(), bad}, 2, {name}, dir);
    // Out of core, every PLY mesh streamed: the same failure, and the store (kept to resume)
    // holds no spill.
    const std::string store = dir + "/store";
    expectOneLineFailure({"fuse", "-o", out, "--store", store, "--stream-ply", "0", gridA(), bad},
                         2, {name}, dir, {"store"});
    EXPECT_FALSE(fs::exists(store + "/mesh-vertices.bin"));
    EXPECT_FALSE(fs::exists(store + "/mesh-faces.bin"));
    fs::remove_all(store);
  }
  EXPECT_GE(files, 24u);
}

TEST(Cli, BadConfFailsWithOneLineNamingIt) {
  const std::string dir = scratchDir();
  const std::string out = dir + "/out.ply";
  const std::pair<const char*, const char*> confs[] = {{"conf_bad_number.conf", "line 3"},
                                                       {"conf_short_line.conf", "line 3"},
                                                       {"conf_zero_quaternion.conf", "line 3"},
                                                       {"conf_no_bmesh.conf", "no 'bmesh' lines"}};
  for (const auto& [conf, where] : confs) {
    SCOPED_TRACE(conf);
    expectOneLineFailure(
        {"fuse", "--conf", fixture(std::string("bad/") + conf), "-o", out, gridA(), gridB()}, 2,
        {conf, where}, dir);
  }
  expectOneLineFailure({"fuse", "--conf", dir + "/absent.conf", "-o", out, gridA(), gridB()}, 2,
                       {"absent.conf"}, dir);
}

TEST(Cli, MissingOrUnregisteredInputsAndTooFewInputs) {
  const std::string dir = scratchDir();
  const std::string out_dir = dir + "/out";
  fs::create_directories(out_dir);
  const std::string out = out_dir + "/out.ply";
  expectOneLineFailure({"fuse", "-o", out, dir + "/missing_scan.ply", gridA()}, 2,
                       {"missing_scan.ply"}, out_dir);
  expectOneLineFailure({"fuse", "-o", out, gridA(), dir + "/missing_scan.ply"}, 2,
                       {"missing_scan.ply"}, out_dir);

  // In the .conf's folder under another name: not listed there.
  const std::string unlisted = dir + "/unlisted_scan.ply";
  fs::copy_file(gridA(), unlisted);
  expectOneLineFailure({"fuse", "--conf", fixture("good/grids.conf"), "-o", out, gridA(), unlisted},
                       2, {"unlisted_scan.ply", "not listed"}, out_dir);

  expectOneLineFailure({"fuse", "-o", out, gridA()}, 2, {"at least two scans"}, out_dir);
  expectOneLineFailure({"fuse", "-o", out}, 2, {"at least two scans"}, out_dir);
}

TEST(Cli, BadOptionsFailWithOneLine) {
  const std::string dir = scratchDir();
  const std::string out = dir + "/out.ply";
  const std::vector<std::pair<std::vector<std::string>, std::vector<std::string>>> cases = {
      {{"--preset", "nope"}, {"--preset", "nope"}},
      {{"--weights", "area=-1"}, {"--weights", "area", "-1"}},
      {{"--weights", "bogus=1"}, {"--weights", "bogus"}},
      {{"--weights", "area"}, {"--weights", "area"}},
      {{"--reduce-rule", "x"}, {"--reduce-rule", "'x'"}},
      {{"--min-gap", "-1"}, {"--min-gap", "-1"}},
      {{"--min-gap", "abc"}, {"--min-gap", "abc"}},
      {{"--max-gap", "0"}, {"--max-gap"}},
      {{"--normal-angle", "200"}, {"--normal-angle", "200"}},
      {{"--preset", "bunny", "--weights", "area=1"}, {"--weights", "--preset"}},
      {{"--no-such-option"}, {"--no-such-option"}},
      {{"--threads", "0"}, {"--threads", "0"}},
      {{"--tile-size", "-1"}, {"--tile-size", "-1"}},
      {{"--halo", "-0.5"}, {"--halo", "-0.5"}},
      {{"--tile-origin", "1,2"}, {"--tile-origin", "'1,2'"}},
      {{"--tile-origin", "1,2,nan"}, {"--tile-origin", "'1,2,nan'"}},
      {{"--tile-origin", "1,2,3,4"}, {"--tile-origin", "'1,2,3,4'"}},
      {{"--store-compression", "snappy"}, {"--store-compression", "'snappy'"}},
      {{"--mesh-max-edge", "-0.1"}, {"--mesh-max-edge", "-0.1"}},
  };
  for (const auto& [extra, mention] : cases) {
    std::vector<std::string> args = {"fuse", "-o", out};
    args.insert(args.end(), extra.begin(), extra.end());
    args.push_back(gridA());
    args.push_back(gridB());
    SCOPED_TRACE(extra[0] + " " + (extra.size() > 1 ? extra[1] : ""));
    expectOneLineFailure(args, 2, mention, dir);
  }
  expectOneLineFailure({"fuse", gridA(), gridB()}, 2, {"--output"}, dir);
  // An edge cap below the grids' 1.4 mm diagonals leaves the first input nothing, in core and
  // out of the store alike.
  for (const bool stored : {false, true}) {
    std::vector<std::string> args = {"fuse", "-o", out, "--mesh-max-edge", "0.0012"};
    if (stored) args.insert(args.end(), {"--store", dir + "/store"});
    args.push_back(gridA());
    args.push_back(gridB());
    SCOPED_TRACE(stored ? "stored" : "in core");
    expectOneLineFailure(args, 2, {"grid_a.ply", "no triangles left", "all 200 dropped"}, dir,
                         stored ? std::vector<std::string>{"store"} : std::vector<std::string>{});
  }
  std::filesystem::remove_all(dir + "/store");
  expectOneLineFailure({}, 2, {"subcommand"}, dir);
}

TEST(Cli, OutputInAMissingFolderFailsWithoutAFile) {
  const std::string dir = scratchDir();
  expectOneLineFailure({"fuse", "-o", dir + "/no_such_folder/out.ply", gridA(), gridB()}, -1,
                       {"no_such_folder/out.ply"}, dir);
}

TEST(Cli, OutputOverwritingAnInputIsRefused) {
  const std::string dir = scratchDir();
  const std::string a = dir + "/a.ply", b = dir + "/b.ply";
  fs::copy_file(gridA(), a);
  fs::copy_file(gridB(), b);
  const std::string before = slurp(a);
  expectOneLineFailure({"fuse", "-o", a, a, b}, 2, {"a.ply", "overwrite an input"}, dir,
                       {"a.ply", "b.ply"});
  // Named another way, still the same file.
  expectOneLineFailure({"fuse", "-o", dir + "/./b.ply", a, b}, 2, {"overwrite an input"}, dir,
                       {"a.ply", "b.ply"});
  EXPECT_EQ(slurp(a), before);
}

TEST(Cli, OutputOrStatsOverwritingTheConfOrAnInputIsRefused) {
  const std::string dir = scratchDir();
  fs::copy_file(gridA(), dir + "/grid_a.ply");
  fs::copy_file(gridB(), dir + "/grid_b.ply");
  fs::copy_file(fixture("good/grids.conf"), dir + "/grids.conf");
  const std::string conf = dir + "/grids.conf", a = dir + "/grid_a.ply";
  const std::string conf_before = slurp(conf), a_before = slurp(a);
  const std::vector<std::string> all = {"grid_a.ply", "grid_b.ply", "grids.conf"};
  expectOneLineFailure({"fuse", "--conf", conf, "-o", conf}, 2, {"grids.conf", "--conf file"}, dir,
                       all);
  expectOneLineFailure({"fuse", "--conf", conf, "-o", dir + "/out.ply", "--stats-json", conf}, 2,
                       {"--stats-json", "--conf file"}, dir, all);
  expectOneLineFailure({"fuse", "--conf", conf, "-o", dir + "/out.ply", "--stats-json", a}, 2,
                       {"--stats-json", "overwrite an input"}, dir, all);
  expectOneLineFailure(
      {"fuse", "--conf", conf, "-o", dir + "/out.ply", "--stats-json", dir + "/./out.ply"}, 2,
      {"same file"}, dir, all);
  EXPECT_EQ(slurp(conf), conf_before);
  EXPECT_EQ(slurp(a), a_before);
}

// ---- a successful run ----------------------------------------------------------------------

uint64_t cyclicKey(uint32_t a, uint32_t b, uint32_t c) {
  const uint32_t m = std::min({a, b, c});
  const uint32_t x = m == a ? b : m == b ? c : a;
  const uint32_t y = m == a ? c : m == b ? a : b;
  return (uint64_t{m} << 42) | (uint64_t{x} << 21) | y;
}

struct RunOutput {
  ScanMesh mesh;
  nlohmann::json stats;
};

// Runs fuse on the two grids; checks what every output must satisfy.
RunOutput runOnGrids(const std::string& dir, const std::string& name, bool ascii,
                     const std::vector<std::string>& extra = {}) {
  RunOutput r;
  const std::string out = dir + "/" + name + ".ply";
  const std::string json = dir + "/" + name + ".json";
  std::vector<std::string> args = {"fuse", "-q", "-o", out, "--stats-json", json, gridA(), gridB()};
  if (ascii) args.push_back("--ascii");
  args.insert(args.end(), extra.begin(), extra.end());
  const CommandResult run = runMeshfuse(args);
  EXPECT_EQ(run.exit_code, 0) << describe(args, run);
  EXPECT_TRUE(run.err.empty()) << "-q must keep stderr quiet: " << run.err;
  EXPECT_TRUE(run.out.empty()) << run.out;
  const std::string bytes = slurp(out);
  EXPECT_EQ(
      bytes.rfind(ascii ? "ply\nformat ascii 1.0\n" : "ply\nformat binary_little_endian 1.0\n", 0),
      0u);
  auto mesh = readPly(out);
  EXPECT_TRUE(mesh.isOk()) << mesh.status().message();
  if (mesh.isOk()) r.mesh = std::move(mesh).value();
  r.stats = nlohmann::json::parse(slurp(json), nullptr, /*allow_exceptions=*/false);
  EXPECT_FALSE(r.stats.is_discarded()) << slurp(json);
  return r;
}

TEST(Cli, FusesTwoGridsIntoAPlyWithProvenance) {
  const std::string dir = scratchDir();
  const RunOutput run = runOnGrids(dir, "fused", /*ascii=*/false);
  const ScanMesh& out = run.mesh;
  std::vector<ScanMesh> in;
  for (const auto& p : {gridA(), gridB()}) {
    auto m = readPly(p);
    ASSERT_TRUE(m.isOk()) << m.status().message();
    in.push_back(std::move(m).value());
  }

  // Columns: x y z scan_id source_vertex; faces vertex_indices + scan_id.
  ASSERT_GT(out.vertexCount(), 0u);
  for (int a = 0; a < 3; ++a) EXPECT_EQ(out.position_type[a], ScalarType::kFloat32);
  ASSERT_EQ(out.attributes.size(), 2u);
  EXPECT_EQ(out.attributes[0].name, "scan_id");
  EXPECT_EQ(out.attributes[1].name, "source_vertex");
  ASSERT_EQ(out.face_attributes.size(), 1u);
  EXPECT_EQ(out.face_attributes[0].name, "scan_id");
  const AttributeColumn& vscan = out.attributes[0];
  const AttributeColumn& vsrc = out.attributes[1];
  const AttributeColumn& fscan = out.face_attributes[0];
  ASSERT_EQ(fscan.size(), out.triangles.size());

  // Every vertex is the input vertex it names, bit for bit.
  for (uint32_t v = 0; v < out.vertexCount(); ++v) {
    const auto s = static_cast<uint32_t>(vscan.value(v));
    const auto i = static_cast<uint32_t>(vsrc.value(v));
    ASSERT_LT(s, 2u);
    ASSERT_LT(i, in[s].vertexCount());
    EXPECT_EQ(std::memcmp(&out.positions[v], &in[s].positions[i], sizeof(Vec3)), 0) << v;
  }
  // Every face tagged with an input is a face of that input; count them per input.
  std::set<uint64_t> input_faces[2];
  for (int s = 0; s < 2; ++s)
    for (const Triangle& t : in[s].triangles) input_faces[s].insert(cyclicKey(t[0], t[1], t[2]));
  uint64_t per_scan[2] = {0, 0}, created = 0;
  for (size_t f = 0; f < out.triangles.size(); ++f) {
    const int s = static_cast<int>(fscan.value(f));
    const Triangle& t = out.triangles[f];
    if (s < 0) {
      EXPECT_EQ(s, -1);
      ++created;
      continue;
    }
    ASSERT_LT(s, 2);
    ++per_scan[s];
    for (uint32_t v : t) EXPECT_EQ(vscan.value(v), s) << "face " << f;
    const auto src = [&](int k) { return static_cast<uint32_t>(vsrc.value(t[k])); };
    EXPECT_TRUE(input_faces[s].count(cyclicKey(src(0), src(1), src(2))))
        << "face " << f << " is not a face of input " << s;
  }
  // Half overlapping grids: both inputs keep faces.
  EXPECT_GT(per_scan[0], 0u);
  EXPECT_GT(per_scan[1], 0u);

  // The stats describe this very output.
  const nlohmann::json& j = run.stats;
  ASSERT_TRUE(j.contains("inputs") && j["inputs"].is_array());
  ASSERT_EQ(j["inputs"].size(), 2u);
  const std::string files[] = {gridA(), gridB()};
  for (size_t s = 0; s < 2; ++s) {
    const auto& i = j["inputs"][s];
    EXPECT_EQ(i.at("file"), files[s]);
    EXPECT_EQ(i.at("triangles"), 200);
    ASSERT_TRUE(i.at("deleted").is_number_unsigned());
    EXPECT_EQ(i.at("kept"), per_scan[s]);
    EXPECT_EQ(i.at("kept").get<uint64_t>() + i.at("deleted").get<uint64_t>() +
                  i.at("dropped_bow_tie").get<uint64_t>(),
              i.at("triangles").get<uint64_t>());
  }
  EXPECT_GT(
      j["inputs"][1].at("deleted").get<uint64_t>() + j["inputs"][0].at("deleted").get<uint64_t>(),
      0u)
      << "the overlap must make some faces redundant";
  for (const char* k : {"seeds", "stitched"})
    EXPECT_TRUE(j.at("created").at(k).is_number_unsigned()) << k;
  for (const char* k : {"before", "after"})
    EXPECT_TRUE(j.at("border_edges").at(k).is_number_unsigned()) << k;
  for (const char* k : {"read", "triangulate", "reduce", "merge", "write"}) {
    ASSERT_TRUE(j.at("seconds").at(k).is_number()) << k;
    EXPECT_GE(j["seconds"][k].get<double>(), 0) << k;
    EXPECT_LT(j["seconds"][k].get<double>(), 60) << k;
  }
  EXPECT_EQ(j.at("output").at("faces"), out.triangles.size());
  EXPECT_EQ(j.at("output").at("vertices"), out.vertexCount());
  EXPECT_EQ(per_scan[0] + per_scan[1] + created, out.triangles.size());
}

// The output's faces as provenance triples (scan_id, source_vertex per corner), rotated to
// start at the smallest, with the face's scan_id.
TEST(Cli, TiledFusionWritesTheSameMesh) {
  const std::string dir = scratchDir();
  const RunOutput whole = runOnGrids(dir, "whole", false);
  // 5 mm tiles cut the 10 mm grids' overlap; 2 threads.
  const RunOutput tiled =
      runOnGrids(dir, "tiled", false, {"--tile-size", "0.005", "--threads", "2"});
  ASSERT_GT(whole.mesh.triangles.size(), 0u);
  EXPECT_EQ(provenanceFaces(tiled.mesh), provenanceFaces(whole.mesh));
  EXPECT_EQ(tiled.mesh.vertexCount(), whole.mesh.vertexCount());
  ASSERT_TRUE(tiled.stats.contains("tiles"));
  EXPECT_GT(tiled.stats["tiles"]["tiles"].get<int>(), 1);
  EXPECT_EQ(tiled.stats["tiles"]["threads"].get<int>(), 2);
  // Each run after a tile's first, by its reason.
  const nlohmann::json& by = tiled.stats["tiles"]["widened_by"];
  EXPECT_EQ(by["reduce"].get<int>() + by["merge_edge"].get<int>() + by["blind_gap"].get<int>(),
            tiled.stats["tiles"]["runs"].get<int>() - tiled.stats["tiles"]["tiles"].get<int>());
  EXPECT_LE(tiled.stats["tiles"]["loaded_discarded"].get<int>(),
            tiled.stats["tiles"]["loaded"].get<int>());
  // The tile runs' thread-seconds by step: none negative, reduce's and merge's some, all
  // together within the run's wall time on each thread (store: 0 in memory).
  const nlohmann::json& spent = tiled.stats["tiles"]["thread_seconds"];
  double spent_sum = 0;
  for (const char* k :
       {"load", "gather", "wait", "prepare", "reduce", "check", "merge", "emit", "store"}) {
    ASSERT_TRUE(spent.at(k).is_number()) << k;
    EXPECT_GE(spent[k].get<double>(), 0) << k;
    spent_sum += spent[k].get<double>();
  }
  EXPECT_GT(spent["reduce"].get<double>(), 0);
  EXPECT_GT(spent["merge"].get<double>(), 0);
  EXPECT_EQ(spent["store"].get<double>(), 0);
  EXPECT_LE(spent_sum, 2 * tiled.stats["seconds"]["total"].get<double>());
  // --in-flight: the most loaded by the tiles fusing at once; with room for one triangle, one
  // tile at a time, and the same faces.
  EXPECT_GE(tiled.stats["tiles"]["loaded_in_flight"].get<uint64_t>(),
            tiled.stats["tiles"]["max_loaded"].get<uint64_t>());
  const RunOutput one_by_one = runOnGrids(
      dir, "one_by_one", false, {"--tile-size", "0.005", "--threads", "2", "--in-flight", "1e-6"});
  EXPECT_EQ(provenanceFaces(one_by_one.mesh), provenanceFaces(whole.mesh));
  EXPECT_EQ(one_by_one.stats["tiles"]["loaded_in_flight"],
            one_by_one.stats["tiles"]["max_loaded"]);
  // The tiles that loaded the most: five (or every tile), most first, the first one's load
  // the largest of any run, each run after a tile's first with its reason.
  const nlohmann::json& largest = tiled.stats["tiles"]["largest"];
  ASSERT_TRUE(largest.is_array());
  EXPECT_EQ(largest.size(), std::min<size_t>(5, tiled.stats["tiles"]["tiles"].get<size_t>()));
  ASSERT_FALSE(largest.empty());
  EXPECT_EQ(largest[0]["loaded"], tiled.stats["tiles"]["max_loaded"]);
  for (size_t k = 0; k < largest.size(); ++k) {
    const nlohmann::json& t = largest[k];
    if (k > 0) {
      EXPECT_LE(t["loaded"].get<uint64_t>(), largest[k - 1]["loaded"].get<uint64_t>());
    }
    EXPECT_EQ(t["tile"].size(), 3u);
    EXPECT_GE(t["runs"].get<int>(), 1);
    EXPECT_GE(t["halo"].get<double>(), tiled.stats["tiles"]["halo"].get<double>());
    // Per side (-x -y -z +x +y +z), the widest being "halo".
    ASSERT_EQ(t["halo_sides"].size(), 6u);
    double widest = 0;
    for (const nlohmann::json& side : t["halo_sides"]) {
      EXPECT_GE(side.get<double>(), tiled.stats["tiles"]["halo"].get<double>());
      widest = std::max(widest, side.get<double>());
    }
    EXPECT_EQ(widest, t["halo"].get<double>());
    EXPECT_LE(t["owned"].get<uint64_t>(), t["loaded"].get<uint64_t>());
    const nlohmann::json& w = t["widened_by"];
    EXPECT_EQ(w["reduce"].get<int>() + w["merge_edge"].get<int>() + w["blind_gap"].get<int>(),
              t["runs"].get<int>() - 1);
  }
  EXPECT_EQ(tiled.stats["output"]["faces"], whole.stats["output"]["faces"]);
  EXPECT_FALSE(whole.stats.contains("tiles"));
  // Tiles of 0.5 mm: some hold no input triangle, only part of the gap merge closes.
  const RunOutput tiny = runOnGrids(dir, "tiny", false, {"--tile-size", "0.0005"});
  EXPECT_EQ(provenanceFaces(tiny.mesh), provenanceFaces(whole.mesh));
  // The lattice's origin: chosen (a multiple of a sixteenth of the tile), or given.
  for (int a = 0; a < 3; ++a) {
    const double k = tiled.stats["tiles"]["origin"][a].get<double>() / 0.005 * 16;
    EXPECT_NEAR(k, std::round(k), 1e-9) << a;
  }
  const RunOutput shifted = runOnGrids(
      dir, "shifted", false, {"--tile-size", "0.005", "--tile-origin", "0.001,-2,0.0037"});
  EXPECT_EQ(provenanceFaces(shifted.mesh), provenanceFaces(whole.mesh));
  EXPECT_EQ(shifted.stats["tiles"]["origin"], nlohmann::json::parse("[0.001, -2, 0.0037]"));
  // Out of core, the grids streamed or loaded whole: the same bytes.
  const RunOutput stored =
      runOnGrids(dir, "stored", false, {"--tile-size", "0.005", "--store", dir + "/store_whole"});
  const RunOutput streamed =
      runOnGrids(dir, "streamed", false,
                 {"--tile-size", "0.005", "--store", dir + "/store_streamed", "--stream-ply", "0"});
  EXPECT_EQ(provenanceFaces(stored.mesh), provenanceFaces(whole.mesh));
  EXPECT_EQ(stored.stats["store"]["meshes_streamed"], 0);
  EXPECT_EQ(streamed.stats["store"]["meshes_streamed"], 2);
  EXPECT_TRUE(slurp(dir + "/streamed.ply") == slurp(dir + "/stored.ply"));
}

TEST(Cli, FacesReachingFarBeyondTheHaloGetANoteAndTheEdgeCapDropsThem) {
  // grid_a with a triangle 1 m long of its own, beside it: it reaches about 0.665 m beyond its
  // 3 mm tile (from its centroid at x = 0.633 to x = 1.3), 27 times the 2.5 cm halo.
  const std::string dir = scratchDir();
  const std::string long_ply = fixture("good/grid_a_fin.ply");
  auto run = [&](const std::string& name, std::vector<std::string> extra) {
    std::vector<std::string> args = {"fuse",
                                     "-o",
                                     dir + "/" + name + ".ply",
                                     "--stats-json",
                                     dir + "/" + name + ".json",
                                     "--tile-size",
                                     "0.003"};
    args.insert(args.end(), extra.begin(), extra.end());
    args.push_back(long_ply);
    args.push_back(gridB());
    const CommandResult r = runMeshfuse(args);
    EXPECT_EQ(r.exit_code, 0) << describe(args, r);
    return std::pair{r, nlohmann::json::parse(slurp(dir + "/" + name + ".json"))};
  };
  for (const auto& [name, extra] :
       {std::pair{std::string("threads"), std::vector<std::string>{"--threads", "2"}},
        std::pair{std::string("stored"), std::vector<std::string>{"--store", dir + "/store"}}}) {
    SCOPED_TRACE(name);
    const auto [r, stats] = run(name, extra);
    EXPECT_NE(r.err.find("note: input faces reach up to 0.66"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("--mesh-max-edge"), std::string::npos) << r.err;
    EXPECT_NEAR(stats["tiles"]["max_reach"].get<double>(), 1.3 - 1.9 / 3, 0.0031);
    // Quiet: nothing.
    std::vector<std::string> quiet = extra;
    quiet.push_back("-q");
    fs::remove_all(dir + "/store");
    EXPECT_EQ(run(name + "_quiet", quiet).first.err, "");
    // Capped: the long triangle goes, and with it the note.
    std::vector<std::string> capped = extra;
    capped.insert(capped.end(), {"--mesh-max-edge", "0.01"});
    fs::remove_all(dir + "/store");
    const auto [c, cstats] = run(name + "_capped", capped);
    EXPECT_EQ(c.err.find("note:"), std::string::npos) << c.err;
    EXPECT_LT(cstats["tiles"]["max_reach"].get<double>(), 0.0015);
    EXPECT_EQ(cstats["inputs"][0]["repaired_dropped"], 1);
    EXPECT_EQ(cstats["inputs"][0]["triangles"], 200);
    EXPECT_EQ(cstats["options"]["mesh_max_edge"], 0.01);
    fs::remove_all(dir + "/store");
  }
}

TEST(Cli, AsciiOutputIsTheSameMesh) {
  const std::string dir = scratchDir();
  const RunOutput binary = runOnGrids(dir, "binary", false);
  const RunOutput ascii = runOnGrids(dir, "ascii", true);
  const ScanMesh& a = binary.mesh;
  const ScanMesh& b = ascii.mesh;
  ASSERT_GT(a.vertexCount(), 0u);
  ASSERT_EQ(b.vertexCount(), a.vertexCount());
  EXPECT_EQ(std::memcmp(a.positions.data(), b.positions.data(), a.positions.size() * sizeof(Vec3)),
            0);
  EXPECT_EQ(a.position_type, b.position_type);
  ASSERT_EQ(a.attributes.size(), b.attributes.size());
  for (size_t k = 0; k < a.attributes.size(); ++k) {
    EXPECT_EQ(a.attributes[k].name, b.attributes[k].name);
    EXPECT_EQ(a.attributes[k].type, b.attributes[k].type);
    EXPECT_EQ(a.attributes[k].bytes, b.attributes[k].bytes) << a.attributes[k].name;
  }
  EXPECT_EQ(a.triangles, b.triangles);
  ASSERT_EQ(a.face_attributes.size(), 1u);
  ASSERT_EQ(b.face_attributes.size(), 1u);
  EXPECT_EQ(a.face_attributes[0].bytes, b.face_attributes[0].bytes);
}

TEST(Cli, SummaryIsOneLineAndConfSuppliesTheInputs) {
  const std::string dir = scratchDir();
  const std::string out = dir + "/from_conf.ply";
  // No inputs on the command line: the .conf lists them (identity registration here).
  const std::vector<std::string> args = {"fuse", "--conf", fixture("good/grids.conf"), "-o", out};
  const CommandResult r = runMeshfuse(args);
  ASSERT_EQ(r.exit_code, 0) << describe(args, r);
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  EXPECT_EQ(r.err.rfind("meshfuse: 2 inputs, 400 triangles", 0), 0u) << r.err;
  EXPECT_NE(r.err.find("from_conf.ply"), std::string::npos) << r.err;
  auto mesh = readPly(out);
  ASSERT_TRUE(mesh.isOk()) << mesh.status().message();
  std::set<double> scans;
  const AttributeColumn* vscan = mesh->attribute("scan_id");
  ASSERT_TRUE(vscan);
  for (uint32_t v = 0; v < mesh->vertexCount(); ++v) scans.insert(vscan->value(v));
  EXPECT_EQ(scans, (std::set<double>{0, 1}));
  EXPECT_EQ(folderListing(dir), std::vector<std::string>{"from_conf.ply"});
}

}  // namespace
}  // namespace meshfuse
