// Range-grid triangulation: tiny grids drawn by hand, then the bunny scans.
#include "meshfuse/scan/range_grid_triangulation.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <numbers>
#include <random>
#include <set>

#include "meshfuse/fusion/fuse_scans.h"
#include "meshfuse/io/conf_reader.h"
#include "meshfuse/scan/load_scan.h"
#include "meshfuse/scan/registration.h"
#include "support/mesh_oracles.h"
#include "support/test_paths.h"
#include "support/threaded_pieces.h"

namespace meshfuse {
namespace {

// A grid scan seen along +z (sensor at +z), points at the given heights; NaN height = no point.
ScanMesh gridScan(uint32_t cols, uint32_t rows, const std::vector<double>& height,
                  double dx = 0.001, double dy = 0.001) {
  ScanMesh s;
  s.file = "grid";
  RangeGrid g;
  g.cols = cols;
  g.rows = rows;
  g.cell_vertex.assign(size_t(cols) * rows, kNoIndex);
  for (uint32_t r = 0; r < rows; ++r)
    for (uint32_t c = 0; c < cols; ++c) {
      const double h = height[size_t(r) * cols + c];
      if (std::isnan(h)) continue;
      g.cell_vertex[size_t(r) * cols + c] = s.vertexCount();
      s.positions.push_back({c * dx, r * dy, h});
    }
  s.grid = g;
  s.sensor = stanfordSensor(RigidTransform{});
  return s;
}

std::set<std::array<uint32_t, 3>> cyclicSet(const std::vector<Triangle>& tris) {
  std::set<std::array<uint32_t, 3>> out;
  for (Triangle t : tris) {
    std::rotate(t.begin(), std::min_element(t.begin(), t.end()), t.end());
    out.insert(t);
  }
  return out;
}

constexpr double kNo = std::numeric_limits<double>::quiet_NaN();

TEST(RangeGridTriangulation, FullBlockSplitsOnShorterDiagonalFacingTheSensor) {
  // 2x2 block, cells (r,c): v0=(0,0) v1=(0,1) v2=(1,0) v3=(1,1). Raise v0 so the v1-v2
  // diagonal is the shorter one.
  ScanMesh s = gridScan(2, 2, {0.0004, 0, 0, 0});
  ASSERT_TRUE(triangulateRangeGrid(s, {}).isOk());
  // Triangles on diagonal v1-v2, wound to face +z (toward the sensor).
  EXPECT_EQ(cyclicSet(s.triangles), cyclicSet({{0, 1, 2}, {1, 3, 2}}));
  for (const Triangle& t : s.triangles) {
    const Vec3 n = triangleNormal(s.positions[t[0]], s.positions[t[1]], s.positions[t[2]]);
    EXPECT_GT(n.z, 0) << "normal must face the sensor at +z";
  }
  // Flat block: equal diagonals, the v0-v3 one is taken.
  ScanMesh flat = gridScan(2, 2, {0, 0, 0, 0});
  ASSERT_TRUE(triangulateRangeGrid(flat, {}).isOk());
  EXPECT_EQ(cyclicSet(flat.triangles), cyclicSet({{0, 1, 3}, {0, 3, 2}}));
}

TEST(RangeGridTriangulation, SensorBehindFlipsTheWholeGrid) {
  ScanMesh s = gridScan(3, 3, std::vector<double>(9, 0.0));
  s.sensor.toward_sensor = {0, 0, -1};
  RangeGridStats st;
  ASSERT_TRUE(triangulateRangeGrid(s, {}, &st).isOk());
  EXPECT_TRUE(st.flipped);
  EXPECT_EQ(s.triangles.size(), 8u);
  for (const Triangle& t : s.triangles)
    EXPECT_LT(triangleNormal(s.positions[t[0]], s.positions[t[1]], s.positions[t[2]]).z, 0);
}

TEST(RangeGridTriangulation, ThreeCellBlocksGiveOneTriangleEach) {
  const char* names[] = {"no (1,1)", "no (1,0)", "no (0,1)", "no (0,0)"};
  for (int missing = 0; missing < 4; ++missing) {
    std::vector<double> h(4, 0.0);
    const int cell[] = {3, 2, 1, 0};
    h[cell[missing]] = kNo;
    ScanMesh s = gridScan(2, 2, h);
    ASSERT_TRUE(triangulateRangeGrid(s, {}).isOk());
    ASSERT_EQ(s.triangles.size(), 1u) << names[missing];
    const Triangle& t = s.triangles[0];
    EXPECT_GT(triangleNormal(s.positions[t[0]], s.positions[t[1]], s.positions[t[2]]).z, 0)
        << names[missing];
  }
}

TEST(RangeGridTriangulation, LongEdgesAndObliqueTrianglesAreRejected) {
  // 3x2 grid; the right column sits 5 mm deeper: its triangles have long, oblique edges.
  ScanMesh s = gridScan(3, 2, {0, 0, -0.005, 0, 0, -0.005});
  RangeGridStats st;
  ASSERT_TRUE(triangulateRangeGrid(s, {}, &st).isOk());
  // The median to 12 bits of mantissa (truncated): 0.001 as 1.0240 x 2^-10 -> 1.02392578 x 2^-10.
  const double spacing = std::bit_cast<double>(std::bit_cast<uint64_t>(0.001) >> 40 << 40);
  EXPECT_DOUBLE_EQ(st.median_spacing, spacing);
  EXPECT_LT(0.001 - spacing, 0.001 / 4096);
  EXPECT_DOUBLE_EQ(st.max_edge, 4 * spacing);
  EXPECT_EQ(s.triangles.size(), 2u);
  EXPECT_EQ(st.rejected_long, 2u);
  // With a generous edge limit the beam test rejects them instead (cos 78.7 deg < cos 60 deg).
  ScanMesh s2 = gridScan(3, 2, {0, 0, -0.005, 0, 0, -0.005});
  RangeGridOptions o;
  o.max_edge = 0.01;
  o.max_beam_angle_deg = 60;
  ASSERT_TRUE(triangulateRangeGrid(s2, o, &st).isOk());
  EXPECT_EQ(s2.triangles.size(), 2u);
  EXPECT_EQ(st.rejected_long, 0u);
  EXPECT_EQ(st.rejected_oblique, 2u);
}

TEST(RangeGridTriangulation, CornerContactIsResolvedByDroppingNotSplitting) {
  // 3x3 grid, present cells x, absent .:
  //   row 0: x x .      block (0,0) has three cells -> triangle (0,0) (0,1) (1,1)
  //   row 1: . x .      blocks (0,1) and (1,0) have two cells -> nothing
  //   row 2: . x x      block (1,1) has three cells -> triangle (1,1) (2,2) (2,1)
  // The two triangles meet only at (1,1): a bow-tie. The fans are equal (one face each), so
  // the one first in grid order stays and the other is dropped; no vertex is split.
  const std::vector<double> h = {0, 0, kNo, kNo, 0, kNo, kNo, 0, 0};
  ScanMesh s = gridScan(3, 3, h);
  RangeGridStats st;
  ASSERT_TRUE(triangulateRangeGrid(s, {}, &st).isOk());
  EXPECT_EQ(s.vertexCount(), 5u);
  EXPECT_EQ(st.dropped_bow_tie, 1u);
  // Vertices in row-major order of present cells: (0,0)=0 (0,1)=1 (1,1)=2 (2,1)=3 (2,2)=4.
  EXPECT_EQ(cyclicSet(s.triangles), cyclicSet({{0, 1, 2}}));
  const auto mr = testing::openMeshCheck(s.positions, s.triangles);
  EXPECT_EQ(mr.nonmanifold_vertices, 0u);
}

TEST(RangeGridTriangulation, ConnectedFansAroundAVertexAreKept) {
  //   row 0: x x .      blocks (0,0) and (1,1) full, (0,1) and (1,0) three cells each:
  //   row 1: x x x      all six triangles around (1,1) form one fan.
  //   row 2: . x x
  const std::vector<double> h = {0, 0, kNo, 0, 0, 0, kNo, 0, 0};
  ScanMesh s = gridScan(3, 3, h);
  RangeGridStats st;
  ASSERT_TRUE(triangulateRangeGrid(s, {}, &st).isOk());
  EXPECT_EQ(s.triangles.size(), 6u);
  EXPECT_EQ(st.dropped_bow_tie, 0u);
}

// Random grids with holes, depth jumps (long edges) and steep patches (oblique triangles): the
// result never has a vertex with two fans (OpenMesh as the oracle). The triangulation looks for
// bow-ties only around vertices next to a missing cell or a rejected triangle, so this checks
// that every way a vertex's ring can open is among those.
TEST(RangeGridTriangulation, RandomGridsWithHolesAndRejectionsAreVertexManifold) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(0, 1);
  uint64_t dropped = 0, long_edges = 0, oblique = 0;
  for (int trial = 0; trial < 60; ++trial) {
    SCOPED_TRACE(trial);
    const uint32_t cols = 12 + trial % 7, rows = 10 + trial % 5;
    std::vector<double> h(size_t(cols) * rows);
    for (double& z : h) {
      const double x = u(rng);
      z = x < 0.22 ? kNo : x < 0.32 ? -0.006 * u(rng) : x < 0.4 ? 0.0015 * u(rng) : 0;
    }
    ScanMesh s = gridScan(cols, rows, h);
    RangeGridOptions o;
    if (trial % 2) {  // a generous edge limit: the beam test rejects the steep triangles
      o.max_edge = 0.02;
      o.max_beam_angle_deg = 50;
    }
    RangeGridStats st;
    ASSERT_TRUE(triangulateRangeGrid(s, o, &st).isOk());
    dropped += st.dropped_bow_tie;
    long_edges += st.rejected_long;
    oblique += st.rejected_oblique;
    if (s.triangles.empty()) continue;
    const auto mr = testing::openMeshCheck(s.positions, s.triangles);
    EXPECT_EQ(mr.nonmanifold_vertices, 0u);
  }
  // The cases the test is about did occur.
  EXPECT_GT(dropped, 20u);
  EXPECT_GT(long_edges, 100u);
  EXPECT_GT(oblique, 100u);
}

// A terrestrial panorama: scanner at the origin, columns = azimuth in 1 degree steps, rows =
// elevation from -10 degrees in 1 degree steps; every point at range 5 m except columns
// [first_near, last_near], at 2 m (an object in front of the wall).
// Cell (r, c) of g: the point at azimuth az, elevation el and `range` from a scanner at the
// origin.
void addBeamPoint(ScanMesh& s, RangeGrid& g, uint32_t r, uint32_t c, double az, double el,
                  double range) {
  g.cell_vertex[size_t(r) * g.cols + c] = s.vertexCount();
  s.positions.push_back({range * std::cos(el) * std::cos(az), range * std::cos(el) * std::sin(az),
                         range * std::sin(el)});
}

// s with grid g, scanned by a scanner at the origin.
ScanMesh seenFromOrigin(ScanMesh s, RangeGrid g) {
  s.grid = std::move(g);
  s.sensor.kind = SensorKind::kViewpoint;
  s.sensor.position = {0, 0, 0};
  return s;
}

ScanMesh panorama(uint32_t cols, uint32_t first_near, uint32_t last_near) {
  ScanMesh s;
  s.file = "panorama";
  s.position_type = {ScalarType::kFloat64, ScalarType::kFloat64, ScalarType::kFloat64};
  const uint32_t rows = 20;
  RangeGrid g;
  g.cols = cols;
  g.rows = rows;
  g.cell_vertex.assign(size_t(cols) * rows, kNoIndex);
  const double deg = std::numbers::pi / 180;
  for (uint32_t r = 0; r < rows; ++r)
    for (uint32_t c = 0; c < cols; ++c) {
      const double az = c * deg, el = (static_cast<double>(r) - 10) * deg;
      const double range = c >= first_near && c <= last_near ? 2.0 : 5.0;
      addBeamPoint(s, g, r, c, az, el, range);
    }
  return seenFromOrigin(std::move(s), std::move(g));
}

TEST(RangeGridTriangulation, FullCirclePanoramaWrapsAndDepthJumpsAreCut) {
  ScanMesh s = panorama(360, 100, 120);
  RangeGridStats st;
  ASSERT_TRUE(triangulateRangeGrid(s, {}, &st).isOk());
  EXPECT_NEAR(st.angular_step, std::numbers::pi / 180, std::numbers::pi / 180 / 4096);
  EXPECT_TRUE(st.wrapped);
  // 360 blocks per row pair (the last joins column 359 to 0), 19 row pairs, 2 triangles each;
  // the blocks 99|100 and 120|121 span the 2 m -> 5 m jump and are rejected.
  EXPECT_EQ(st.rejected_long, 2u * 19 * 2);
  EXPECT_EQ(s.triangles.size(), 2u * 19 * 360 - 2u * 19 * 2);
  for (const Triangle& t : s.triangles) {
    const Vec3 c = (s.positions[t[0]] + s.positions[t[1]] + s.positions[t[2]]) / 3.0;
    const Vec3 n = triangleNormal(s.positions[t[0]], s.positions[t[1]], s.positions[t[2]]);
    EXPECT_LT(dot(n, c), 0) << "normals face the scanner";
  }
  const auto mr = testing::openMeshCheck(s.positions, s.triangles);
  EXPECT_EQ(mr.refused_faces, 0u);
  EXPECT_EQ(mr.nonmanifold_vertices, 0u);
}

TEST(RangeGridTriangulation, HalfPanoramaDoesNotWrap) {
  ScanMesh s = panorama(180, 200, 200);  // no near object
  RangeGridStats st;
  ASSERT_TRUE(triangulateRangeGrid(s, {}, &st).isOk());
  EXPECT_FALSE(st.wrapped);
  EXPECT_EQ(s.triangles.size(), 2u * 19 * 179);
  // With wrapping switched off a full circle stays open too.
  ScanMesh full = panorama(360, 400, 400);
  RangeGridOptions o;
  o.wrap = false;
  ASSERT_TRUE(triangulateRangeGrid(full, o, &st).isOk());
  EXPECT_FALSE(st.wrapped);
  EXPECT_EQ(full.triangles.size(), 2u * 19 * 359);
}

TEST(RangeGridTriangulation, BunnyScansAreManifoldAndFaceTheirSensor) {
  const std::string dir = testing::bunnyDir();
  if (dir.empty()) return;
  auto reg = readConf(dir + "/data/bun.conf");
  ASSERT_TRUE(reg.isOk()) << reg.status().message();
  LoadOptions lo;
  lo.registration = &*reg;
  for (const auto& e : reg->entries) {
    LoadReport rep;
    auto scan = loadScan(reg->resolve(e), lo, &rep);
    ASSERT_TRUE(scan.isOk()) << scan.status().message();
    EXPECT_TRUE(rep.triangulated);
    // Median spacing between grid neighbours: SOURCE.md measures 0.56 mm along a row and
    // 0.82 mm between rows on bun000; every scan is in that range.
    EXPECT_GT(rep.grid.median_spacing, 0.0004) << e.file;
    EXPECT_LT(rep.grid.median_spacing, 0.0009) << e.file;
    EXPECT_GT(scan->triangles.size(), scan->vertexCount() * 3 / 2) << e.file;
    const auto mr = testing::openMeshCheck(scan->positions, scan->triangles);
    EXPECT_EQ(mr.refused_faces, 0u) << e.file;
    EXPECT_EQ(mr.nonmanifold_vertices, 0u) << e.file;
    EXPECT_EQ(mr.duplicate_faces, 0u) << e.file;
    EXPECT_EQ(mr.degenerate_faces, 0u) << e.file;
    size_t facing = 0;
    for (const Triangle& t : scan->triangles) {
      const Vec3 n =
          triangleNormal(scan->positions[t[0]], scan->positions[t[1]], scan->positions[t[2]]);
      facing += dot(n, scan->sensor.toward_sensor) > 0;
    }
    EXPECT_EQ(facing, scan->triangles.size()) << e.file << ": every kept triangle faces the sensor";
  }
}

// --- Pieces (RangeGridOptions::parallel) and the repair the grid makes unneeded -------------

// A full-circle TLS-like scan of `cols` x `rows` at 360 / cols degrees: walls at 4-6 m with
// random range noise, depth jumps, a sector seen at a grazing angle, and random cells without
// a return (so blocks of three cells, corner-touching triangles and bow-ties occur).
ScanMesh noisyPanorama(uint32_t cols, uint32_t rows, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0, 1);
  ScanMesh s;
  s.file = "noisy";
  s.position_type = {ScalarType::kFloat64, ScalarType::kFloat64, ScalarType::kFloat64};
  RangeGrid g;
  g.cols = cols;
  g.rows = rows;
  g.cell_vertex.assign(size_t(cols) * rows, kNoIndex);
  const double step = 2 * std::numbers::pi / cols;
  for (uint32_t r = 0; r < rows; ++r)
    for (uint32_t c = 0; c < cols; ++c) {
      if (u(rng) < 0.08) continue;  // no return
      const double az = c * step, el = (static_cast<double>(r) - rows / 2.0) * step;
      double range = 4 + std::sin(3 * az) + 0.01 * u(rng);
      if ((c / 37) % 5 == 0) range += 1.5;  // depth jumps
      if (c > cols / 2 && c < cols / 2 + cols / 20) range *= 1 + 4 * (c - cols / 2.0) / cols;
      addBeamPoint(s, g, r, c, az, el, range);
    }
  return seenFromOrigin(std::move(s), std::move(g));
}

