// `meshfuse convert` and `meshfuse eval`, end to end, and `fuse` on a multi-scan PTX.
//  - convert: every PTX point with a return comes out with its scan_id and source_vertex (checked
//    against the PTX parsed here, independently of the reader) and its coordinates bit for bit;
//    faces as the triangulation makes them; every refusal is one line naming the file (and the
//    line), with no output and no temporary file left.
//  - eval: on a mesh and a scene written by the test, every printed and JSON number is exact;
//    bad scene files, meshes and stations fail with one line naming what is wrong.
//  - fuse on a two-scan PTX written by the test: every output vertex is a convert vertex with
//    the same provenance, and eval measures the fused floor to the offset the test gave it.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <tuple>

#include "meshfuse/fusion/fuse_scans.h"
#include "meshfuse/io/ply_reader.h"
#include "meshfuse/io/ptx.h"
#include "meshfuse/mesh/mesh_stats.h"
#include "meshfuse/scan/load_scan.h"
#include "meshfuse/scene/scene.h"
#include "support/cli_expectations.h"
#include "support/test_paths.h"

namespace meshfuse {
namespace {

namespace fs = std::filesystem;
using testing::CommandResult;
using testing::describe;
using testing::expectOneLineFailure;
using testing::folderListing;
using testing::slurp;
using testing::fixture;
using testing::runMeshfuse;
using testing::scratchDir;

const char* const kGoodPtx[] = {"single_scan_identity.ptx", "two_scans_georeferenced.ptx"};

void writeText(const std::string& path, const std::string& text) {
  std::ofstream(path, std::ios::binary) << text;
}

CommandResult runOk(const std::vector<std::string>& args) {
  const CommandResult r = runMeshfuse(args);
  EXPECT_EQ(r.exit_code, 0) << describe(args, r);
  return r;
}

ScanMesh readOutput(const std::string& path) {
  auto m = readPly(path);
  EXPECT_TRUE(m.isOk()) << m.status().message();
  return m.isOk() ? std::move(m).value() : ScanMesh{};
}

// ---- an independent PTX parse ---------------------------------------------------------------

struct ParsedPoint {
  uint32_t line_in_scan;  // 0-based among the scan's cols x rows point lines
  double x, y, z;         // as in the file (scanner-local)
  float intensity;
};
struct ParsedScan {
  bool identity = true;  // transform is the identity: world = file coordinates
  std::vector<ParsedPoint> returns;
};

std::vector<ParsedScan> parsePtx(const std::string& path) {
  std::istringstream in(slurp(path));
  std::vector<ParsedScan> scans;
  std::string line;
  const auto next = [&]() {
    std::getline(in, line);
    return line;
  };
  while (std::getline(in, line)) {
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    const unsigned long cols = std::stoul(line), rows = std::stoul(next());
    ParsedScan s;
    for (int k = 0; k < 4; ++k) next();  // scanner position and axes
    for (int r = 0; r < 4; ++r) {
      std::istringstream row(next());
      for (int c = 0; c < 4; ++c) {
        double v;
        row >> v;
        s.identity = s.identity && v == (r == c ? 1 : 0);
      }
    }
    for (uint32_t i = 0; i < cols * rows; ++i) {
      std::istringstream pt(next());
      std::string x, y, z, intensity;
      pt >> x >> y >> z >> intensity;
      ParsedPoint p{i, std::strtod(x.c_str(), nullptr), std::strtod(y.c_str(), nullptr),
                    std::strtod(z.c_str(), nullptr), std::strtof(intensity.c_str(), nullptr)};
      if (p.x != 0 || p.y != 0 || p.z != 0) s.returns.push_back(p);
    }
    scans.push_back(std::move(s));
  }
  return scans;
}

float floatAt(const AttributeColumn& c, size_t i) {
  float f;
  std::memcpy(&f, c.at(i), sizeof f);
  return f;
}

// Checks a convert output's vertex v against point `p` of scan `s` (reader's `scan`).
void expectVertexIs(const ScanMesh& out, uint32_t v, uint32_t s, const ParsedScan& parsed,
                    const ParsedPoint& p, const ScanMesh& scan, uint32_t i) {
  SCOPED_TRACE("vertex " + std::to_string(v) + " = scan " + std::to_string(s) + " point line " +
               std::to_string(p.line_in_scan));
  EXPECT_EQ(out.attribute("scan_id")->value(v), s);
  EXPECT_EQ(out.attribute("source_vertex")->value(v), p.line_in_scan);
  EXPECT_EQ(scan.sourceIndex(i), p.line_in_scan);
  EXPECT_EQ(std::memcmp(&out.positions[v], &scan.positions[i], sizeof(Vec3)), 0)
      << "not the reader's double bits";
  if (parsed.identity) {
    EXPECT_EQ(out.positions[v], Vec3(p.x, p.y, p.z));
  }
  EXPECT_EQ(floatAt(*out.attribute("intensity"), v), p.intensity);
}

// ---- convert ---------------------------------------------------------------------------------

TEST(ConvertPtx, PointsOnlyWritesEveryReturnWithItsProvenanceAndDoubleBits) {
  const std::string dir = scratchDir();
  for (const char* name : kGoodPtx) {
    SCOPED_TRACE(name);
    const std::string in = fixture(std::string("good/") + name);
    const auto parsed = parsePtx(in);
    auto scans = readPtxScans(in);
    ASSERT_TRUE(scans.isOk()) << scans.status().message();
    ASSERT_EQ(scans->size(), parsed.size());
    for (const bool ascii : {false, true}) {
      const std::string out = dir + "/" + name + (ascii ? ".ascii.ply" : ".ply");
      std::vector<std::string> args = {"convert", "-q", "--points-only", in, "-o", out};
      if (ascii) args.push_back("--ascii");
      const CommandResult r = runOk(args);
      EXPECT_TRUE(r.err.empty() && r.out.empty()) << describe(args, r);
      const std::string bytes = slurp(out);
      EXPECT_NE(bytes.find("property double x\nproperty double y\nproperty double z\n"),
                std::string::npos);
      const ScanMesh m = readOutput(out);
      for (ScalarType t : m.position_type) EXPECT_EQ(t, ScalarType::kFloat64);
      ASSERT_TRUE(m.attribute("scan_id") && m.attribute("source_vertex") &&
                  m.attribute("intensity"));
      EXPECT_EQ(m.attribute("intensity")->type, ScalarType::kFloat32);
      EXPECT_TRUE(m.triangles.empty());
      size_t returns = 0;
      for (const auto& s : parsed) returns += s.returns.size();
      ASSERT_EQ(m.vertexCount(), returns);
      // Ordered by (scan_id, source_vertex): the returns in file order.
      uint32_t v = 0;
      for (uint32_t s = 0; s < parsed.size(); ++s) {
        ASSERT_EQ((*scans)[s].vertexCount(), parsed[s].returns.size());
        for (uint32_t i = 0; i < parsed[s].returns.size(); ++i, ++v)
          expectVertexIs(m, v, s, parsed[s], parsed[s].returns[i], (*scans)[s], i);
      }
      // Colour: a column wherever one scan has it, zero for the scans without.
      const bool rgb = (*scans)[0].attribute("red") != nullptr;
      EXPECT_EQ(m.attribute("red") != nullptr, rgb);
      if (rgb) {
        v = 0;
        for (uint32_t s = 0; s < scans->size(); ++s)
          for (uint32_t i = 0; i < (*scans)[s].vertexCount(); ++i, ++v)
            for (const char* c : {"red", "green", "blue"}) {
              const AttributeColumn* want = (*scans)[s].attribute(c);
              EXPECT_EQ(m.attribute(c)->value(v), want ? want->value(i) : 0) << c << " " << v;
            }
      }
    }
  }
}

// The faces are the range grid's triangulation after the input repair, as `fuse` sees them.
TEST(ConvertPtx, FacesAreTheTriangulatedGridWithOnlyTheirVertices) {
  const std::string dir = scratchDir();
  const std::string in = fixture("good/single_scan_identity.ptx");
  const std::string out = dir + "/faces.ply";
  const CommandResult r = runOk({"convert", in, "-o", out});
  EXPECT_EQ(r.err.rfind("meshfuse: 1 scan; wrote " + out, 0), 0u) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  const ScanMesh m = readOutput(out);
  auto scans = loadScans(in, LoadOptions{});
  ASSERT_TRUE(scans.isOk()) << scans.status().message();
  ASSERT_EQ(scans->size(), 1u);
  ScanMesh& want = (*scans)[0];
  repairInputMesh(want);
  ASSERT_GT(want.triangles.size(), 0u);
  ASSERT_EQ(m.triangles.size(), want.triangles.size());
  const AttributeColumn* fscan = m.faceAttribute("scan_id");
  ASSERT_TRUE(fscan);
  const AttributeColumn* src = m.attribute("source_vertex");
  ASSERT_TRUE(src);
  std::set<uint32_t> used;
  for (size_t f = 0; f < m.triangles.size(); ++f) {
    EXPECT_EQ(fscan->value(f), 0);
    for (int k = 0; k < 3; ++k) {
      used.insert(m.triangles[f][k]);
      EXPECT_EQ(src->value(m.triangles[f][k]), want.sourceIndex(want.triangles[f][k]));
    }
  }
  EXPECT_EQ(used.size(), m.vertexCount()) << "only vertices of faces are written";
  // Vertex by vertex, the point its provenance names.
  const auto parsed = parsePtx(in);
  for (uint32_t v = 0; v < m.vertexCount(); ++v) {
    const auto source = static_cast<uint32_t>(src->value(v));
    const auto it = std::find_if(parsed[0].returns.begin(), parsed[0].returns.end(),
                                 [&](const ParsedPoint& p) { return p.line_in_scan == source; });
    ASSERT_NE(it, parsed[0].returns.end()) << "source_vertex " << source << " is no return";
    const auto i = static_cast<uint32_t>(it - parsed[0].returns.begin());
    expectVertexIs(m, v, 0, parsed[0], *it, want, i);
  }
}

// A scan the grid gives no triangle (scan #1 of the fixture: one column) cannot be converted
// with faces, as `fuse` could not use it; --points-only still converts it (above).
TEST(ConvertPtx, ScanWithoutTrianglesIsRefusedUnlessPointsOnly) {
  const std::string dir = scratchDir();
  expectOneLineFailure(
      {"convert", fixture("good/two_scans_georeferenced.ptx"), "-o", dir + "/out.ply"}, 2,
      {"two_scans_georeferenced.ptx#1", "no triangles"}, dir);
}

TEST(ConvertPly, MeshComesOutWithProvenanceAndTheSameBits) {
  const std::string dir = scratchDir();
  const std::string in = fixture("good/grid_a.ply");
  const ScanMesh src = readOutput(in);
  for (const bool with_conf : {false, true}) {
    SCOPED_TRACE(with_conf ? "with the .conf (identity)" : "alone");
    const std::string out = dir + (with_conf ? "/conf.ply" : "/plain.ply");
    std::vector<std::string> args = {"convert", "-q", in, "-o", out};
    if (with_conf) args.insert(args.begin() + 1, {"--conf", fixture("good/grids.conf")});
    runOk(args);
    const ScanMesh m = readOutput(out);
    ASSERT_EQ(m.vertexCount(), src.vertexCount());
    EXPECT_EQ(m.position_type, src.position_type);
    EXPECT_EQ(
        std::memcmp(m.positions.data(), src.positions.data(), src.positions.size() * sizeof(Vec3)),
        0);
    for (uint32_t v = 0; v < m.vertexCount(); ++v) {
      EXPECT_EQ(m.attribute("scan_id")->value(v), 0);
      EXPECT_EQ(m.attribute("source_vertex")->value(v), v);
    }
    EXPECT_EQ(m.triangles, src.triangles);
    EXPECT_EQ(m.faceAttribute("scan_id")->size(), src.triangles.size());
  }
}

TEST(ConvertPly, TheEdgeCapDropsTheFacesFuseDrops) {
  // grid_a with a 1 m triangle beside it: kept without a cap, dropped with one (and its
  // vertices, used by no face, not written), as `fuse --mesh-max-edge` drops it.
  const std::string dir = scratchDir();
  const std::string in = fixture("good/grid_a_fin.ply");
  const ScanMesh src = readOutput(in);
  ASSERT_EQ(src.triangles.size(), 201u);
  const std::string plain = dir + "/plain.ply", capped = dir + "/capped.ply";
  runOk({"convert", "-q", in, "-o", plain});
  EXPECT_EQ(readOutput(plain).triangles, src.triangles);
  const CommandResult r = runOk({"convert", in, "-o", capped, "--mesh-max-edge", "0.5"});
  EXPECT_NE(r.err.find("200 faces, 1 dropped before fusing"), std::string::npos) << r.err;
  const ScanMesh m = readOutput(capped);
  EXPECT_EQ(m.vertexCount(), 121u);
  EXPECT_EQ(m.triangles, std::vector<Triangle>(src.triangles.begin(), src.triangles.end() - 1));
  expectOneLineFailure({"convert", in, "-o", dir + "/bad.ply", "--mesh-max-edge", "-1"}, 2,
                       {"--mesh-max-edge"}, dir, {"capped.ply", "plain.ply"});
}

TEST(ConvertRefuses, MissingAndMalformedInputsWithOneLineAndNoFile) {
  const std::string dir = scratchDir();
  const std::string out_dir = dir + "/out";
  fs::create_directories(out_dir);
  const std::string out = out_dir + "/out.ply";
  for (const char* missing : {"/missing_scan.ptx", "/missing_scan.ply"})
    expectOneLineFailure({"convert", dir + missing, "-o", out}, 2, {dir + missing}, out_dir);
  // Every malformed PTX: its error names the file and the line.
  size_t files = 0;
  for (const auto& entry : fs::directory_iterator(fixture("bad"))) {
    if (entry.path().extension() != ".ptx") continue;
    ++files;
    SCOPED_TRACE(entry.path().filename().string());
    expectOneLineFailure({"convert", entry.path().string(), "-o", out}, 2,
                         {entry.path().string() + ": line "}, out_dir);
    expectOneLineFailure({"convert", "--points-only", entry.path().string(), "-o", out}, 2,
                         {entry.path().string() + ": line "}, out_dir);
  }
  EXPECT_GE(files, 20u);
  // A few exactly.
  const std::pair<const char*, const char*> exact[] = {
      {"point_nan.ptx", "line 13: NaN or infinite coordinate x 'nan'"},
      {"truncated_scan.ptx", "line 27: truncated"},
      {"header_cols_zero.ptx", "line 1: scan #0 header: column count is 0"},
      {"rgb_out_of_range.ptx", "line 12: colour value '256' outside 0..255"}};
  for (const auto& [file, message] : exact) {
    const std::string path = fixture(std::string("bad/") + file);
    expectOneLineFailure({"convert", path, "-o", out}, 2, {path + ": " + message}, out_dir);
  }
  expectOneLineFailure({"convert", fixture("bad/nan_coordinate.ply"), "-o", out}, 2,
                       {"nan_coordinate.ply"}, out_dir);
}

TEST(ConvertRefuses, OverwritingItsInputOrConf) {
  const std::string dir = scratchDir();
  const std::string ptx = dir + "/in.ptx", ply = dir + "/grid_a.ply", conf = dir + "/grids.conf";
  fs::copy_file(fixture("good/single_scan_identity.ptx"), ptx);
  fs::copy_file(fixture("good/grid_a.ply"), ply);
  fs::copy_file(fixture("good/grids.conf"), conf);
  fs::copy_file(fixture("good/grid_b.ply"), dir + "/grid_b.ply");
  const std::vector<std::string> all = {"grid_a.ply", "grid_b.ply", "grids.conf", "in.ptx"};
  const std::string before = slurp(ptx);
  expectOneLineFailure({"convert", ptx, "-o", ptx}, 2, {"in.ptx", "overwrite the input"}, dir, all);
  expectOneLineFailure({"convert", ptx, "-o", dir + "/./in.ptx"}, 2, {"overwrite the input"}, dir,
                       all);
  EXPECT_EQ(slurp(ptx), before);
  expectOneLineFailure({"convert", "--conf", conf, ply, "-o", conf}, 2,
                       {"grids.conf", "overwrite the --conf"}, dir, all);
  // A .conf registers PLY inputs only; with a PTX it would silently do nothing.
  expectOneLineFailure({"convert", "--conf", conf, ptx, "-o", dir + "/x.ply"}, 2,
                       {"--conf", "in.ptx"}, dir, all);
  expectOneLineFailure({"convert", ptx, "-o", dir + "/no_such_folder/x.ply"}, 1,
                       {"no_such_folder/x.ply"}, dir, all);
}

TEST(ConvertAndEval, HelpNamesEveryOption) {
  const CommandResult convert = runOk({"convert", "--help"});
  for (const char* option : {"--output", "--conf", "--points-only", "--ascii", "--max-edge",
                             "--max-edge-factor", "--max-beam-angle", "--mesh-max-edge", "--quiet"})
    EXPECT_NE(convert.out.find(option), std::string::npos) << option << "\n" << convert.out;
  const CommandResult eval = runOk({"eval", "--help"});
  for (const char* option : {"--scene", "--station", "X,Y,Z", "--visibility-tolerance", "--cell",
                             "--cells-csv", "--json", "error_m", "--quiet"})
    EXPECT_NE(eval.out.find(option), std::string::npos) << option << "\n" << eval.out;
}

// ---- eval --------------------------------------------------------------------------------------

// A bare 4 x 3 x 2.5 m hall: a point h above the middle of the floor is h from the truth.
Scene emptyHall() {
  HallOptions o;
  o.length = 4;
  o.width = 3;
  o.height = 2.5;
  o.columns_per_side = 0;
  o.windows_per_long_wall = 0;
  o.furniture_boxes = 0;
  o.relief_patches = 0;
  return Scene::hall(o);
}

// Scan 0: a square 1/64 and 3/64 m above the floor; scan 1: a square 2/64 m up; one created
// face between them; vertex 8 (1 m up) is used by no face. All in the cell (4, 4, 0) of 0.25 m.
struct EvalCase {
  std::vector<Vec3> positions = {
      {1.0625, 1.0625, 1 / 64.0}, {1.125, 1.0625, 1 / 64.0},   {1.125, 1.125, 3 / 64.0},
      {1.0625, 1.125, 3 / 64.0},  {1.15625, 1.0625, 2 / 64.0}, {1.21875, 1.0625, 2 / 64.0},
      {1.21875, 1.125, 2 / 64.0}, {1.15625, 1.125, 2 / 64.0},  {2, 2, 1}};
  std::vector<uint32_t> vertex_scan = {0, 0, 0, 0, 1, 1, 1, 1, 0};
  std::vector<Triangle> faces = {{0, 1, 2}, {0, 2, 3}, {4, 5, 6}, {4, 6, 7}, {1, 4, 2}};
  std::vector<int> face_scan = {0, 0, 1, 1, -1};

