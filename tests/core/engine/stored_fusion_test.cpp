// The out-of-core engine (issue 4 sections 1, 4, 5): bucketing a scan into tile inputs against
// a brute-force oracle; fusing out of the store writes the in-core mesh (the same vertices in
// the same order, the same faces); a stopped run resumes without redoing finished inputs or
// tiles and writes the same bytes as an uninterrupted one; a store of other options is
// refused; per-tile files hold every triangle once.
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <bit>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <mutex>
#include <random>
#include <set>
#include <sstream>
#include <thread>

#include "experiments/bunny_split.h"
#include "experiments/tls_claim.h"
#include "meshfuse/engine/stored_fusion.h"
#include "meshfuse/engine/tile_fuser.h"
#include "meshfuse/fusion/fuse_scans.h"
#include "meshfuse/io/fused_ply_writer.h"
#include "meshfuse/io/ply_reader.h"
#include "meshfuse/io/ptx.h"
#include "meshfuse/scan/load_scan.h"
#include "meshfuse/scene/scene.h"
#include "scan_simulator.h"
#include "support/cli_expectations.h"
#include "support/raw_store.h"
#include "support/test_paths.h"
#include "support/threaded_pieces.h"

namespace meshfuse {
namespace {

namespace fs = std::filesystem;

using testing::slurp;

// A w x h grid of unit squares (two triangles each) with an intensity column.
ScanMesh grid(uint32_t w, uint32_t h, double step, const std::string& file) {
  ScanMesh s;
  s.file = file;
  AttributeColumn intensity{"intensity", ScalarType::kFloat32, {}};
  for (uint32_t y = 0; y <= h; ++y)
    for (uint32_t x = 0; x <= w; ++x) {
      s.positions.push_back({x * step, y * step, 0.001 * ((x * 7 + y * 3) % 5)});
      const float v = static_cast<float>(x + y) / 100.0f;
      const auto* b = reinterpret_cast<const unsigned char*>(&v);
      intensity.bytes.insert(intensity.bytes.end(), b, b + 4);
    }
  s.attributes.push_back(std::move(intensity));
  auto id = [&](uint32_t x, uint32_t y) { return y * (w + 1) + x; };
  for (uint32_t y = 0; y < h; ++y)
    for (uint32_t x = 0; x < w; ++x) {
      s.triangles.push_back({id(x, y), id(x + 1, y), id(x + 1, y + 1)});
      s.triangles.push_back({id(x, y), id(x + 1, y + 1), id(x, y + 1)});
    }
  return s;
}

TEST(BucketScan, EveryFaceOnceInItsOwnersChunkWithItsVerticesDegreesAndFirstTiles) {
  ScanMesh s = grid(13, 9, 0.1, "g.ply");
  const TileLattice lattice(0.25);
  std::vector<std::pair<uint64_t, TileInput>> got;
  ASSERT_TRUE(engine::bucketScan(
                  s, 3, lattice,
                  [&](uint64_t m, TileInput&& in) {
                    got.emplace_back(m, std::move(in));
                    return Status::ok();
                  },
                  /*max_chunk_faces=*/5)
                  .isOk());
  // Oracle: owner tile of each face from its centroid summed in vertex order (ids ascending
  // within one scan), degrees and first faces by brute force.
  auto owner = [&](uint32_t f) {
    std::array<uint32_t, 3> t = s.triangles[f];
    std::sort(t.begin(), t.end());
    return mortonCode(
        lattice.tileOf((s.positions[t[0]] + s.positions[t[1]] + s.positions[t[2]]) / 3.0));
  };
  std::vector<int> seen(s.triangles.size(), 0);
  uint64_t previous = 0;
  std::map<uint64_t, uint32_t> chunks_of, last_face;
  for (const auto& [m, in] : got) {
    EXPECT_GE(m, previous) << "tiles in Morton order";
    previous = m;
    EXPECT_EQ(in.scan, 3u);
    EXPECT_EQ(in.chunk, chunks_of[m]++);
    EXPECT_LE(in.faces.size(), 5u);
    EXPECT_EQ(in.attribute_stride, 4u);
    ASSERT_EQ(in.vertex_attributes.size(), in.vertices.size() * 4);
    EXPECT_TRUE(std::is_sorted(in.vertices.begin(), in.vertices.end(),
                               [](const auto& a, const auto& b) { return a.gid < b.gid; }));
    const Aabb box = lattice.box(tileOfMorton(m));
    double reach = 0;
    std::set<uint64_t> used;
    for (const TileFaceRecord& f : in.faces) {
      ASSERT_LT(f.face, s.triangles.size());
      ++seen[f.face];
      if (last_face.count(m)) {
        EXPECT_GT(f.face, last_face[m]) << "a tile's faces in scan order, across its chunks";
      }
      last_face[m] = f.face;
      EXPECT_EQ(owner(f.face), m);
      for (int k = 0; k < 3; ++k) {
        EXPECT_EQ(f.v[k], globalVertexId(3, s.triangles[f.face][k]));
        used.insert(f.v[k]);
        const Vec3& p = s.positions[s.triangles[f.face][k]];
        for (int a = 0; a < 3; ++a) reach = std::max({reach, box.lo[a] - p[a], p[a] - box.hi[a]});
      }
    }
    EXPECT_EQ(in.reach, reach);
    ASSERT_EQ(used.size(), in.vertices.size()) << "exactly the vertices its faces use";
    for (size_t i = 0; i < in.vertices.size(); ++i) {
      const TileVertexRecord& v = in.vertices[i];
      const uint32_t local = vertexOf(v.gid);
      EXPECT_EQ(Vec3(v.x, v.y, v.z), s.positions[local]);
      EXPECT_EQ(v.source, local);
      uint32_t degree = 0, first = kNoIndex;
      for (uint32_t f = 0; f < s.triangles.size(); ++f)
        for (uint32_t c : s.triangles[f])
          if (c == local) {
            ++degree;
            first = std::min(first, f);
          }
      EXPECT_EQ(v.degree, degree);
      EXPECT_EQ(v.first_tile, owner(first));
      EXPECT_TRUE(std::equal(in.vertex_attributes.begin() + static_cast<long>(i * 4),
                             in.vertex_attributes.begin() + static_cast<long>(i * 4 + 4),
                             s.attributes[0].at(local)));
    }
  }
  EXPECT_TRUE(std::all_of(seen.begin(), seen.end(), [](int n) { return n == 1; }));
  EXPECT_GT(chunks_of.size(), 4u);
}

TEST(BucketScan, PiecesInParallelEmitTheSameInputsInTheSameOrder) {
  // 240 k faces: several pieces of faces; chunks of 700 faces: many windows of inputs.
  const ScanMesh s = grid(400, 300, 0.01, "big.ply");
  const TileLattice lattice(0.3);
  auto bucket = [&](const ParallelFor& parallel) {
    std::vector<std::pair<uint64_t, TileInput>> got;
    const Status st = engine::bucketScan(
        s, 1, lattice,
        [&](uint64_t m, TileInput&& in) {
          got.emplace_back(m, std::move(in));
          return Status::ok();
        },
        700, parallel);
    EXPECT_TRUE(st.isOk()) << st.message();
    return got;
  };
  const auto serial = bucket({});
  ASSERT_GT(serial.size(), 300u);
  for (const ParallelFor& parallel : {tbbParallelFor(2), testing::threadedPieces(3)}) {
    const auto got = bucket(parallel);
    ASSERT_EQ(got.size(), serial.size());
    for (size_t i = 0; i < got.size(); ++i) {
      const TileInput &a = got[i].second, &b = serial[i].second;
      ASSERT_EQ(got[i].first, serial[i].first) << i;
      EXPECT_EQ(a.scan, b.scan);
      EXPECT_EQ(a.chunk, b.chunk);
      EXPECT_EQ(a.reach, b.reach);
      EXPECT_EQ(a.attribute_stride, b.attribute_stride);
      ASSERT_EQ(a.faces.size(), b.faces.size());
      for (size_t f = 0; f < a.faces.size(); ++f) {
        EXPECT_EQ(a.faces[f].face, b.faces[f].face);
        for (int k = 0; k < 3; ++k) EXPECT_EQ(a.faces[f].v[k], b.faces[f].v[k]);
      }
      EXPECT_EQ(a.vertices, b.vertices);
      EXPECT_EQ(a.vertex_attributes, b.vertex_attributes);
    }
  }
  // A face beyond the lattice's range fails the same way from any piece.
  ScanMesh far = s;
  far.positions[far.triangles.back()[0]].x = 1e30;
  for (const ParallelFor& parallel : {ParallelFor{}, tbbParallelFor(2)}) {
    const Status st = engine::bucketScan(
        far, 1, lattice, [](uint64_t, TileInput&&) { return Status::ok(); }, 700, parallel);
    ASSERT_FALSE(st.isOk());
    EXPECT_NE(st.message().find("big.ply: coordinates beyond"), std::string::npos) << st.message();
  }
}

TEST(PrepareChunk, CornersIndexTheChunksVerticesAndBadChunksAreRefused) {
  ScanMesh s = grid(6, 5, 0.1, "g.ply");
  const TileLattice lattice(0.25);
  std::vector<TileInput> inputs;
  ASSERT_TRUE(engine::bucketScan(s, 2, lattice, [&](uint64_t, TileInput&& in) {
                inputs.push_back(std::move(in));
                return Status::ok();
              }).isOk());
  ASSERT_GT(inputs.size(), 2u);
  for (const TileInput& in : inputs) {
    auto c = engine::prepareChunk(TileInput(in));
    ASSERT_TRUE(c.isOk()) << c.status().message();
    EXPECT_EQ(c->scan, in.scan);
    EXPECT_EQ(c->reach, in.reach);
    EXPECT_EQ(c->vertices, in.vertices);
    EXPECT_EQ(c->vertex_attributes, in.vertex_attributes);
    EXPECT_EQ(c->attribute_stride, in.attribute_stride);
    ASSERT_EQ(c->face.size(), in.faces.size());
    ASSERT_EQ(c->corners.size(), in.faces.size());
    for (size_t f = 0; f < in.faces.size(); ++f) {
      EXPECT_EQ(c->face[f], in.faces[f].face);
      for (int k = 0; k < 3; ++k) {
        ASSERT_LT(c->corners[f][k], in.vertices.size());
        EXPECT_EQ(in.vertices[c->corners[f][k]].gid, in.faces[f].v[k]);
      }
    }
  }
  TileInput missing = inputs[1];
  missing.faces.back().v[2] = globalVertexId(2, 9999);
  auto m = engine::prepareChunk(std::move(missing));
  ASSERT_FALSE(m.isOk());
  EXPECT_NE(m.status().message().find("uses a vertex it does not hold"), std::string::npos)
      << m.status().message();
  TileInput other = inputs[1];
  other.faces.front().scan = 5;
  auto o = engine::prepareChunk(std::move(other));
  ASSERT_FALSE(o.isOk());
  EXPECT_NE(o.status().message().find("is of scan 5"), std::string::npos) << o.status().message();
}

// sum of squared tile counts over the sum of counts: the tile size a typical triangle sees.
double typicalTileCount(const ScanMesh& s, double size, double weight) {
  std::map<uint64_t, double> count;
  const TileLattice lattice(size);
  for (const Triangle& t : s.triangles)
    count[mortonCode(lattice.tileOf((s.positions[t[0]] + s.positions[t[1]] + s.positions[t[2]]) /
                                    3.0))] += weight;
  double sum = 0, sq = 0;
  for (const auto& [m, n] : count) {
    sum += n;
    sq += n * n;
  }
  return sq / sum;
}

TEST(ChooseTiling, TheLargestPowerOfTwoTimesTheHaloWithinTheTarget) {
  const ScanMesh s = grid(100, 100, 0.01, "g.ply");  // 20,000 triangles over 1 m x 1 m
  FusionOptions o;
  TiledOptions t;
  t.halo = 0.01;
  for (uint64_t target : {500u, 2000u, 9000u}) {
    for (double weight : {1.0, 3.0}) {
      t.target_triangles = target;
      const engine::Tiling tiling = engine::chooseTiling({s}, o, t, weight);
      const double size = tiling.size;
      EXPECT_EQ(tiling.halo, 0.01);
      const double k = std::log2(size / tiling.halo);
      EXPECT_EQ(k, std::round(k)) << size;
      EXPECT_LE(typicalTileCount(s, size, weight), static_cast<double>(target));
      EXPECT_GT(typicalTileCount(s, 2 * size, weight), static_cast<double>(target))
          << "target " << target << " weight " << weight << ": " << size << " m is not the largest";
    }
  }
  // Everything fits one tile: no larger than needed for that, also when the data straddles
  // the origin (some tiles stay apart whatever their size).
  t.target_triangles = 1000000;
  const double size = engine::chooseTiling({s}, o, t).size;
  EXPECT_LE(size, 2.56);
  EXPECT_EQ(typicalTileCount(s, size, 1), 20000);
  ScanMesh centred = s;
  for (Vec3& p : centred.positions) p = p - Vec3{0.5, 0.5, 0.0005};
  const double straddling = engine::chooseTiling({centred}, o, t).size;
  EXPECT_LE(straddling, 2.56);
  // Given sizes are kept.
  t.tile_size = 0.3;
  EXPECT_EQ(engine::chooseTiling({s}, o, t).size, 0.3);
}

TEST(ChooseTiling, TheOriginKeepsTileSidesAwayFromTheSurfaces) {
  // A floor at z = 0 to 0.004 m and a wall at x = 0 to 0.004 (the grid turned up), both on
  // the sides of tiles anchored at the origin.
  ScanMesh floor = grid(100, 100, 0.01, "floor.ply");
  ScanMesh wall = floor;
  for (Vec3& p : wall.positions) p = {p.z, p.y, p.x};
  for (Triangle& t : wall.triangles) std::swap(t[1], t[2]);
  FusionOptions o;
  TiledOptions t;
  t.halo = 0.01;
  t.tile_size = 0.32;
  const engine::Tiling tiling = engine::chooseTiling({floor, wall}, o, t);
  EXPECT_EQ(tiling.size, 0.32);
  // Per axis: the centroids within a halo of a side, for origin k x size / 16.
  auto near = [&](int a, double origin) {
    uint64_t n = 0;
    for (const ScanMesh* s : {&floor, &wall})
      for (const Triangle& f : s->triangles) {
        const Vec3 c = (s->positions[f[0]] + s->positions[f[1]] + s->positions[f[2]]) / 3.0;
        const double u = (c[a] - origin) / tiling.size;
        const double d = (u - std::floor(u)) * tiling.size;
        n += std::min(d, tiling.size - d) < tiling.halo;
      }
    return n;
  };
  for (int a = 0; a < 3; ++a) {
    const double k = tiling.origin[a] / tiling.size * 16;
    EXPECT_EQ(k, std::round(k)) << a;
    for (int j = 0; j < 16; ++j)
      EXPECT_LE(near(a, tiling.origin[a]), near(a, tiling.size * j / 16));
  }
  // The floor lies inside a layer of tiles, the wall inside a column: on the lattice at the
  // origin both lay on tile sides.
  EXPECT_EQ(near(2, 0), near(0, 0));
  EXPECT_GT(near(2, 0), floor.triangles.size() - 1);
  EXPECT_LT(near(2, tiling.origin.z), wall.triangles.size() / 10 + 1);
  EXPECT_LT(near(0, tiling.origin.x), wall.triangles.size() / 10 + 1);
  // A given origin is kept.
  t.origin = Vec3{0.1, -0.2, 0};
  EXPECT_EQ(engine::chooseTiling({floor, wall}, o, t).origin, (Vec3{0.1, -0.2, 0}));
}

// The bunny split's two scans, each its own input file.
struct SplitBunny {
  std::vector<ScanMesh> scans;
  FusionOptions options;
};
SplitBunny splitBunny() {
  SplitBunny b;
  const std::string dir = testing::bunnyDir();
  auto z = readPly(dir + "/reconstruction/bun_zipper.ply");
  EXPECT_TRUE(z.isOk()) << z.status().message();
  if (!z.isOk()) return b;
  auto split = experiments::splitBunny(*z);
  EXPECT_TRUE(split.isOk());
  if (!split.isOk()) return b;
  b.scans = {split->bottom, split->top};
  b.options.quality.weights = *qualityPreset("bunny");
  b.options.quality.area_edge = b.options.max_gap;
  return b;
}

StoredInputs inputsOf(const std::vector<ScanMesh>& scans, const std::string& fingerprint) {
  StoredInputs in;
  in.files = scans.size();
  in.fingerprint = fingerprint;
  in.load = [&scans](size_t i, const ParallelFor&) -> Result<std::vector<ScanMesh>> {
    return std::vector<ScanMesh>{scans[i]};
  };
  return in;
}

using testing::provenanceFaces;
using FaceRow = testing::ProvenanceFace;

// Everything up to the face rows: header and vertex rows.
std::string headerAndVertices(const std::string& bytes, const ScanMesh& m) {
  const size_t header = bytes.find("end_header\n") + 11;
  size_t row = 0;
  for (int a = 0; a < 3; ++a) row += scalarSize(m.position_type[a]);
  for (const AttributeColumn& c : m.attributes) row += scalarSize(c.type);
  return bytes.substr(0, header + row * m.vertexCount());
}

TEST(StoredFusion, WritesTheInCoreMeshFromTheStore) {
  SplitBunny b = splitBunny();
  ASSERT_EQ(b.scans.size(), 2u);
  const std::string dir = testing::scratchDir();
  std::vector<ScanMesh> copy = b.scans;
  FuseReport rep;
  auto in_core = fuseScans(copy, b.options, rep);
  ASSERT_TRUE(in_core.isOk()) << in_core.status().message();
  ASSERT_TRUE(writeFusedPly(dir + "/in_core.ply", copy, *in_core, {}).isOk());

  for (int threads : {1, 2}) {
    TiledOptions t;
    t.tile_size = 0.02;  // cuts the overlap
    t.threads = threads;
    // On 2 threads, free memory is given back after every file and tile (on 1, never): the
    // output is the same.
    t.release_memory_above = threads == 2 ? 1 : 0;
    StoredOutput out;
    out.path = dir + "/stored" + std::to_string(threads) + ".ply";
    StoredReport report;
    const Status st = fuseStored(inputsOf(b.scans, "split"), b.options, t,
                                 dir + "/store" + std::to_string(threads), out, report);
    ASSERT_TRUE(st.isOk()) << st.message();
    EXPECT_EQ(report.files_ingested, 2u);
    EXPECT_EQ(report.tiles_resumed, 0u);
    EXPECT_EQ(report.tiles_fused, report.tiles.tiles);
    EXPECT_GT(report.tiles.tiles, 10u);
    EXPECT_GT(report.store_bytes, 0u);
#if defined(__SANITIZE_ADDRESS__)
    EXPECT_EQ(report.memory_releases, 0u) << "the sanitizer's allocator gives nothing back";
#else
    EXPECT_EQ(report.memory_releases, threads == 2 ? 2 + report.tiles_fused : 0u);
#endif
    auto a = readPly(dir + "/in_core.ply");
    auto s = readPly(out.path);
    ASSERT_TRUE(a.isOk() && s.isOk());
    ASSERT_EQ(s->vertexCount(), a->vertexCount());
    // Same header and vertex rows byte for byte (vertices by (scan, vertex) in both), and the
    // same faces (order: by tile here, by scan in core).
    EXPECT_TRUE(headerAndVertices(slurp(out.path), *s) ==
                headerAndVertices(slurp(dir + "/in_core.ply"), *a));
    EXPECT_EQ(provenanceFaces(*s), provenanceFaces(*a));
    EXPECT_EQ(report.output_faces, in_core->size());
    uint64_t kept = 0;
    for (const InputReport& r : report.inputs) kept += r.kept;
    EXPECT_EQ(kept + report.tiles.created, in_core->size());
  }
}

TEST(StoredFusion, PtxFilesStreamedBandByBandGiveTheMeshOfWholeOnes) {
  // The TLS claim's hall: two stations 20 m apart, 1 degree steps, one PTX file each (full
  // circles: the last band closes on the first).
  const std::string dir = testing::scratchDir();
  experiments::TlsClaimSetup setup = experiments::defaultTlsClaimSetup(1.0, dir + "/unused.ptx");
  auto scene = Scene::tryHall(setup.hall);
  ASSERT_TRUE(scene.isOk());
  std::vector<std::string> files;
  const scansim::ScanSimulator sim(*scene, setup.scan);
  for (uint32_t st = 0; st < setup.stations.size(); ++st) {
    files.push_back(dir + "/station" + std::to_string(st) + ".ptx");
    auto writer = PtxWriter::create(files.back(), false);
    ASSERT_TRUE(writer.isOk());
    std::vector<PtxPoint> column;
    ASSERT_TRUE((*writer)->beginScan(sim.header(setup.stations[st])).isOk());
    for (uint32_t col = 0; col < sim.grid().cols; ++col) {
      sim.column(setup.stations[st], st, col, column);
      ASSERT_TRUE((*writer)->writeColumn(column).isOk());
    }
    ASSERT_TRUE((*writer)->commit().isOk());
  }
  LoadOptions lo;
  lo.grid.band_cells = 8 * sim.grid().rows;  // bands of 8 columns: 45 of them
  FusionOptions o;
  o.min_gap = 0.02;
  o.max_gap = 0.25;
  o.quality.weights = *qualityPreset("tls");
  o.quality.area_edge = o.max_gap;
  o.quality.distance_max = 30;
  std::vector<ScanMesh> scans;
  for (const std::string& f : files) {
    auto loaded = loadScans(f, lo);
    ASSERT_TRUE(loaded.isOk()) << loaded.status().message();
    for (ScanMesh& m : *loaded) scans.push_back(std::move(m));
  }
  std::vector<ScanMesh> copy = scans;
  FuseReport rep;
  auto in_core = fuseScans(copy, o, rep);
  ASSERT_TRUE(in_core.isOk()) << in_core.status().message();
  ASSERT_TRUE(writeFusedPly(dir + "/in_core.ply", copy, *in_core, {}).isOk());
  auto a = readPly(dir + "/in_core.ply");
  ASSERT_TRUE(a.isOk());

  StoredInputs in;
  in.files = files.size();
  in.fingerprint = "hall";
  in.load = [&](size_t i, const ParallelFor& parallel) {
    LoadOptions l = lo;
    l.grid.parallel = parallel;
    return loadScans(files[i], l);
  };
  in.ptx = [&](size_t i) -> std::optional<StreamedPtxInput> {
    return StreamedPtxInput{files[i], lo.grid};
  };
  std::string whole_bytes;
  for (const auto& [stream_bytes, threads] :
       {std::pair{UINT64_MAX, 1}, std::pair{uint64_t{0}, 1}, std::pair{uint64_t{0}, 2}}) {
    const bool stream = stream_bytes == 0;
    SCOPED_TRACE((stream ? "streamed, " : "whole, ") + std::to_string(threads) + " threads");
    TiledOptions t;
    t.tile_size = 4;
    t.origin = Vec3{0.5, 0.5, 0.5};  // not chosen from the data: the same tiles streamed or not
    t.threads = threads;
    t.stream_ptx_bytes = stream_bytes;
    StoredOutput out;
    const std::string name = (stream ? "streamed" : "whole") + std::to_string(threads);
    out.path = dir + "/" + name + ".ply";
    StoredReport report;
    const Status st = fuseStored(in, o, t, dir + "/store_" + name, out, report);
    ASSERT_TRUE(st.isOk()) << st.message();
    EXPECT_EQ(report.files_ingested, 2u);
    EXPECT_EQ(report.files_streamed, stream ? 2u : 0u);
    EXPECT_FALSE(std::filesystem::exists(dir + "/store_" + name + "/spill.bin"));
    auto s = readPly(out.path);
    ASSERT_TRUE(s.isOk());
    ASSERT_EQ(s->vertexCount(), a->vertexCount());
    EXPECT_TRUE(headerAndVertices(slurp(out.path), *s) ==
                headerAndVertices(slurp(dir + "/in_core.ply"), *a));
    EXPECT_EQ(provenanceFaces(*s), provenanceFaces(*a));
    EXPECT_EQ(report.output_faces, in_core->size());
    EXPECT_GT(report.tiles.tiles, 20u);
    EXPECT_GT(report.tiles.created, 100u);
    for (size_t k = 0; k < report.inputs.size(); ++k) {
      EXPECT_EQ(report.inputs[k].triangles, scans[k].triangles.size());
      EXPECT_EQ(report.inputs[k].vertices, scans[k].vertexCount());
    }
    // Streamed or whole, the store gives the same file byte for byte.
    if (whole_bytes.empty()) {
      whole_bytes = slurp(out.path);
    } else {
      EXPECT_TRUE(slurp(out.path) == whole_bytes);
    }
  }
  // Stopped within the second file's streamed ingest (after some of its bands), then resumed
  // with PTX streaming off: the file is streamed again as it began, and the bytes are the same.
  TiledOptions t;
  t.tile_size = 4;
  t.origin = Vec3{0.5, 0.5, 0.5};
  t.stream_ptx_bytes = 0;
  StoredOutput out;
  out.path = dir + "/resumed.ply";
  StoredReport stopped;
  int calls = 0;  // with one file done: once after it, then once per band of the second
  const Status st =
      fuseStored(in, o, t, dir + "/store_resumed", out, stopped, [&](const TiledProgress& p) {
        calls += std::string(p.phase) == "ingest" && p.done == 1;
        return calls < 10;
      });
  ASSERT_EQ(st.code(), StatusCode::kCancelled) << st.message();
  EXPECT_EQ(stopped.files_ingested, 1u);
  t.stream_ptx_bytes = UINT64_MAX;
  StoredReport resumed;
  ASSERT_TRUE(fuseStored(in, o, t, dir + "/store_resumed", out, resumed).isOk());
  EXPECT_EQ(resumed.files_resumed, 1u);
  EXPECT_EQ(resumed.files_streamed, 1u) << "the second file as it began";
  EXPECT_TRUE(slurp(out.path) == whole_bytes);
}

// PLY files as stored inputs: plain meshes may be streamed window by window, as the CLI has it.
StoredInputs plyInputs(const std::vector<std::string>& files, const std::string& fingerprint) {
  StoredInputs in;
  in.files = files.size();
  in.fingerprint = fingerprint;
  in.load = [files](size_t i, const ParallelFor&) { return loadScans(files[i], LoadOptions{}); };
  in.mesh = [files](size_t i) -> std::optional<StreamedMeshInput> {
    if (!plyIsPlainMesh(files[i])) return std::nullopt;
    const std::string path = files[i];
    return StreamedMeshInput{
        path, [path](const PlyMeshSink& sink) { return streamScan(path, LoadOptions{}, sink); }};
  };
  return in;
}

// Fuses `in` out of `dir`/store_NAME with t's settings, PLY meshes loaded whole on 1 thread,
// then streamed on 1 and 2 threads: `check` looks at each run (its report, its output path,
// whether streamed), and all three must write the same bytes, which are returned.
std::string fuseWholeAndStreamed(
    const StoredInputs& in, const FusionOptions& o, const TiledOptions& base,
    const std::string& dir,
    const std::function<void(const StoredReport&, const std::string&, bool)>& check) {
  std::string whole_bytes;
  for (const auto& [stream_bytes, threads] :
       {std::pair{UINT64_MAX, 1}, std::pair{uint64_t{0}, 1}, std::pair{uint64_t{0}, 2}}) {
    const bool stream = stream_bytes == 0;
    SCOPED_TRACE((stream ? "streamed, " : "whole, ") + std::to_string(threads) + " threads");
    TiledOptions t = base;
    t.threads = threads;
    t.stream_mesh_bytes = stream_bytes;
    StoredOutput out;
    const std::string name = (stream ? "streamed" : "whole") + std::to_string(threads);
    out.path = dir + "/" + name + ".ply";
    StoredReport report;
    const Status st = fuseStored(in, o, t, dir + "/store_" + name, out, report);
    EXPECT_TRUE(st.isOk()) << st.message();
    if (!st.isOk()) return "";
    EXPECT_EQ(report.meshes_streamed, stream ? in.files : 0u);
    for (const char* spill : {"mesh-vertices.bin", "mesh-faces.bin", "mesh-faces-repaired.bin"})
      EXPECT_FALSE(fs::exists(dir + "/store_" + name + "/" + spill)) << spill;
    check(report, out.path, stream);
    if (whole_bytes.empty()) {
      whole_bytes = slurp(out.path);
    } else {
      EXPECT_TRUE(slurp(out.path) == whole_bytes);
    }
  }
  return whole_bytes;
}

TEST(StoredFusion, PlyMeshesStreamedWindowByWindowGiveTheMeshOfWholeOnes) {
  // The split bunny's two halves as PLY files, binary and ascii, and a third file that needs
  // repair (apart from the bunny), repaired alike when streamed.
  SplitBunny b = splitBunny();
  ASSERT_EQ(b.scans.size(), 2u);
  const std::string dir = testing::scratchDir();
  std::vector<std::string> files = {dir + "/bottom.ply", dir + "/top.ply", dir + "/repair.ply"};
  ASSERT_TRUE(writeScanPly(files[0], b.scans[0], {}).isOk());
  PlyWriteOptions ascii;
  ascii.ascii = true;
  ASSERT_TRUE(writeScanPly(files[1], b.scans[1], ascii).isOk());
  // Three faces on the edge 0-1, two of them the same way round: one must go.
  ScanMesh repair;
  repair.positions = {
      {1, 1, 1}, {1.001, 1, 1}, {1.0005, 1.001, 1}, {1.0005, 0.999, 1}, {1.0005, 1, 1.001}};
  repair.triangles = {{0, 1, 2}, {1, 0, 3}, {0, 1, 4}};
  ASSERT_TRUE(writeScanPly(files[2], repair, {}).isOk());
  const StoredInputs in = plyInputs(files, "split bunny files");
  TiledOptions base;  // tiles chosen from the first file: from its sample when streamed
  base.target_triangles = 4000;
  const std::string whole_bytes = fuseWholeAndStreamed(
      in, b.options, base, dir, [](const StoredReport& report, const std::string&, bool) {
        EXPECT_EQ(report.files_ingested, 3u);
        EXPECT_GT(report.tiles.tiles, 10u);
        ASSERT_EQ(report.inputs.size(), 3u);
        EXPECT_EQ(report.inputs[2].repaired_dropped, 1u);
      });
  EXPECT_GT(whole_bytes.size(), 500000u);
  // Stopped within the second file's streamed ingest, then resumed with every file to be
  // loaded whole: the second file is streamed again as it began (its records under the same
  // keys, not a second set beside them), the third loaded whole, and the bytes are the same.
  {
    TiledOptions t;
    t.target_triangles = 4000;
    t.stream_mesh_bytes = 0;
    StoredOutput out;
    out.path = dir + "/resumed.ply";
    StoredReport stopped;
    int calls = 0;  // with one file done: once after it, then from within the second
    const Status st = fuseStored(in, b.options, t, dir + "/store_resumed", out, stopped,
                                 [&](const TiledProgress& p) {
                                   calls += std::string(p.phase) == "ingest" && p.done == 1;
                                   return calls < 2;
                                 });
    ASSERT_EQ(st.code(), StatusCode::kCancelled) << st.message();
    EXPECT_EQ(stopped.files_ingested, 1u);
    EXPECT_FALSE(fs::exists(out.path));
    t.stream_mesh_bytes = UINT64_MAX;
    StoredReport resumed;
    ASSERT_TRUE(fuseStored(in, b.options, t, dir + "/store_resumed", out, resumed).isOk());
    EXPECT_EQ(resumed.files_resumed, 1u);
    EXPECT_EQ(resumed.files_ingested, 2u);
    EXPECT_EQ(resumed.meshes_streamed, 1u) << "the second file as it began";
    EXPECT_TRUE(slurp(out.path) == whole_bytes);
  }
  fs::remove_all(dir);
}

TEST(StoredFusion, AnEdgeLengthCapDropsTheSameFacesStreamedOrWhole) {
  // The split bunny's halves as PLY files with 12 faces across the bunny each (5-15 cm edges,
  // as a mesher without an edge limit makes), fused with FusionOptions::max_input_edge = 2 cm:
  // streamed window by window or loaded whole, on 1 and 2 threads, the mesh of the in-core run
  // of the files with the long faces filtered out by hand, those counted as dropped.
  SplitBunny b = splitBunny();
  ASSERT_EQ(b.scans.size(), 2u);
  const std::string dir = testing::scratchDir();
  const std::vector<std::string> files = {dir + "/bottom.ply", dir + "/top.ply"};
  const double cap = 0.02;
  auto tooLong = [cap](const ScanMesh& m, const Triangle& t) {
    const auto& P = m.positions;
    return distance(P[t[0]], P[t[1]]) > cap || distance(P[t[1]], P[t[2]]) > cap ||
           distance(P[t[2]], P[t[0]]) > cap;
  };
  std::vector<ScanMesh> filtered;
  std::vector<uint64_t> long_faces;
  for (size_t s = 0; s < 2; ++s) {
    ScanMesh m = b.scans[s];
    std::mt19937 rng(static_cast<uint32_t>(s + 7));
    for (int added = 0; added < 12;) {
      const Triangle t = {static_cast<uint32_t>(rng() % m.vertexCount()),
                          static_cast<uint32_t>(rng() % m.vertexCount()),
                          static_cast<uint32_t>(rng() % m.vertexCount())};
      const auto& P = m.positions;
      const double shortest = std::min(
          {distance(P[t[0]], P[t[1]]), distance(P[t[1]], P[t[2]]), distance(P[t[2]], P[t[0]])});
      if (shortest < 0.05 || !tooLong(m, t) ||
          std::max({distance(P[t[0]], P[t[1]]), distance(P[t[1]], P[t[2]]),
                    distance(P[t[2]], P[t[0]])}) > 0.15)
        continue;
      m.triangles.insert(m.triangles.begin() + static_cast<std::ptrdiff_t>(rng() % 1000), t);
      ++added;
    }
    PlyWriteOptions w;
    w.ascii = s == 1;
    ASSERT_TRUE(writeScanPly(files[s], m, w).isOk());
    auto read = loadScans(files[s], LoadOptions{});
    ASSERT_TRUE(read.isOk()) << read.status().message();
    ScanMesh f = std::move((*read)[0]);
    const size_t before = f.triangles.size();
    std::erase_if(f.triangles, [&](const Triangle& t) { return tooLong(f, t); });
    long_faces.push_back(before - f.triangles.size());
    EXPECT_GE(long_faces.back(), 12u);
    filtered.push_back(std::move(f));
  }
  FuseReport by_hand;
  auto in_core = fuseScans(filtered, b.options, by_hand);
  ASSERT_TRUE(in_core.isOk()) << in_core.status().message();
  ASSERT_TRUE(writeFusedPly(dir + "/in_core.ply", filtered, *in_core, {}).isOk());
  auto a = readPly(dir + "/in_core.ply");
  ASSERT_TRUE(a.isOk());

  FusionOptions o = b.options;
  o.max_input_edge = cap;
  TiledOptions base;
  base.tile_size = 0.02;
  base.origin = Vec3{0, 0, 0};  // not chosen from the data: the same tiles streamed or not
  auto check = [&](const StoredReport& report, const std::string& path, bool) {
    auto s = readPly(path);
    ASSERT_TRUE(s.isOk());
    ASSERT_EQ(s->vertexCount(), a->vertexCount());
    EXPECT_TRUE(headerAndVertices(slurp(path), *s) ==
                headerAndVertices(slurp(dir + "/in_core.ply"), *a));
    EXPECT_EQ(provenanceFaces(*s), provenanceFaces(*a));
    ASSERT_EQ(report.inputs.size(), 2u);
    for (size_t k = 0; k < 2; ++k)
      EXPECT_EQ(report.inputs[k].repaired_dropped,
                by_hand.inputs[k].repaired_dropped + long_faces[k]);
  };
  EXPECT_FALSE(
      fuseWholeAndStreamed(plyInputs(files, "split bunny with long faces"), o, base, dir, check)
          .empty());
  fs::remove_all(dir);
}

// The split bunny out of the store in 2 cm tiles on 2 threads, and its uninterrupted run
// (output whole.path), for stopped and resumed runs to be compared with.
struct SplitJob {
  SplitBunny b;
  TiledOptions t;
  std::string dir;
  StoredOutput whole;
  StoredReport wr;
};
void runSplitJob(SplitJob& job) {
  job.b = splitBunny();
  ASSERT_EQ(job.b.scans.size(), 2u);
  job.dir = testing::scratchDir();
  job.t.tile_size = 0.02;
  job.t.threads = 2;
  job.whole.path = job.dir + "/whole.ply";
  const Status st = fuseStored(inputsOf(job.b.scans, "split"), job.b.options, job.t,
                               job.dir + "/whole", job.whole, job.wr);
  ASSERT_TRUE(st.isOk()) << st.message();
}

TEST(StoredFusion, AStoppedRunResumesWithoutRedoingWorkAndWritesTheSameBytes) {
  SplitJob job;
  ASSERT_NO_FATAL_FAILURE(runSplitJob(job));
  const SplitBunny& b = job.b;
  const TiledOptions& t = job.t;
  const std::string& dir = job.dir;
  const StoredOutput& whole = job.whole;
  const StoredReport& wr = job.wr;

  // Stop after the first input, then after 5 tiles, then finish.
  const std::string store = dir + "/resumed";
  StoredOutput out;
  out.path = dir + "/resumed.ply";
  StoredReport r1, r2, r3;
  Status st = fuseStored(inputsOf(b.scans, "split"), b.options, t, store, out, r1,
                         [](const TiledProgress& p) { return std::string(p.phase) != "ingest"; });
  EXPECT_EQ(st.code(), StatusCode::kCancelled) << st.message();
  EXPECT_EQ(r1.files_ingested, 1u);
  st = fuseStored(inputsOf(b.scans, "split"), b.options, t, store, out, r2,
                  [](const TiledProgress& p) {
                    return std::string(p.phase) != "tiles" || p.done < 5;
                  });
  EXPECT_EQ(st.code(), StatusCode::kCancelled) << st.message();
  EXPECT_EQ(r2.files_resumed, 1u);
  EXPECT_EQ(r2.files_ingested, 1u);
  EXPECT_EQ(r2.tiles_fused, 5u);
  EXPECT_FALSE(fs::exists(out.path));
  // The third run is told about 5 tiles found done (its first call of the tiles phase, before
  // any tile runs, with the halo and reach) and fuses only the rest.
  std::vector<TiledProgress> tiles_calls;
  st = fuseStored(inputsOf(b.scans, "split"), b.options, t, store, out, r3,
                  [&](const TiledProgress& p) {
                    if (std::string(p.phase) == "tiles") tiles_calls.push_back(p);
                    return true;
                  });
  ASSERT_TRUE(st.isOk()) << st.message();
  EXPECT_EQ(r3.files_resumed, 2u);
  EXPECT_EQ(r3.files_ingested, 0u);
  EXPECT_EQ(r3.tiles_resumed, 5u);
  EXPECT_EQ(r3.tiles_fused, wr.tiles.tiles - 5);
  ASSERT_EQ(tiles_calls.size(), wr.tiles.tiles - 5 + 1);
  EXPECT_EQ(tiles_calls[0].done, 5u);
  EXPECT_EQ(tiles_calls[0].resumed, 5u);
  EXPECT_EQ(tiles_calls[0].halo, wr.tiles.halo);
  EXPECT_EQ(tiles_calls[0].max_reach, wr.tiles.max_reach);
  EXPECT_GT(wr.tiles.max_reach, 0);
  EXPECT_EQ(tiles_calls[1].done, 6u);
  EXPECT_TRUE(slurp(out.path) == slurp(whole.path)) << "resumed output differs";
  EXPECT_EQ(r3.tiles.tile_runs, wr.tiles.tile_runs);
  EXPECT_EQ(r3.tiles.created, wr.tiles.created);

  // A finished store writes the output again without fusing anything.
  StoredReport r4;
  ASSERT_TRUE(fuseStored(inputsOf(b.scans, "split"), b.options, t, store, out, r4).isOk());
  EXPECT_EQ(r4.tiles_fused, 0u);
  EXPECT_TRUE(slurp(out.path) == slurp(whole.path));
}

TEST(StoredFusion, EachFileRecordsItsTilesReachAndAStoreWithoutTheRecordsFusesTheSame) {
  SplitJob job;
  ASSERT_NO_FATAL_FAILURE(runSplitJob(job));
  const SplitBunny& b = job.b;
  const TiledOptions& t = job.t;
  const std::string& dir = job.dir;
  const StoredOutput& whole = job.whole;
  auto ingestOnly = [&](const std::string& store) {
    StoredOutput out;
    out.path = store + ".ply";
    StoredReport r;
    const Status st =
        fuseStored(inputsOf(b.scans, "split"), b.options, t, store, out, r,
                   [](const TiledProgress& p) { return p.phase != std::string("tiles"); });
    EXPECT_EQ(st.code(), StatusCode::kCancelled) << st.message();
  };
  auto resume = [&](const std::string& store, StoredReport& r) {
    StoredOutput out;
    out.path = store + ".ply";
    return fuseStored(inputsOf(b.scans, "split"), b.options, t, store, out, r);
  };

  // meta/tile_reach/N: (morton u64, reach f64) little-endian per tile the file put inputs in,
  // Morton ascending; the largest reach is the one meta/ingested/N gives.
  const std::string old_store = dir + "/old";
  ingestOnly(old_store);
  {
    testing::RawDb raw(old_store);
    for (int file = 0; file < 2; ++file) {
      const std::string value = raw.get("meta", "tile_reach/" + std::to_string(file));
      ASSERT_GT(value.size(), 0u);
      ASSERT_EQ(value.size() % 16, 0u);
      double largest = 0;
      uint64_t last = 0;
      for (size_t at = 0; at < value.size(); at += 16) {
        uint64_t m = 0, r = 0;
        for (int k = 0; k < 8; ++k) {
          m |= uint64_t{static_cast<uint8_t>(value[at + k])} << (8 * k);
          r |= uint64_t{static_cast<uint8_t>(value[at + 8 + k])} << (8 * k);
        }
        if (at > 0) {
          EXPECT_GT(m, last);
        }
        last = m;
        EXPECT_GE(std::bit_cast<double>(r), 0);
        largest = std::max(largest, std::bit_cast<double>(r));
      }
      const std::string ingested = raw.get("meta", "ingested/" + std::to_string(file));
      EXPECT_EQ(largest, std::strtod(ingested.substr(0, ingested.find('\n')).c_str(), nullptr));
      // As a store ingested before files kept their tiles' reach.
      raw.remove("meta", "tile_reach/" + std::to_string(file));
    }
  }
  // Without the records every tile counts as reaching as far as the farthest: the same bytes.
  StoredReport r;
  const Status resumed = resume(old_store, r);
  ASSERT_TRUE(resumed.isOk()) << resumed.message();
  EXPECT_EQ(r.files_resumed, 2u);
  EXPECT_TRUE(slurp(old_store + ".ply") == slurp(whole.path));

  // A record that does not decode: an error naming it, nothing written.
  const std::string bad_store = dir + "/bad";
  ingestOnly(bad_store);
  {
    testing::RawDb raw(bad_store);
    raw.put("meta", "tile_reach/1", std::string(15, 'x'));
  }
  StoredReport rb;
  const Status bad = resume(bad_store, rb);
  EXPECT_EQ(bad.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(bad.message().find("meta/tile_reach/1"), std::string::npos) << bad.message();
  EXPECT_FALSE(fs::exists(bad_store + ".ply"));
}

TEST(StoredFusion, AnIngestModeThisInputCannotBeIsRefused) {
  // A run stopped after its first file, whose store then says the second is to be streamed as
  // PTX (or in a mode no build knows): these inputs cannot be, so the run says so, naming the
  // key, and writes nothing.
  SplitBunny b = splitBunny();
  ASSERT_EQ(b.scans.size(), 2u);
  const std::string dir = testing::scratchDir();
  TiledOptions t;
  t.tile_size = 0.02;
  for (const char* mode : {"ptx", "mesh", "later"}) {
    const std::string store = dir + "/" + mode;
    StoredOutput out;
    out.path = store + ".ply";
    StoredReport r1;
    const Status stopped = fuseStored(
        inputsOf(b.scans, "split"), b.options, t, store, out, r1,
        [](const TiledProgress& p) { return p.phase != std::string("ingest") || p.done < 1; });
    ASSERT_EQ(stopped.code(), StatusCode::kCancelled) << stopped.message();
    ASSERT_EQ(r1.files_ingested, 1u);
    {
      testing::RawDb raw(store);
      EXPECT_EQ(raw.get("meta", "ingest_mode/0"), "whole");
      raw.put("meta", "ingest_mode/1", mode);
    }
    StoredReport r2;
    const Status st = fuseStored(inputsOf(b.scans, "split"), b.options, t, store, out, r2);
    EXPECT_EQ(st.code(), StatusCode::kInvalidArgument) << mode;
    EXPECT_NE(st.message().find("meta/ingest_mode/1 is '" + std::string(mode) +
                                "', which this input cannot be"),
              std::string::npos)
        << st.message();
    EXPECT_FALSE(fs::exists(out.path));
  }
}

TEST(StoredFusion, FilesLoadedAheadOnTwoThreadsAreIngestedInOrderAndOnce) {
  // Four files; the third fails to load. With 2 threads file i + 1 loads while file i is
  // bucketed: the first two are ingested (and marked) before the failure is reported, each
  // file is loaded once, and the run resumed with the bad file mended loads only the rest and
  // writes what a 1-thread run writes.
  std::vector<ScanMesh> scans;
  for (int k = 0; k < 4; ++k) {
    scans.push_back(grid(12, 12, 0.01, "s" + std::to_string(k) + ".ply"));
    for (auto& p : scans.back().positions) p.z += 0.0003 * k;
  }
  const std::string dir = testing::scratchDir();
  FusionOptions o;
  TiledOptions t;
  t.tile_size = 0.03;
  t.threads = 2;
  std::mutex mutex;
  std::vector<int> loads(4, 0);
  std::vector<std::thread::id> loader(4);
  std::vector<size_t> pieces_run(4, 0);
  bool broken = true;
  StoredInputs in;
  in.files = scans.size();
  in.fingerprint = "four";
  in.load = [&](size_t i, const ParallelFor& parallel) -> Result<std::vector<ScanMesh>> {
    // The engine's threads are offered for work within the file: 2 threads, so not empty.
    std::atomic<size_t> ran{0};
    if (parallel) parallel(5, [&](size_t) { ++ran; });
    std::lock_guard<std::mutex> lock(mutex);
    pieces_run[i] = ran;
    ++loads[i];
    loader[i] = std::this_thread::get_id();
    if (i == 2 && broken) return Status::invalid("s2.ply: truncated");
    return std::vector<ScanMesh>{scans[i]};
  };
  StoredOutput out;
  out.path = dir + "/out.ply";
  StoredReport r1;
  const Status st = fuseStored(in, o, t, dir + "/store", out, r1);
  EXPECT_EQ(st.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(st.message().find("s2.ply: truncated"), std::string::npos) << st.message();
  EXPECT_EQ(r1.files_ingested, 2u);
  EXPECT_EQ(loads, (std::vector<int>{1, 1, 1, 0})) << "a file is loaded once, none past a failure";
  EXPECT_EQ(loader[0], std::this_thread::get_id());
  EXPECT_NE(loader[1], std::this_thread::get_id()) << "file 1 is loaded ahead, on another thread";
  EXPECT_EQ(pieces_run, (std::vector<size_t>{5, 5, 5, 0}));
  EXPECT_FALSE(fs::exists(out.path));
  broken = false;
  StoredReport r2;
  ASSERT_TRUE(fuseStored(in, o, t, dir + "/store", out, r2).isOk());
  EXPECT_EQ(r2.files_resumed, 2u);
  EXPECT_EQ(r2.files_ingested, 2u);
  EXPECT_EQ(loads, (std::vector<int>{1, 1, 2, 1}));
  EXPECT_NE(loader[3], std::this_thread::get_id()) << "file 3 is loaded ahead of file 2";
  // Files above load_ahead_triangles are not loaded ahead (each grid has 288 triangles).
  TiledOptions big = t;
  big.load_ahead_triangles = 287;
  StoredOutput big_out;
  big_out.path = dir + "/big.ply";
  StoredReport r4;
  ASSERT_TRUE(fuseStored(in, o, big, dir + "/big", big_out, r4).isOk());
  EXPECT_EQ(loads, (std::vector<int>{2, 2, 3, 2}));
  for (const auto& id : loader) EXPECT_EQ(id, std::this_thread::get_id());
  EXPECT_TRUE(slurp(big_out.path) == slurp(out.path));
  TiledOptions one = t;
  one.threads = 1;
  StoredOutput single;
  single.path = dir + "/single.ply";
  StoredReport r3;
  StoredInputs serial = inputsOf(scans, "four");
  bool offered = false;
  const auto load = serial.load;
  serial.load = [&](size_t i, const ParallelFor& parallel) {
    offered = offered || static_cast<bool>(parallel);
    return load(i, parallel);
  };
  ASSERT_TRUE(fuseStored(serial, o, one, dir + "/single", single, r3).isOk());
  EXPECT_FALSE(offered) << "one thread: no parallelism offered";
  EXPECT_TRUE(slurp(out.path) == slurp(single.path));
}

TEST(StoredFusion, AStoreOfOtherInputsOrOptionsIsRefused) {
  std::vector<ScanMesh> scans = {grid(10, 10, 0.01, "a.ply"), grid(10, 10, 0.01, "b.ply")};
  for (auto& p : scans[1].positions) p.z += 0.0004;
  const std::string dir = testing::scratchDir();
  FusionOptions o;
  TiledOptions t;
  t.tile_size = 0.03;
  StoredOutput out;
  out.path = dir + "/out.ply";
  StoredReport r;
  ASSERT_TRUE(fuseStored(inputsOf(scans, "a b"), o, t, dir + "/store", out, r).isOk());
  const std::string first = slurp(out.path);
  FusionOptions other = o;
  other.min_gap *= 2;
  TiledOptions other_tiles = t;
  other_tiles.tile_size = 0.05;
  FusionOptions capped = o;  // an edge-length cap longer than every edge: still another job
  capped.max_input_edge = 1;
  for (const auto& [opt, til, fp] :
       {std::tuple{other, t, std::string("a b")}, std::tuple{o, other_tiles, std::string("a b")},
        std::tuple{o, t, std::string("a c")}, std::tuple{capped, t, std::string("a b")}}) {
    StoredReport rr;
    const Status st = fuseStored(inputsOf(scans, fp), opt, til, dir + "/store", out, rr);
    EXPECT_EQ(st.code(), StatusCode::kInvalidArgument);
    EXPECT_NE(st.message().find("store was made with other inputs or options"), std::string::npos)
        << st.message();
    EXPECT_TRUE(slurp(out.path) == first) << "a refused run must not touch the output";
  }
  // More threads is the same job.
  TiledOptions more = t;
  more.threads = 2;
  StoredReport rr;
  ASSERT_TRUE(fuseStored(inputsOf(scans, "a b"), o, more, dir + "/store", out, rr).isOk());
  EXPECT_EQ(rr.tiles_fused, 0u);
}

TEST(StoredFusion, PerTileFilesHoldEveryTriangleOnce) {
  SplitBunny b = splitBunny();
  ASSERT_EQ(b.scans.size(), 2u);
  const std::string dir = testing::scratchDir();
  TiledOptions t;
  t.tile_size = 0.03;
  t.threads = 2;
  StoredOutput out;
  out.path = dir + "/all.ply";
  out.tiles_dir = dir + "/tiles";
  StoredReport r;
  const Status st = fuseStored(inputsOf(b.scans, "split"), b.options, t, dir + "/store", out, r);
  ASSERT_TRUE(st.isOk()) << st.message();
  auto all = readPly(out.path);
  ASSERT_TRUE(all.isOk());
  std::vector<FaceRow> pieces;
  size_t files = 0;
  for (const auto& e : fs::directory_iterator(out.tiles_dir)) {
    ++files;
    auto m = readPly(e.path().string());
    ASSERT_TRUE(m.isOk()) << m.status().message();
    // Only the vertices its faces use.
    std::vector<uint8_t> used(m->vertexCount(), 0);
    for (const Triangle& f : m->triangles)
      for (uint32_t v : f) used[v] = 1;
    EXPECT_TRUE(std::all_of(used.begin(), used.end(), [](uint8_t u) { return u; }));
    const auto f = provenanceFaces(*m);
    pieces.insert(pieces.end(), f.begin(), f.end());
  }
  EXPECT_EQ(files, r.tile_files);
  EXPECT_GT(files, 5u);
  std::sort(pieces.begin(), pieces.end());
  EXPECT_EQ(pieces, provenanceFaces(*all));
}

}  // namespace
}  // namespace meshfuse