void expectSameTriangulation(const ScanMesh& base, const RangeGridOptions& serial_options) {
  ScanMesh serial = base;
  RangeGridStats st;
  ASSERT_TRUE(triangulateRangeGrid(serial, serial_options, &st).isOk());
  const std::vector<ParallelFor> ways = {testing::threadedPieces(3), testing::reversedPieces()};
  for (size_t w = 0; w < ways.size(); ++w) {
    SCOPED_TRACE(w == 0 ? "three threads" : "pieces in reverse order");
    ScanMesh s = base;
    RangeGridOptions o = serial_options;
    o.parallel = ways[w];
    RangeGridStats sp;
    ASSERT_TRUE(triangulateRangeGrid(s, o, &sp).isOk());
    EXPECT_EQ(s.triangles, serial.triangles);
    EXPECT_EQ(sp.median_spacing, st.median_spacing);
    EXPECT_EQ(sp.angular_step, st.angular_step);
    EXPECT_EQ(sp.max_edge, st.max_edge);
    EXPECT_EQ(sp.wrapped, st.wrapped);
    EXPECT_EQ(sp.flipped, st.flipped);
    EXPECT_EQ(sp.candidates, st.candidates);
    EXPECT_EQ(sp.rejected_long, st.rejected_long);
    EXPECT_EQ(sp.rejected_oblique, st.rejected_oblique);
    EXPECT_EQ(sp.dropped_bow_tie, st.dropped_bow_tie);
    EXPECT_EQ(s.grid_manifold, serial.grid_manifold);
  }
}