  std::string ply() const {
    std::string s = "ply\nformat ascii 1.0\nelement vertex " + std::to_string(positions.size()) +
                    "\nproperty double x\nproperty double y\nproperty double z\nproperty uint "
                    "scan_id\nelement face " +
                    std::to_string(faces.size()) +
                    "\nproperty list uchar int vertex_indices\nproperty int scan_id\nend_header\n";
    char line[160];
    for (size_t v = 0; v < positions.size(); ++v) {
      std::snprintf(line, sizeof line, "%.17g %.17g %.17g %u\n", positions[v].x, positions[v].y,
                    positions[v].z, vertex_scan[v]);
      s += line;
    }
    for (size_t f = 0; f < faces.size(); ++f)
      s += "3 " + std::to_string(faces[f][0]) + " " + std::to_string(faces[f][1]) + " " +
           std::to_string(faces[f][2]) + " " + std::to_string(face_scan[f]) + "\n";
    return s;
  }
};

struct EvalFiles {
  std::string dir, mesh, scene;
};

// The mesh and the scene in a fresh folder; `stations` (if any) in the scene file.
EvalFiles writeEvalCase(const std::vector<std::vector<double>>& stations = {}) {
  EvalFiles f;
  f.dir = scratchDir();
  f.mesh = f.dir + "/mesh.ply";
  f.scene = f.dir + "/hall.scene.json";
  writeText(f.mesh, EvalCase().ply());
  auto j = nlohmann::ordered_json::parse(emptyHall().toJson());
  if (!stations.empty()) j["stations"] = stations;
  writeText(f.scene, j.dump(2));
  return f;
}

nlohmann::json readJson(const std::string& path) {
  auto j = nlohmann::json::parse(slurp(path), nullptr, /*allow_exceptions=*/false);
  EXPECT_FALSE(j.is_discarded()) << path << ":\n" << slurp(path);
  return j;
}

// The five numbers of a table row ("all", "scan 1", ...), in mm as printed.
std::vector<std::string> tableRow(const std::string& out, const std::string& name) {
  std::istringstream in(out);
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind(name + " ", 0) != 0) continue;
    std::istringstream words(line.substr(name.size()));
    std::vector<std::string> w;
    for (std::string x; words >> x;) w.push_back(x);
    return w;
  }
  ADD_FAILURE() << "no row '" << name << "' in\n" << out;
  return {};
}

