// The tiled engine against the in-core fusion (issue 4 section 3): for the same inputs and
// options, the same reduce decisions exactly (the kept input triangles, as sets of provenance
// triples), for several tile sizes - tiles that cut through overlaps and seams - and 1, 2 and 4
// threads; merge's created triangles too (every test here asks for exactly the same ones).
#include <gtest/gtest.h>

#include <algorithm>
#include <map>
#include <optional>
#include <random>
#include <set>

#include "experiments/bunny_split.h"
#include "experiments/tls_claim.h"
#include "meshfuse/engine/tile_fuser.h"
#include "meshfuse/engine/tiled_fusion.h"
#include "meshfuse/fusion/fuse_scans.h"
#include "meshfuse/io/conf_reader.h"
#include "meshfuse/io/ply_reader.h"
#include "meshfuse/io/ptx.h"
#include "meshfuse/scan/load_scan.h"
#include "meshfuse/scene/scene.h"
#include "scan_simulator.h"
#include "support/test_paths.h"

namespace meshfuse {
namespace {

using FaceKey = std::array<uint64_t, 3>;
FaceKey key(const FusedFace& f) {
  FaceKey k = f.v;
  std::rotate(k.begin(), std::min_element(k.begin(), k.end()), k.end());
  return k;
}
struct FaceSets {
  std::set<FaceKey> kept, created;
  size_t total = 0;
};
FaceSets setsOf(const std::vector<FusedFace>& faces) {
  FaceSets s;
  for (const FusedFace& f : faces) (f.scan < 0 ? s.created : s.kept).insert(key(f));
  s.total = faces.size();
  return s;
}
size_t symmetricDifference(const std::set<FaceKey>& a, const std::set<FaceKey>& b) {
  std::vector<FaceKey> d;
  std::set_symmetric_difference(a.begin(), a.end(), b.begin(), b.end(), std::back_inserter(d));
  return d.size();
}

struct Comparison {
  size_t created_in_core = 0, created_diff = 0;
  TiledReport report;
};

// Fuses in core and in tiles; reduce must agree exactly, merge within `created_tolerance`
// (fraction of the in-core created triangles differing; every test here asks for 0).
Comparison expectSameAsInCore(const std::vector<ScanMesh>& scans, const FusionOptions& o,
                              const TiledOptions& t, double created_tolerance) {
  std::vector<ScanMesh> a = scans, b = scans;
  FuseReport rep;
  auto in_core = fuseScans(a, o, rep);
  EXPECT_TRUE(in_core.isOk()) << in_core.status().message();
  TiledReport trep;
  auto tiled = fuseTiled(b, o, t, trep);
  EXPECT_TRUE(tiled.isOk()) << tiled.status().message();
  Comparison c;
  if (!in_core.isOk() || !tiled.isOk()) return c;
  const FaceSets x = setsOf(*in_core), y = setsOf(*tiled);
  EXPECT_EQ(x.kept.size(), y.kept.size());
  EXPECT_TRUE(x.kept == y.kept) << symmetricDifference(x.kept, y.kept)
                                << " kept input triangles differ";
  EXPECT_EQ(y.total, y.kept.size() + y.created.size()) << "a triangle emitted twice";
  c.created_in_core = x.created.size();
  c.created_diff = symmetricDifference(x.created, y.created);
  EXPECT_LE(static_cast<double>(c.created_diff),
            created_tolerance * static_cast<double>(c.created_in_core))
      << c.created_diff << " of " << c.created_in_core << " created triangles differ";
  EXPECT_GT(trep.tiles, 1u);
  // Every run after a tile's first has one reason.
  EXPECT_EQ(trep.widened_by.total(), trep.tile_runs - trep.tiles);
  EXPECT_LE(trep.widened, trep.widened_by.total());
  // The tiles that loaded the most, most first, the first one the largest run; each extra run
  // doubles the halo on one side or more, so a tile's widest side is the halo doubled at most
  // once per extra run, and at least once if there was one.
  EXPECT_EQ(trep.largest.size(), std::min<size_t>(TiledReport::kLargestTiles, trep.tiles));
  if (!trep.largest.empty()) {
    EXPECT_EQ(trep.largest[0].loaded, trep.max_loaded);
  }
  for (size_t k = 0; k < trep.largest.size(); ++k) {
    const TileRunSummary& s = trep.largest[k];
    if (k > 0) {
      EXPECT_LE(s.loaded, trep.largest[k - 1].loaded);
    }
    EXPECT_EQ(s.widened_by.total() + 1, s.runs);
    const int doublings = std::ilogb(s.halo / trep.halo);
    EXPECT_EQ(s.halo, std::ldexp(trep.halo, doublings));
    EXPECT_LE(doublings, static_cast<int>(s.runs) - 1);
    EXPECT_EQ(doublings > 0, s.runs > 1);
    // Per side likewise, the widest side being the halo above.
    EXPECT_EQ(*std::max_element(s.halo_sides.begin(), s.halo_sides.end()), s.halo);
    for (double side : s.halo_sides) {
      const int side_doublings = std::ilogb(side / trep.halo);
      EXPECT_EQ(side, std::ldexp(trep.halo, side_doublings));
      EXPECT_GE(side_doublings, 0);
      EXPECT_LE(side_doublings, doublings);
    }
    EXPECT_LE(s.owned_inputs, s.loaded);
  }
  // The gate (TiledOptions::loaded_in_flight) admitted the largest run, and with more than one
  // thread never more at once than its budget or, alone, the largest run.
  EXPECT_GE(trep.loaded_in_flight, trep.max_loaded);
  if (t.threads == 1 || t.loaded_in_flight > 0) {
    EXPECT_LE(trep.loaded_in_flight,
              std::max(t.threads == 1 ? 0 : t.loaded_in_flight, trep.max_loaded));
  }
  // Only a widened tile drops runs, and it keeps its last one.
  if (trep.widened == 0) {
    EXPECT_EQ(trep.loaded_discarded, 0u);
  } else {
    EXPECT_GT(trep.loaded_discarded, 0u);
    EXPECT_LT(trep.loaded_discarded, trep.loaded);
  }
  c.report = trep;
  std::printf(
      "    tile %.4g m, halo %.4g m, %llu tiles (%llu runs, %llu widened: reduce %llu, merge "
      "edge %llu, blind gap %llu), %d threads: created %zu in core, %zu differ\n",
      trep.tile_size, trep.halo, static_cast<unsigned long long>(trep.tiles),
      static_cast<unsigned long long>(trep.tile_runs),
      static_cast<unsigned long long>(trep.widened),
      static_cast<unsigned long long>(trep.widened_by.reduce),
      static_cast<unsigned long long>(trep.widened_by.merge_edge),
      static_cast<unsigned long long>(trep.widened_by.blind_gap), t.threads, c.created_in_core,
      c.created_diff);
  return c;
}

FusionOptions bunnyOptions(ReduceRule rule) {
  FusionOptions o;
  o.quality.weights = *qualityPreset("bunny");
  o.quality.area_edge = o.max_gap;
  o.reduce_rule = rule;
  return o;
}

TEST(TiledFusion, BunnySplitMatchesInCoreForTileSizesAndThreads) {
  const std::string dir = testing::bunnyDir();
  if (dir.empty()) return;
  auto z = readPly(dir + "/reconstruction/bun_zipper.ply");
  ASSERT_TRUE(z.isOk());
  auto split = experiments::splitBunny(*z);
  ASSERT_TRUE(split.isOk());
  struct Case {
    ReduceRule rule;
    bool noisy;
    double tile, halo;  // halo 0: the default; a narrow one forces tiles to widen theirs
    int threads;
    uint64_t in_flight;  // TiledOptions::loaded_in_flight (1: one tile run at a time)
  };
  for (const Case& c : {Case{ReduceRule::kHoleFree, false, 0.015, 0, 1, 3000000},
                        Case{ReduceRule::kHoleFree, true, 0.04, 0.008, 2, 0},
                        Case{ReduceRule::kPaper, false, 0.04, 0, 4, 1},
                        Case{ReduceRule::kPaper, true, 0.025, 0.012, 2, 20000}}) {
    std::string name = c.rule == ReduceRule::kPaper ? "paper" : "hole-free";
    if (c.noisy) name.append(", noisy");
    SCOPED_TRACE(name);
    TiledOptions t;
    t.tile_size = c.tile;
    t.halo = c.halo;
    t.threads = c.threads;
    t.loaded_in_flight = c.in_flight;
    const Comparison r = expectSameAsInCore(
        {c.noisy ? split->bottom_noisy : split->bottom, split->top}, bunnyOptions(c.rule), t, 0);
    if (c.in_flight == 1) {
      EXPECT_EQ(r.report.loaded_in_flight, r.report.max_loaded) << "runs admitted together";
    }
  }
}

// The noisy split bunny (bottom scan with noise, top scan) with `rings` quality rings in tiles
// of `tile` with a halo of `halo`, on 2 threads, against in core (nothing without the data).
std::optional<Comparison> noisySplitInTiles(int rings, double tile, double halo) {
  const std::string dir = testing::bunnyDir();
  if (dir.empty()) return std::nullopt;
  auto z = readPly(dir + "/reconstruction/bun_zipper.ply");
  EXPECT_TRUE(z.isOk());
  if (!z.isOk()) return std::nullopt;
  auto split = experiments::splitBunny(*z);
  EXPECT_TRUE(split.isOk());
  if (!split.isOk()) return std::nullopt;
  FusionOptions o = bunnyOptions(ReduceRule::kHoleFree);
  o.quality_rings = rings;
  TiledOptions t;
  t.tile_size = tile;
  t.halo = halo;
  t.threads = 2;
  return expectSameAsInCore({split->bottom_noisy, split->top}, o, t, 0);
}

// A face's quality is averaged over its quality rings, so a halo that holds a core face's
// min-gap partners may still cut its rings short; the tile must then distrust its quality and
// widen toward the faces missing (the sides beyond which their vertices lie). 4 rings, 2 cm
// tiles and a 4 mm halo: with quality's doubt ignored (vertices with faces not loaded counted
// as complete), 4 kept input triangles differ from the in-core set.
TEST(TiledFusion, QualityRingsCutByTheHaloWidenIt) {
  const auto c = noisySplitInTiles(4, 0.02, 0.004);
  if (c) {
    EXPECT_GT(c->report.widened_by.reduce, 0u);
  }
}

// Merge in a tile leans on reduce's decisions in its halo too: a vertex's border, normal and
// nearest partners rest on the faces around it. 3 quality rings in 2 cm tiles: with a 5 mm
// halo, a tile whose own decisions were all certain paired a seed differently from the
// in-core run (a border vertex 1 mm beyond its core, whose faces' fates it could not vouch
// for, was not on its border), and its walk took the border edges of a triangle the in-core
// run makes there: one created triangle missing; with a 7 mm halo two, once tiles widened
// toward what they lack (a neighbour's triangles took them). Now merge counts a corner within
// maxGap of a face in doubt (MergeResult::near_doubt), and a tile distrusts such a triangle
// of a neighbour's too when a triangle it owns could share an edge with it.
TEST(TiledFusion, MergeDoesNotLeanOnHaloDecisionsInDoubt) {
  for (double halo : {0.005, 0.007}) {
    SCOPED_TRACE(halo);
    const auto c = noisySplitInTiles(3, 0.02, halo);
    if (c) {
      EXPECT_GT(c->report.widened_by.merge_edge, 0u);
    }
  }
}

TEST(TiledFusion, TenBunnyScansMatchInCore) {
  const std::string dir = testing::bunnyDir();
  if (dir.empty()) return;
  auto reg = readConf(dir + "/data/bun.conf");
  ASSERT_TRUE(reg.isOk());
  LoadOptions lo;
  lo.registration = &*reg;
  std::vector<ScanMesh> scans;
  for (const auto& e : reg->entries) {
    auto s = loadScan(reg->resolve(e), lo);
    ASSERT_TRUE(s.isOk()) << s.status().message();
    scans.push_back(std::move(s).value());
  }
  FusionOptions o = bunnyOptions(ReduceRule::kHoleFree);
  for (int threads : {4}) {
    TiledOptions t;
    t.tile_size = 0.05;
    t.threads = threads;
    expectSameAsInCore(scans, o, t, 0);
  }
  // The command line's options (preset tls) with a halo below maxGap: reduce's check passes
  // for most tiles at 4 mm, and a walk there runs to the halo's edge. Without merge's own
  // check one tile kept a triangle the in-core run does not create.
  FusionOptions cli;
  cli.quality.weights = *qualityPreset("tls");
  cli.quality.area_edge = cli.max_gap;
  cli.quality.distance_max = 30;
  TiledOptions t;
  t.tile_size = 0.03;
  t.halo = 0.004;
  t.origin = Vec3{};  // the lattice this case was found on
  t.threads = 2;
  const Comparison c = expectSameAsInCore(scans, cli, t, 0);
  EXPECT_GT(c.report.widened, 0u);
  EXPECT_GT(c.report.widened_by.merge_edge, 0u);
}

// Two scans of one long strip, 1 mm apart, quality (intensity) falling along it: every
// triangle's fate hangs on a chain of redundant partners back to the strip's start. Tiles see
// the chain cut off by their halo, must notice, and widen it until they see the start.
std::vector<ScanMesh> chainStrips(int cells) {
  std::vector<ScanMesh> scans(2);
  for (int s = 0; s < 2; ++s) {
    ScanMesh& m = scans[s];
    m.file = std::string(1, static_cast<char>('A' + s));
    m.position_type = {ScalarType::kFloat64, ScalarType::kFloat64, ScalarType::kFloat64};
    AttributeColumn intensity{"intensity", ScalarType::kFloat32, {}};
    const double shift = s == 0 ? 0.0 : 0.005, z = s == 0 ? 0.0 : 0.001;
    for (int i = 0; i <= cells; ++i)
      for (int j = 0; j < 2; ++j) {
        const double x = 0.01 * i + shift;
        m.positions.push_back({x, 0.01 * j, z});
        // Falls along x; scan B a little below scan A at the same x.
        const float v = static_cast<float>(1.0 - 0.4 * x - (s == 0 ? 0.0 : 0.001));
        const auto* b = reinterpret_cast<const unsigned char*>(&v);
        intensity.bytes.insert(intensity.bytes.end(), b, b + 4);
      }
    m.attributes.push_back(std::move(intensity));
    for (uint32_t i = 0; i < static_cast<uint32_t>(cells); ++i) {
      const uint32_t a = 2 * i, b = a + 2, c = a + 3, d = a + 1;
      m.triangles.push_back({a, b, c});
      m.triangles.push_back({a, c, d});
    }
  }
  return scans;
}

TEST(TiledFusion, ALongChainOfDecisionsWidensTheHalo) {
  const std::vector<ScanMesh> scans = chainStrips(200);  // 2 m
  FusionOptions o;
  o.min_gap = 0.004;
  o.max_gap = 0.008;
  o.quality.weights = {0, 0, 1, 0, 0};  // intensity only
  o.quality_rings = 0;
  TiledOptions t;
  t.tile_size = 0.1;
  t.threads = 2;
  const Comparison c = expectSameAsInCore(scans, o, t, 0);
  EXPECT_GT(c.report.widened, 0u);
  // Merge creates nothing here, so only reduce's check can have widened.
  EXPECT_EQ(c.created_in_core, 0u);
  EXPECT_EQ(c.report.widened_by.reduce, c.report.widened_by.total());
  // The chain leaves the loaded region along the strip (x) only: the strip is 1 cm wide and
  // flat, within the halo across it, so its tiles widened along it and not across it.
  ASSERT_FALSE(c.report.largest.empty());
  for (const TileRunSummary& s : c.report.largest) {
    ASSERT_GT(s.runs, 1u);
    for (int side : {1, 2, 4, 5}) EXPECT_EQ(s.halo_sides[side], c.report.halo) << side;
    EXPECT_GT(std::max(s.halo_sides[0], s.halo_sides[3]), c.report.halo);
  }
  // With the halo it starts from and no widening allowed, a tile says so instead of guessing.
  std::vector<ScanMesh> copy = scans;
  TiledReport r;
  t.max_halo_doublings = 0;
  auto refused = fuseTiled(copy, o, t, r);
  ASSERT_FALSE(refused.isOk());
  EXPECT_NE(refused.status().message().find("depends on faces farther than"), std::string::npos)
      << refused.status().message();
}

// Two stations 20 m apart in the default hall, 0.5 degree steps (the TLS claim's setup), and
// the options the TLS claim test fuses them with (0.5 degree steps: 4 cm at 5 m).
void simulatedHall(std::vector<ScanMesh>& scans, FusionOptions& o) {
  const std::string ptx = testing::scratchDir() + "/hall.ptx";
  experiments::TlsClaimSetup setup = experiments::defaultTlsClaimSetup(0.5, ptx);
  auto scene = Scene::tryHall(setup.hall);
  ASSERT_TRUE(scene.isOk());
  {
    auto writer = PtxWriter::create(ptx, false);
    ASSERT_TRUE(writer.isOk());
    const scansim::ScanSimulator sim(*scene, setup.scan);
    std::vector<PtxPoint> column;
    for (uint32_t s = 0; s < setup.stations.size(); ++s) {
      ASSERT_TRUE((*writer)->beginScan(sim.header(setup.stations[s])).isOk());
      for (uint32_t col = 0; col < sim.grid().cols; ++col) {
        sim.column(setup.stations[s], s, col, column);
        ASSERT_TRUE((*writer)->writeColumn(column).isOk());
      }
    }
    ASSERT_TRUE((*writer)->commit().isOk());
  }
  auto loaded = loadScans(ptx, LoadOptions{});
  ASSERT_TRUE(loaded.isOk()) << loaded.status().message();
  scans = std::move(*loaded);
  o = FusionOptions{};
  o.min_gap = 0.02;
  o.max_gap = 0.25;
  o.quality.weights = *qualityPreset("tls");
  o.quality.area_edge = o.max_gap;
  o.quality.distance_max = 30;
}

TEST(TiledFusion, SimulatedHallMatchesInCore) {
  std::vector<ScanMesh> scans;
  FusionOptions o;
  ASSERT_NO_FATAL_FAILURE(simulatedHall(scans, o));
  for (const auto& [tile, threads] : {std::pair{1.5, 2}, std::pair{4.0, 1}}) {
    TiledOptions t;
    t.tile_size = tile;
    t.threads = threads;
    expectSameAsInCore(scans, o, t, 0);
  }
}

// Adds to `scan` up to n triangles metres long: each on a border edge of the scan (wound the
// other way, so that edge becomes an inner one) to a border vertex min_length to max_length
// away. Returns how many it added.
size_t addLongTriangles(ScanMesh& scan, size_t n, double min_length, double max_length,
                        uint32_t seed) {
  std::map<std::pair<uint32_t, uint32_t>, int> edges;  // directed edge -> faces
  for (const Triangle& t : scan.triangles)
    for (int k = 0; k < 3; ++k) ++edges[{t[k], t[(k + 1) % 3]}];
  std::vector<std::pair<uint32_t, uint32_t>> border;
  std::vector<uint32_t> border_vertices;
  for (const auto& [e, count] : edges)
    if (!edges.contains({e.second, e.first})) {
      border.push_back(e);
      border_vertices.push_back(e.first);
    }
  std::mt19937 rng(seed);
  std::set<uint32_t> used;  // a vertex in at most one added triangle
  size_t added = 0;
  for (int tries = 0; added < n && tries < 100000 && !border.empty(); ++tries) {
    const auto [a, b] = border[rng() % border.size()];
    const uint32_t c = border_vertices[rng() % border_vertices.size()];
    if (used.contains(a) || used.contains(b) || used.contains(c)) continue;
    const Vec3 pa = scan.positions[a], pb = scan.positions[b], pc = scan.positions[c];
    const double length = std::max(distance(pa, pc), distance(pb, pc));
    if (std::min(distance(pa, pc), distance(pb, pc)) < min_length || length > max_length) continue;
    scan.triangles.push_back({b, a, c});
    used.insert({a, b, c});
    ++added;
  }
  return added;
}

TEST(TiledFusion, TrianglesMetresLongMatchInCore) {
  // The hall with 8 triangles 2-5 m long in each scan (fins across a corner of the room, as a
  // mesher without an edge limit makes): their tiles load far (TileLoading tests which tiles a
  // run loads), and still decide as in core.
  std::vector<ScanMesh> scans;
  FusionOptions o;
  ASSERT_NO_FATAL_FAILURE(simulatedHall(scans, o));
  std::vector<ScanMesh>& long_scans = scans;
  for (uint32_t s = 0; s < long_scans.size(); ++s) {
    ASSERT_EQ(addLongTriangles(long_scans[s], 8, 2.0, 5.0, s + 1), 8u);
    // Most of them pass input repair (a vertex with a second fan is a bow-tie, which is kept).
    ScanMesh repaired = long_scans[s];
    const uint64_t dropped = engine::repairForFusion(repaired);
    size_t long_kept = 0;
    for (const Triangle& t : repaired.triangles)
      long_kept += distance(repaired.positions[t[0]], repaired.positions[t[2]]) >= 2.0 ||
                   distance(repaired.positions[t[1]], repaired.positions[t[2]]) >= 2.0;
    EXPECT_GE(long_kept, 6u) << dropped << " faces dropped by repair";
  }
  for (const auto& [tile, threads] : {std::pair{1.5, 2}, std::pair{4.0, 1}}) {
    TiledOptions t;
    t.tile_size = tile;
    t.threads = threads;
    expectSameAsInCore(long_scans, o, t, 0);
  }
}

TEST(TiledFusion, AnEdgeLengthCapDropsTheLongTrianglesAsIfTheyWereNeverThere) {
  // The hall with long triangles as meshes read with their faces (PLY, not range grids) and
  // FusionOptions::max_input_edge = 1 m: in core, the same mesh as for the scans without the
  // faces longer than 1 m (filtered here by hand), with them counted as dropped by repair; in
  // tiles, the same as in core, the long triangles' reach gone from the tiles.
  std::vector<ScanMesh> scans;
  FusionOptions o;
  ASSERT_NO_FATAL_FAILURE(simulatedHall(scans, o));
  std::vector<ScanMesh> filtered;
  std::vector<uint64_t> long_faces;
  for (uint32_t s = 0; s < scans.size(); ++s) {
    ASSERT_EQ(addLongTriangles(scans[s], 8, 2.0, 5.0, s + 1), 8u);
    scans[s].grid_manifold = false;
    ScanMesh f = scans[s];
    const auto& P = f.positions;
    std::erase_if(f.triangles, [&P](const Triangle& t) {
      return distance(P[t[0]], P[t[1]]) > 1 || distance(P[t[1]], P[t[2]]) > 1 ||
             distance(P[t[2]], P[t[0]]) > 1;
    });
    long_faces.push_back(scans[s].triangles.size() - f.triangles.size());
    EXPECT_GE(long_faces.back(), 8u);  // the added ones, and any the scan had
    filtered.push_back(std::move(f));
  }
  FusionOptions capped = o;
  capped.max_input_edge = 1.0;
  std::vector<ScanMesh> a = scans, b = filtered;
  FuseReport with_cap, by_hand;
  auto x = fuseScans(a, capped, with_cap);
  auto y = fuseScans(b, o, by_hand);
  ASSERT_TRUE(x.isOk()) << x.status().message();
  ASSERT_TRUE(y.isOk()) << y.status().message();
  ASSERT_EQ(x->size(), y->size());
  for (size_t i = 0; i < x->size(); ++i) ASSERT_TRUE((*x)[i].v == (*y)[i].v) << "face " << i;
  ASSERT_EQ(with_cap.inputs.size(), scans.size());
  for (size_t s = 0; s < scans.size(); ++s)
    EXPECT_EQ(with_cap.inputs[s].repaired_dropped,
              by_hand.inputs[s].repaired_dropped + long_faces[s]);
  // Nothing changes for a cap longer than every edge.
  FusionOptions loose = o;
  loose.max_input_edge = 10;
  std::vector<ScanMesh> c = scans, d = scans;
  FuseReport r1, r2;
  auto u = fuseScans(c, loose, r1);
  auto w = fuseScans(d, o, r2);
  ASSERT_TRUE(u.isOk() && w.isOk());
  EXPECT_EQ(setsOf(*u).kept, setsOf(*w).kept);
  EXPECT_EQ(setsOf(*u).created, setsOf(*w).created);

  TiledOptions t;
  t.tile_size = 1.5;
  t.threads = 2;
  const Comparison capped_tiles = expectSameAsInCore(scans, capped, t, 0);
  const Comparison uncapped_tiles = expectSameAsInCore(scans, o, t, 0);
  EXPECT_LT(capped_tiles.report.loaded, uncapped_tiles.report.loaded);
  // A face reaches beyond its tile's cube less than its longest edge.
  EXPECT_LE(capped_tiles.report.max_reach, 1.0);
  EXPECT_GT(uncapped_tiles.report.max_reach, capped_tiles.report.max_reach);
  ASSERT_EQ(capped_tiles.report.repaired_dropped.size(), scans.size());
  for (size_t s = 0; s < scans.size(); ++s)
    EXPECT_EQ(capped_tiles.report.repaired_dropped[s], with_cap.inputs[s].repaired_dropped);
}

TEST(TiledFusion, WalksFromSeedsBeyondTheHaloAreSeen) {
  // The four stations of scripts/scale-bench.sh's 10 M hall, one PTX file each (as that
  // script writes them), at 0.7 degree steps. Along a gap between two scans' borders whose
  // vertices are too far apart in normal for a seed (at a crease, say), the only seed may lie
  // far away: one walk from it stitches the whole gap, triangles that tiles which never see
  // the seed own. Those tiles find the gap unstitched from the edge of their faces into their
  // core (MergeResult::blind_gap) and are fused again with more halo. Without that, 2.8 m
  // tiles anchored at the origin lose 13 of the in-core run's created triangles (a crack along
  // such a gap).
  auto scene = Scene::tryHall(HallOptions{});
  ASSERT_TRUE(scene.isOk());
  const Vec3 stations[] = {{5, 4, 1.5}, {25, 12, 1.5}, {15, 8, 1.5}, {10, 12, 1.5}};
  std::vector<ScanMesh> scans;
  for (int k = 0; k < 4; ++k) {
    const std::string ptx = testing::scratchDir() + "/walk" + std::to_string(k) + ".ptx";
    scansim::ScanSettings settings;
    settings.pattern.h_step_deg = settings.pattern.v_step_deg = 0.7;
    settings.sensor.k = 1e-5;
    settings.sensor.seed = static_cast<uint64_t>(k + 1);
    const scansim::ScanSimulator sim(*scene, settings);
    const scansim::Station station{stations[k], 0};
    auto writer = PtxWriter::create(ptx, false);
    ASSERT_TRUE(writer.isOk());
    ASSERT_TRUE((*writer)->beginScan(sim.header(station)).isOk());
    std::vector<PtxPoint> column;
    for (uint32_t col = 0; col < sim.grid().cols; ++col) {
      sim.column(station, 0, col, column);
      ASSERT_TRUE((*writer)->writeColumn(column).isOk());
    }
    ASSERT_TRUE((*writer)->commit().isOk());
    auto loaded = loadScans(ptx, LoadOptions{});
    ASSERT_TRUE(loaded.isOk()) << loaded.status().message();
    for (ScanMesh& s : *loaded) scans.push_back(std::move(s));
  }
  FusionOptions o;  // as `meshfuse fuse --preset tls --min-gap 0.02 --max-gap 0.2`
  o.min_gap = 0.02;
  o.max_gap = 0.2;
  o.quality.weights = *qualityPreset("tls");
  o.quality.area_edge = o.max_gap;
  TiledOptions t;
  t.tile_size = 2.8;
  t.origin = Vec3{};  // the lattice this case was found on
  t.threads = 2;
  const Comparison c = expectSameAsInCore(scans, o, t, 0);
  EXPECT_GT(c.created_in_core, 5000u);
  EXPECT_GT(c.report.widened_by.blind_gap, 0u);
}

}  // namespace
}  // namespace meshfuse
