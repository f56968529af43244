#include "meshfuse/mesh/mesh_stats.h"

#include <algorithm>
#include <cmath>
#include <numeric>

#include "meshfuse/geometry/triangle_geometry.h"
#include "meshfuse/mesh/fan_repair.h"

namespace meshfuse {

MeshStats computeMeshStats(const std::vector<Vec3>& P, const std::vector<Triangle>& faces) {
  MeshStats st;
  st.faces = faces.size();
  const uint32_t nv = static_cast<uint32_t>(P.size());
  // Directed edges, sorted by undirected key: counts per edge and direction.
  struct Half {
    uint64_t key;  // (min << 32) | max
    uint32_t face;
    bool forward;  // from min to max
  };
  std::vector<Half> halves;
  halves.reserve(faces.size() * 3);
  std::vector<uint8_t> used(nv, 0);
  std::vector<double> pointed;
  pointed.reserve(faces.size());
  for (uint32_t f = 0; f < faces.size(); ++f) {
    const Triangle& t = faces[f];
    for (uint32_t v : t) used[v] = 1;
    const double l0 = distance(P[t[0]], P[t[1]]), l1 = distance(P[t[1]], P[t[2]]),
                 l2 = distance(P[t[2]], P[t[0]]);
    if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2] || zeroArea(P[t[0]], P[t[1]], P[t[2]])) {
      ++st.degenerate_faces;
    } else {
      pointed.push_back(std::max({l0, l1, l2}) / std::min({l0, l1, l2}));
    }
    for (int k = 0; k < 3; ++k) {
      const uint32_t a = t[k], b = t[(k + 1) % 3];
      if (a == b) continue;
      halves.push_back({(uint64_t{std::min(a, b)} << 32) | std::max(a, b), f, a < b});
    }
  }
  st.vertices = static_cast<uint64_t>(std::count(used.begin(), used.end(), 1));
  std::sort(halves.begin(), halves.end(), [](const Half& x, const Half& y) { return x.key < y.key; });
  // Components through shared edges (union-find over faces).
  std::vector<uint32_t> parent(faces.size());
  std::iota(parent.begin(), parent.end(), 0u);
  auto find = [&](uint32_t i) {
    while (parent[i] != i) i = parent[i] = parent[parent[i]];
    return i;
  };
  for (size_t i = 0; i < halves.size();) {
    size_t j = i;
    int fwd = 0, bwd = 0;
    while (j < halves.size() && halves[j].key == halves[i].key) {
      (halves[j].forward ? fwd : bwd)++;
      if (j > i) parent[find(halves[j].face)] = find(halves[i].face);
      ++j;
    }
    ++st.edges;
    const int n = fwd + bwd;
    if (n == 1) ++st.border_edges;
    if (n >= 3) ++st.nonmanifold_edges;
    if (n == 2 && (fwd == 2 || bwd == 2)) ++st.inconsistent_edges;
    i = j;
  }
  for (uint32_t f = 0; f < faces.size(); ++f) st.components += find(f) == f;
  // Non-manifold vertices: several fans around them.
  std::vector<uint32_t> offset(nv + 1, 0);
  for (const Triangle& t : faces)
    for (uint32_t v : t) ++offset[v + 1];
  std::partial_sum(offset.begin(), offset.end(), offset.begin());
  std::vector<uint32_t> incident(offset.back());
  std::vector<uint32_t> fill(offset.begin(), offset.end() - 1);
  for (uint32_t f = 0; f < faces.size(); ++f)
    for (uint32_t v : faces[f]) incident[fill[v]++] = f;
  VertexFans fans;
  std::vector<uint32_t> scratch;
  for (uint32_t v = 0; v < nv; ++v) {
    const uint32_t b = offset[v], e = offset[v + 1];
    if (e - b < 2) continue;
    fansAround(v, faces, std::span<const uint32_t>(incident.data() + b, e - b), fans, scratch);
    if (fans.fan_count > 1) ++st.nonmanifold_vertices;
  }
  if (!pointed.empty()) {
    double sum = 0;
    for (double x : pointed) sum += x;
    st.pointedness_mean = sum / static_cast<double>(pointed.size());
    std::sort(pointed.begin(), pointed.end());
    st.pointedness_p95 = pointed[std::min(pointed.size() - 1, pointed.size() * 95 / 100)];
    st.pointedness_max = pointed.back();
  }
  return st;
}

}  // namespace meshfuse
