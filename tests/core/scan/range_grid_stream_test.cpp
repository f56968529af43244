// triangulateRangeGridStream against triangulateRangeGrid on the same column-major grids: the
// same faces under the same numbers, the same statistics, and for every vertex of a piece the
// degree and first face the whole scan gives it; and the banded repair's own property, a
// vertex-manifold result with bands of one column.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <numbers>
#include <random>

#include "meshfuse/fusion/fuse_scans.h"
#include "meshfuse/scan/range_grid_triangulation.h"
#include "support/mesh_oracles.h"
#include "support/threaded_pieces.h"

namespace meshfuse {
namespace {

// A column-major scan as the PTX reader makes one: vertices numbered column by column, source
// index c * rows + r, a float intensity per vertex. A TLS-like panorama over `degrees` of
// azimuth (360: a full circle) with range noise, depth jumps, a grazing sector, cells without
// a return and, with `repeats`, points repeated from the cell above (zero-area faces).
ScanMesh columnScan(uint32_t cols, uint32_t rows, double degrees, uint64_t seed, bool repeats) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0, 1);
  ScanMesh s;
  s.file = "stream";
  s.position_type = {ScalarType::kFloat64, ScalarType::kFloat64, ScalarType::kFloat64};
  RangeGrid g;
  g.cols = cols;
  g.rows = rows;
  g.column_major = true;
  g.cell_vertex.assign(size_t(cols) * rows, kNoIndex);
  std::vector<float> intensity;
  const double step = degrees / cols * std::numbers::pi / 180;
  for (uint32_t c = 0; c < cols; ++c)
    for (uint32_t r = 0; r < rows; ++r) {
      if (u(rng) < 0.08) continue;
      const double az = c * step, el = (static_cast<double>(r) - rows / 2.0) * step;
      double range = 4 + std::sin(3 * az) + 0.01 * u(rng);
      if ((c / 7) % 5 == 0) range += 1.5;
      if (c > cols / 2 && c < cols / 2 + cols / 10) range *= 1 + 4 * (c - cols / 2.0) / cols;
      Vec3 p{range * std::cos(el) * std::cos(az), range * std::cos(el) * std::sin(az),
             range * std::sin(el)};
      if (repeats && r > 0 && g.at(r - 1, c) != kNoIndex && u(rng) < 0.05)
        p = s.positions[g.at(r - 1, c)];
      g.cell_vertex[size_t(r) * cols + c] = s.vertexCount();
      s.positions.push_back(p);
      s.source_index.push_back(c * rows + r);
      intensity.push_back(static_cast<float>(u(rng)));
    }
  AttributeColumn a;
  a.name = "intensity";
  a.type = ScalarType::kFloat32;
  a.bytes.resize(intensity.size() * 4);
  std::memcpy(a.bytes.data(), intensity.data(), a.bytes.size());
  s.attributes.push_back(std::move(a));
  s.grid = std::move(g);
  s.sensor.kind = SensorKind::kViewpoint;
  s.sensor.position = {0, 0, 0};
  return s;
}

// The scan's grid as a GridColumnSource (counting the columns it is asked for).
class MemorySource : public GridColumnSource {
 public:
  explicit MemorySource(const ScanMesh& s) : s_(s), g_(*s.grid) {
    first_.assign(g_.cols + 1, 0);
    for (uint32_t c = 0; c < g_.cols; ++c) {
      uint32_t n = 0;
      for (uint32_t r = 0; r < g_.rows; ++r) n += g_.at(r, c) != kNoIndex;
      first_[c + 1] = first_[c] + n;
    }
  }
  uint32_t cols() const override { return g_.cols; }
  uint32_t rows() const override { return g_.rows; }
  uint32_t firstVertex(uint32_t c) const override { return first_[c]; }
  Status read(uint32_t c0, uint32_t c1, GridColumns& out) override {
    if (c0 > c1 || c1 > g_.cols) return Status::invalid("columns out of range");
    columns_read += c1 - c0;
    out = GridColumns{};
    out.c0 = c0;
    out.c1 = c1;
    out.first_vertex = first_[c0];
    AttributeColumn a = s_.attributes[0];
    a.bytes.clear();
    for (uint32_t c = c0; c < c1; ++c)
      for (uint32_t r = 0; r < g_.rows; ++r) {
        const uint32_t v = g_.at(r, c);
        if (v == kNoIndex) {
          out.cell.push_back(kNoIndex);
          continue;
        }
        EXPECT_EQ(v, first_[c0] + out.positions.size()) << "vertices numbered column by column";
        out.cell.push_back(static_cast<uint32_t>(out.positions.size()));
        out.positions.push_back(s_.positions[v]);
        out.source.push_back(s_.source_index[v]);
        a.bytes.insert(a.bytes.end(), s_.attributes[0].at(v), s_.attributes[0].at(v) + 4);
      }
    out.attributes.push_back(std::move(a));
    return Status::ok();
  }
  uint64_t columns_read = 0;