void expectSummary(const nlohmann::json& j, uint64_t n, double mean, double rms, double p95,
                   double max) {
  EXPECT_EQ(j.at("vertices").get<uint64_t>(), n) << j;
  EXPECT_EQ(j.at("mean").get<double>(), mean) << j;
  EXPECT_EQ(j.at("rms").get<double>(), rms) << j;
  EXPECT_EQ(j.at("p95").get<double>(), p95) << j;
  EXPECT_EQ(j.at("max").get<double>(), max) << j;
}

TEST(Eval, PrintsAndWritesExactNumbers) {
  const EvalFiles f = writeEvalCase({{0.5, 0.5, 1.5, 0}, {3.5, 2.5, 1.5, 90}});
  const std::string json = f.dir + "/eval.json", csv = f.dir + "/cells.csv";
  const CommandResult r =
      runOk({"eval", f.mesh, "--scene", f.scene, "--json", json, "--cells-csv", csv});
  EXPECT_TRUE(r.err.empty()) << r.err;
  EXPECT_EQ(folderListing(f.dir),
            (std::vector<std::string>{"cells.csv", "eval.json", "hall.scene.json", "mesh.ply"}))
      << "no temporary file left";

  // Used vertices' errors (1/64 m): 1, 1, 3, 3 (scan 0) and 2, 2, 2, 2 (scan 1).
  const double all_rms = std::sqrt(36.0 / 4096 / 8), scan0_rms = std::sqrt(20.0 / 4096 / 4);
  const auto row_all = tableRow(r.out, "all");
  EXPECT_EQ(row_all, (std::vector<std::string>{"8", "31.250", "33.146", "46.875", "46.875"}));
  EXPECT_EQ(tableRow(r.out, "overlap"),
            (std::vector<std::string>{"8", "31.250", "33.146", "46.875", "46.875"}))
      << "the empty hall: both stations see everything";
  EXPECT_EQ(tableRow(r.out, "single"),
            (std::vector<std::string>{"0", "0.000", "0.000", "0.000", "0.000"}));
  EXPECT_EQ(tableRow(r.out, "scan 0"),
            (std::vector<std::string>{"4", "31.250", "34.939", "46.875", "46.875"}));
  EXPECT_EQ(tableRow(r.out, "scan 1"),
            (std::vector<std::string>{"4", "31.250", "31.250", "31.250", "31.250"}));
  EXPECT_NE(r.out.find("mesh: 5 faces (1 created)"), std::string::npos) << r.out;

  const nlohmann::json j = readJson(json);
  EXPECT_EQ(j.at("mesh"), f.mesh);
  EXPECT_EQ(j.at("scene"), f.scene);
  EXPECT_EQ(j.at("stations"), nlohmann::json::parse("[[0.5, 0.5, 1.5], [3.5, 2.5, 1.5]]"));
  const auto& e = j.at("error_m");
  expectSummary(e.at("all"), 8, 2 / 64.0, all_rms, 3 / 64.0, 3 / 64.0);
  expectSummary(e.at("overlap"), 8, 2 / 64.0, all_rms, 3 / 64.0, 3 / 64.0);
  expectSummary(e.at("single"), 0, 0, 0, 0, 0);
  ASSERT_EQ(e.at("by_scan").size(), 2u);
  expectSummary(e.at("by_scan").at("0"), 4, 2 / 64.0, scan0_rms, 3 / 64.0, 3 / 64.0);
  expectSummary(e.at("by_scan").at("1"), 4, 2 / 64.0, 2 / 64.0, 2 / 64.0, 2 / 64.0);
  const auto& c = e.at("overlap_cells");
  EXPECT_EQ(c.at("cell"), 0.25);
  EXPECT_EQ(c.at("cells"), 1) << "one cell of 8 vertices";
  EXPECT_EQ(c.at("rms").get<double>(), all_rms);
  EXPECT_EQ(c.at("multi_scan_cells"), 0) << "4 vertices per scan are too few alone";
  for (const char* k : {"best_scan_rms", "worst_scan_rms"}) EXPECT_TRUE(c.at(k).is_number()) << k;

  const EvalCase ec;
  std::vector<Vec3> p = ec.positions;
  const MeshStats ms = computeMeshStats(p, ec.faces);
  const auto& s = j.at("stats");
  EXPECT_EQ(s.at("vertices"), 8);
  EXPECT_EQ(s.at("faces"), 5);
  EXPECT_EQ(s.at("created_faces"), 1);
  EXPECT_EQ(s.at("border_edges"), ms.border_edges);
  EXPECT_EQ(s.at("nonmanifold_edges"), ms.nonmanifold_edges);
  EXPECT_EQ(s.at("nonmanifold_vertices"), ms.nonmanifold_vertices);
  EXPECT_EQ(s.at("inconsistent_edges"), ms.inconsistent_edges);
  EXPECT_EQ(s.at("degenerate_faces"), 0);
  EXPECT_EQ(s.at("components"), ms.components);
  EXPECT_EQ(s.at("pointedness_max").get<double>(), ms.pointedness_max);
  for (const char* k : {"pointedness_mean", "pointedness_p95"}) EXPECT_TRUE(s.at(k).is_number());

  // The cells CSV: the cell as a whole (-1), then per scan; centres at (ix + 0.5) * cell.
  std::istringstream lines(slurp(csv));
  std::string line;
  std::getline(lines, line);
  EXPECT_EQ(line, "ix,iy,iz,x,y,z,scan,vertices,rms_m");
  const std::pair<int, double> want[] = {{8, all_rms}, {4, scan0_rms}, {4, 2 / 64.0}};
  for (int k = 0; k < 3; ++k) {
    ASSERT_TRUE(std::getline(lines, line));
    int ix, iy, iz, scan;
    double x, y, z, rms;
    unsigned n;
    ASSERT_EQ(std::sscanf(line.c_str(), "%d,%d,%d,%lf,%lf,%lf,%d,%u,%lf", &ix, &iy, &iz, &x, &y, &z,
                          &scan, &n, &rms),
              9)
        << line;
    EXPECT_EQ(std::tie(ix, iy, iz, scan), std::make_tuple(4, 4, 0, k - 1)) << line;
    EXPECT_EQ(std::tie(x, y, z), std::make_tuple(1.125, 1.125, 0.125)) << line;
    EXPECT_EQ(static_cast<int>(n), want[k].first) << line;
    EXPECT_NEAR(rms, want[k].second, 5e-6 * want[k].second) << line;  // %.6g
  }
  EXPECT_FALSE(std::getline(lines, line)) << "extra line " << line;
}

