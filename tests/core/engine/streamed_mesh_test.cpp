// A PLY mesh ingested window by window (engine::ingestStreamedMesh) against the oracle of the
// same file loaded whole, repaired and bucketed (bucketScan): every tile gets the same faces in
// the same order and the same vertex records, the scan table row is the same, and so is the
// tiling chosen from its sample; a mesh that needs repair is repaired alike.
#include "meshfuse/engine/streamed_mesh.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <map>
#include <random>

#include "meshfuse/fusion/fuse_scans.h"
#include "meshfuse/io/fused_ply_writer.h"
#include "meshfuse/io/ply_reader.h"
#include "meshfuse/scan/load_scan.h"
#include "support/test_paths.h"
#include "support/threaded_pieces.h"

namespace meshfuse {
namespace {

namespace fs = std::filesystem;

// A w x h grid of squares (two triangles each) over a wavy surface, with an intensity column,
// its faces in a shuffled order (a window then reaches all over the grid and vertices' first
// faces lie in earlier windows), and a zero-area face over three collinear extra vertices.
ScanMesh shuffledGrid(uint32_t w, uint32_t h, double step, uint32_t seed) {
  ScanMesh s;
  s.file = "grid.ply";
  AttributeColumn intensity{"intensity", ScalarType::kFloat32, {}};
  auto addVertex = [&](Vec3 p, float v) {
    s.positions.push_back(p);
    const auto* b = reinterpret_cast<const unsigned char*>(&v);
    intensity.bytes.insert(intensity.bytes.end(), b, b + 4);
  };
  for (uint32_t y = 0; y <= h; ++y)
    for (uint32_t x = 0; x <= w; ++x)
      addVertex({x * step, y * step, 0.002 * std::sin(x * 0.3) * std::cos(y * 0.2)},
                static_cast<float>(x + y) / 100.0f);
  auto id = [&](uint32_t x, uint32_t y) { return y * (w + 1) + x; };
  for (uint32_t y = 0; y < h; ++y)
    for (uint32_t x = 0; x < w; ++x) {
      s.triangles.push_back({id(x, y), id(x + 1, y), id(x + 1, y + 1)});
      s.triangles.push_back({id(x, y), id(x + 1, y + 1), id(x, y + 1)});
    }
  std::mt19937 rng(seed);
  std::shuffle(s.triangles.begin(), s.triangles.end(), rng);
  const auto first = static_cast<uint32_t>(s.positions.size());
  for (int k = 0; k < 3; ++k) addVertex({5.0 + k, 5.0 + k, 5.0 + k}, 1.0f);
  s.triangles.insert(s.triangles.begin() + s.triangles.size() / 2, {first, first + 1, first + 2});
  s.attributes.push_back(std::move(intensity));
  return s;
}

// What every tile gets: its faces in chunk order, and its vertex records (and attribute bytes)
// by id.
struct TileInputs {
  std::vector<TileFaceRecord> faces;
  std::map<uint64_t, std::pair<TileVertexRecord, std::vector<uint8_t>>> vertices;
  double reach = 0;
};
using Tiles = std::map<uint64_t, TileInputs>;

// Collects emitted inputs; checks that a tile's chunks come in ascending order and that a
// vertex given twice is given alike.
struct Collector {
  Tiles tiles;
  std::map<uint64_t, uint32_t> last_chunk;
  Status add(uint64_t m, TileInput&& in) {
    if (last_chunk.count(m) && in.chunk <= last_chunk[m])
      return Status::internal("chunks out of order");
    last_chunk[m] = in.chunk;
    TileInputs& t = tiles[m];
    t.reach = std::max(t.reach, in.reach);
    t.faces.insert(t.faces.end(), in.faces.begin(), in.faces.end());
    for (size_t i = 0; i < in.vertices.size(); ++i) {
      const uint8_t* a = in.vertex_attributes.data() + i * in.attribute_stride;
      std::pair<TileVertexRecord, std::vector<uint8_t>> v{in.vertices[i],
                                                          {a, a + in.attribute_stride}};
      auto [it, fresh] = t.vertices.emplace(in.vertices[i].gid, v);
      if (!fresh && it->second != v) return Status::internal("a vertex given two ways");
    }
    return Status::ok();
  }
};

void expectSameTiles(const Tiles& got, const Tiles& want) {
  ASSERT_EQ(got.size(), want.size());
  for (const auto& [m, w] : want) {
    SCOPED_TRACE(m);
    ASSERT_TRUE(got.count(m));
    const TileInputs& g = got.at(m);
    EXPECT_EQ(g.faces, w.faces);
    EXPECT_EQ(g.vertices, w.vertices);
    EXPECT_EQ(g.reach, w.reach);
  }
}

// A sink that collects what is emitted into `got` and counts the ticks.
void collectInto(engine::MeshStreamSink& sink, Collector& got, int& ticks) {
  sink.emit = [&got](uint64_t m, TileInput&& in) { return got.add(m, std::move(in)); };
  sink.tick = [&ticks] {
    ++ticks;
    return Status::ok();
  };
}

engine::MeshReader readerOf(const std::string& path) {
  return [path](const PlyMeshSink& sink) { return streamScan(path, LoadOptions{}, sink); };
}

TEST(StreamedMesh, TilesGetWhatBucketingTheWholeScanGivesThem) {
  const std::string dir = testing::scratchDir();
  // 138 k faces: a sample of every second face.
  const ScanMesh made = shuffledGrid(300, 230, 0.01, 7);
  const std::string path = dir + "/grid.ply";
  ASSERT_TRUE(writeScanPly(path, made, {}).isOk());

  auto whole = readPly(path);
  ASSERT_TRUE(whole.isOk()) << whole.status().message();
  const uint64_t dropped = engine::repairForFusion(*whole);
  EXPECT_EQ(dropped, 1u) << "the zero-area face";
  const TileLattice lattice(0.25, {0.03, 0.01, 0});
  Collector oracle;
  ASSERT_TRUE(engine::bucketScan(*whole, 4, lattice, [&](uint64_t m, TileInput&& in) {
                return oracle.add(m, std::move(in));
              }).isOk());
  ASSERT_GT(oracle.tiles.size(), 50u);

  FusionOptions options;
  options.min_gap = 0.002;
  options.max_gap = 0.01;
  const engine::Tiling want_tiling = engine::chooseTiling({*whole}, options, TiledOptions{}, 3);
  // (Windows of 2^18 faces: one window, which bucketPiece cuts into pieces of 2^16 faces.)
  for (const auto& [window, threaded] :
       {std::pair{977u, false}, std::pair{1u << 18, false}, std::pair{1u << 18, true}}) {
    SCOPED_TRACE(std::to_string(window) + (threaded ? " in threaded pieces" : ""));
    const ParallelFor parallel = threaded ? testing::threadedPieces(3) : ParallelFor{};
    Collector got;
    int sampled = 0, ticks = 0;
    engine::MeshStreamSink sink;
    sink.sampled = [&](const ScanMesh& sample, double weight) {
      ++sampled;
      EXPECT_EQ(got.tiles.size(), 0u) << "sampled before any input";
      EXPECT_EQ(weight, 2.0);
      const engine::Tiling t = engine::chooseTiling({sample}, options, TiledOptions{}, weight * 3);
      EXPECT_EQ(t.size, want_tiling.size);
      EXPECT_EQ(t.halo, want_tiling.halo);
      EXPECT_EQ(t.origin, want_tiling.origin);
      return Status::ok();
    };
    collectInto(sink, got, ticks);
    auto r =
        engine::ingestStreamedMesh(readerOf(path), dir, 4, lattice, sink, window, 500, parallel);
    ASSERT_TRUE(r.isOk()) << r.status().message();
    EXPECT_EQ(sampled, 1);
    // One tick for the triangles read (fewer than 2^20), one for the star check's one pass,
    // one per window.
    EXPECT_EQ(ticks, 2 + static_cast<int>((whole->triangles.size() + window - 1) / window));
    expectSameTiles(got.tiles, oracle.tiles);
    const engine::ScanInfo want = engine::scanInfo(*whole, dropped);
    EXPECT_EQ(r->info.file, want.file);
    EXPECT_EQ(r->info.vertices, want.vertices);
    EXPECT_EQ(r->info.triangles, want.triangles);
    EXPECT_EQ(r->info.repaired_dropped, want.repaired_dropped);
    EXPECT_EQ(r->info.attributes, want.attributes);
    EXPECT_EQ(r->info.position_type, want.position_type);
    // The spills are gone.
    EXPECT_FALSE(fs::exists(dir + "/mesh-vertices.bin"));
    EXPECT_FALSE(fs::exists(dir + "/mesh-faces.bin"));
  }
  // Cancelled while reading, in the star check and between windows: the tick's status, and
  // no spill left.
  for (int stop : {1, 2, 3}) {
    SCOPED_TRACE(stop);
    engine::MeshStreamSink sink;
    int ticks = 0;
    sink.emit = [](uint64_t, TileInput&&) { return Status::ok(); };
    sink.tick = [&] { return ++ticks == stop ? Status::cancelled("stop") : Status::ok(); };
    auto r = engine::ingestStreamedMesh(readerOf(path), dir, 4, lattice, sink, 977, 500);
    ASSERT_FALSE(r.isOk());
    EXPECT_EQ(r.status().code(), StatusCode::kCancelled);
    EXPECT_EQ(ticks, stop);
    EXPECT_FALSE(fs::exists(dir + "/mesh-vertices.bin"));
    EXPECT_FALSE(fs::exists(dir + "/mesh-faces.bin"));
  }
  fs::remove_all(dir);
}

// A mesh that needs repair is repaired as when loaded whole: bow-ties only (two fans at a
// vertex, which the half-edge mesh takes: nothing is dropped), and faces flipped, repeated and
// on a third side of an edge (dropped, so the faces are put in the repaired order).
TEST(StreamedMesh, AMeshThatNeedsRepairIsRepairedAsWhenLoadedWhole) {
  const std::string dir = testing::scratchDir();
  for (const bool refusing : {false, true}) {
    SCOPED_TRACE(refusing ? "faces refused" : "bow-ties only");
    ScanMesh s = shuffledGrid(120, 90, 0.01, 11);
    std::mt19937 rng(12);
    const auto grid_faces = static_cast<uint32_t>(s.triangles.size());
    const auto extra = static_cast<uint32_t>(s.positions.size());
    std::vector<uint8_t> extra_intensity(4 * 40, 0);
    for (int k = 0; k < 40; ++k) s.positions.push_back({0.3 + 0.01 * k, -0.05, 0.01});
    s.attributes[0].bytes.insert(s.attributes[0].bytes.end(), extra_intensity.begin(),
                                 extra_intensity.end());
    for (uint32_t k = 0; k < 20; ++k) {
      // A second fan at a vertex on the grid's border (a bow-tie; at an interior vertex the
      // half-edge mesh would refuse it), over two vertices of its own.
      s.triangles.push_back({5 * k + 3, extra + 2 * k, extra + 2 * k + 1});
      if (refusing) {
        const Triangle t = s.triangles[rng() % grid_faces];
        s.triangles.push_back({t[0], t[2], t[1]});  // flipped twin
        const Triangle u = s.triangles[rng() % grid_faces];
        s.triangles.push_back({u[1], u[0], extra + 2 * k});  // a fin
      }
    }
    std::shuffle(s.triangles.begin(), s.triangles.end(), rng);
    const std::string path = dir + "/broken.ply";
    ASSERT_TRUE(writeScanPly(path, s, {}).isOk());

    auto whole = readPly(path);
    ASSERT_TRUE(whole.isOk()) << whole.status().message();
    const uint64_t dropped = engine::repairForFusion(*whole);
    if (refusing) {
      EXPECT_GT(dropped, 20u);
    } else {
      EXPECT_EQ(dropped, 1u) << "the zero-area face only";
    }
    const TileLattice lattice(0.25, {0.03, 0.01, 0});
    Collector oracle;
    ASSERT_TRUE(engine::bucketScan(*whole, 4, lattice, [&](uint64_t m, TileInput&& in) {
                  return oracle.add(m, std::move(in));
                }).isOk());
    for (const auto& [window, threaded] : {std::pair{977u, false}, std::pair{1u << 18, true}}) {
      SCOPED_TRACE(std::to_string(window) + (threaded ? " in threaded pieces" : ""));
      const ParallelFor parallel = threaded ? testing::threadedPieces(3) : ParallelFor{};
      Collector got;
      int ticks = 0;
      engine::MeshStreamSink sink;
      collectInto(sink, got, ticks);
      auto r =
          engine::ingestStreamedMesh(readerOf(path), dir, 4, lattice, sink, window, 500, parallel);
      ASSERT_TRUE(r.isOk()) << r.status().message();
      // Reading, the star check, the repair, and one per window.
      EXPECT_EQ(ticks, 3 + static_cast<int>((whole->triangles.size() + window - 1) / window));
      expectSameTiles(got.tiles, oracle.tiles);
      EXPECT_EQ(r->info.triangles, whole->triangles.size());
      EXPECT_EQ(r->info.repaired_dropped, dropped);
      for (const char* spill : {"mesh-vertices.bin", "mesh-faces.bin", "mesh-faces-repaired.bin"})
        EXPECT_FALSE(fs::exists(dir + "/" + spill)) << spill;
    }
    // Cancelled at the repair: its status, and no spill left.
    engine::MeshStreamSink sink;
    int ticks = 0;
    sink.emit = [](uint64_t, TileInput&&) { return Status::ok(); };
    sink.tick = [&] { return ++ticks == 3 ? Status::cancelled("stop") : Status::ok(); };
    auto r = engine::ingestStreamedMesh(readerOf(path), dir, 4, lattice, sink, 977, 500);
    ASSERT_FALSE(r.isOk());
    EXPECT_EQ(r.status().code(), StatusCode::kCancelled);
    for (const char* spill : {"mesh-vertices.bin", "mesh-faces.bin", "mesh-faces-repaired.bin"})
      EXPECT_FALSE(fs::exists(dir + "/" + spill)) << spill;
  }
  fs::remove_all(dir);
}

TEST(StreamedMesh, BadFilesFailNamingTheFileAndLeaveNoSpill) {
  const std::string dir = testing::scratchDir();
  engine::MeshStreamSink sink;
  sink.emit = [](uint64_t, TileInput&&) { return Status::ok(); };
  for (const char* bad : {"truncated_binary.ply", "nan_coordinate.ply", "index_out_of_range.ply"}) {
    SCOPED_TRACE(bad);
    const std::string path = testing::fixture(std::string("bad/") + bad);
    auto r = engine::ingestStreamedMesh(readerOf(path), dir, 0, TileLattice(1), sink, 100, 100);
    ASSERT_FALSE(r.isOk());
    EXPECT_EQ(r.status().message(), readPly(path).status().message());
    EXPECT_FALSE(fs::exists(dir + "/mesh-vertices.bin"));
    EXPECT_FALSE(fs::exists(dir + "/mesh-faces.bin"));
  }
  // Faces that all have zero area: no triangles, as when loaded whole.
  ScanMesh flat;
  flat.file = "flat.ply";
  flat.positions = {{0, 0, 0}, {1, 0, 0}, {2, 0, 0}};
  flat.triangles = {{0, 1, 2}};
  const std::string path = dir + "/flat.ply";
  ASSERT_TRUE(writeScanPly(path, flat, {}).isOk());
  auto r = engine::ingestStreamedMesh(readerOf(path), dir, 0, TileLattice(1), sink, 100, 100);
  ASSERT_FALSE(r.isOk());
  EXPECT_EQ(r.status().message(), noTrianglesLeft(path, 1).message());
  EXPECT_NE(r.status().message().find("all 1 dropped"), std::string::npos);
  // Faces all longer than the input edge cap: likewise; one shorter: it is kept.
  ScanMesh wide;
  wide.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0.1, 0, 0}, {0, 0.1, 0}};
  wide.triangles = {{0, 1, 2}, {0, 3, 4}};
  ASSERT_TRUE(writeScanPly(path, wide, {}).isOk());
  for (const double cap : {0.1, 0.5}) {
    auto w =
        engine::ingestStreamedMesh(readerOf(path), dir, 0, TileLattice(1), sink, 100, 100, {}, cap);
    if (cap < 0.14) {
      ASSERT_FALSE(w.isOk());
      EXPECT_EQ(w.status().message(), noTrianglesLeft(path, 2).message());
    } else {
      ASSERT_TRUE(w.isOk()) << w.status().message();
      EXPECT_EQ(w->info.triangles, 1u);
      EXPECT_EQ(w->info.repaired_dropped, 1u);
    }
  }
  fs::remove_all(dir);
}

}  // namespace
}  // namespace meshfuse