 private:
  const ScanMesh& s_;
  const RangeGrid& g_;
  std::vector<uint32_t> first_;
};

struct Compared {
  uint64_t bands = 0, dropped_bow_tie = 0, zero_area = 0;
  bool wrapped = false;
};

// Streams `base` and checks everything against the whole triangulation.
Compared expectStreamedAsWhole(const ScanMesh& base, const RangeGridOptions& o) {
  Compared out;
  ScanMesh whole = base;
  RangeGridStats st;
  EXPECT_TRUE(triangulateRangeGrid(whole, o, &st).isOk());
  out.zero_area = dropZeroAreaFaces(whole);
  // Degree and first face of every vertex in the whole scan.
  std::vector<uint32_t> degree(whole.vertexCount(), 0);
  std::vector<uint64_t> first(whole.vertexCount(), UINT64_MAX);
  for (size_t f = 0; f < whole.triangles.size(); ++f)
    for (const uint32_t v : whole.triangles[f]) {
      ++degree[v];
      first[v] = std::min<uint64_t>(first[v], f);
    }

  MemorySource source(base);
  std::vector<int> seen(whole.triangles.size(), 0);
  std::vector<uint32_t> order;
  bool sampled = false;
  GridStreamSink sink;
  sink.sampled = [&](const ScanMesh& sample, double weight) {
    EXPECT_FALSE(sampled);
    EXPECT_GE(weight, 1);
    EXPECT_FALSE(sample.triangles.empty());
    sampled = true;
    return Status::ok();
  };
  sink.piece = [&](ScanPiece&& p) {
    EXPECT_TRUE(sampled) << "the sample comes before the pieces";
    order.push_back(p.index);
    const ScanMesh& m = p.mesh;
    EXPECT_EQ(m.positions.size(), p.vertex.size());
    for (size_t i = 0; i < m.triangles.size(); ++i) {
      const uint64_t f = p.first_face + i;
      if (f >= whole.triangles.size()) {
        ADD_FAILURE() << "face " << f << " beyond the whole scan's";
        break;
      }
      ++seen[f];
      Triangle t;
      for (int k = 0; k < 3; ++k) t[k] = p.vertex[m.triangles[i][k]];
      EXPECT_EQ(t, whole.triangles[f]) << "face " << f;
      for (const uint32_t v : m.triangles[i]) {
        const uint32_t g = p.vertex[v];
        EXPECT_EQ(m.positions[v], base.positions[g]);
        EXPECT_EQ(m.source_index[v], base.source_index[g]);
        EXPECT_EQ(0, std::memcmp(m.attributes[0].at(v), base.attributes[0].at(g), 4));
        EXPECT_EQ(p.degree[v], degree[g]) << "vertex " << g;
        Triangle ff;
        for (int k = 0; k < 3; ++k) ff[k] = p.vertex[p.first_face_of[v][k]];
        EXPECT_EQ(ff, whole.triangles[first[g]]) << "first face of vertex " << g;
      }
    }
    return Status::ok();
  };
  auto streamed = triangulateRangeGridStream(source, base.sensor, o, sink);
  EXPECT_TRUE(streamed.isOk()) << streamed.status().message();
  if (!streamed.isOk()) return out;
  EXPECT_EQ(std::count(seen.begin(), seen.end(), 1), static_cast<long>(seen.size()))
      << "every face in exactly one piece";
  const RangeGridStats& ss = streamed->stats;
  EXPECT_EQ(streamed->vertices, base.vertexCount());
  EXPECT_EQ(streamed->triangles, whole.triangles.size());
  EXPECT_EQ(streamed->zero_area_dropped, out.zero_area);
  EXPECT_EQ(ss.median_spacing, st.median_spacing);
  EXPECT_EQ(ss.angular_step, st.angular_step);
  EXPECT_EQ(ss.max_edge, st.max_edge);
  EXPECT_EQ(ss.wrapped, st.wrapped);
  EXPECT_EQ(ss.flipped, st.flipped);
  EXPECT_EQ(ss.candidates, st.candidates);
  EXPECT_EQ(ss.rejected_long, st.rejected_long);
  EXPECT_EQ(ss.rejected_oblique, st.rejected_oblique);
  EXPECT_EQ(ss.dropped_bow_tie, st.dropped_bow_tie);
  std::sort(order.begin(), order.end());
  for (size_t k = 0; k < order.size(); ++k) EXPECT_EQ(order[k], k) << "each piece once";
  out.bands = order.size();
  out.dropped_bow_tie = st.dropped_bow_tie;
  out.wrapped = st.wrapped;
  // Memory: each pass reads the grid about once (windows overlap by a few columns).
  EXPECT_LT(source.columns_read, uint64_t{base.grid->cols} * 4 + out.bands * 12 + 16);
  return out;
}