TEST(Eval, StationsFromTheCommandLineReplaceTheSceneFiles) {
  const EvalFiles f = writeEvalCase({{0.5, 0.5, 1.5, 0}, {3.5, 2.5, 1.5, 90}});
  const std::string json = f.dir + "/eval.json";
  // One station: everything is single.
  const CommandResult r =
      runOk({"eval", "-q", f.mesh, "--scene", f.scene, "--station", "2,1.5,1", "--json", json});
  EXPECT_TRUE(r.out.empty()) << "-q prints no table: " << r.out;
  EXPECT_TRUE(r.err.empty()) << r.err;
  const nlohmann::json j = readJson(json);
  EXPECT_EQ(j.at("stations"), nlohmann::json::parse("[[2, 1.5, 1]]"));
  EXPECT_EQ(j.at("error_m").at("single").at("vertices"), 8);
  EXPECT_EQ(j.at("error_m").at("overlap").at("vertices"), 0);

  // No stations anywhere: no regions, the cells are every vertex's.
  const EvalFiles bare = writeEvalCase();
  const std::string json2 = bare.dir + "/eval.json";
  runOk({"eval", "-q", bare.mesh, "--scene", bare.scene, "--json", json2});
  const nlohmann::json k = readJson(json2);
  EXPECT_EQ(k.at("stations"), nlohmann::json::array());
  EXPECT_FALSE(k.at("error_m").contains("overlap"));
  EXPECT_FALSE(k.at("error_m").contains("single"));
  EXPECT_EQ(k.at("error_m").at("overlap_cells").at("cells"), 1);
  EXPECT_EQ(k.at("error_m").at("all").at("vertices"), 8);
}

