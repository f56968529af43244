// HalfedgeMesh: tiny hand-drawn cases with exact expected connectivity, random insertion orders
// of known meshes against a brute-force border computed from the face list, and a fuzzer whose
// accept/refuse decisions are checked against a brute-force manifold rule and OpenMesh.
#include "meshfuse/mesh/halfedge_mesh.h"

#include <gtest/gtest.h>

#include "core/mesh/grid_meshes.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <numbers>
#include <random>
#include <set>
#include <utility>
#include <vector>

#include "support/mesh_oracles.h"

namespace meshfuse {
namespace {

VertexId V(uint32_t i) { return VertexId(i); }

#define ASSERT_VALID(mesh)                    \
  do {                                        \
    const Status st_ = (mesh).validate();     \
    ASSERT_TRUE(st_.isOk()) << st_.message(); \
  } while (0)

// Everything observable through the public API, to prove that checkFace and refused faces
// change nothing.
struct Snapshot {
  std::vector<uint32_t> head, next, prev, face, outgoing, face_he;
  bool operator==(const Snapshot&) const = default;
};
Snapshot snapshot(const HalfedgeMesh& m) {
  Snapshot s;
  for (uint32_t h = 0; h < m.halfedgeCount(); ++h) {
    s.head.push_back(m.head(HalfedgeId(h)).index);
    s.next.push_back(m.next(HalfedgeId(h)).index);
    s.prev.push_back(m.prev(HalfedgeId(h)).index);
    s.face.push_back(m.face(HalfedgeId(h)).index);
  }
  for (uint32_t v = 0; v < m.vertexCount(); ++v) s.outgoing.push_back(m.outgoing(V(v)).index);
  for (uint32_t f = 0; f < m.faceCount(); ++f) s.face_he.push_back(m.faceHalfedge(FaceId(f)).index);
  return s;
}

// Rotates a triangle so that its smallest vertex comes first (keeps the winding).
Triangle canonicalRotation(Triangle t) {
  while (t[0] != std::min({t[0], t[1], t[2]})) t = {t[1], t[2], t[0]};
  return t;
}

// addFace after checkFace, asserting that checkFace changed nothing and agreed, that a refusal
// changed nothing, that an accepted face has the given vertices in the given winding, and that
// the mesh validates.
AddFaceError addChecked(HalfedgeMesh& m, uint32_t a, uint32_t b, uint32_t c) {
  const Snapshot before = snapshot(m);
  const AddFaceError checked = m.checkFace(V(a), V(b), V(c));
  EXPECT_TRUE(snapshot(m) == before) << "checkFace changed the mesh";
  const HalfedgeMesh::AddResult r = m.addFace(V(a), V(b), V(c));
  EXPECT_EQ(r.error, checked) << "checkFace and addFace disagree on " << a << " " << b << " " << c;
  if (r.error != AddFaceError::kNone) {
    EXPECT_FALSE(r.face.valid());
    EXPECT_TRUE(snapshot(m) == before) << "refused face changed the mesh";
  } else {
    EXPECT_TRUE(r.face.valid());
    EXPECT_EQ(r.face.index + 1, m.faceCount());
    const auto fv = m.faceVertices(r.face);
    EXPECT_EQ(canonicalRotation({fv[0].index, fv[1].index, fv[2].index}),
              canonicalRotation({a, b, c}));
  }
  const Status st = m.validate();
  EXPECT_TRUE(st.isOk()) << st.message();
  return r.error;
}

using DirectedEdge = std::pair<uint32_t, uint32_t>;

// The border as the face list defines it: the halfedge v -> u of every face edge u -> v that
// no face uses the other way.
std::set<DirectedEdge> bruteBorderHalfedges(const std::vector<Triangle>& faces) {
  std::set<DirectedEdge> used;
  for (const Triangle& t : faces)
    for (int i = 0; i < 3; ++i) used.insert({t[i], t[(i + 1) % 3]});
  std::set<DirectedEdge> border;
  for (const auto& [u, v] : used)
    if (!used.count({v, u})) border.insert({v, u});
  return border;
}

std::vector<int> bruteGapCounts(uint32_t vertex_count, const std::set<DirectedEdge>& border) {
  std::vector<int> gaps(vertex_count, 0);
  for (const auto& e : border) ++gaps[e.first];
  return gaps;
}

using Loop = std::vector<uint32_t>;
Loop canonicalLoop(Loop l) {
  std::rotate(l.begin(), std::min_element(l.begin(), l.end()), l.end());
  return l;
}

// Border loops as vertex cycles; only defined when every vertex has at most one gap.
std::vector<Loop> bruteBorderLoops(const std::set<DirectedEdge>& border) {
  std::map<uint32_t, uint32_t> next_of;
  for (const auto& [u, v] : border) next_of[u] = v;
  std::set<uint32_t> seen;
  std::vector<Loop> loops;
  for (const auto& [start, unused] : next_of) {
    if (seen.count(start)) continue;
    Loop l;
    for (uint32_t v = start; !seen.count(v); v = next_of.at(v)) {
      seen.insert(v);
      l.push_back(v);
    }
    loops.push_back(canonicalLoop(l));
  }
  std::sort(loops.begin(), loops.end());
  return loops;
}

std::set<DirectedEdge> meshBorderHalfedges(const HalfedgeMesh& m) {
  std::set<DirectedEdge> border;
  for (uint32_t h = 0; h < m.halfedgeCount(); ++h)
    if (!m.isDeleted(HalfedgeId(h)) && m.isBorder(HalfedgeId(h)))
      border.insert({m.tail(HalfedgeId(h)).index, m.head(HalfedgeId(h)).index});
  return border;
}

std::vector<Loop> meshBorderLoops(const HalfedgeMesh& m) {
  std::vector<uint8_t> seen(m.halfedgeCount(), 0);
  std::vector<Loop> loops;
  for (uint32_t s = 0; s < m.halfedgeCount(); ++s) {
    if (m.isDeleted(HalfedgeId(s)) || !m.isBorder(HalfedgeId(s)) || seen[s]) continue;
    Loop l;
    for (HalfedgeId h(s); !seen[h.index]; h = m.next(h)) {
      seen[h.index] = 1;
      EXPECT_TRUE(m.isBorder(h)) << "border loop leaves the border";
      l.push_back(m.tail(h).index);
    }
    loops.push_back(canonicalLoop(l));
  }
  std::sort(loops.begin(), loops.end());
  return loops;
}

// The mesh's border against the brute force from `faces`: border halfedges, gap counts,
// isBorderVertex and, when every vertex has at most one gap, the border loops.
void expectBorderMatches(const HalfedgeMesh& m, const std::vector<Triangle>& faces) {
  uint32_t live_faces = 0;
  for (uint32_t f = 0; f < m.faceCount(); ++f) live_faces += !m.isDeleted(FaceId(f));
  ASSERT_EQ(live_faces, faces.size());
  const std::set<DirectedEdge> border = bruteBorderHalfedges(faces);
  const std::set<DirectedEdge> mesh_border = meshBorderHalfedges(m);
  EXPECT_EQ(mesh_border, border);
  uint32_t mesh_border_count = 0;
  for (uint32_t h = 0; h < m.halfedgeCount(); ++h)
    mesh_border_count += !m.isDeleted(HalfedgeId(h)) && m.isBorder(HalfedgeId(h));
  EXPECT_EQ(mesh_border_count, border.size());
  const std::vector<int> gaps = bruteGapCounts(m.vertexCount(), border);
  std::vector<uint8_t> used(m.vertexCount(), 0);
  for (const Triangle& t : faces)
    for (uint32_t v : t) used[v] = 1;
  bool manifold_border = true;
  for (uint32_t v = 0; v < m.vertexCount(); ++v) {
    EXPECT_EQ(m.borderGapCount(V(v)), gaps[v]) << "vertex " << v;
    EXPECT_EQ(m.isIsolated(V(v)), !used[v]) << "vertex " << v;
    EXPECT_EQ(m.isBorderVertex(V(v)), !used[v] || gaps[v] > 0) << "vertex " << v;
    manifold_border &= gaps[v] <= 1;
  }
  if (manifold_border) {
    EXPECT_EQ(meshBorderLoops(m), bruteBorderLoops(border));
  }
}

// --- Tiny exact cases -------------------------------------------------------------------------

TEST(HalfedgeMesh, OneTriangle) {
  HalfedgeMesh m(3);
  ASSERT_VALID(m);
  ASSERT_EQ(addChecked(m, 0, 1, 2), AddFaceError::kNone);
  EXPECT_EQ(m.faceCount(), 1u);
  EXPECT_EQ(m.halfedgeCount(), 6u);
  const HalfedgeId b10 = m.findHalfedge(V(1), V(0)), b02 = m.findHalfedge(V(0), V(2)),
                   b21 = m.findHalfedge(V(2), V(1));
  ASSERT_TRUE(b10.valid() && b02.valid() && b21.valid());
  for (HalfedgeId h : {b10, b02, b21}) EXPECT_TRUE(m.isBorder(h));
  // The border loop runs against the face: 1 -> 0 -> 2 -> 1.
  EXPECT_EQ(m.next(b10), b02);
  EXPECT_EQ(m.next(b02), b21);
  EXPECT_EQ(m.next(b21), b10);
  EXPECT_EQ(m.prev(b10), b21);
  EXPECT_EQ(m.prev(b02), b10);
  EXPECT_EQ(m.prev(b21), b02);
  const HalfedgeId f01 = m.findHalfedge(V(0), V(1)), f12 = m.findHalfedge(V(1), V(2)),
                   f20 = m.findHalfedge(V(2), V(0));
  for (HalfedgeId h : {f01, f12, f20}) EXPECT_EQ(m.face(h), FaceId(0));
  EXPECT_EQ(m.next(f01), f12);
  EXPECT_EQ(m.next(f12), f20);
  EXPECT_EQ(m.next(f20), f01);
  EXPECT_EQ(HalfedgeMesh::twin(f01), b10);
  EXPECT_EQ(HalfedgeMesh::twin(f12), b21);
  EXPECT_EQ(HalfedgeMesh::twin(f20), b02);
  EXPECT_EQ(m.outgoing(V(0)), b02);
  EXPECT_EQ(m.outgoing(V(1)), b10);
  EXPECT_EQ(m.outgoing(V(2)), b21);
  for (uint32_t v = 0; v < 3; ++v) {
    EXPECT_EQ(m.borderGapCount(V(v)), 1);
    EXPECT_TRUE(m.isBorderVertex(V(v)));
    EXPECT_FALSE(m.isIsolated(V(v)));
  }
  EXPECT_FALSE(m.findHalfedge(V(0), V(0)).valid());
  expectBorderMatches(m, {{0, 1, 2}});
}

TEST(HalfedgeMesh, IsolatedVerticesAndDegenerateFace) {
  HalfedgeMesh m(4);
  for (uint32_t v = 0; v < 4; ++v) {
    EXPECT_TRUE(m.isIsolated(V(v)));
    EXPECT_TRUE(m.isBorderVertex(V(v)));
    EXPECT_EQ(m.borderGapCount(V(v)), 0);
  }
  EXPECT_EQ(addChecked(m, 0, 0, 1), AddFaceError::kDegenerate);
  EXPECT_EQ(addChecked(m, 0, 1, 1), AddFaceError::kDegenerate);
  EXPECT_EQ(addChecked(m, 2, 1, 2), AddFaceError::kDegenerate);
  EXPECT_EQ(m.faceCount(), 0u);
  EXPECT_EQ(m.halfedgeCount(), 0u);
}

TEST(HalfedgeMesh, TwoTrianglesSharingAnEdge) {
  // 3---2
  // |  /|
  // | / |
  // |/  |
  // 0---1
  HalfedgeMesh m(4);
  ASSERT_EQ(addChecked(m, 0, 1, 2), AddFaceError::kNone);
  ASSERT_EQ(addChecked(m, 0, 2, 3), AddFaceError::kNone);
  EXPECT_EQ(m.halfedgeCount(), 10u);  // five edges
  const HalfedgeId e02 = m.findHalfedge(V(0), V(2));
  ASSERT_TRUE(e02.valid());
  EXPECT_EQ(m.face(e02), FaceId(1));
  EXPECT_EQ(m.face(HalfedgeMesh::twin(e02)), FaceId(0));
  // One border loop 0 -> 3 -> 2 -> 1 -> 0.
  const HalfedgeId b03 = m.findHalfedge(V(0), V(3)), b32 = m.findHalfedge(V(3), V(2)),
                   b21 = m.findHalfedge(V(2), V(1)), b10 = m.findHalfedge(V(1), V(0));
  for (HalfedgeId h : {b03, b32, b21, b10}) ASSERT_TRUE(h.valid() && m.isBorder(h));
  EXPECT_EQ(m.next(b03), b32);
  EXPECT_EQ(m.next(b32), b21);
  EXPECT_EQ(m.next(b21), b10);
  EXPECT_EQ(m.next(b10), b03);
  EXPECT_EQ(m.outgoing(V(0)), b03);
  EXPECT_EQ(m.outgoing(V(2)), b21);
  for (uint32_t v = 0; v < 4; ++v) EXPECT_EQ(m.borderGapCount(V(v)), 1);
  expectBorderMatches(m, {{0, 1, 2}, {0, 2, 3}});
}

TEST(HalfedgeMesh, SecondTriangleGivenAsRotation) {
  HalfedgeMesh m(4);
  ASSERT_EQ(addChecked(m, 1, 2, 0), AddFaceError::kNone);
  ASSERT_EQ(addChecked(m, 3, 0, 2), AddFaceError::kNone);
  expectBorderMatches(m, {{1, 2, 0}, {3, 0, 2}});
}

// The hexagon fan around vertex 0 with ring 1..6 (counter-clockwise).
std::vector<Triangle> hexagonFan() {
  std::vector<Triangle> f;
  for (uint32_t i = 1; i <= 6; ++i) f.push_back({0, i, i % 6 + 1});
  return f;
}

void expectClosingFanMakesInterior(const std::vector<int>& order) {
  const std::vector<Triangle> fan = hexagonFan();
  HalfedgeMesh m(9);
  std::vector<Triangle> added;
  for (size_t k = 0; k < order.size(); ++k) {
    const Triangle& t = fan[order[k]];
    ASSERT_EQ(addChecked(m, t[0], t[1], t[2]), AddFaceError::kNone) << "face " << order[k];
    added.push_back(t);
    expectBorderMatches(m, added);
    if (k + 1 < order.size()) {
      EXPECT_TRUE(m.isBorderVertex(V(0)));
    }
  }
  EXPECT_FALSE(m.isBorderVertex(V(0)));
  EXPECT_EQ(m.borderGapCount(V(0)), 0);
  EXPECT_FALSE(m.isBorder(m.outgoing(V(0))));
  for (uint32_t v = 1; v <= 6; ++v) EXPECT_EQ(m.borderGapCount(V(v)), 1);
  // Vertex 0 is surrounded: nothing more may touch it, whatever the other vertices.
  EXPECT_EQ(addChecked(m, 0, 7, 8), AddFaceError::kComplexVertex);
  EXPECT_EQ(addChecked(m, 7, 0, 8), AddFaceError::kComplexVertex);
  EXPECT_EQ(addChecked(m, 7, 8, 0), AddFaceError::kComplexVertex);
  EXPECT_EQ(addChecked(m, 0, 2, 7), AddFaceError::kComplexVertex);
  EXPECT_EQ(m.faceCount(), 6u);
  // The ring is still open to the outside.
  EXPECT_EQ(addChecked(m, 2, 1, 7), AddFaceError::kNone);
  added.push_back({2, 1, 7});
  expectBorderMatches(m, added);
}

TEST(HalfedgeMesh, ClosingAFanInOrderMakesTheVertexInterior) {
  expectClosingFanMakesInterior({0, 1, 2, 3, 4, 5});
}

TEST(HalfedgeMesh, ClosingAFanFromSeparatePiecesMakesTheVertexInterior) {
  // Three separate fans at vertex 0 first (a bow-tie of three), then the joining faces.
  expectClosingFanMakesInterior({0, 2, 4, 1, 3, 5});
  expectClosingFanMakesInterior({0, 3, 1, 4, 5, 2});
  expectClosingFanMakesInterior({5, 1, 3, 0, 4, 2});
}

TEST(HalfedgeMesh, RepeatedDirectedEdgeIsAComplexEdge) {
  HalfedgeMesh m(6);
  ASSERT_EQ(addChecked(m, 0, 1, 2), AddFaceError::kNone);
  // Flipped orientation: the neighbour across 0-1 wound like the first face.
  EXPECT_EQ(addChecked(m, 0, 1, 3), AddFaceError::kComplexEdge);
  EXPECT_EQ(addChecked(m, 3, 0, 1), AddFaceError::kComplexEdge);
  EXPECT_EQ(addChecked(m, 2, 3, 1), AddFaceError::kComplexEdge);  // 1 -> 2 again
  // The same face again, any rotation.
  EXPECT_EQ(addChecked(m, 0, 1, 2), AddFaceError::kComplexEdge);
  EXPECT_EQ(addChecked(m, 1, 2, 0), AddFaceError::kComplexEdge);
  // A consistent neighbour is fine; afterwards edge 0-1 has both sides taken.
  ASSERT_EQ(addChecked(m, 1, 0, 3), AddFaceError::kNone);
  // A third face on edge 0-1 (non-manifold edge), in either direction.
  EXPECT_EQ(addChecked(m, 0, 1, 4), AddFaceError::kComplexEdge);
  EXPECT_EQ(addChecked(m, 1, 0, 4), AddFaceError::kComplexEdge);
  EXPECT_EQ(addChecked(m, 4, 1, 0), AddFaceError::kComplexEdge);
  EXPECT_EQ(m.faceCount(), 2u);
  expectBorderMatches(m, {{0, 1, 2}, {1, 0, 3}});
}

TEST(HalfedgeMesh, OppositeWoundDuplicateIsRefused) {
  HalfedgeMesh m(3);
  ASSERT_EQ(addChecked(m, 0, 1, 2), AddFaceError::kNone);
  EXPECT_EQ(addChecked(m, 0, 2, 1), AddFaceError::kDuplicate);
  EXPECT_EQ(addChecked(m, 2, 1, 0), AddFaceError::kDuplicate);
  EXPECT_EQ(addChecked(m, 1, 0, 2), AddFaceError::kDuplicate);
  EXPECT_EQ(m.faceCount(), 1u);
  expectBorderMatches(m, {{0, 1, 2}});
}

TEST(HalfedgeMesh, TriangularHoleCanBeFilled) {
  // Three triangles around the hole 0-1-2; its filling face has all three edges already.
  // 0 = (0,0), 1 = (2,0), 2 = (1,2), outer 3 = (1,-1), 4 = (2.5,1.5), 5 = (-0.5,1.5).
  HalfedgeMesh m(6);
  std::vector<Triangle> faces = {{1, 0, 3}, {2, 1, 4}, {0, 2, 5}};
  for (const Triangle& t : faces) ASSERT_EQ(addChecked(m, t[0], t[1], t[2]), AddFaceError::kNone);
  ASSERT_EQ(addChecked(m, 0, 1, 2), AddFaceError::kNone);
  faces.push_back({0, 1, 2});
  expectBorderMatches(m, faces);
  for (uint32_t v = 0; v < 3; ++v) EXPECT_EQ(m.borderGapCount(V(v)), 1);
}

TEST(HalfedgeMesh, BowTieThenJoiningAdjacentGaps) {
  // Two fans at vertex 0: (0,1,2) and (0,3,4).
  HalfedgeMesh m(5);
  std::vector<Triangle> faces = {{0, 1, 2}, {0, 3, 4}};
  for (const Triangle& t : faces) ASSERT_EQ(addChecked(m, t[0], t[1], t[2]), AddFaceError::kNone);
  EXPECT_EQ(m.borderGapCount(V(0)), 2);
  EXPECT_TRUE(m.isBorderVertex(V(0)));
  expectBorderMatches(m, faces);
  // (0,2,3) joins the fans through the border halfedges 0->2 and 3->0, adjacent at 0.
  ASSERT_EQ(addChecked(m, 0, 2, 3), AddFaceError::kNone);
  faces.push_back({0, 2, 3});
  EXPECT_EQ(m.borderGapCount(V(0)), 1);
  expectBorderMatches(m, faces);
}

TEST(HalfedgeMesh, BowTieOfThreeFansJoinedAcrossNonAdjacentGaps) {
  // Fans A = (0,1,2), B = (0,3,4), C = (0,5,6) at vertex 0, added in this order: the border
  // at 0 then runs 1->0->4 (A into B), 3->0->6 (B into C), 5->0->2 (C into A).
  HalfedgeMesh m(7);
  std::vector<Triangle> faces = {{0, 1, 2}, {0, 3, 4}, {0, 5, 6}};
  for (const Triangle& t : faces) ASSERT_EQ(addChecked(m, t[0], t[1], t[2]), AddFaceError::kNone);
  EXPECT_EQ(m.borderGapCount(V(0)), 3);
  expectBorderMatches(m, faces);
  const HalfedgeId in_a = m.findHalfedge(V(1), V(0)), out_c = m.findHalfedge(V(0), V(6));
  ASSERT_TRUE(in_a.valid() && out_c.valid());
  ASSERT_NE(m.next(in_a), out_c) << "the case needs non-adjacent gaps";
  // (1,0,6) joins A and C through halfedges 1->0 and 0->6: B must move to another gap.
  ASSERT_EQ(addChecked(m, 1, 0, 6), AddFaceError::kNone);
  faces.push_back({1, 0, 6});
  EXPECT_EQ(m.borderGapCount(V(0)), 2);
  expectBorderMatches(m, faces);
  // Join the remaining two fans, then close the single fan left: 0 becomes interior.
  ASSERT_EQ(addChecked(m, 0, 2, 3), AddFaceError::kNone);
  faces.push_back({0, 2, 3});
  EXPECT_EQ(m.borderGapCount(V(0)), 1);
  expectBorderMatches(m, faces);
  ASSERT_EQ(addChecked(m, 0, 4, 5), AddFaceError::kNone);
  faces.push_back({0, 4, 5});
  EXPECT_EQ(m.borderGapCount(V(0)), 0);
  EXPECT_FALSE(m.isBorderVertex(V(0)));
  expectBorderMatches(m, faces);
}

TEST(HalfedgeMesh, ClosingOneFanWhileOthersMeetThereIsRefused) {
  // A fan that would close around vertex 0 while other fans still meet there would leave 0
  // with a closed fan plus open ones: not representable, refused whatever the number of fans.
  for (uint32_t extra_fans = 1; extra_fans <= 3; ++extra_fans) {
    SCOPED_TRACE(extra_fans);
    HalfedgeMesh m(4 + 2 * extra_fans);
    std::vector<Triangle> faces = {{0, 1, 2}, {0, 2, 3}};
    for (uint32_t k = 0; k < extra_fans; ++k) faces.push_back({0, 4 + 2 * k, 5 + 2 * k});
    for (const Triangle& t : faces) ASSERT_EQ(addChecked(m, t[0], t[1], t[2]), AddFaceError::kNone);
    EXPECT_EQ(m.borderGapCount(V(0)), static_cast<int>(1 + extra_fans));
    // (0,3,1) closes fan {(0,1,2), (0,2,3)} around 0.
    EXPECT_EQ(addChecked(m, 0, 3, 1), AddFaceError::kRelinkFailed);
    expectBorderMatches(m, faces);
  }
}

// --- Random insertion orders of known meshes --------------------------------------------------

struct TestMesh {
  uint32_t vertex_count = 0;
  std::vector<Triangle> faces;
};

TestMesh icosahedron() {
  // Vertices: 0 top, 1..5 upper ring, 6..10 lower ring, 11 bottom; outward winding.
  TestMesh m{12, {}};
  for (uint32_t i = 0; i < 5; ++i) {
    const uint32_t u0 = 1 + i, u1 = 1 + (i + 1) % 5, l0 = 6 + i, l1 = 6 + (i + 1) % 5;
    m.faces.push_back({0, u0, u1});
    m.faces.push_back({u0, l0, u1});
    m.faces.push_back({u1, l0, l1});
    m.faces.push_back({11, l1, l0});
  }
  return m;
}

// Octahedron with every face split into four (closed, 18 vertices, 32 faces).
TestMesh subdividedOctahedron() {
  const std::vector<Triangle> octa = {{0, 2, 4}, {2, 1, 4}, {1, 3, 4}, {3, 0, 4},
                                      {2, 0, 5}, {1, 2, 5}, {3, 1, 5}, {0, 3, 5}};
  TestMesh m{6, {}};
  std::map<std::pair<uint32_t, uint32_t>, uint32_t> mid;
  auto midpoint = [&](uint32_t a, uint32_t b) {
    const auto key = std::minmax(a, b);
    auto [it, inserted] = mid.emplace(key, m.vertex_count);
    if (inserted) ++m.vertex_count;
    return it->second;
  };
  for (const Triangle& t : octa) {
    const uint32_t ab = midpoint(t[0], t[1]), bc = midpoint(t[1], t[2]), ca = midpoint(t[2], t[0]);
    m.faces.push_back({t[0], ab, ca});
    m.faces.push_back({ab, t[1], bc});
    m.faces.push_back({ca, bc, t[2]});
    m.faces.push_back({ab, bc, ca});
  }
  return m;
}

// n x n vertices, each quad split along a diagonal that alternates.
TestMesh grid(uint32_t n) { return TestMesh{n * n, testing::alternatingGridFaces(n)}; }

// A band around a cylinder: `ring` vertices per row, `rows` rows; two border loops.
TestMesh cylinderBand(uint32_t ring, uint32_t rows) {
  TestMesh m{ring * rows, {}};
  for (uint32_t r = 0; r + 1 < rows; ++r)
    for (uint32_t i = 0; i < ring; ++i) {
      const uint32_t a = r * ring + i, b = r * ring + (i + 1) % ring;
      const uint32_t c = b + ring, d = a + ring;
      m.faces.push_back({a, b, c});
      m.faces.push_back({a, c, d});
    }
  return m;
}

// Meshes with bow-tie vertices: three fans of four faces around vertex 0, plus two grid
// patches sharing one corner vertex.
TestMesh starOfFans() {
  TestMesh m{1, {}};
  for (int fan = 0; fan < 3; ++fan) {
    const uint32_t first = m.vertex_count;
    m.vertex_count += 5;
    for (uint32_t k = 0; k < 4; ++k) m.faces.push_back({0, first + k, first + k + 1});
  }
  return m;
}

TestMesh gridsSharingACorner() {
  TestMesh a = grid(4), b = grid(4);
  // Corner 3 of a is corner 12 of b; both corners carry two faces in the alternating split.
  TestMesh m{a.vertex_count + b.vertex_count - 1, a.faces};
  auto remap = [&](uint32_t v) {
    if (v == 12) return 3u;
    return v < 12 ? a.vertex_count + v : a.vertex_count + v - 1;
  };
  for (const Triangle& t : b.faces) m.faces.push_back({remap(t[0]), remap(t[1]), remap(t[2])});
  return m;
}

void expectEveryOrderAccepted(const TestMesh& mesh, int orders, uint64_t seed,
                              int expected_max_gap) {
  std::mt19937_64 rng(seed);
  for (int o = 0; o < orders; ++o) {
    SCOPED_TRACE("order " + std::to_string(o));
    std::vector<Triangle> faces = mesh.faces;
    std::shuffle(faces.begin(), faces.end(), rng);
    // Random rotation of each face too (same winding).
    for (Triangle& t : faces)
      for (int r = static_cast<int>(rng() % 3); r > 0; --r) t = {t[1], t[2], t[0]};
    HalfedgeMesh m(mesh.vertex_count);
    m.reserveFaces(faces.size());
    std::vector<Triangle> added;
    for (const Triangle& t : faces) {
      const HalfedgeMesh::AddResult r = m.addFace(V(t[0]), V(t[1]), V(t[2]));
      ASSERT_EQ(r.error, AddFaceError::kNone)
          << addFaceErrorName(r.error) << " for " << t[0] << " " << t[1] << " " << t[2];
      added.push_back(t);
      ASSERT_VALID(m);
    }
    expectBorderMatches(m, added);
    int max_gap = 0;
    for (uint32_t v = 0; v < m.vertexCount(); ++v)
      max_gap = std::max(max_gap, m.borderGapCount(V(v)));
    EXPECT_EQ(max_gap, expected_max_gap);
    if (::testing::Test::HasFailure()) return;
  }
}

TEST(HalfedgeMeshOrders, Icosahedron) {
  const TestMesh m = icosahedron();
  ASSERT_TRUE(bruteBorderHalfedges(m.faces).empty());
  expectEveryOrderAccepted(m, 50, 1, 0);
}

TEST(HalfedgeMeshOrders, SubdividedOctahedron) {
  const TestMesh m = subdividedOctahedron();
  ASSERT_EQ(m.vertex_count, 18u);
  ASSERT_TRUE(bruteBorderHalfedges(m.faces).empty());
  expectEveryOrderAccepted(m, 50, 2, 0);
}

TEST(HalfedgeMeshOrders, Grid12x12) {
  const TestMesh m = grid(12);
  ASSERT_EQ(bruteBorderHalfedges(m.faces).size(), 44u);
  expectEveryOrderAccepted(m, 50, 3, 1);
}

TEST(HalfedgeMeshOrders, CylinderBand) {
  const TestMesh m = cylinderBand(10, 4);
  ASSERT_EQ(bruteBorderLoops(bruteBorderHalfedges(m.faces)).size(), 2u);
  expectEveryOrderAccepted(m, 50, 4, 1);
}

TEST(HalfedgeMeshOrders, StarOfThreeFans) { expectEveryOrderAccepted(starOfFans(), 50, 5, 3); }

TEST(HalfedgeMeshOrders, GridsSharingACorner) {
  const TestMesh m = gridsSharingACorner();
  ASSERT_EQ(bruteGapCounts(m.vertex_count, bruteBorderHalfedges(m.faces))[3], 2);
  expectEveryOrderAccepted(m, 50, 6, 2);
}

// --- Fuzzer -----------------------------------------------------------------------------------

// Brute-force rule for what addFace may accept: no directed edge twice, not the reverse of an
// existing face, and afterwards no vertex with a closed fan next to other faces. Returns the
// set of reasons that apply (empty: must be accepted).
std::set<AddFaceError> bruteRefusalReasons(const std::vector<Triangle>& faces, const Triangle& t) {
  std::set<AddFaceError> reasons;
  if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2]) return {AddFaceError::kDegenerate};
  std::set<DirectedEdge> used;
  for (const Triangle& f : faces)
    for (int i = 0; i < 3; ++i) used.insert({f[i], f[(i + 1) % 3]});
  for (int i = 0; i < 3; ++i)
    if (used.count({t[i], t[(i + 1) % 3]})) reasons.insert(AddFaceError::kComplexEdge);
  const Triangle reversed_key = canonicalRotation({t[0], t[2], t[1]});
  for (const Triangle& f : faces)
    if (canonicalRotation(f) == reversed_key) reasons.insert(AddFaceError::kDuplicate);
  // A vertex is surrounded before: it has faces and no border halfedge.
  const std::set<DirectedEdge> border = bruteBorderHalfedges(faces);
  for (uint32_t v : t) {
    bool has_face = false, has_gap = false;
    for (const Triangle& f : faces) has_face |= f[0] == v || f[1] == v || f[2] == v;
    for (const auto& e : border) has_gap |= e.first == v;
    if (has_face && !has_gap) reasons.insert(AddFaceError::kComplexVertex);
  }
  if (!reasons.empty()) return reasons;
  // After adding: fans at each vertex of t (faces linked through a shared edge at v).
  std::vector<Triangle> after = faces;
  after.push_back(t);
  std::set<DirectedEdge> used_after = used;
  for (int i = 0; i < 3; ++i) used_after.insert({t[i], t[(i + 1) % 3]});
  for (uint32_t v : t) {
    std::vector<Triangle> around;
    for (const Triangle& f : after)
      if (f[0] == v || f[1] == v || f[2] == v) around.push_back(f);
    std::vector<int> fan(around.size(), -1);
    int fans = 0;
    bool any_closed = false;
    for (size_t s = 0; s < around.size(); ++s) {
      if (fan[s] >= 0) continue;
      std::vector<size_t> stack = {s};
      fan[s] = fans;
      bool closed = true;
      while (!stack.empty()) {
        const Triangle f = around[stack.back()];
        stack.pop_back();
        for (uint32_t w : f) {
          if (w == v) continue;
          if (!used_after.count({v, w}) || !used_after.count({w, v})) closed = false;
          for (size_t o = 0; o < around.size(); ++o) {
            if (fan[o] >= 0) continue;
            const Triangle& g = around[o];
            if (g[0] == w || g[1] == w || g[2] == w) {
              fan[o] = fans;
              stack.push_back(o);
            }
          }
        }
      }
      any_closed |= closed;
      ++fans;
    }
    if (any_closed && fans > 1) reasons.insert(AddFaceError::kRelinkFailed);
  }
  return reasons;
}

