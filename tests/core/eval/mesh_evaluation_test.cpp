// evaluateMesh and computeMeshStats: tiny hand-made meshes in an empty hall (and one with a box
// that blocks a station's view), where every error is a known dyadic height above the floor, so
// means, RMS, percentiles and cell errors are exact; then mesh statistics against a brute-force
// count on random meshes.
#include "meshfuse/eval/mesh_evaluation.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <numeric>
#include <random>
#include <set>

#include "meshfuse/mesh/mesh_stats.h"
#include "meshfuse/scene/scene.h"

namespace meshfuse {
namespace {

// A bare 4 x 3 x 2.5 m room: the distance of an inside point is its distance to the nearest of
// floor, ceiling and walls, so a point h above the floor and far from the rest is h off.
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

// The same room with one 0.5 x 0.5 x 1 m box in its middle (x 1.75..2.25, y 1.25..1.75).
Scene hallWithBox() {
  SceneDescription d;
  d.room.length = 4;
  d.room.width = 3;
  d.room.height = 2.5;
  BoxDescription b;
  b.x = 2;
  b.y = 1.5;
  b.half_x = 0.25;
  b.half_y = 0.25;
  b.height = 1;
  d.boxes.push_back(b);
  auto s = Scene::build(d);
  EXPECT_TRUE(s.isOk()) << s.status().message();
  return *s;
}

AttributeColumn column(const std::string& name, ScalarType type, const std::vector<double>& v) {
  AttributeColumn c;
  c.name = name;
  c.type = type;
  c.bytes.resize(v.size() * scalarSize(type));
  for (size_t i = 0; i < v.size(); ++i)
    doubleToScalar(type, v[i], c.bytes.data() + i * scalarSize(type));
  return c;
}

EvalOptions singleThreaded() {
  EvalOptions o;
  o.threads = 1;
  return o;
}

TEST(SummarizeErrors, EmptyOneAndThePercentileRank) {
  const ErrorSummary none = summarizeErrors({});
  EXPECT_EQ(none.count, 0u);
  EXPECT_EQ(none.mean, 0);
  EXPECT_EQ(none.max, 0);
  const ErrorSummary one = summarizeErrors({0.25});
  EXPECT_EQ(one.count, 1u);
  EXPECT_EQ(one.mean, 0.25);
  EXPECT_EQ(one.rms, 0.25);
  EXPECT_EQ(one.p95, 0.25);
  EXPECT_EQ(one.max, 0.25);
  // p95 is the value of rank floor(0.95 n) (0-based) among the sorted errors: for 20 values
  // rank 19, the largest; for 40 values rank 38, the second largest.
  std::vector<double> e;
  for (int k = 20; k >= 1; --k) e.push_back(k);
  EXPECT_EQ(summarizeErrors(e).p95, 20);
  for (int k = 21; k <= 40; ++k) e.push_back(k);
  EXPECT_EQ(summarizeErrors(e).p95, 39);
  EXPECT_EQ(summarizeErrors(e).max, 40);
}

// 40 points at heights k/64, k = 1..40, shuffled, spread over the middle of the floor.
TEST(MeshEvaluation, PointsAtKnownHeightsGiveExactSummaries) {
  const Scene scene = emptyHall();
  std::vector<int> k(40);
  std::iota(k.begin(), k.end(), 1);
  std::shuffle(k.begin(), k.end(), std::mt19937(7));
  std::vector<Vec3> p;
  for (size_t i = 0; i < k.size(); ++i)
    p.push_back({1.5 + 0.025 * static_cast<double>(i % 8), 1.25 + 0.1 * static_cast<double>(i / 8),
                 k[i] / 64.0});
  const MeshEvaluation ev = evaluateMesh(p, {}, nullptr, nullptr, scene, singleThreaded());
  EXPECT_FALSE(ev.has_regions);
  EXPECT_EQ(ev.all.count, 40u);
  // sum k = 820, sum k^2 = 22140: mean 820/64/40 = 41/128, RMS sqrt(22140/4096/40).
  EXPECT_EQ(ev.all.mean, 41.0 / 128);
  EXPECT_EQ(ev.all.rms, std::sqrt(1107.0 / 8192));
  EXPECT_EQ(ev.all.p95, 39.0 / 64);
  EXPECT_EQ(ev.all.max, 40.0 / 64);
  EXPECT_TRUE(ev.by_scan.empty()) << "no scan_id column, no per-scan split";
  EXPECT_EQ(ev.created_faces, 0u);
  EXPECT_EQ(ev.stats.faces, 0u);

  // Threads split the vertices; the result is the same bits.
  EvalOptions four;
  four.threads = 4;
  std::vector<Vec3> many;
  for (int r = 0; r < 300; ++r) many.insert(many.end(), p.begin(), p.end());
  const MeshEvaluation a = evaluateMesh(many, {}, nullptr, nullptr, scene, singleThreaded());
  const MeshEvaluation b = evaluateMesh(many, {}, nullptr, nullptr, scene, four);
  EXPECT_EQ(a.all.count, 12000u);
  EXPECT_EQ(a.all.mean, b.all.mean);
  EXPECT_EQ(a.all.rms, b.all.rms);
  EXPECT_EQ(a.all.p95, 39.0 / 64);
  EXPECT_EQ(b.all.max, 40.0 / 64);
}

TEST(MeshEvaluation, ScanIdColumnSplitsBySource) {
  const Scene scene = emptyHall();
  // Scan 2: heights 1/8, 3/8; scan 0: 1/4, 1/2, 1/2 (ids need not be contiguous).
  const std::vector<Vec3> p = {
      {1, 1, 0.125}, {1.5, 1, 0.25}, {2, 1, 0.375}, {2.5, 1, 0.5}, {3, 1, 0.5}};
  const AttributeColumn scan = column("scan_id", ScalarType::kUInt32, {2, 0, 2, 0, 0});
  const MeshEvaluation ev = evaluateMesh(p, {}, &scan, nullptr, scene, singleThreaded());
  ASSERT_EQ(ev.by_scan.size(), 2u);
  ASSERT_TRUE(ev.by_scan.count(0) && ev.by_scan.count(2));
  const ErrorSummary& s0 = ev.by_scan.at(0);
  const ErrorSummary& s2 = ev.by_scan.at(2);
  EXPECT_EQ(s2.count, 2u);
  EXPECT_EQ(s2.mean, 0.25);
  EXPECT_EQ(s2.rms, std::sqrt((0.015625 + 0.140625) / 2));
  EXPECT_EQ(s2.max, 0.375);
  EXPECT_EQ(s0.count, 3u);
  EXPECT_EQ(s0.mean, 1.25 / 3);
  EXPECT_EQ(s0.p95, 0.5);
  EXPECT_EQ(s0.max, 0.5);
  EXPECT_EQ(ev.all.count, 5u);
  EXPECT_EQ(ev.all.mean, 1.75 / 5);
}

TEST(MeshEvaluation, UnusedVerticesAreIgnoredWhenThereAreFaces) {
  const Scene scene = emptyHall();
  // A square of two triangles 1/16 and 1/8 above the floor; vertex 4 (1 m up) and vertex 5
  // (0.9 m up, scan 9) are used by no face.
  const std::vector<Vec3> p = {{1, 1, 0.0625},  {1.5, 1, 0.0625}, {1.5, 1.5, 0.125},
                               {1, 1.5, 0.125}, {2, 2, 1},        {2, 1, 0.875}};
  const std::vector<Triangle> f = {{0, 1, 2}, {0, 2, 3}};
  const AttributeColumn scan = column("scan_id", ScalarType::kUInt32, {0, 0, 1, 1, 0, 9});
  const MeshEvaluation ev = evaluateMesh(p, f, &scan, nullptr, scene, singleThreaded());
  EXPECT_EQ(ev.all.count, 4u);
  EXPECT_EQ(ev.all.mean, 0.09375);
  EXPECT_EQ(ev.all.max, 0.125);
  EXPECT_EQ(ev.by_scan.size(), 2u) << "scan 9 has only an unused vertex";
  EXPECT_EQ(ev.by_scan.at(0).max, 0.0625);
  EXPECT_EQ(ev.by_scan.at(1).mean, 0.125);
  EXPECT_EQ(ev.stats.vertices, 4u);
  EXPECT_EQ(ev.stats.faces, 2u);
  EXPECT_EQ(ev.stats.border_edges, 4u);

  // The same points without faces: all six count.
  const MeshEvaluation points = evaluateMesh(p, {}, &scan, nullptr, scene, singleThreaded());
  EXPECT_EQ(points.all.count, 6u);
  EXPECT_EQ(points.all.max, 1.0);
  EXPECT_EQ(points.by_scan.size(), 3u);
}

TEST(MeshEvaluation, CreatedFacesAreThoseWithNegativeScanId) {
  const Scene scene = emptyHall();
  const std::vector<Vec3> p = {{1, 1, 0.5}, {2, 1, 0.5}, {2, 2, 0.5}, {1, 2, 0.5}, {3, 2, 0.5}};
  const std::vector<Triangle> f = {{0, 1, 2}, {0, 2, 3}, {1, 4, 2}, {3, 2, 4}, {0, 3, 4}};
  const AttributeColumn fscan = column("scan_id", ScalarType::kInt32, {0, -1, 3, -1, -5});
  EXPECT_EQ(evaluateMesh(p, f, nullptr, &fscan, scene, singleThreaded()).created_faces, 3u);
  EXPECT_EQ(evaluateMesh(p, f, nullptr, nullptr, scene, singleThreaded()).created_faces, 0u);
}

// Stations at either end of the box, at 0.5 m: floor points beyond the box are seen by one.
TEST(MeshEvaluation, OverlapWhereTwoStationsSeeSingleWhereOne) {
  const Scene scene = hallWithBox();
  const std::vector<Vec3> p = {
      {2.75, 1.5, 1 / 64.0},  // behind the box from A: single
      {1.25, 1.5, 2 / 64.0},  // behind the box from B: single
      {2, 0.25, 3 / 64.0},    // beside the box: overlap
      {1, 0.5, 4 / 64.0},     // overlap
      {3, 2.5, 5 / 64.0},     // overlap
  };
  for (const Vec3& q : p) ASSERT_EQ(scene.distance(q), q.z);
  EvalOptions o = singleThreaded();
  o.stations = {{0.5, 1.5, 0.5}, {3.5, 1.5, 0.5}};
  o.min_cell_vertices = 1;
  const MeshEvaluation ev = evaluateMesh(p, {}, nullptr, nullptr, scene, o);
  ASSERT_TRUE(ev.has_regions);
  EXPECT_EQ(ev.single.count, 2u);
  EXPECT_EQ(ev.single.mean, 1.5 / 64);
  EXPECT_EQ(ev.single.max, 2 / 64.0);
  EXPECT_EQ(ev.overlap.count, 3u);
  EXPECT_EQ(ev.overlap.mean, 4 / 64.0);
  EXPECT_EQ(ev.overlap.max, 5 / 64.0);
  EXPECT_EQ(ev.all.count, 5u);
  // The cells are the overlap's only: three vertices, one per cell.
  EXPECT_EQ(ev.overlap_cells.cells, 3u);
  EXPECT_EQ(ev.overlap_cells.rms, std::sqrt((9.0 + 16 + 25) / 4096 / 3));

  // One station: nothing is overlap.
  o.stations = {{0.5, 1.5, 0.5}};
  const MeshEvaluation one = evaluateMesh(p, {}, nullptr, nullptr, scene, o);
  EXPECT_TRUE(one.has_regions);
  EXPECT_EQ(one.overlap.count, 0u);
  EXPECT_EQ(one.single.count, 5u);
  EXPECT_EQ(one.overlap_cells.cells, 0u);
  EXPECT_EQ(one.overlap_cells.rms, 0);

  // Without the box every point is seen from both.
  o.stations = {{0.5, 1.5, 0.5}, {3.5, 1.5, 0.5}};
  const MeshEvaluation open = evaluateMesh(p, {}, nullptr, nullptr, emptyHall(), o);
  EXPECT_EQ(open.overlap.count, 5u);
  EXPECT_EQ(open.single.count, 0u);
}

// Cells of 0.25 m along y = 1..1.25 (iy = 4), all in iz = 0; per cell (scan: vertices x height):
//   A (ix 4): scan 0: 8 x 1/32, scan 1: 8 x 3/32  -> both qualify (8 vertices each)
//   B (ix 5): scan 0: 12 x 2/32, scan 1: 4 x 6/32 -> only scan 0 qualifies
//   D (ix 6): scan 0: 6 x 1/32, scan 1: 2 x 3/32  -> the cell qualifies (8), no scan alone
//   C (ix 7): scan 1: 7 x 5/32                     -> too few vertices, no cell
TEST(MeshEvaluation, CellRmsWeighsCellsEquallyAndTakesTheBestAndWorstScanPerCell) {
  const Scene scene = emptyHall();
  std::vector<Vec3> p;
  std::vector<double> scan;
  const auto put = [&](int ix, int s, int count, int height_32nds) {
    int j = 0;
    for (const Vec3& q : p) j += q.x >= ix * 0.25 && q.x < (ix + 1) * 0.25;
    for (int i = 0; i < count; ++i, ++j) {
      p.push_back({ix * 0.25 + (j % 8 + 1) / 64.0, 1 + (j / 8 + 1) / 64.0, height_32nds / 32.0});
      scan.push_back(s);
    }
  };
  put(4, 0, 8, 1);
  put(4, 1, 8, 3);
  put(5, 0, 12, 2);
  put(5, 1, 4, 6);
  put(6, 0, 6, 1);
  put(6, 1, 2, 3);
  put(7, 1, 7, 5);
  const AttributeColumn vscan = column("scan_id", ScalarType::kUInt32, scan);
  EvalOptions o = singleThreaded();
  o.keep_cells = true;
  const MeshEvaluation ev = evaluateMesh(p, {}, &vscan, nullptr, scene, o);

  // Vertex-weighted: sum of squares 471/1024 over 47 vertices.
  EXPECT_EQ(ev.all.count, 47u);
  EXPECT_EQ(ev.all.rms, std::sqrt(471.0 / 1024 / 47));
  // Cell-weighted: cell MSEs A 80/16, B 192/16, D 24/8 (in 1/1024), C left out.
  const CellErrors& c = ev.overlap_cells;
  EXPECT_EQ(c.cells, 3u);
  EXPECT_EQ(c.rms, std::sqrt((5.0 + 12 + 3) / 1024 / 3));
  EXPECT_GT(std::fabs(c.rms - ev.all.rms), 1e-3) << "the case must tell the two weightings apart";
  EXPECT_EQ(c.multi_scan_cells, 1u);
  // Best per cell: A scan 0 (1), B scan 0 (4), D its main scan 0 (1); worst: A scan 1 (9).
  EXPECT_EQ(c.best_scan_rms, std::sqrt(2.0) / 32);
  EXPECT_EQ(c.worst_scan_rms, std::sqrt((9.0 + 4 + 1) / 1024 / 3));

  // Every cell's records, low cells included, sorted, the whole cell (-1) first.
  struct Want {
    int64_t ix, scan;
    uint64_t n;
    double rms;
  };
  const Want want[] = {{4, -1, 16, std::sqrt(5.0) / 32},
                       {4, 0, 8, 1 / 32.0},
                       {4, 1, 8, 3 / 32.0},
                       {5, -1, 16, std::sqrt(12.0) / 32},
                       {5, 0, 12, 2 / 32.0},
                       {5, 1, 4, 6 / 32.0},
                       {6, -1, 8, std::sqrt(3.0) / 32},
                       {6, 0, 6, 1 / 32.0},
                       {6, 1, 2, 3 / 32.0},
                       {7, -1, 7, 5 / 32.0},
                       {7, 1, 7, 5 / 32.0}};
  ASSERT_EQ(ev.cells.size(), std::size(want));
  for (size_t i = 0; i < ev.cells.size(); ++i) {
    SCOPED_TRACE(i);
    const CellRecord& r = ev.cells[i];
    EXPECT_EQ(r.ix, want[i].ix);
    EXPECT_EQ(r.iy, 4);
    EXPECT_EQ(r.iz, 0);
    EXPECT_EQ(r.scan, want[i].scan);
    EXPECT_EQ(r.vertices, want[i].n);
    EXPECT_EQ(r.rms, want[i].rms);
  }
  // Without keep_cells no records.
  EXPECT_TRUE(evaluateMesh(p, {}, &vscan, nullptr, scene, singleThreaded()).cells.empty());
}

TEST(MeshEvaluation, CellsOnNegativeCoordinatesAreTheirOwn) {
  // Cell index floor(v / cell): -0.1 is in cell -1, 0.1 in cell 0 (no truncation toward zero).
  const Scene scene = emptyHall();
  const std::vector<Vec3> p = {{1.1, 1.1, -0.125}, {1.1, 1.1, 0.125}};
  EvalOptions o = singleThreaded();
  o.min_cell_vertices = 1;
  o.keep_cells = true;
  const MeshEvaluation ev = evaluateMesh(p, {}, nullptr, nullptr, scene, o);
  EXPECT_EQ(ev.overlap_cells.cells, 2u);
  ASSERT_EQ(ev.cells.size(), 4u);
  EXPECT_EQ(ev.cells[0].iz, -1);
  EXPECT_EQ(ev.cells[2].iz, 0);
}

// ---- mesh statistics -----------------------------------------------------------------------

TEST(MeshStats, SingleTriangleHasThreeBorderEdges) {
  const std::vector<Vec3> p = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {5, 5, 5}};
  const MeshStats s = computeMeshStats(p, {{0, 1, 2}});
  EXPECT_EQ(s.vertices, 3u);
  EXPECT_EQ(s.faces, 1u);
  EXPECT_EQ(s.edges, 3u);
  EXPECT_EQ(s.border_edges, 3u);
  EXPECT_EQ(s.nonmanifold_edges, 0u);
  EXPECT_EQ(s.nonmanifold_vertices, 0u);
  EXPECT_EQ(s.inconsistent_edges, 0u);
  EXPECT_EQ(s.components, 1u);
  EXPECT_EQ(s.degenerate_faces, 0u);
  EXPECT_EQ(s.pointedness_max, std::sqrt(2.0));
  EXPECT_EQ(s.pointedness_mean, std::sqrt(2.0));
}

TEST(MeshStats, ClosedTetrahedronHasNoBorder) {
  const std::vector<Vec3> p = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  // Outward: every edge used once in each direction.
  std::vector<Triangle> f = {{0, 2, 1}, {0, 1, 3}, {1, 2, 3}, {0, 3, 2}};
  MeshStats s = computeMeshStats(p, f);
  EXPECT_EQ(s.edges, 6u);
  EXPECT_EQ(s.border_edges, 0u);
  EXPECT_EQ(s.inconsistent_edges, 0u);
  EXPECT_EQ(s.nonmanifold_edges, 0u);
  EXPECT_EQ(s.nonmanifold_vertices, 0u);
  EXPECT_EQ(s.components, 1u);
  // One face flipped: its three edges are used twice in one direction.
  f[2] = {1, 3, 2};
  s = computeMeshStats(p, f);
  EXPECT_EQ(s.border_edges, 0u);
  EXPECT_EQ(s.inconsistent_edges, 3u);
}

TEST(MeshStats, NonManifoldEdgeVertexDegenerateAndComponents) {
  const std::vector<Vec3> p = {// a fin: three triangles on the edge (0, 1)
                               {0, 0, 0},
                               {1, 0, 0},
                               {0.5, 1, 0},
                               {0.5, -1, 0},
                               {0.5, 0, 1},
                               // a bow-tie at vertex 5: two triangles meeting only there
                               {3, 0, 0},
                               {4, 1, 0},
                               {4, -1, 0},
                               {2, 1, 0},
                               {2, -1, 0},
                               // collinear, then a face with a repeated index
                               {6, 0, 0},
                               {7, 0, 0},
                               {8, 0, 0},
                               {9, 0, 0},
                               {10, 1, 0}};
  const std::vector<Triangle> f = {{0, 1, 2}, {1, 0, 3},    {0, 1, 4},   {5, 6, 7},
                                   {5, 8, 9}, {10, 11, 12}, {13, 13, 14}};
  const MeshStats s = computeMeshStats(p, f);
  EXPECT_EQ(s.nonmanifold_edges, 1u);
  EXPECT_EQ(s.nonmanifold_vertices, 1u) << "vertex 5; vertices 0 and 1 have one fan each";
  EXPECT_EQ(s.degenerate_faces, 2u);
  // Edge-connected: the fin, the two bow-tie halves, the collinear face, the repeated one.
  EXPECT_EQ(s.components, 5u);
  EXPECT_EQ(s.vertices, 15u);
  // Fin: 6 border edges + (0, 1); bow-tie: 6; collinear: 3; (13, 14) used once each way.
  EXPECT_EQ(s.border_edges, 6u + 6 + 3);
  EXPECT_EQ(s.edges, 7u + 6 + 3 + 1);
  EXPECT_EQ(s.inconsistent_edges, 0u);
  // Pointedness over the five non-degenerate faces: the fin's three (sides 1, sqrt(1.25),
  // sqrt(1.25)) and the bow-tie's two (sides sqrt(2), sqrt(2), 2).
  EXPECT_DOUBLE_EQ(s.pointedness_max, std::sqrt(2.0));
  EXPECT_DOUBLE_EQ(s.pointedness_mean, (3 * std::sqrt(1.25) + 2 * std::sqrt(2.0)) / 5);
}

// Brute force: every vertex pair tried as an edge against every face, face adjacency by shared
// vertex pairs, fans by shared second vertex.
MeshStats bruteForceStats(const std::vector<Vec3>& p, const std::vector<Triangle>& faces) {
  MeshStats s;
  const uint32_t nv = static_cast<uint32_t>(p.size());
  s.faces = faces.size();
  std::set<uint32_t> used;
  for (const Triangle& t : faces) used.insert(t.begin(), t.end());
  s.vertices = used.size();
  const auto has = [](const Triangle& t, uint32_t v) {
    return t[0] == v || t[1] == v || t[2] == v;
  };
  const auto directed = [](const Triangle& t, uint32_t a, uint32_t b) {
    for (int k = 0; k < 3; ++k)
      if (t[k] == a && t[(k + 1) % 3] == b) return true;
    return false;
  };
  for (uint32_t a = 0; a < nv; ++a)
    for (uint32_t b = a + 1; b < nv; ++b) {
      int fwd = 0, bwd = 0;
      for (const Triangle& t : faces) {
        fwd += directed(t, a, b);
        bwd += directed(t, b, a);
      }
      const int n = fwd + bwd;
      if (n == 0) continue;
      ++s.edges;
      s.border_edges += n == 1;
      s.nonmanifold_edges += n >= 3;
      s.inconsistent_edges += n == 2 && fwd != 1;
    }
  const auto shared = [&](const Triangle& x, const Triangle& y) {
    int n = 0;
    for (uint32_t v : x) n += has(y, v);
    return n;
  };
  // Connected components of a graph on `nodes` by flood fill.
  const auto components = [](size_t n, const auto& linked) {
    std::vector<int> label(n, -1);
    uint64_t count = 0;
    for (size_t i = 0; i < n; ++i) {
      if (label[i] >= 0) continue;
      std::vector<size_t> stack = {i};
      label[i] = static_cast<int>(count);
      while (!stack.empty()) {
        const size_t u = stack.back();
        stack.pop_back();
        for (size_t w = 0; w < n; ++w)
          if (label[w] < 0 && linked(u, w)) {
            label[w] = static_cast<int>(count);
            stack.push_back(w);
          }
      }
      ++count;
    }
    return count;
  };
  s.components =
      components(faces.size(), [&](size_t i, size_t j) { return shared(faces[i], faces[j]) >= 2; });
  for (uint32_t v = 0; v < nv; ++v) {
    std::vector<Triangle> around;
    for (const Triangle& t : faces)
      if (has(t, v)) around.push_back(t);
    const auto fans = components(around.size(), [&](size_t i, size_t j) {
      for (uint32_t w : around[i])
        if (w != v && has(around[j], w)) return true;
      return false;
    });
    s.nonmanifold_vertices += fans > 1;
  }
  std::vector<double> pointed;
  for (const Triangle& t : faces) {
    const Vec3 e1 = p[t[1]] - p[t[0]], e2 = p[t[2]] - p[t[0]];
    const Vec3 n = cross(e1, e2);
    if (n.x == 0 && n.y == 0 && n.z == 0) {
      ++s.degenerate_faces;
      continue;
    }
    const double l[3] = {distance(p[t[0]], p[t[1]]), distance(p[t[1]], p[t[2]]),
                         distance(p[t[2]], p[t[0]])};
    pointed.push_back(*std::max_element(l, l + 3) / *std::min_element(l, l + 3));
  }
  if (!pointed.empty()) {
    s.pointedness_max = *std::max_element(pointed.begin(), pointed.end());
    s.pointedness_mean =
        std::accumulate(pointed.begin(), pointed.end(), 0.0) / static_cast<double>(pointed.size());
  }
  return s;
}

TEST(MeshStats, RandomMeshesAgreeWithBruteForce) {
  // Few vertices and many faces: non-manifold edges, bow-ties, flipped neighbours, duplicate
  // faces and (integer coordinates, some coincident or collinear) degenerate faces all occur.
  uint64_t seen_nonmanifold = 0, seen_bowtie = 0, seen_inconsistent = 0, seen_degenerate = 0;
  for (uint32_t seed = 1; seed <= 40; ++seed) {
    SCOPED_TRACE(seed);
    std::mt19937 rng(seed);
    const uint32_t nv = 6 + seed % 10, nf = 3 + seed % 17;
    std::uniform_int_distribution<int> coord(0, 3);
    std::uniform_int_distribution<uint32_t> vertex(0, nv - 1);
    std::vector<Vec3> p(nv);
    for (Vec3& q : p) q = {double(coord(rng)), double(coord(rng)), double(coord(rng))};
    std::vector<Triangle> f;
    while (f.size() < nf) {
      const Triangle t = {vertex(rng), vertex(rng), vertex(rng)};
      if (t[0] != t[1] && t[1] != t[2] && t[0] != t[2]) f.push_back(t);
    }
    const MeshStats got = computeMeshStats(p, f);
    const MeshStats want = bruteForceStats(p, f);
    EXPECT_EQ(got.vertices, want.vertices);
    EXPECT_EQ(got.faces, want.faces);
    EXPECT_EQ(got.edges, want.edges);
    EXPECT_EQ(got.border_edges, want.border_edges);
    EXPECT_EQ(got.nonmanifold_edges, want.nonmanifold_edges);
    EXPECT_EQ(got.inconsistent_edges, want.inconsistent_edges);
    EXPECT_EQ(got.nonmanifold_vertices, want.nonmanifold_vertices);
    EXPECT_EQ(got.components, want.components);
    EXPECT_EQ(got.degenerate_faces, want.degenerate_faces);
    EXPECT_EQ(got.pointedness_max, want.pointedness_max);
    EXPECT_NEAR(got.pointedness_mean, want.pointedness_mean, 1e-12);
    seen_nonmanifold += want.nonmanifold_edges;
    seen_bowtie += want.nonmanifold_vertices;
    seen_inconsistent += want.inconsistent_edges;
    seen_degenerate += want.degenerate_faces;
  }
  // The meshes exercise every count.
  EXPECT_GT(seen_nonmanifold, 0u);
  EXPECT_GT(seen_bowtie, 0u);
  EXPECT_GT(seen_inconsistent, 0u);
  EXPECT_GT(seen_degenerate, 0u);
}

}  // namespace
}  // namespace meshfuse