TEST(Eval, BadSceneFilesFailNamingTheField) {
  const EvalFiles f = writeEvalCase();
  const std::string good = slurp(f.scene);
  const std::string bad = f.dir + "/bad.scene.json";
  const auto edited = [&](const std::function<void(nlohmann::ordered_json&)>& edit) {
    auto j = nlohmann::ordered_json::parse(good);
    edit(j);
    return j.dump(2);
  };
  const std::vector<std::pair<std::string, std::vector<std::string>>> cases = {
      {"{\"format\": ", {"bad.scene.json", "not valid JSON"}},
      {edited([](auto& j) { j["room"].erase("height"); }),
       {"bad.scene.json", "room.height: missing"}},
      {edited([](auto& j) { j["room"]["width"] = "wide"; }), {"room.width: must be a number"}},
      {edited([](auto& j) { j["rooms"] = 1; }), {"rooms: unknown field"}},
      {edited([](auto& j) { j["room"]["length"] = -4; }), {"bad.scene.json"}},
      {edited([](auto& j) { j["stations"] = nlohmann::json::parse("[[1, 2]]"); }),
       {"bad.scene.json", "stations[0]"}},
      {edited(
           [](auto& j) { j["stations"] = nlohmann::json::parse("[[1, 1, 1, 0], [1, \"2\", 1]]"); }),
       {"stations[1]"}},
      {edited([](auto& j) { j["stations"] = 3; }), {"stations: must be an array"}},
  };
  for (const auto& [text, mention] : cases) {
    SCOPED_TRACE(mention.back());
    writeText(bad, text);
    expectOneLineFailure({"eval", f.mesh, "--scene", bad, "--json", f.dir + "/out.json"}, 2,
                         mention, f.dir, {"bad.scene.json", "hall.scene.json", "mesh.ply"});
  }
  expectOneLineFailure({"eval", f.mesh, "--scene", f.dir + "/absent.json"}, 2, {"absent.json"},
                       f.dir, {"bad.scene.json", "hall.scene.json", "mesh.ply"});
}

