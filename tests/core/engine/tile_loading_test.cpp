// Which tiles a tile run loads (TileContext::setTiles, the neighbourhood of fuseTile): exactly
// those whose reach takes their faces into the run's region, the region being the core grown on
// each side by how far the owned faces go past it on that side, plus the halo. Checked against
// every tile tested one by one, with few and with many tiles reaching far (the search around
// the region, and the tiles checked one by one beyond it).
#include <gtest/gtest.h>

#include <algorithm>
#include <random>
#include <set>

#include "meshfuse/engine/tile_fuser.h"

namespace meshfuse::engine {
namespace {

struct Layout {
  std::vector<uint64_t> tiles;
  std::vector<double> reach;
};

// n tiles at random in a cube of 25 tiles a side; far_share of them reach 1-3 tiles, 30 of the
// others 5-20 tiles, the rest up to half a tile.
Layout randomLayout(size_t n, double far_share, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int32_t> coord(-12, 12);
  std::set<uint64_t> codes;
  while (codes.size() < n) codes.insert(mortonCode({coord(rng), coord(rng), coord(rng)}));
  Layout l;
  l.tiles.assign(codes.begin(), codes.end());
  std::uniform_real_distribution<double> unit(0, 1);
  for (size_t i = 0; i < n; ++i) {
    const double u = unit(rng);
    l.reach.push_back(u < far_share ? 1 + 2 * unit(rng) : 0.5 * unit(rng));
  }
  for (int k = 0; k < 30; ++k) l.reach[rng() % n] = 5 + 15 * unit(rng);
  return l;
}

void expectExactLoads(const Layout& layout, size_t expect_far_at_most) {
  TileContext c;
  c.lattice = TileLattice(1.0, Vec3{0.25, -0.5, 0.125});
  c.halo = 0.3;
  c.scans.resize(1);
  c.setTiles(layout.tiles, layout.reach);
  ASSERT_EQ(c.tiles(), layout.tiles);
  EXPECT_LE(c.far().size(), expect_far_at_most);
  EXPECT_GE(c.nearReach(), c.lattice.size());
  for (uint32_t i : c.far()) EXPECT_GT(c.tileReach(i), c.nearReach());

  std::mt19937 rng(7);
  std::uniform_real_distribution<double> offset(-4, 4);
  for (int run = 0; run < 40; ++run) {
    const size_t centre = rng() % layout.tiles.size();
    const uint64_t m = layout.tiles[centre];
    const Aabb core = c.lattice.box(tileOfMorton(m));
    // The tile's one face: a corner in the core, one up to 4 tiles away, one a little outside.
    const Vec3 mid = (core.lo + core.hi) * 0.5;
    const Vec3 corners[3] = {mid, mid + Vec3{offset(rng), offset(rng), offset(rng)},
                             core.hi + Vec3{0.05, -0.5, 0.02}};
    auto own = std::make_shared<std::vector<LoadedChunk>>(1);
    LoadedChunk& chunk = own->front();
    Aabb face_box;
    for (uint32_t k = 0; k < 3; ++k) {
      chunk.vertices.push_back(
          {globalVertexId(0, k), corners[k].x, corners[k].y, corners[k].z, k, 1, m});
      face_box.extend(corners[k]);
    }
    for (int a = 0; a < 3; ++a)
      chunk.reach =
          std::max({chunk.reach, core.lo[a] - face_box.lo[a], face_box.hi[a] - core.hi[a]});
    chunk.face = {0};
    chunk.corners = {{0, 1, 2}};
    std::vector<uint64_t> loads;
    const auto none = std::make_shared<const std::vector<LoadedChunk>>();
    c.load = [&](uint64_t tile) -> Result<TileChunks> {
      loads.push_back(tile);
      if (tile == m) return TileChunks(own);
      return none;
    };
    const TileOutcome out = fuseTile(c, m, false);
    ASSERT_TRUE(out.status.isOk()) << out.status.message();
    EXPECT_EQ(out.runs, 1u);
    ASSERT_FALSE(loads.empty());
    EXPECT_EQ(loads.front(), m);  // its own faces first, for the region
    // The oracle: every tile tested against the region.
    Aabb region = core;
    region.extend(face_box);
    region = region.inflated(c.halo);
    std::vector<uint64_t> expected;
    for (size_t i = 0; i < layout.tiles.size(); ++i)
      if (c.lattice.box(tileOfMorton(layout.tiles[i])).inflated(layout.reach[i]).overlaps(region))
        expected.push_back(layout.tiles[i]);
    std::vector<uint64_t> got(loads.begin() + 1, loads.end());
    std::sort(got.begin(), got.end());
    EXPECT_TRUE(std::adjacent_find(got.begin(), got.end()) == got.end()) << "a tile loaded twice";
    EXPECT_EQ(got, expected) << "run " << run << " around tile " << centre;
  }
}

TEST(TileLoading, ARunLoadsExactlyTheTilesReachingItsRegionWithFewReachingFar) {
  // 30 tiles reaching 5-20 tiles and a tenth reaching 1-3: all checked one by one.
  expectExactLoads(randomLayout(3000, 0.1, 1), 1024);
}

TEST(TileLoading, ARunLoadsExactlyTheTilesReachingItsRegionWithManyReachingFar) {
  // Half the tiles reach past their neighbours: the search around the region goes farther and
  // at most 1024 tiles are checked one by one.
  expectExactLoads(randomLayout(3000, 0.5, 2), 1024);
  // Every tile reaching far, the same.
  expectExactLoads(randomLayout(1500, 1.0, 3), 1024);
}

TEST(TileLoading, TileIndexFindsATileOrSaysItHasNoInputs) {
  TileContext c;
  c.setTiles({mortonCode({0, 0, 0}), mortonCode({1, 0, 0})}, {0.5, 0});
  EXPECT_EQ(c.tileIndex(mortonCode({0, 0, 0})), 0u);
  EXPECT_EQ(c.tileIndex(mortonCode({1, 0, 0})), 1u);
  EXPECT_EQ(c.tileIndex(mortonCode({2, 0, 0})), 2u);
  EXPECT_TRUE(c.hasTile(mortonCode({1, 0, 0})));
  EXPECT_FALSE(c.hasTile(mortonCode({0, 1, 0})));
  EXPECT_EQ(c.tileReach(0), 0.5);
  EXPECT_TRUE(c.far().empty());  // nothing reaches past a tile
}

}  // namespace
}  // namespace meshfuse::engine