TEST(RangeGridStream, GivesTheWholeTriangulationBandByBand) {
  uint64_t bands = 0, dropped = 0, wrapped = 0, cases = 0;
  for (const double degrees : {360.0, 200.0})
    for (const uint64_t seed : {1, 2, 3}) {
      const ScanMesh base = columnScan(90, 40, degrees, seed, false);
      // Bands of 1, 2, 3 and 7 columns, and one band for the whole grid.
      for (const uint32_t band_cols : {1u, 2u, 3u, 7u, 1000u}) {
        SCOPED_TRACE(std::to_string(degrees) + " degrees, seed " + std::to_string(seed) + ", " +
                     std::to_string(band_cols) + " columns a band");
        RangeGridOptions o;
        o.band_cells = band_cols * 40;
        const Compared c = expectStreamedAsWhole(base, o);
        bands += c.bands;
        dropped += c.dropped_bow_tie;
        wrapped += c.wrapped;
        ++cases;
      }
    }
  // What the test is about did happen: many bands, bow-ties dropped, full circles closed.
  EXPECT_GT(bands, cases * 10);
  EXPECT_GT(dropped, 50u);
  EXPECT_EQ(wrapped, cases / 2);
}

TEST(RangeGridStream, ThreadsAndZeroAreaFacesChangeNothing) {
  // Points repeated from the cell above make zero-area faces; without a sensor no beam test
  // rejects them, so the stream must drop them as engine::repairForFusion does.
  ScanMesh base = columnScan(60, 30, 360, 9, true);
  base.sensor = Sensor{};
  RangeGridOptions o;
  o.band_cells = 3 * 30;
  const Compared plain = expectStreamedAsWhole(base, o);
  EXPECT_GT(plain.zero_area, 0u);
  EXPECT_GT(plain.bands, 10u);
  // Pieces on three threads, and in reverse order, on a grid large enough to cut into pieces.
  const ScanMesh big = columnScan(400, 300, 360, 4, false);
  for (const ParallelFor& p : {testing::threadedPieces(3), testing::reversedPieces()}) {
    RangeGridOptions po;
    po.band_cells = 90 * 300;
    po.parallel = p;
    const Compared c = expectStreamedAsWhole(big, po);
    EXPECT_GT(c.bands, 3u);
  }
}

TEST(RangeGridStream, BandsOfOneColumnStayVertexManifold) {
  // The repair band by band (faces next to a finished band are never dropped) must still leave
  // no bow-tie anywhere, the seams and the closing of the circle included.
  uint64_t dropped = 0;
  for (const uint64_t seed : {5, 6, 7, 8}) {
    ScanMesh s = columnScan(120, 50, 360, seed, false);
    RangeGridOptions o;
    o.band_cells = 50;  // one column
    RangeGridStats st;
    ASSERT_TRUE(triangulateRangeGrid(s, o, &st).isOk());
    EXPECT_TRUE(st.wrapped);
    dropped += st.dropped_bow_tie;
    const auto mr = testing::openMeshCheck(s.positions, s.triangles);
    EXPECT_EQ(mr.refused_faces, 0u) << "seed " << seed;
    EXPECT_EQ(mr.nonmanifold_vertices, 0u) << "seed " << seed;
  }
  EXPECT_GT(dropped, 20u);
}

TEST(RangeGridStream, ASourceErrorIsReturned) {
  // A source that fails (a spill file gone bad) stops the stream with its message.
  class Failing : public MemorySource {
   public:
    using MemorySource::MemorySource;
    Status read(uint32_t c0, uint32_t c1, GridColumns& out) override {
      if (++reads == 3) return Status::invalid("spill: short read");
      return MemorySource::read(c0, c1, out);
    }
    int reads = 0;
  };
  const ScanMesh base = columnScan(40, 20, 360, 1, false);
  Failing source(base);
  RangeGridOptions o;
  o.band_cells = 5 * 20;
  GridStreamSink sink;
  sink.piece = [](ScanPiece&&) { return Status::ok(); };
  auto r = triangulateRangeGridStream(source, base.sensor, o, sink);
  ASSERT_FALSE(r.isOk());
  EXPECT_EQ(r.status().message(), "spill: short read");
}

}  // namespace
}  // namespace meshfuse
