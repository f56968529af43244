// ringAveraged against a brute-force oracle: the ring of a face found by comparing vertex ids
// with every other face, the passes done literally. Meshes with borders, holes, a vertex where
// two fans meet, and closed surfaces.
#include <gtest/gtest.h>

#include <random>

#include "meshfuse/fusion/reduce_overlap.h"
#include "meshfuse/mesh/halfedge_mesh.h"

namespace meshfuse {
namespace {

std::vector<int64_t> oracle(const std::vector<Triangle>& faces, std::vector<int64_t> q, int rings) {
  const size_t n = faces.size();
  auto share = [&](size_t f, size_t g) {
    for (uint32_t a : faces[f])
      for (uint32_t b : faces[g])
        if (a == b) return true;
    return false;
  };
  for (int pass = 0; pass < rings; ++pass) {
    std::vector<int64_t> next(n);
    for (size_t f = 0; f < n; ++f) {
      int64_t sum = 0, count = 0;
      for (size_t g = 0; g < n; ++g)
        if (share(f, g)) {
          sum += q[g];
          ++count;
        }
      next[f] = (sum + count / 2) / count;
    }
    q = next;
  }
  return q;
}

// Builds the mesh; every face must be accepted.
HalfedgeMesh meshOf(uint32_t vertices, const std::vector<Triangle>& faces) {
  HalfedgeMesh mesh(vertices);
  for (const Triangle& t : faces) {
    const auto added = mesh.addFace(VertexId(t[0]), VertexId(t[1]), VertexId(t[2]));
    EXPECT_TRUE(added.face.valid()) << t[0] << " " << t[1] << " " << t[2];
  }
  return mesh;
}

// An n x n vertex grid, two triangles per cell, with each cell missing with probability `hole`
// (faces whose removal the mesh would refuse as a complex vertex are skipped).
std::vector<Triangle> gridFaces(uint32_t n, double hole, std::mt19937& rng) {
  std::bernoulli_distribution drop(hole);
  std::vector<Triangle> faces;
  HalfedgeMesh probe(n * n);
  for (uint32_t r = 0; r + 1 < n; ++r)
    for (uint32_t c = 0; c + 1 < n; ++c) {
      const uint32_t a = r * n + c, b = a + 1, d = a + n, e = d + 1;
      for (Triangle t : {Triangle{a, b, e}, Triangle{a, e, d}}) {
        if (drop(rng)) continue;
        if (probe.addFace(VertexId(t[0]), VertexId(t[1]), VertexId(t[2])).face.valid())
          faces.push_back(t);
      }
    }
  return faces;
}

void expectSameAsOracle(uint32_t vertices, const std::vector<Triangle>& faces, uint64_t seed) {
  const HalfedgeMesh mesh = meshOf(vertices, faces);
  std::mt19937_64 rng(seed);
  std::uniform_int_distribution<int64_t> value(0, int64_t{1} << 41);
  std::vector<int64_t> q(faces.size());
  for (auto& v : q) v = value(rng);
  for (int rings : {0, 1, 2, 3})
    EXPECT_EQ(ringAveraged(mesh, faces, q, rings), oracle(faces, q, rings)) << "rings " << rings;
}

TEST(QualityRings, GridsWithBordersAndHolesMatchTheOracle) {
  std::mt19937 rng(7);
  for (double hole : {0.0, 0.1, 0.35}) {
    const auto faces = gridFaces(9, hole, rng);
    ASSERT_GT(faces.size(), 20u);
    expectSameAsOracle(81, faces, static_cast<uint64_t>(hole * 100) + 1);
  }
}

TEST(QualityRings, TwoFansMeetingAtAVertexMatchTheOracle) {
  // Two triangles fans around vertex 0 that touch only there (a bow-tie), plus a lone face.
  const std::vector<Triangle> faces = {{0, 1, 2}, {0, 2, 3}, {0, 4, 5}, {0, 5, 6}, {7, 8, 9}};
  expectSameAsOracle(10, faces, 3);
}

TEST(QualityRings, ClosedSurfacesMatchTheOracle) {
  // ringAveraged counts on a face sharing two vertices with f only across one edge. The one
  // other way, f's flipped twin (a closed surface of two triangles), the mesh refuses.
  HalfedgeMesh pillow(3);
  ASSERT_TRUE(pillow.addFace(VertexId(0), VertexId(1), VertexId(2)).face.valid());
  ASSERT_FALSE(pillow.addFace(VertexId(0), VertexId(2), VertexId(1)).face.valid());
  // A tetrahedron: every ring is all four faces.
  const std::vector<Triangle> tet = {{0, 2, 1}, {0, 1, 3}, {1, 2, 3}, {0, 3, 2}};
  const HalfedgeMesh tmesh = meshOf(4, tet);
  EXPECT_EQ(ringAveraged(tmesh, tet, {0, 4, 8, 13}, 1), (std::vector<int64_t>(4, 6)));  // 6.25
  expectSameAsOracle(4, tet, 6);
}

}  // namespace
}  // namespace meshfuse
