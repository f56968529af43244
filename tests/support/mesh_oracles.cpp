#include "support/mesh_oracles.h"

#include <CGAL/Box_intersection_d/Box_with_handle_d.h>
#include <CGAL/Exact_predicates_exact_constructions_kernel.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/box_intersection_d.h>
#include <CGAL/intersections.h>

#include <OpenMesh/Core/Mesh/TriMesh_ArrayKernelT.hh>
#include <algorithm>
#include <cmath>
#include <set>
#include <unordered_map>

namespace meshfuse::testing {

namespace {
using K = CGAL::Exact_predicates_exact_constructions_kernel;
using P3 = K::Point_3;
using T3 = K::Triangle_3;
using S3 = K::Segment_3;
// Exact predicates on double input (no constructions): cheap and exact.
using Kp = CGAL::Exact_predicates_inexact_constructions_kernel;
Kp::Point_3 toPred(const Vec3& p) { return Kp::Point_3(p.x, p.y, p.z); }
struct OmTraits : public OpenMesh::DefaultTraits {};
using OmMesh = OpenMesh::TriMesh_ArrayKernelT<OmTraits>;
P3 toCgal(const Vec3& p) { return P3(p.x, p.y, p.z); }
}  // namespace

ManifoldReport openMeshCheck(const std::vector<Vec3>& positions,
                             const std::vector<Triangle>& faces) {
  ManifoldReport r;
  OmMesh m;
  std::vector<OmMesh::VertexHandle> vh;
  vh.reserve(positions.size());
  for (const Vec3& p : positions)
    vh.push_back(m.add_vertex(
        OmMesh::Point(static_cast<float>(p.x), static_cast<float>(p.y), static_cast<float>(p.z))));
  std::set<std::array<uint32_t, 3>> seen;
  // OpenMesh prints each refusal to its error stream; silence it.
  omerr().disable();
  for (const Triangle& t : faces) {
    if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2] ||
        cross(positions[t[1]] - positions[t[0]], positions[t[2]] - positions[t[0]]) ==
            Vec3{0, 0, 0}) {
      ++r.degenerate_faces;
      continue;
    }
    std::array<uint32_t, 3> key = t;
    std::sort(key.begin(), key.end());
    if (!seen.insert(key).second) ++r.duplicate_faces;
    const auto f = m.add_face(vh[t[0]], vh[t[1]], vh[t[2]]);
    if (!f.is_valid()) ++r.refused_faces;
  }
  omerr().enable();
  for (auto v : m.vertices())
    if (!m.is_manifold(v)) ++r.nonmanifold_vertices;
  for (auto e : m.edges())
    if (m.is_boundary(e)) ++r.border_edges;
  return r;
}

bool cgalTrianglesIntersect(const TriangleRef& s, const TriangleRef& t) {
  return CGAL::do_intersect(T3(toCgal(s.a), toCgal(s.b), toCgal(s.c)),
                            T3(toCgal(t.a), toCgal(t.b), toCgal(t.c)));
}

namespace {

// Does the intersection of faces a and b go beyond the vertices and edges they share? Exact:
// predicates where they decide (the common case), exact constructions otherwise.
bool intersectsBeyondShared(const std::vector<Vec3>& P, const Triangle& a, const Triangle& b) {
  std::vector<uint32_t> shared;
  for (uint32_t u : a)
    for (uint32_t w : b)
      if (u == w) shared.push_back(u);
  if (shared.size() >= 3) return true;  // duplicate face
  auto other = [&](const Triangle& t, uint32_t skip0, uint32_t skip1) {
    std::vector<uint32_t> out;
    for (uint32_t v : t)
      if (v != skip0 && v != skip1) out.push_back(v);
    return out;
  };
  if (shared.empty()) {
    const Kp::Triangle_3 ta(toPred(P[a[0]]), toPred(P[a[1]]), toPred(P[a[2]]));
    const Kp::Triangle_3 tb(toPred(P[b[0]]), toPred(P[b[1]]), toPred(P[b[2]]));
    return CGAL::do_intersect(ta, tb);
  }
  if (shared.size() == 2) {
    // Sharing edge (u, v) with apexes p and q: non-coplanar triangles meet in exactly that
    // edge; coplanar ones overlap iff p and q lie on the same side of the edge.
    const auto u = toPred(P[shared[0]]), v = toPred(P[shared[1]]);
    const auto p = toPred(P[other(a, shared[0], shared[1])[0]]);
    const auto q = toPred(P[other(b, shared[0], shared[1])[0]]);
    if (CGAL::orientation(u, v, p, q) != CGAL::COPLANAR) return false;
    return CGAL::coplanar_orientation(u, v, p, q) == CGAL::POSITIVE;
  }
  // Sharing one vertex w: if the triangles are not coplanar, what they share beyond w is a
  // segment from w on their planes' common line; its far end lies on an edge opposite w.
  const uint32_t w = shared[0];
  const auto ao = other(a, w, w), bo = other(b, w, w);
  const auto pw = toPred(P[w]);
  const Kp::Triangle_3 ta(pw, toPred(P[ao[0]]), toPred(P[ao[1]]));
  const Kp::Triangle_3 tb(pw, toPred(P[bo[0]]), toPred(P[bo[1]]));
  const bool coplanar =
      CGAL::orientation(pw, toPred(P[ao[0]]), toPred(P[ao[1]]), toPred(P[bo[0]])) ==
          CGAL::COPLANAR &&
      CGAL::orientation(pw, toPred(P[ao[0]]), toPred(P[ao[1]]), toPred(P[bo[1]])) == CGAL::COPLANAR;
  if (!coplanar)
    return CGAL::do_intersect(Kp::Segment_3(toPred(P[ao[0]]), toPred(P[ao[1]])), tb) ||
           CGAL::do_intersect(Kp::Segment_3(toPred(P[bo[0]]), toPred(P[bo[1]])), ta);
  // Coplanar: compute the intersection exactly; anything but the point w is an overlap.
  const T3 ea(toCgal(P[a[0]]), toCgal(P[a[1]]), toCgal(P[a[2]]));
  const T3 eb(toCgal(P[b[0]]), toCgal(P[b[1]]), toCgal(P[b[2]]));
  const auto res = CGAL::intersection(ea, eb);
  if (!res) return false;
  if (const P3* pt = boost::get<P3>(&*res)) return !(*pt == toCgal(P[w]));
  return true;
}

}  // namespace

