// manifoldBorderEdges against the half-edge mesh: exact answers on tiny meshes, and on random
// ones (grids with holes, closed surfaces, then broken on purpose) every mesh it passes is
// taken whole by HalfedgeMesh in shuffled orders, with the border edge count it gives.
#include "meshfuse/mesh/star_check.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <map>
#include <random>
#include <vector>

#include "grid_meshes.h"
#include "meshfuse/mesh/halfedge_mesh.h"

namespace meshfuse {
namespace {

// Border edges of the half-edge mesh of `faces` added in `order`, or -1 if it refuses one.
int64_t halfedgeBorder(uint32_t n, const std::vector<Triangle>& faces,
                       const std::vector<uint32_t>& order) {
  HalfedgeMesh mesh(n);
  for (uint32_t f : order)
    if (!mesh.addFace(VertexId(faces[f][0]), VertexId(faces[f][1]), VertexId(faces[f][2]))
             .face.valid())
      return -1;
  return static_cast<int64_t>(mesh.borderHalfedgeCount());
}

// The same answer at every chunk size, with the faces given in blocks of any size, and with
// the vertices' degrees given (for faces that repeat no vertex).
std::optional<uint64_t> check(uint32_t n, const std::vector<Triangle>& faces) {
  const auto whole = manifoldBorderEdges(n, faces);
  bool repeats = false;
  std::vector<uint32_t> degree(n, 0);
  for (const Triangle& t : faces) {
    repeats |= t[0] == t[1] || t[1] == t[2] || t[0] == t[2];
    for (uint32_t v : t) ++degree[v];
  }
  // checkStars: no failed star exactly when the faces pass, then the same border count.
  const StarVerdicts verdicts = checkStars(n, faces);
  EXPECT_EQ(verdicts.failed_count == 0, whole.has_value());
  EXPECT_EQ(static_cast<uint64_t>(std::count(verdicts.failed.begin(), verdicts.failed.end(), 1)),
            verdicts.failed_count);
  if (whole) {
    EXPECT_EQ(verdicts.border_halfedges, *whole);
  }
  for (size_t chunk : {1, 2, 7, 100}) {
    EXPECT_EQ(manifoldBorderEdges(n, faces, chunk), whole) << "chunk " << chunk;
    const StarVerdicts by_range = checkStars(n, faces, chunk);
    EXPECT_EQ(by_range.failed, verdicts.failed) << "chunk " << chunk;
    EXPECT_EQ(by_range.border_halfedges, verdicts.border_halfedges) << "chunk " << chunk;
    for (size_t block : {1, 3}) {
      const FaceBlocks blocks = [&](const std::function<void(const Triangle*, size_t)>& visit) {
        for (size_t f = 0; f < faces.size(); f += block)
          visit(faces.data() + f, std::min(block, faces.size() - f));
      };
      EXPECT_EQ(manifoldBorderEdges(n, blocks, chunk), whole) << chunk << " " << block;
      if (!repeats) {
        EXPECT_EQ(manifoldBorderEdges(n, blocks, chunk, degree.data()), whole)
            << chunk << " " << block << " with degrees";
        const StarVerdicts by_block = checkStars(n, blocks, chunk, degree.data());
        EXPECT_EQ(by_block.failed, verdicts.failed) << chunk << " " << block << " with degrees";
        EXPECT_EQ(by_block.border_halfedges, verdicts.border_halfedges) << chunk << " " << block;
      }
    }
  }
  return whole;
}

TEST(StarCheck, TinyMeshes) {
  EXPECT_EQ(check(3, {{0, 1, 2}}), 3u);
  EXPECT_EQ(check(4, {{0, 1, 2}, {0, 2, 3}}), 4u);              // a quad
  EXPECT_EQ(check(4, {{0, 1, 2}, {0, 3, 2}}), std::nullopt);    // wound against its neighbour
  EXPECT_EQ(check(3, {{0, 1, 2}, {1, 2, 0}}), std::nullopt);    // the same face twice
  EXPECT_EQ(check(3, {{0, 1, 2}, {0, 2, 1}}), std::nullopt);    // a face and its flipped twin
  EXPECT_EQ(check(5, {{0, 1, 2}, {0, 3, 4}}), std::nullopt);    // two fans at vertex 0
  EXPECT_EQ(check(5, {{0, 1, 2}, {1, 0, 3}, {0, 1, 4}}), std::nullopt);  // an edge of three
  EXPECT_EQ(check(3, {{0, 1, 1}}), std::nullopt);               // a repeated vertex
  EXPECT_EQ(check(5, {}), 0u);
  // A tetrahedron (closed, outward), and two sharing only vertex 0 (two closed fans there).
  const std::vector<Triangle> tet = {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}};
  EXPECT_EQ(check(4, tet), 0u);
  std::vector<Triangle> two = tet;
  for (const Triangle& t : tet) {
    Triangle u = t;
    for (uint32_t& v : u) v = v == 0 ? 0 : v + 3;
    two.push_back(u);
  }
  EXPECT_EQ(check(7, two), std::nullopt);
  // A closed fan of a vertex with an open one elsewhere: an open box (a cube without its top).
  const std::vector<Triangle> box = {{0, 2, 1}, {0, 3, 2}, {0, 1, 5}, {0, 5, 4}, {1, 2, 6},
                                     {1, 6, 5}, {2, 3, 7}, {2, 7, 6}, {3, 0, 4}, {3, 4, 7}};
  EXPECT_EQ(check(8, box), 4u);
}

// An n x n grid of vertices with random quads left out, and maybe broken: a face flipped, a
// face repeated (maybe flipped), a third face on an edge, two corners of a quad's faces swapped.
struct RandomMesh {
  uint32_t vertices;
  std::vector<Triangle> faces;
};

RandomMesh randomGrid(std::mt19937_64& rng, uint32_t n, double hole_rate, int breakage) {
  RandomMesh m{n * n + 2, {}};
  const std::vector<Triangle> all = testing::alternatingGridFaces(n);
  std::bernoulli_distribution hole(hole_rate);
  for (size_t q = 0; q + 1 < all.size(); q += 2)
    if (!hole(rng)) {
      m.faces.push_back(all[q]);
      m.faces.push_back(all[q + 1]);
    }
  if (m.faces.empty()) return m;
  auto pick = [&] { return static_cast<size_t>(rng() % m.faces.size()); };
  switch (breakage) {
    case 1: {  // a face flipped
      Triangle& t = m.faces[pick()];
      std::swap(t[1], t[2]);
      break;
    }
    case 2:  // a face repeated, rotated
      m.faces.push_back({m.faces[pick()][1], m.faces[pick()][2], m.faces[pick()][0]});
      break;
    case 3: {  // a face repeated, flipped
      const Triangle t = m.faces[pick()];
      m.faces.push_back({t[0], t[2], t[1]});
      break;
    }
    case 4: {  // a face on an edge, to a vertex off the grid (a third face, or a fin on a border)
      const Triangle t = m.faces[pick()];
      m.faces.push_back({t[1], t[0], n * n});
      break;
    }
    case 5: {  // a face to two vertices off the grid: a second fan at a grid vertex
      const Triangle t = m.faces[pick()];
      m.faces.push_back({t[0], n * n, n * n + 1});
      break;
    }
    default:
      break;
  }
  std::shuffle(m.faces.begin(), m.faces.end(), rng);
  return m;
}

TEST(StarCheck, WhatItPassesTheHalfedgeMeshTakesWholeInAnyOrder) {
  std::mt19937_64 rng(31);
  int passed = 0, failed = 0, passed_with_border = 0;
  for (int round = 0; round < 900; ++round) {
    const uint32_t n = 3 + static_cast<uint32_t>(rng() % 8);
    const double holes = (round % 4) * 0.05;
    const int breakage = round % 6;
    RandomMesh m = randomGrid(rng, n, holes, breakage);
    SCOPED_TRACE("round " + std::to_string(round));
    const auto border = check(m.vertices, m.faces);
    std::vector<uint32_t> order(m.faces.size());
    for (uint32_t f = 0; f < order.size(); ++f) order[f] = f;
    const int64_t in_file_order = halfedgeBorder(m.vertices, m.faces, order);
    if (!border) {
      ++failed;
      continue;
    }
    ++passed;
    passed_with_border += *border > 0;
    ASSERT_EQ(in_file_order, static_cast<int64_t>(*border));
    for (int k = 0; k < 5; ++k) {
      std::shuffle(order.begin(), order.end(), rng);
      ASSERT_EQ(halfedgeBorder(m.vertices, m.faces, order), static_cast<int64_t>(*border));
    }
  }
  EXPECT_GT(passed, 120);
  EXPECT_GT(failed, 300);
  EXPECT_GT(passed_with_border, 120);
}

// The unbroken grids always pass (whatever the holes leave: a grid's quads with shared corners
// only are two fans, and those fail); and a face flipped, repeated or added on an edge always
// fails.
TEST(StarCheck, BrokenGridsFailAndWholeOnesPass) {
  std::mt19937_64 rng(32);
  for (int round = 0; round < 200; ++round) {
    const uint32_t n = 3 + static_cast<uint32_t>(rng() % 6);
    const RandomMesh whole = randomGrid(rng, n, 0.0, 0);
    EXPECT_EQ(check(whole.vertices, whole.faces), uint64_t{4 * (n - 1)});
    for (int breakage : {1, 2, 3}) {
      const RandomMesh broken = randomGrid(rng, n, 0.0, breakage);
      EXPECT_EQ(check(broken.vertices, broken.faces), std::nullopt) << "breakage " << breakage;
    }
  }
}

// Closed surfaces: a subdivided octahedron, in shuffled face orders, has no border and passes;
// with one face removed, three border edges.
TEST(StarCheck, ClosedSurfaces) {
  std::vector<Triangle> faces = {{0, 2, 4}, {2, 1, 4}, {1, 3, 4}, {3, 0, 4},
                                 {2, 0, 5}, {1, 2, 5}, {3, 1, 5}, {0, 3, 5}};
  uint32_t vertices = 6;
  // Two rounds of 1-to-4 subdivision (midpoint vertices shared by both faces of an edge).
  for (int round = 0; round < 2; ++round) {
    std::map<std::pair<uint32_t, uint32_t>, uint32_t> mid;
    auto midpoint = [&](uint32_t a, uint32_t b) {
      const auto key = std::minmax(a, b);
      auto [it, added] = mid.try_emplace({key.first, key.second}, vertices);
      if (added) ++vertices;
      return it->second;
    };
    std::vector<Triangle> next;
    for (const Triangle& t : faces) {
      const uint32_t ab = midpoint(t[0], t[1]), bc = midpoint(t[1], t[2]),
                     ca = midpoint(t[2], t[0]);
      next.push_back({t[0], ab, ca});
      next.push_back({ab, t[1], bc});
      next.push_back({ca, bc, t[2]});
      next.push_back({ab, bc, ca});
    }
    faces.swap(next);
  }
  ASSERT_EQ(faces.size(), 128u);
  std::mt19937_64 rng(33);
  for (int k = 0; k < 20; ++k) {
    std::shuffle(faces.begin(), faces.end(), rng);
    EXPECT_EQ(check(vertices, faces), 0u);
    std::vector<uint32_t> order(faces.size());
    for (uint32_t f = 0; f < order.size(); ++f) order[f] = f;
    EXPECT_EQ(halfedgeBorder(vertices, faces, order), 0);
    std::vector<Triangle> open(faces.begin() + 1, faces.end());
    EXPECT_EQ(check(vertices, open), 3u);
  }
}

}  // namespace
}  // namespace meshfuse