TEST(Eval, MissingOrBadMeshAndBadStationsFailWithOneLine) {
  const EvalFiles f = writeEvalCase();
  const std::vector<std::string> files = {"hall.scene.json", "mesh.ply"};
  expectOneLineFailure({"eval", f.dir + "/absent.ply", "--scene", f.scene}, 2, {"absent.ply"},
                       f.dir, files);
  expectOneLineFailure({"eval", fixture("bad/index_out_of_range.ply"), "--scene", f.scene}, 2,
                       {"index_out_of_range.ply"}, f.dir, files);
  for (const char* station : {"1,2", "1,2,3x", "1,2,3,4", "a,b,c", "nan,1,1", "1,,2", ""}) {
    SCOPED_TRACE(station);
    expectOneLineFailure({"eval", f.mesh, "--scene", f.scene, "--station", "2,1.5,1", "--station",
                          station, "--json", f.dir + "/out.json"},
                         2, {"--station", std::string("'") + station + "'"}, f.dir, files);
  }
  // Spaces after the commas and signs are fine; "+-1" is not.
  runOk({"eval", "-q", f.mesh, "--scene", f.scene, "--station", "2, 1.5, 1", "--station",
         "+2,-1e-1,1"});
  expectOneLineFailure({"eval", f.mesh, "--scene", f.scene, "--station", "+-1,1,1"}, 2,
                       {"'+-1,1,1'"}, f.dir, files);
  expectOneLineFailure(
      {"eval", f.mesh, "--scene", f.scene, "--json", f.dir + "/x", "--cells-csv", f.dir + "/x"}, 2,
      {"--json", "--cells-csv"}, f.dir, files);
  // Outputs never overwrite the inputs.
  expectOneLineFailure({"eval", f.mesh, "--scene", f.scene, "--json", f.scene}, 2,
                       {"hall.scene.json", "overwrite"}, f.dir, files);
  expectOneLineFailure({"eval", f.mesh, "--scene", f.scene, "--cells-csv", f.mesh}, 2,
                       {"mesh.ply", "overwrite"}, f.dir, files);
  expectOneLineFailure({"eval", f.mesh, "--scene", f.scene, "--cell", "0"}, 2, {"--cell"}, f.dir,
                       files);
  expectOneLineFailure({"eval", f.mesh, "--scene", f.scene, "--cell", "1e-9"}, 2,
                       {"--cell", "too small"}, f.dir, files);
  expectOneLineFailure({"eval", f.mesh, "--scene", f.scene, "--json", f.dir + "/no/x.json"}, 1,
                       {"no/x.json"}, f.dir, files);
}