std::vector<std::pair<uint32_t, uint32_t>> intersectingPairs(const std::vector<Vec3>& P,
                                                             const std::vector<Triangle>& faces,
                                                             const std::vector<uint8_t>& check) {
  using Box = CGAL::Box_intersection_d::Box_with_info_d<double, 3, uint32_t>;
  std::vector<Box> boxes;
  boxes.reserve(faces.size());
  for (uint32_t f = 0; f < faces.size(); ++f) {
    const Aabb b = triangleBox(P[faces[f][0]], P[faces[f][1]], P[faces[f][2]]);
    double lo[3] = {b.lo.x, b.lo.y, b.lo.z}, hi[3] = {b.hi.x, b.hi.y, b.hi.z};
    boxes.emplace_back(lo, hi, f);
  }
  std::vector<std::pair<uint32_t, uint32_t>> bad;
  CGAL::box_self_intersection_d(boxes.begin(), boxes.end(), [&](const Box& x, const Box& y) {
    uint32_t i = x.info(), j = y.info();
    if (!check[i] && !check[j]) return;
    if (i > j) std::swap(i, j);
    if (intersectsBeyondShared(P, faces[i], faces[j])) bad.emplace_back(i, j);
  });
  std::sort(bad.begin(), bad.end());
  return bad;
}

std::vector<std::pair<uint32_t, uint32_t>> nearBoxPairs(const std::vector<Aabb>& boxes, double r) {
  double cell = r;
  for (const Aabb& b : boxes) cell = std::max({cell, b.size().x, b.size().y, b.size().z});
  cell *= 2;
  struct Key {
    int64_t x, y, z;
    bool operator==(const Key&) const = default;
  };
  struct Hash {
    size_t operator()(const Key& k) const {
      return std::hash<int64_t>()(k.x * 73856093 ^ k.y * 19349663 ^ k.z * 83492791);
    }
  };
  std::unordered_map<Key, std::vector<uint32_t>, Hash> cells;
  auto keyOf = [&](const Vec3& p) {
    return Key{static_cast<int64_t>(std::floor(p.x / cell)),
               static_cast<int64_t>(std::floor(p.y / cell)),
               static_cast<int64_t>(std::floor(p.z / cell))};
  };
  for (uint32_t i = 0; i < boxes.size(); ++i) cells[keyOf(boxes[i].lo)].push_back(i);
  std::vector<std::pair<uint32_t, uint32_t>> out;
  for (uint32_t i = 0; i < boxes.size(); ++i) {
    const Key k = keyOf(boxes[i].lo);
    const Aabb q = boxes[i].inflated(r);
    for (int64_t dx = -1; dx <= 1; ++dx)
      for (int64_t dy = -1; dy <= 1; ++dy)
        for (int64_t dz = -1; dz <= 1; ++dz) {
          auto it = cells.find(Key{k.x + dx, k.y + dy, k.z + dz});
          if (it == cells.end()) continue;
          for (uint32_t j : it->second)
            if (j > i && q.overlaps(boxes[j])) out.emplace_back(i, j);
        }
  }
  std::sort(out.begin(), out.end());
  return out;
}

}  // namespace meshfuse::testing
