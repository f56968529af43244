// fansAround and dropBowTieFans: hand-drawn cases with exact kept sets, a cascade, and random
// grids with holes punched in them, checked against OpenMesh's manifold test and for
// independence of the vertex numbering and of the face order.
#include "meshfuse/mesh/fan_repair.h"

#include <gtest/gtest.h>

#include "core/mesh/grid_meshes.h"

#include <algorithm>
#include <numeric>
#include <random>
#include <set>
#include <vector>

#include "support/mesh_oracles.h"

namespace meshfuse {
namespace {

std::vector<uint32_t> incidentFaces(uint32_t v, const std::vector<Triangle>& faces) {
  std::vector<uint32_t> out;
  for (uint32_t f = 0; f < faces.size(); ++f)
    if (faces[f][0] == v || faces[f][1] == v || faces[f][2] == v) out.push_back(f);
  return out;
}

VertexFans fansOf(uint32_t v, const std::vector<Triangle>& faces) {
  const std::vector<uint32_t> inc = incidentFaces(v, faces);
  return fansAround(v, faces, inc);
}

std::vector<uint32_t> identityRank(size_t n) {
  std::vector<uint32_t> r(n);
  std::iota(r.begin(), r.end(), 0u);
  return r;
}

std::vector<uint32_t> aliveFaces(const std::vector<uint8_t>& alive) {
  std::vector<uint32_t> out;
  for (uint32_t f = 0; f < alive.size(); ++f)
    if (alive[f]) out.push_back(f);
  return out;
}

// Number of fans at v among the alive faces, by brute force (faces linked through an edge at v).
uint32_t bruteFanCount(uint32_t v, const std::vector<Triangle>& faces,
                       const std::vector<uint8_t>& alive) {
  std::vector<uint32_t> around;
  for (uint32_t f = 0; f < faces.size(); ++f)
    if (alive[f] && (faces[f][0] == v || faces[f][1] == v || faces[f][2] == v)) around.push_back(f);
  std::vector<int> fan(around.size(), -1);
  uint32_t fans = 0;
  for (size_t s = 0; s < around.size(); ++s) {
    if (fan[s] >= 0) continue;
    fan[s] = static_cast<int>(fans);
    std::vector<size_t> stack = {s};
    while (!stack.empty()) {
      const Triangle a = faces[around[stack.back()]];
      stack.pop_back();
      for (size_t o = 0; o < around.size(); ++o) {
        if (fan[o] >= 0) continue;
        const Triangle& b = faces[around[o]];
        int shared = 0;
        for (uint32_t x : a)
          for (uint32_t y : b) shared += x == y;
        if (shared >= 2) {  // v and one more: an edge at v
          fan[o] = static_cast<int>(fans);
          stack.push_back(o);
        }
      }
    }
    ++fans;
  }
  return fans;
}

// --- fansAround -------------------------------------------------------------------------------

TEST(FansAround, SingleFace) {
  const std::vector<Triangle> faces = {{0, 1, 2}};
  const VertexFans f = fansOf(0, faces);
  EXPECT_EQ(f.fan_count, 1u);
  EXPECT_EQ(f.faces, (std::vector<uint32_t>{0}));
  EXPECT_EQ(f.fan, (std::vector<uint32_t>{0}));
}

TEST(FansAround, EdgeNeighboursAreOneFan) {
  const std::vector<Triangle> faces = {{0, 1, 2}, {0, 2, 3}, {0, 3, 4}};
  EXPECT_EQ(fansOf(0, faces).fan_count, 1u);
  EXPECT_EQ(fansOf(2, faces).fan_count, 1u);
  EXPECT_EQ(fansOf(1, faces).fan_count, 1u);
}

TEST(FansAround, BowTieHasTwoFansLabelledInOrder) {
  // Faces 0 and 2 form one fan at 0, face 1 another; faces 3 does not touch 0.
  const std::vector<Triangle> faces = {{0, 1, 2}, {0, 3, 4}, {0, 2, 5}, {6, 7, 8}};
  const VertexFans f = fansOf(0, faces);
  EXPECT_EQ(f.fan_count, 2u);
  EXPECT_EQ(f.faces, (std::vector<uint32_t>{0, 1, 2}));
  EXPECT_EQ(f.fan, (std::vector<uint32_t>{0, 1, 0}));
  // At vertex 2 there is only one fan (faces 0 and 2 share edge 0-2).
  EXPECT_EQ(fansOf(2, faces).fan_count, 1u);
}

TEST(FansAround, SharingOnlyAVertexOtherThanTheCentreDoesNotJoin) {
  // Faces (0,1,2) and (0,3,4) share vertex 0 only; (1,3,5) shares 1 and 3 with them but not
  // at vertex 0, so at 0 they stay two fans.
  const std::vector<Triangle> faces = {{0, 1, 2}, {0, 3, 4}, {1, 3, 5}};
  EXPECT_EQ(fansOf(0, faces).fan_count, 2u);
}

TEST(FansAround, JoinedThroughAThirdFace) {
  // The third face links the first two, listed before it (union through a later face).
  const std::vector<Triangle> faces = {{0, 1, 2}, {0, 3, 4}, {0, 2, 3}};
  const VertexFans f = fansOf(0, faces);
  EXPECT_EQ(f.fan_count, 1u);
  EXPECT_EQ(f.fan, (std::vector<uint32_t>(3, 0)));
}

TEST(FansAround, ClosedFanAndThreeFans) {
  std::vector<Triangle> closed;
  for (uint32_t i = 1; i <= 6; ++i) closed.push_back({0, i, i % 6 + 1});
  EXPECT_EQ(fansOf(0, closed).fan_count, 1u);
  const std::vector<Triangle> three = {{0, 1, 2}, {0, 3, 4}, {0, 5, 6}, {0, 6, 7}, {0, 4, 8}};
  const VertexFans f = fansOf(0, three);
  EXPECT_EQ(f.fan_count, 3u);
  EXPECT_EQ(f.fan, (std::vector<uint32_t>{0, 1, 2, 2, 1}));
}

// --- dropBowTieFans: hand cases ---------------------------------------------------------------

TEST(DropBowTieFans, KeepsTheLargerFan) {
  // At 0: fan {0, 1, 2} (three faces) and fan {3, 4} (two faces).
  const std::vector<Triangle> faces = {{0, 1, 2}, {0, 2, 3}, {0, 3, 4}, {0, 5, 6}, {0, 6, 7}};
  std::vector<uint8_t> alive(faces.size(), 1);
  // Ranks favour the small fan: size still wins.
  const std::vector<uint32_t> rank = {4, 3, 2, 1, 0};
  EXPECT_EQ(dropBowTieFans(8, faces, alive, rank), 2u);
  EXPECT_EQ(aliveFaces(alive), (std::vector<uint32_t>{0, 1, 2}));
}

TEST(DropBowTieFans, EqualFansKeepTheLowestRank) {
  const std::vector<Triangle> faces = {{0, 1, 2}, {0, 2, 3}, {0, 4, 5}, {0, 5, 6}};
  {
    std::vector<uint8_t> alive(faces.size(), 1);
    EXPECT_EQ(dropBowTieFans(7, faces, alive, std::vector<uint32_t>{5, 7, 6, 8}), 2u);
    EXPECT_EQ(aliveFaces(alive), (std::vector<uint32_t>{0, 1}));
  }
  {
    // The best rank (2) is in the second fan now.
    std::vector<uint8_t> alive(faces.size(), 1);
    EXPECT_EQ(dropBowTieFans(7, faces, alive, std::vector<uint32_t>{5, 7, 6, 2}), 2u);
    EXPECT_EQ(aliveFaces(alive), (std::vector<uint32_t>{2, 3}));
  }
  {
    // Three single-face fans: the lowest rank wins.
    const std::vector<Triangle> three = {{0, 1, 2}, {0, 3, 4}, {0, 5, 6}};
    std::vector<uint8_t> alive(three.size(), 1);
    EXPECT_EQ(dropBowTieFans(7, three, alive, std::vector<uint32_t>{9, 1, 4}), 2u);
    EXPECT_EQ(aliveFaces(alive), (std::vector<uint32_t>{1}));
  }
}

TEST(DropBowTieFans, DeadFacesDoNotCount) {
  // Without face 2 the fans at 0 are {0} and {1}; face 2 (which would join them) is dead.
  const std::vector<Triangle> faces = {{0, 1, 2}, {0, 3, 4}, {0, 2, 3}};
  std::vector<uint8_t> alive = {1, 1, 0};
  EXPECT_EQ(dropBowTieFans(5, faces, alive, std::vector<uint32_t>{1, 0, 2}), 1u);
  EXPECT_EQ(alive, (std::vector<uint8_t>{0, 1, 0}));
  // With it alive there is nothing to do.
  std::vector<uint8_t> all = {1, 1, 1};
  EXPECT_EQ(dropBowTieFans(5, faces, all, std::vector<uint32_t>{1, 0, 2}), 0u);
  EXPECT_EQ(all, (std::vector<uint8_t>{1, 1, 1}));
}

// A planar mesh (counter-clockwise faces) whose repair needs two rounds:
//  - at vertex 0, fan L = {0, 1, 2} (three faces, left) beats fan R = {3, 4} (right);
//  - dropping R leaves vertex a = 5 with fans {5: h2} and {6, 7: h1, h3}; round two drops h2.
struct CascadeMesh {
  std::vector<Vec3> positions;
  std::vector<Triangle> faces;
};
CascadeMesh cascadeMesh() {
  CascadeMesh m;
  m.positions = {
      {0, 0, 0},                                                    // 0 centre
      {-1, 1.5, 0},  {-2, 0.5, 0},   {-2, -0.5, 0}, {-1, -1.5, 0},  // 1..4 left ring
      {2, 0, 0},                                                    // 5 a
      {1.5, 1.2, 0}, {1.5, -1.2, 0},                                // 6 b, 7 c
      {3, 1.5, 0},   {3, -1.5, 0},   {3.5, 0, 0},                   // 8 d, 9 e, 10 f
  };
  m.faces = {
      {0, 1, 2}, {0, 2, 3},  {0, 3, 4},  // L
      {0, 5, 6}, {0, 7, 5},              // R: g1, g2 (share 0-5)
      {5, 7, 9},                         // h2, shares 5-7 with g2
      {6, 5, 8}, {8, 5, 10},             // h1 (shares 5-6 with g1), h3 (shares 5-8 with h1)
  };
  return m;
}

TEST(DropBowTieFans, CascadeRunsUntilNoBowTieIsLeft) {
  const CascadeMesh m = cascadeMesh();
  // The input itself is edge-manifold and consistently oriented, with one bow-tie (vertex 0).
  const testing::ManifoldReport in = testing::openMeshCheck(m.positions, m.faces);
  ASSERT_EQ(in.refused_faces, 0u);
  ASSERT_EQ(in.nonmanifold_vertices, 1u);
  std::vector<uint8_t> alive(m.faces.size(), 1);
  EXPECT_EQ(dropBowTieFans(11, m.faces, alive, identityRank(m.faces.size())), 3u);
  EXPECT_EQ(aliveFaces(alive), (std::vector<uint32_t>{0, 1, 2, 6, 7}));
  std::vector<Triangle> kept;
  for (uint32_t f : aliveFaces(alive)) kept.push_back(m.faces[f]);
  const testing::ManifoldReport out = testing::openMeshCheck(m.positions, kept);
  EXPECT_EQ(out.refused_faces, 0u);
  EXPECT_EQ(out.nonmanifold_vertices, 0u);
}

TEST(DropBowTieFans, OnlyAtRestrictsTheFirstRound) {
  const CascadeMesh m = cascadeMesh();
  {
    // Vertex 0 not examined: nothing happens (no other vertex is a bow-tie).
    std::vector<uint8_t> alive(m.faces.size(), 1), only_at(11, 1);
    only_at[0] = 0;
    EXPECT_EQ(dropBowTieFans(11, m.faces, alive, identityRank(m.faces.size()), only_at), 0u);
    EXPECT_EQ(aliveFaces(alive).size(), m.faces.size());
  }
  {
    // Only vertex 0 examined: the cascade at vertex 5 still follows in round two.
    std::vector<uint8_t> alive(m.faces.size(), 1), only_at(11, 0);
    only_at[0] = 1;
    EXPECT_EQ(dropBowTieFans(11, m.faces, alive, identityRank(m.faces.size()), only_at), 3u);
    EXPECT_EQ(aliveFaces(alive), (std::vector<uint32_t>{0, 1, 2, 6, 7}));
  }
}

// n x n vertices on the plane z = 0, counter-clockwise faces, alternating diagonals.
CascadeMesh planarGrid(uint32_t n) {
  CascadeMesh m;
  for (uint32_t y = 0; y < n; ++y)
    for (uint32_t x = 0; x < n; ++x) m.positions.push_back({double(x), double(y), 0});
  m.faces = testing::alternatingGridFaces(n);
  return m;
}

TEST(DropBowTieFans, VertexManifoldInputIsUntouched) {
  const CascadeMesh g = planarGrid(10);
  std::vector<uint8_t> alive(g.faces.size(), 1);
  EXPECT_EQ(dropBowTieFans(100, g.faces, alive, identityRank(g.faces.size())), 0u);
  EXPECT_EQ(aliveFaces(alive).size(), g.faces.size());
  // Also with some faces already dead, as long as no bow-tie arises: drop a whole row.
  std::vector<uint8_t> some = alive;
  for (uint32_t f = 0; f < 18; ++f) some[f] = 0;
  const std::vector<uint8_t> before = some;
  EXPECT_EQ(dropBowTieFans(100, g.faces, some, identityRank(g.faces.size())), 0u);
  EXPECT_EQ(some, before);
}

// --- dropBowTieFans: random grids with holes --------------------------------------------------

struct Repaired {
  std::vector<uint8_t> alive;
  uint64_t dropped = 0;
};
Repaired repair(uint32_t vertex_count, const std::vector<Triangle>& faces,
                const std::vector<uint8_t>& alive, const std::vector<uint32_t>& rank) {
  Repaired r{alive, 0};
  r.dropped = dropBowTieFans(vertex_count, faces, r.alive, rank);
  return r;
}

TEST(DropBowTieFans, RandomHolesEndVertexManifoldAndIndependentOfNumbering) {
  std::mt19937_64 rng(77);
  const CascadeMesh g = planarGrid(24);
  const uint32_t nv = static_cast<uint32_t>(g.positions.size());
  const uint32_t nf = static_cast<uint32_t>(g.faces.size());
  uint64_t total_dropped = 0, total_bow_ties = 0;
  for (int trial = 0; trial < 40; ++trial) {
    SCOPED_TRACE("trial " + std::to_string(trial));
    std::vector<uint8_t> alive(nf);
    const double keep = 0.55 + 0.4 * static_cast<double>(trial % 5) / 4.0;
    std::bernoulli_distribution keep_face(keep);
    for (uint8_t& a : alive) a = keep_face(rng);
    for (uint32_t v = 0; v < nv; ++v) total_bow_ties += bruteFanCount(v, g.faces, alive) > 1;
    std::vector<uint32_t> rank = identityRank(nf);
    std::shuffle(rank.begin(), rank.end(), rng);

    const Repaired r = repair(nv, g.faces, alive, rank);
    total_dropped += r.dropped;
    // Only alive faces are dropped, and the count is what changed.
    uint64_t changed = 0;
    for (uint32_t f = 0; f < nf; ++f) {
      EXPECT_LE(r.alive[f], alive[f]);
      changed += alive[f] != r.alive[f];
    }
    EXPECT_EQ(changed, r.dropped);
    // No vertex has more than one fan left, by brute force and by OpenMesh.
    for (uint32_t v = 0; v < nv; ++v) EXPECT_LE(bruteFanCount(v, g.faces, r.alive), 1u) << v;
    std::vector<Triangle> kept;
    for (uint32_t f : aliveFaces(r.alive)) kept.push_back(g.faces[f]);
    const testing::ManifoldReport om = testing::openMeshCheck(g.positions, kept);
    EXPECT_EQ(om.refused_faces, 0u);
    EXPECT_EQ(om.nonmanifold_vertices, 0u);
    // A second pass has nothing to do.
    std::vector<uint8_t> again = r.alive;
    EXPECT_EQ(dropBowTieFans(nv, g.faces, again, rank), 0u);
    EXPECT_EQ(again, r.alive);

    // Relabel the vertices: the same faces (by index) are kept.
    std::vector<uint32_t> relabel(nv);
    std::iota(relabel.begin(), relabel.end(), 0u);
    std::shuffle(relabel.begin(), relabel.end(), rng);
    std::vector<Triangle> relabelled = g.faces;
    for (Triangle& t : relabelled)
      for (uint32_t& v : t) v = relabel[v];
    EXPECT_EQ(repair(nv, relabelled, alive, rank).alive, r.alive);

    // Reorder the faces, carrying alive and rank along: the same faces are kept.
    std::vector<uint32_t> order = identityRank(nf);
    std::shuffle(order.begin(), order.end(), rng);
    std::vector<Triangle> shuffled(nf);
    std::vector<uint8_t> shuffled_alive(nf);
    std::vector<uint32_t> shuffled_rank(nf);
    for (uint32_t i = 0; i < nf; ++i) {
      shuffled[i] = g.faces[order[i]];
      shuffled_alive[i] = alive[order[i]];
      shuffled_rank[i] = rank[order[i]];
    }
    const Repaired s = repair(nv, shuffled, shuffled_alive, shuffled_rank);
    for (uint32_t i = 0; i < nf; ++i) EXPECT_EQ(s.alive[i], r.alive[order[i]]) << i;
    if (HasFailure()) return;
  }
  // The trials did exercise the repair.
  EXPECT_GT(total_bow_ties, 100u);
  EXPECT_GT(total_dropped, 100u);
}

}  // namespace
}  // namespace meshfuse
