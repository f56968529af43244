#include "support/fusion_invariants.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <set>
#include <unordered_map>
#include <unordered_set>

#include "meshfuse/fusion/face_frames.h"
#include "meshfuse/fusion/reduce_overlap.h"
#include "meshfuse/mesh/halfedge_mesh.h"
#include "support/mesh_oracles.h"

namespace meshfuse::testing {

namespace {

constexpr int kShow = 5;  // instances reported per broken invariant

uint64_t key3(uint32_t a, uint32_t b, uint32_t c) {
  return (uint64_t{a} * 0x9E3779B97F4A7C15ull) ^ (uint64_t{b} * 0xC2B2AE3D27D4EB4Full) ^
         (uint64_t{c} * 0x165667B19E3779F9ull);
}

// A face as its rotation with the smallest first index, so cyclic order is kept.
std::array<uint32_t, 3> cyclicKey(uint32_t a, uint32_t b, uint32_t c) {
  if (a <= b && a <= c) return {a, b, c};
  if (b <= a && b <= c) return {b, c, a};
  return {c, a, b};
}

struct ArrayHash {
  size_t operator()(const std::array<uint32_t, 3>& t) const { return key3(t[0], t[1], t[2]); }
};

}  // namespace

std::vector<uint8_t> facesFarFromOtherScans(const std::vector<Vec3>& P,
                                            const std::vector<Triangle>& faces,
                                            const std::vector<uint32_t>& face_scan, double r) {
  const size_t n = faces.size();
  std::vector<Aabb> box(n);
  double size = 0;
  for (size_t f = 0; f < n; ++f) {
    box[f] = triangleBox(P[faces[f][0]], P[faces[f][1]], P[faces[f][2]]);
    size = std::max({size, box[f].size().x, box[f].size().y, box[f].size().z});
  }
  const double cell = r + size;
  struct Key {
    int64_t x, y, z;
    bool operator==(const Key&) const = default;
  };
  struct Hash {
    size_t operator()(const Key& k) const {
      return std::hash<int64_t>()(k.x * 73856093 ^ k.y * 19349663 ^ k.z * 83492791);
    }
  };
  auto keyOf = [&](const Vec3& p) {
    return Key{static_cast<int64_t>(std::floor(p.x / cell)),
               static_cast<int64_t>(std::floor(p.y / cell)),
               static_cast<int64_t>(std::floor(p.z / cell))};
  };
  std::unordered_map<Key, std::vector<uint32_t>, Hash> cells;
  for (uint32_t f = 0; f < n; ++f) cells[keyOf(box[f].lo)].push_back(f);
  std::vector<uint8_t> far(n, 1);
  for (uint32_t f = 0; f < n; ++f) {
    const Key k = keyOf(box[f].lo);
    const Aabb q = box[f].inflated(r);
    const TriangleRef tf{P[faces[f][0]], P[faces[f][1]], P[faces[f][2]]};
    for (int64_t dx = -1; dx <= 1 && far[f]; ++dx)
      for (int64_t dy = -1; dy <= 1 && far[f]; ++dy)
        for (int64_t dz = -1; dz <= 1 && far[f]; ++dz) {
          auto it = cells.find(Key{k.x + dx, k.y + dy, k.z + dz});
          if (it == cells.end()) continue;
          for (uint32_t g : it->second) {
            if (face_scan[g] == face_scan[f] || !q.overlaps(box[g])) continue;
            const TriangleRef tg{P[faces[g][0]], P[faces[g][1]], P[faces[g][2]]};
            if (trianglesWithin(tf, tg, r)) {
              far[f] = 0;
              break;
            }
          }
        }
  }
  return far;
}

InvariantCounts expectFusionInvariants(const std::vector<ScanMesh>& inputs, const ScanMesh& out,
                                       const FusionOptions& o) {
  InvariantCounts counts;
  counts.vertices = out.vertexCount();
  const AttributeColumn* vscan = out.attribute("scan_id");
  const AttributeColumn* vsrc = out.attribute("source_vertex");
  const AttributeColumn* fscan = out.faceAttribute("scan_id");
  if (!vscan || !vsrc || !fscan) {
    ADD_FAILURE() << "output lacks scan_id / source_vertex columns";
    return counts;
  }

  // Invariant 1: every vertex is an input vertex, bit for bit, with its attributes.
  std::vector<uint32_t> v_scan(out.vertexCount()), v_src(out.vertexCount());
  int bad = 0;
  std::set<std::pair<uint32_t, uint32_t>> provenance_seen;
  for (uint32_t v = 0; v < out.vertexCount(); ++v) {
    const uint32_t s = static_cast<uint32_t>(vscan->value(v));
    const uint32_t source = static_cast<uint32_t>(vsrc->value(v));
    v_scan[v] = s;
    // The input vertex with that source index (vertex = source index unless the scan keeps a
    // source_index column, which is ascending).
    uint32_t i = source;
    if (s < inputs.size() && !inputs[s].source_index.empty()) {
      const auto& idx = inputs[s].source_index;
      const auto it = std::lower_bound(idx.begin(), idx.end(), source);
      i = it != idx.end() && *it == source ? static_cast<uint32_t>(it - idx.begin()) : kNoIndex;
    }
    v_src[v] = i;
    if (s >= inputs.size() || i >= inputs[s].vertexCount()) {
      if (bad++ < kShow)
        ADD_FAILURE() << "vertex " << v << ": provenance (" << s << ", " << source
                      << ") is no input vertex";
      continue;
    }
    if (!provenance_seen.insert({s, source}).second && bad++ < kShow)
      ADD_FAILURE() << "vertex " << v << ": provenance (" << s << ", " << i << ") written twice";
    const Vec3& a = out.positions[v];
    const Vec3& b = inputs[s].positions[i];
    if (std::memcmp(&a, &b, sizeof(Vec3)) != 0 && bad++ < kShow)
      ADD_FAILURE() << "vertex " << v << " (scan " << s << ", vertex " << i
                    << "): coordinates differ from the input";
    for (const auto& col : inputs[s].attributes) {
      const std::string name =
          col.name == "scan_id" || col.name == "source_vertex" ? "prior_" + col.name : col.name;
      const AttributeColumn* oc = out.attribute(name);
      if (!oc) {
        if (bad++ < kShow) ADD_FAILURE() << "output lacks input attribute " << col.name;
        continue;
      }
      const bool same = oc->type == col.type
                            ? std::memcmp(oc->at(v), col.at(i), scalarSize(col.type)) == 0
                            : oc->value(v) == col.value(i);
      if (!same && bad++ < kShow)
        ADD_FAILURE() << "vertex " << v << ": attribute " << col.name << " differs from the input";
    }
  }
  for (int a = 0; a < 3; ++a) {
    ScalarType want = inputs[0].position_type[a];
    for (const auto& s : inputs) want = widerType(want, s.position_type[a]);
    EXPECT_EQ(out.position_type[a], want) << "axis " << a << " type";
  }

  // Invariant 1/3 for faces: kept faces are input faces; created faces join scans.
  std::vector<std::unordered_set<std::array<uint32_t, 3>, ArrayHash>> input_faces(inputs.size());
  std::vector<std::unordered_set<uint64_t>> input_edges(inputs.size());
  for (size_t s = 0; s < inputs.size(); ++s)
    for (const Triangle& t : inputs[s].triangles) {
      input_faces[s].insert(cyclicKey(t[0], t[1], t[2]));
      for (int k = 0; k < 3; ++k) {
        const uint32_t u = std::min(t[k], t[(k + 1) % 3]), w = std::max(t[k], t[(k + 1) % 3]);
        input_edges[s].insert((uint64_t{u} << 32) | w);
      }
    }
  std::vector<uint8_t> created(out.triangles.size(), 0);
  std::vector<std::unordered_set<std::array<uint32_t, 3>, ArrayHash>> kept(inputs.size());
  bad = 0;
  for (size_t f = 0; f < out.triangles.size(); ++f) {
    const Triangle& t = out.triangles[f];
    const int fs = static_cast<int>(fscan->value(f));
    if (fs >= 0) {
      ++counts.kept_faces;
      bool ok = fs < static_cast<int>(inputs.size());
      for (uint32_t v : t) ok = ok && v_scan[v] == static_cast<uint32_t>(fs);
      const auto key = cyclicKey(v_src[t[0]], v_src[t[1]], v_src[t[2]]);
      ok = ok && input_faces[fs].count(key);
      if (ok) kept[fs].insert(key);
      if (!ok && bad++ < kShow)
        ADD_FAILURE() << "face " << f << " (scan " << fs << ") is not a face of that input";
    } else {
      ++counts.created_faces;
      created[f] = 1;
      if (fs != -1 && bad++ < kShow) ADD_FAILURE() << "face " << f << ": scan_id " << fs;
      if (v_scan[t[0]] == v_scan[t[1]] && v_scan[t[1]] == v_scan[t[2]] && bad++ < kShow)
        ADD_FAILURE() << "created face " << f << " uses one scan only";
      for (int k = 0; k < 3; ++k) {
        const uint32_t a = t[k], b = t[(k + 1) % 3];
        const bool old_edge =
            v_scan[a] == v_scan[b] &&
            input_edges[v_scan[a]].count((uint64_t{std::min(v_src[a], v_src[b])} << 32) |
                                         std::max(v_src[a], v_src[b]));
        if (!old_edge && distance(out.positions[a], out.positions[b]) > o.max_gap && bad++ < kShow)
          ADD_FAILURE() << "created face " << f << " has a new edge longer than maxGap";
      }
    }
  }

  // Invariant 2: input triangles far from every other scan are in the output unchanged.
  {
    std::vector<Vec3> P;
    std::vector<Triangle> F;
    std::vector<uint32_t> FS;
    std::vector<uint32_t> offset;
    for (size_t s = 0; s < inputs.size(); ++s) {
      offset.push_back(static_cast<uint32_t>(P.size()));
      P.insert(P.end(), inputs[s].positions.begin(), inputs[s].positions.end());
      for (const Triangle& t : inputs[s].triangles) {
        F.push_back({t[0] + offset[s], t[1] + offset[s], t[2] + offset[s]});
        FS.push_back(static_cast<uint32_t>(s));
      }
    }
    const auto far = facesFarFromOtherScans(P, F, FS, o.min_gap + o.max_gap);
    bad = 0;
    for (size_t f = 0; f < F.size(); ++f) {
      if (!far[f]) continue;
      ++counts.far_input_faces;
      const uint32_t s = FS[f];
      const auto key = cyclicKey(F[f][0] - offset[s], F[f][1] - offset[s], F[f][2] - offset[s]);
      if (!kept[s].count(key) && bad++ < kShow)
        ADD_FAILURE() << "input face of scan " << s
                      << " far from other scans is missing in the output";
    }
  }

  // Invariant 3: 2-manifold, no duplicate or degenerate faces, consistent orientation (OpenMesh),
  // and our own half-edge validator agrees.
  const ManifoldReport mr = openMeshCheck(out.positions, out.triangles);
  EXPECT_EQ(mr.refused_faces, 0u) << "faces OpenMesh refuses (non-manifold edge or orientation)";
  EXPECT_EQ(mr.nonmanifold_vertices, 0u);
  EXPECT_EQ(mr.duplicate_faces, 0u);
  EXPECT_EQ(mr.degenerate_faces, 0u);
  {
    HalfedgeMesh h(out.vertexCount());
    size_t refused = 0;
    for (const Triangle& t : out.triangles)
      refused += !h.addFace(VertexId(t[0]), VertexId(t[1]), VertexId(t[2])).face.valid();
    EXPECT_EQ(refused, 0u);
    const Status st = h.validate();
    EXPECT_TRUE(st.isOk()) << st.message();
  }
  // No created triangle intersects anything (CGAL, exact).
  const auto pairs = intersectingPairs(out.positions, out.triangles, created);
  EXPECT_TRUE(pairs.empty()) << pairs.size() << " intersecting pairs, e.g. faces " << pairs[0].first
                             << " and " << pairs[0].second;

  // Invariant 4: no redundant pair of input triangles of different scans left.
  {
    FusionProblem p;
    p.positions = out.positions;
    p.vertex_scan = v_scan;
    for (const auto& s : inputs) p.sensors.push_back(s.sensor);
    for (size_t f = 0; f < out.triangles.size(); ++f) {
      if (created[f]) continue;
      p.faces.push_back(out.triangles[f]);
      p.face_scan.push_back(static_cast<uint32_t>(fscan->value(f)));
    }
    FaceFrames frames;
    frames.build(p);
    const RedundancyTest test(p, frames, o);
    bad = 0;
    std::vector<Aabb> boxes(p.faceCount());
    for (uint32_t f = 0; f < p.faceCount(); ++f) boxes[f] = frames.box(p, f);
    for (const auto& [f, g] : nearBoxPairs(boxes, o.min_gap)) {
      if (p.face_scan[f] == p.face_scan[g]) continue;
      ++counts.redundant_pairs_checked;
      if (test.redundant(f, g) && bad++ < kShow)
        ADD_FAILURE() << "redundant pair left: faces of scans " << p.face_scan[f] << " and "
                      << p.face_scan[g];
    }
  }
  return counts;
}

}  // namespace meshfuse::testing