TEST(HalfedgeMeshFuzz, RandomTrianglesOverThirtyVertices) {
  constexpr uint32_t kVertices = 30;
  std::mt19937_64 rng(20240611);
  std::uniform_real_distribution<double> coord(-1, 1);
  std::vector<Vec3> positions(kVertices);
  for (Vec3& p : positions) p = {coord(rng), coord(rng), coord(rng)};
  std::map<AddFaceError, int> outcomes;
  int relinks_accepted = 0;
  for (int run = 0; run < 12; ++run) {
    SCOPED_TRACE("run " + std::to_string(run));
    HalfedgeMesh m(kVertices);
    std::vector<Triangle> accepted;
    // Small runs use few vertices so that faces crowd around them.
    const uint32_t n = run % 3 == 0 ? 8 : (run % 3 == 1 ? 14 : kVertices);
    for (int attempt = 0; attempt < 1500; ++attempt) {
      Triangle t = {static_cast<uint32_t>(rng() % n), static_cast<uint32_t>(rng() % n),
                    static_cast<uint32_t>(rng() % n)};
      // Bias toward faces that reuse an existing edge, where the interesting cases are.
      if (!accepted.empty() && rng() % 3 != 0) {
        const Triangle& f = accepted[rng() % accepted.size()];
        const int i = static_cast<int>(rng() % 3);
        t = rng() % 2 ? Triangle{f[(i + 1) % 3], f[i], t[2]} : Triangle{t[2], f[(i + 1) % 3], f[i]};
      }
      const std::set<AddFaceError> reasons = bruteRefusalReasons(accepted, t);
      bool relink = false;
      for (int i = 0; i < 3; ++i) {
        const HalfedgeId in = m.findHalfedge(V(t[i]), V(t[(i + 1) % 3]));
        const HalfedgeId out = m.findHalfedge(V(t[(i + 1) % 3]), V(t[(i + 2) % 3]));
        relink |=
            in.valid() && out.valid() && m.isBorder(in) && m.isBorder(out) && m.next(in) != out;
      }
      const AddFaceError e = addChecked(m, t[0], t[1], t[2]);
      ASSERT_FALSE(::testing::Test::HasFailure()) << "attempt " << attempt;
      ++outcomes[e];
      if (reasons.empty()) {
        ASSERT_EQ(e, AddFaceError::kNone) << "refused a valid face " << t[0] << " " << t[1] << " "
                                          << t[2] << ": " << addFaceErrorName(e);
        accepted.push_back(t);
        relinks_accepted += relink;
        expectBorderMatches(m, accepted);
        ASSERT_FALSE(::testing::Test::HasFailure()) << "attempt " << attempt;
      } else {
        ASSERT_TRUE(reasons.count(e))
            << "face " << t[0] << " " << t[1] << " " << t[2] << " got " << addFaceErrorName(e)
            << ", expected a refusal for another reason";
      }
    }
    const testing::ManifoldReport om = testing::openMeshCheck(positions, accepted);
    EXPECT_EQ(om.refused_faces, 0u);
    EXPECT_EQ(om.duplicate_faces, 0u);
    EXPECT_EQ(om.degenerate_faces, 0u);
    EXPECT_EQ(om.border_edges, meshBorderHalfedges(m).size());
  }
  // The fuzzer reached every kind of decision.
  for (AddFaceError e :
       {AddFaceError::kNone, AddFaceError::kDegenerate, AddFaceError::kComplexVertex,
        AddFaceError::kComplexEdge, AddFaceError::kRelinkFailed, AddFaceError::kDuplicate})
    EXPECT_GT(outcomes[e], 0) << addFaceErrorName(e);
  EXPECT_GT(relinks_accepted, 0);
}