// ---- fuse on a multi-scan PTX, then eval --------------------------------------------------------

// Two stations over one floor patch of the empty hall, 20 x 20 points 1 cm apart each; scan 1
// is shifted 9.5 cm in x (so half overlaps) and sits 0.5 mm above the floor; every 7th of its
// points has no return.
std::string writeTwoScanPtx(const std::string& dir) {
  const std::string path = dir + "/two_stations.ptx";
  auto w = PtxWriter::create(path, /*rgb=*/false);
  EXPECT_TRUE(w.isOk()) << w.status().message();
  const double identity[3][3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  const Vec3 stations[2] = {{0.6, 1.1, 1.5}, {2.1, 1.1, 1.5}};
  for (int s = 0; s < 2; ++s) {
    EXPECT_TRUE((*w)->beginScan(rigidPtxHeader(20, 20, identity, stations[s])).isOk());
    for (int c = 0; c < 20; ++c) {
      std::vector<PtxPoint> column(20);
      for (int r = 0; r < 20; ++r) {
        PtxPoint& p = column[r];
        p.position = {1.2 + 0.01 * c + 0.095 * s, 1.0 + 0.01 * r, 0.0005 * s};
        p.intensity = 0.5f;
        p.valid = s == 0 || (c * 20 + r) % 7 != 3;
      }
      const Status st = (*w)->writeColumn(column);
      EXPECT_TRUE(st.isOk()) << st.message();
    }
  }
  const Status st = (*w)->commit();
  EXPECT_TRUE(st.isOk()) << st.message();
  return path;
}

TEST(FusePtx, TwoScanPtxFusesToOriginalVerticesAndEvalMeasuresThem) {
  const std::string dir = scratchDir();
  const std::string ptx = writeTwoScanPtx(dir);
  const std::string points = dir + "/points.ply", fused = dir + "/fused.ply";
  runOk({"convert", "-q", "--points-only", ptx, "-o", points});
  // Gaps up to 1.5 cm: the grids' diagonals, so merge can close what the reduction opens.
  const CommandResult r =
      runOk({"fuse", "-q", "--min-gap", "0.002", "--max-gap", "0.015", "-o", fused, ptx});
  EXPECT_TRUE(r.err.empty()) << r.err;
  const ScanMesh all = readOutput(points);
  const ScanMesh out = readOutput(fused);
  ASSERT_EQ(all.vertexCount(), 400u + 400 - 57);
  ASSERT_GT(out.triangles.size(), 0u);

  std::map<std::pair<uint32_t, uint32_t>, uint32_t> by_provenance;
  for (uint32_t v = 0; v < all.vertexCount(); ++v)
    by_provenance[{static_cast<uint32_t>(all.attribute("scan_id")->value(v)),
                   static_cast<uint32_t>(all.attribute("source_vertex")->value(v))}] = v;
  const AttributeColumn* vscan = out.attribute("scan_id");
  const AttributeColumn* vsrc = out.attribute("source_vertex");
  const AttributeColumn* fscan = out.faceAttribute("scan_id");
  ASSERT_TRUE(vscan && vsrc && fscan && out.attribute("intensity"));
  for (ScalarType t : out.position_type) EXPECT_EQ(t, ScalarType::kFloat64);
  std::set<uint32_t> scans_kept;
  for (uint32_t v = 0; v < out.vertexCount(); ++v) {
    const auto key = std::make_pair(static_cast<uint32_t>(vscan->value(v)),
                                    static_cast<uint32_t>(vsrc->value(v)));
    const auto it = by_provenance.find(key);
    ASSERT_NE(it, by_provenance.end()) << "vertex " << v << " is no point of the PTX";
    EXPECT_EQ(std::memcmp(&out.positions[v], &all.positions[it->second], sizeof(Vec3)), 0)
        << "vertex " << v;
    EXPECT_EQ(floatAt(*out.attribute("intensity"), v), 0.5f);
  }
  uint64_t created = 0;
  for (size_t f = 0; f < out.triangles.size(); ++f) {
    const int s = static_cast<int>(fscan->value(f));
    if (s < 0) {
      ++created;
      const auto scan_of = [&](int k) { return vscan->value(out.triangles[f][k]); };
      EXPECT_FALSE(scan_of(0) == scan_of(1) && scan_of(1) == scan_of(2))
          << "created face " << f << " joins no two scans";
      continue;
    }
    scans_kept.insert(static_cast<uint32_t>(s));
    for (uint32_t v : out.triangles[f]) EXPECT_EQ(vscan->value(v), s) << "face " << f;
  }
  EXPECT_EQ(scans_kept, (std::set<uint32_t>{0, 1})) << "both scans keep faces";
  EXPECT_LT(out.vertexCount(), all.vertexCount()) << "the overlap was reduced";
  EXPECT_GT(created, 0u) << "and the scans were joined";

  // eval on the fused floor: scan 0 lies on it, scan 1 0.5 mm above.
  const std::string scene = dir + "/hall.scene.json", json = dir + "/eval.json";
  writeText(scene, emptyHall().toJson());
  runOk({"eval", "-q", fused, "--scene", scene, "--json", json, "--station", "0.6,1.1,1.5",
         "--station", "2.1,1.1,1.5"});
  const nlohmann::json j = readJson(json);
  const auto& by_scan = j.at("error_m").at("by_scan");
  EXPECT_NEAR(by_scan.at("0").at("max").get<double>(), 0, 1e-12);
  EXPECT_NEAR(by_scan.at("1").at("mean").get<double>(), 0.0005, 1e-12);
  EXPECT_NEAR(by_scan.at("1").at("max").get<double>(), 0.0005, 1e-12);
  EXPECT_EQ(j.at("stats").at("faces"), out.triangles.size());
  EXPECT_EQ(j.at("stats").at("created_faces"), created);
  EXPECT_EQ(j.at("error_m").at("overlap").at("vertices").get<uint64_t>() +
                j.at("error_m").at("single").at("vertices").get<uint64_t>(),
            j.at("error_m").at("all").at("vertices").get<uint64_t>());
}

TEST(FusePtx, StreamedBandByBandOutOfCoreWritesTheSameFile) {
  const std::string dir = scratchDir();
  const std::string ptx = writeTwoScanPtx(dir);
  auto fuse = [&](const std::string& name, std::vector<std::string> extra) {
    std::vector<std::string> args = {"fuse",      "-q",    "--min-gap", "0.002",
                                     "--max-gap", "0.015", "-o",        dir + "/" + name + ".ply",
                                     ptx};
    args.insert(args.end(), extra.begin(), extra.end());
    runOk(args);
    return dir + "/" + name + ".ply";
  };
  const std::string in_core = fuse("in_core", {});
  const std::string whole = fuse("whole", {"--store", dir + "/whole.store"});
  const std::string streamed =
      fuse("streamed", {"--store", dir + "/streamed.store", "--stream-ptx", "0", "--threads", "2",
                        "--stats-json", dir + "/streamed.json"});
  EXPECT_EQ(readJson(dir + "/streamed.json").at("store").at("files_streamed"), 1);
  EXPECT_FALSE(fs::exists(dir + "/streamed.store/spill.bin"));
  EXPECT_TRUE(slurp(streamed) == slurp(whole));
  EXPECT_EQ(testing::provenanceFaces(readOutput(streamed)),
            testing::provenanceFaces(readOutput(in_core)));
  // Every malformed PTX, streamed: one line naming the file and the line, no output, and no
  // spill file left in the store.
  const std::string out_dir = dir + "/out";
  fs::create_directories(out_dir);
  size_t files = 0;
  for (const auto& entry : fs::directory_iterator(fixture("bad"))) {
    if (entry.path().extension() != ".ptx") continue;
    ++files;
    SCOPED_TRACE(entry.path().filename().string());
    const std::string store = out_dir + "/store";
    expectOneLineFailure({"fuse", "-q", "--store", store, "--stream-ptx", "0", ptx,
                          entry.path().string(), "-o", out_dir + "/out.ply"},
                         2, {entry.path().string() + ": line "}, out_dir, {"store"});
    EXPECT_FALSE(fs::exists(store + "/spill.bin"));
    fs::remove_all(store);
  }
  EXPECT_GE(files, 20u);
}

}  // namespace
}  // namespace meshfuse