TEST(RangeGridTriangulation, PiecesInParallelGiveTheSameTriangles) {
  // 720 x 400 cells: several pieces of block rows, of triangles and of vertices.
  for (uint64_t seed : {1, 2}) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    const ScanMesh base = noisyPanorama(720, 400, seed);
    ScanMesh probe = base;
    RangeGridStats st;
    ASSERT_TRUE(triangulateRangeGrid(probe, {}, &st).isOk());
    // Every step has work to do.
    EXPECT_TRUE(st.wrapped);
    EXPECT_GT(st.rejected_long, 0u);
    EXPECT_GT(st.rejected_oblique, 0u);
    EXPECT_GT(st.dropped_bow_tie, 0u);
    expectSameTriangulation(base, {});
  }
  // A grid seen along a direction (the Stanford scans: median spacing, no angular step), flipped.
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(0, 1);
  std::vector<double> h(400 * 400);
  for (double& x : h) x = u(rng) < 0.1 ? kNo : 0.0002 * u(rng);
  ScanMesh flat = gridScan(400, 400, h);
  flat.sensor.toward_sensor = -flat.sensor.toward_sensor;
  expectSameTriangulation(flat, {});
}

TEST(RangeGridTriangulation, GridTrianglesNeedNoHalfedgeRepair) {
  // ScanMesh::grid_manifold: the triangles of a grid whose cells hold vertices of their own are
  // accepted by a half-edge mesh in file order, as are any subset of them: the repair of
  // engine::repairForFusion needs to drop only the zero-area faces. Zero-area faces (a point
  // repeated in the next cell) are made on purpose, with no sensor so no beam test removes
  // them; dropping them leaves bow-ties, which the half-edge mesh must accept too.
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(0, 1);
  uint64_t zero_area = 0, bow_ties = 0;
  for (int trial = 0; trial < 12; ++trial) {
    SCOPED_TRACE("trial " + std::to_string(trial));
    const uint32_t n = 30 + 7 * trial;
    std::vector<double> h(size_t(n) * n);
    for (double& x : h) x = u(rng) < 0.15 ? kNo : 0.0003 * u(rng);
    ScanMesh s = gridScan(n, n, h);
    s.sensor = Sensor{};
    const RangeGrid& g = *s.grid;
    for (uint32_t r = 0; r < n; ++r)
      for (uint32_t c = 1; c < n; ++c) {
        const uint32_t v = g.at(r, c), left = g.at(r, c - 1);
        if (v != kNoIndex && left != kNoIndex && u(rng) < 0.05) s.positions[v] = s.positions[left];
      }
    ASSERT_TRUE(triangulateRangeGrid(s, {}).isOk());
    EXPECT_TRUE(s.grid_manifold);
    ScanMesh by_area = s, by_mesh = s;
    const uint64_t dropped = dropZeroAreaFaces(by_area);
    zero_area += dropped;
    const InputRepair rep = repairInputMesh(by_mesh);
    EXPECT_EQ(rep.dropped, dropped);
    EXPECT_EQ(by_mesh.triangles, by_area.triangles);
    const testing::ManifoldReport om = testing::openMeshCheck(by_area.positions, by_area.triangles);
    EXPECT_EQ(om.refused_faces, 0u);
    bow_ties += om.nonmanifold_vertices;
    // Any subset: a random 40% of the faces removed.
    ScanMesh subset = by_area;
    std::erase_if(subset.triangles, [&](const Triangle&) { return u(rng) < 0.4; });
    const size_t kept = subset.triangles.size();
    EXPECT_EQ(repairInputMesh(subset).dropped, 0u);
    EXPECT_EQ(subset.triangles.size(), kept);
  }
  EXPECT_GT(zero_area, 0u);
  EXPECT_GT(bow_ties, 0u) << "dropping the zero-area faces was to leave bow-ties";
  // The wrapped full circle too (its last column joined to its first).
  ScanMesh pano = noisyPanorama(360, 60, 3);
  RangeGridStats st;
  ASSERT_TRUE(triangulateRangeGrid(pano, {}, &st).isOk());
  ASSERT_TRUE(st.wrapped);
  EXPECT_TRUE(pano.grid_manifold);
  EXPECT_EQ(repairInputMesh(pano).dropped, 0u);

  // A cell sharing its vertex with another: no such promise.
  ScanMesh shared = gridScan(3, 3, std::vector<double>(9, 0.0));
  shared.grid->cell_vertex[1] = shared.grid->cell_vertex[0];
  ASSERT_TRUE(triangulateRangeGrid(shared, {}).isOk());
  EXPECT_FALSE(shared.grid_manifold);
}

}  // namespace
}  // namespace meshfuse