// --- Removing faces ---------------------------------------------------------------------------

// Adds every face, removes them all in a random order and adds them back in another, checking
// after each step that the mesh is valid and its border is the brute force of the faces left.
void expectRemovalRoundTrip(const TestMesh& mesh, uint64_t seed) {
  std::mt19937_64 rng(seed);
  HalfedgeMesh m(mesh.vertex_count);
  std::vector<FaceId> ids;
  for (const Triangle& t : mesh.faces) {
    const auto r = m.addFace(V(t[0]), V(t[1]), V(t[2]));
    ASSERT_TRUE(r.face.valid());
    ids.push_back(r.face);
  }
  std::vector<size_t> order(mesh.faces.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::shuffle(order.begin(), order.end(), rng);
  std::vector<uint8_t> alive(mesh.faces.size(), 1);
  for (size_t k = 0; k < order.size(); ++k) {
    m.removeFace(ids[order[k]]);
    EXPECT_TRUE(m.isDeleted(ids[order[k]]));
    alive[order[k]] = 0;
    ASSERT_VALID(m);
    std::vector<Triangle> left;
    for (size_t f = 0; f < mesh.faces.size(); ++f)
      if (alive[f]) left.push_back(mesh.faces[f]);
    expectBorderMatches(m, left);
    if (::testing::Test::HasFailure()) return;
  }
  for (uint32_t v = 0; v < m.vertexCount(); ++v) EXPECT_TRUE(m.isIsolated(V(v)));
  // Everything removed: the same faces go back in, in another order, all accepted.
  std::shuffle(order.begin(), order.end(), rng);
  std::vector<Triangle> added;
  for (size_t k : order) {
    const Triangle& t = mesh.faces[k];
    ASSERT_EQ(m.addFace(V(t[0]), V(t[1]), V(t[2])).error, AddFaceError::kNone);
    added.push_back(t);
    ASSERT_VALID(m);
  }
  expectBorderMatches(m, added);
}

TEST(HalfedgeMeshRemoval, RemovingFacesKeepsTheMeshValid) {
  expectRemovalRoundTrip(icosahedron(), 11);
  expectRemovalRoundTrip(grid(8), 12);
  expectRemovalRoundTrip(cylinderBand(10, 4), 13);
  expectRemovalRoundTrip(starOfFans(), 14);
  expectRemovalRoundTrip(gridsSharingACorner(), 15);
}

TEST(HalfedgeMeshRemoval, RemovingTheMiddleOfAStripSplitsItsBorder) {
  // A strip 0-1-2 over 3-4-5 of four faces. Removing (1,5,4) leaves (0,1,4) and (1,2,5)
  // meeting only at vertex 1 (a bow-tie); removing (1,2,5) too isolates 2 and 5.
  HalfedgeMesh m(6);
  const FaceId a = m.addFace(V(0), V(1), V(4)).face;
  const FaceId b = m.addFace(V(0), V(4), V(3)).face;
  const FaceId c = m.addFace(V(1), V(2), V(5)).face;
  const FaceId d = m.addFace(V(1), V(5), V(4)).face;
  ASSERT_TRUE(a.valid() && b.valid() && c.valid() && d.valid());
  m.removeFace(d);
  ASSERT_VALID(m);
  // Vertex 1 now has faces a and c meeting only at it: two gaps.
  EXPECT_EQ(m.borderGapCount(V(1)), 2);
  EXPECT_TRUE(m.isIsolated(V(5)) == false);
  expectBorderMatches(m, {{0, 1, 4}, {0, 4, 3}, {1, 2, 5}});
  m.removeFace(c);
  ASSERT_VALID(m);
  EXPECT_TRUE(m.isIsolated(V(2)));
  EXPECT_TRUE(m.isIsolated(V(5)));
  EXPECT_EQ(m.borderGapCount(V(1)), 1);
  expectBorderMatches(m, {{0, 1, 4}, {0, 4, 3}});
}

}  // namespace
}  // namespace meshfuse
