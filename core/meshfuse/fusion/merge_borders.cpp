#include "meshfuse/fusion/merge_borders.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numbers>

#include "meshfuse/geometry/uniform_grid.h"
#include "meshfuse/mesh/fan_repair.h"
#include "meshfuse/mesh/halfedge_mesh.h"

namespace meshfuse {
namespace {

double cosDeg(double deg) { return std::cos(deg * std::numbers::pi / 180.0); }

// Faces closer to parallel than this are tested for folding onto each other.
constexpr double kParallelCos = 0.984807753012208;  // cos(10 deg)
// A triangle whose doubled area is below this fraction of its longest edge squared is
// degenerate (the smallest height is under 1/1000 of the longest side).
constexpr double kDegenerateRatio = 1e-3;
// Grid tag of created faces (input faces carry their scan).
constexpr uint32_t kCreatedTag = 0xffffffffu;

class Merger {
 public:
  Merger(const FusionProblem& p, const FaceFrames& frames, BoxGrid& grid,
         const std::vector<FaceFate>& fate, const FusionOptions& o)
      : p_(p),
        frames_(frames),
        grid_(grid),
        fate_(fate),
        o_(o),
        n_input_(p.faceCount()),
        max_gap2_(o.max_gap * o.max_gap),
        crease_cos_(cosDeg(o.max_crease_deg)),
        normal_cos_(cosDeg(o.normal_angle_deg)),
        opposite_cos_(cosDeg(o.opposite_angle_deg)) {}

  MergeResult run() {
    auto t = std::chrono::steady_clock::now();
    auto lap = [&t](double& acc) {
      const auto now = std::chrono::steady_clock::now();
      acc += std::chrono::duration<double>(now - t).count();
      t = now;
    };
    buildMesh();
    findBorderVertices();
    r_.border_edges_before = countBorderEdges();
    lap(r_.seconds_setup);
    auto seeds = findSeeds();
    r_.seed_pairs = seeds.size();
    lap(r_.seconds_seeds);
    std::vector<FaceId> seed_faces;
    for (const auto& s : seeds) {
      const FaceId f = placeSeed(s.x, s.y);
      if (f.valid()) seed_faces.push_back(f);
    }
    for (FaceId f : seed_faces) {
      const HalfedgeId h0 = mesh_.faceHalfedge(f);
      HalfedgeId hs[3] = {h0, mesh_.next(h0), mesh_.next(mesh_.next(h0))};
      for (HalfedgeId h : hs) {
        const HalfedgeId t = HalfedgeMesh::twin(h);
        if (mesh_.isBorder(t)) walk(t);
      }
    }
    lap(r_.seconds_stitch);
    repairBowTies();
    lap(r_.seconds_repair);
    for (size_t i = 0; i < created_.size(); ++i) {
      if (!created_alive_[i]) continue;
      r_.created.push_back(created_[i]);
      r_.kind.push_back(created_kind_[i]);
      (created_kind_[i] == CreatedKind::kSeed ? r_.seeds : r_.stitched)++;
    }
    r_.border_edges_after = countBorderEdges();
    return std::move(r_);
  }

 private:
  struct Seed {
    uint32_t x, y;
    double d2;
  };

  const Vec3& pos(VertexId v) const { return p_.positions[v.index]; }
  uint32_t scan(VertexId v) const { return p_.vertex_scan[v.index]; }

  void buildMesh() {
    mesh_ = HalfedgeMesh(p_.vertexCount());
    mesh_.reserveFaces(n_input_);
    face_source_.clear();
    for (uint32_t f = 0; f < n_input_; ++f) {
      if (fate_[f] != FaceFate::kKept) continue;
      const Triangle& t = p_.faces[f];
      const auto res = mesh_.addFace(VertexId(t[0]), VertexId(t[1]), VertexId(t[2]));
      // The input was made manifold before reduce, so a kept face always fits.
      if (res.face.valid()) face_source_.push_back(f);
    }
  }

  Vec3 meshFaceNormal(FaceId f) const {
    const uint32_t src = face_source_[f.index];
    if (src < n_input_) return frames_.normal[src];
    const Triangle& t = created_[src - n_input_];
    return triangleNormal(p_.positions[t[0]], p_.positions[t[1]], p_.positions[t[2]]);
  }

  void findBorderVertices() {
    const uint32_t nv = p_.vertexCount();
    excluded_.assign(nv, 0);
    vertex_normal_.assign(nv, Vec3{});
    for (uint32_t f = 0; f < n_input_; ++f) {
      if (fate_[f] != FaceFate::kKept) continue;
      const Triangle& t = p_.faces[f];
      const Vec3 n =
          cross(p_.positions[t[1]] - p_.positions[t[0]], p_.positions[t[2]] - p_.positions[t[0]]);
      for (uint32_t v : t) vertex_normal_[v] += n;
    }
    for (uint32_t v = 0; v < nv; ++v) {
      vertex_normal_[v] = normalized(vertex_normal_[v]);
      const int gaps = mesh_.borderGapCount(VertexId(v));
      if (gaps > 1) excluded_[v] = 1;  // a bow-tie already in the input: leave it alone
      if (gaps == 1) border_.push_back(v);
    }
    r_.border_vertices = border_.size();
  }

  uint64_t countBorderEdges() const {
    uint64_t n = 0;
    for (uint32_t h = 0; h < mesh_.halfedgeCount(); ++h)
      if (mesh_.isBorder(HalfedgeId(h))) ++n;
    return n;
  }

  // Could x and y show the same surface? Normals within normal_angle, beams not opposite.
  bool compatible(uint32_t x, uint32_t y) const {
    if (dot(vertex_normal_[x], vertex_normal_[y]) < normal_cos_) return false;
    const Sensor& sx = p_.sensors[p_.vertex_scan[x]];
    const Sensor& sy = p_.sensors[p_.vertex_scan[y]];
    if (sx.known() && sy.known() &&
        dot(sx.beam(p_.positions[x]), sy.beam(p_.positions[y])) < opposite_cos_)
      return false;
    return true;
  }

  std::vector<Seed> findSeeds() {
    std::vector<Vec3> pts(border_.size());
    for (size_t i = 0; i < border_.size(); ++i) pts[i] = p_.positions[border_[i]];
    UniformGrid vgrid;
    vgrid.build(pts, {}, o_.max_gap);
    // nearest[i]: index into border_ of i's nearest compatible border vertex of another scan.
    std::vector<uint32_t> nearest(border_.size(), kNoIndex);
    std::vector<double> nearest_d2(border_.size(), 0);
    for (size_t i = 0; i < border_.size(); ++i) {
      const uint32_t x = border_[i];
      const Vec3& px = pts[i];
      Aabb q{px, px};
      q = q.inflated(o_.max_gap);
      uint32_t best = kNoIndex;
      double best_d2 = max_gap2_;
      vgrid.forEachCandidate(q, [&](uint32_t j) {
        const uint32_t y = border_[j];
        if (p_.vertex_scan[y] == p_.vertex_scan[x]) return;
        const double d2 = squaredDistance(px, pts[j]);
        if (d2 > best_d2) return;
        if (best != kNoIndex && d2 == best_d2 && !lexLess(pts[j], pts[best])) return;
        if (!compatible(x, y)) return;
        best = j;
        best_d2 = d2;
      });
      nearest[i] = best;
      nearest_d2[i] = best_d2;
    }
    std::vector<Seed> seeds;
    for (size_t i = 0; i < border_.size(); ++i) {
      const uint32_t j = nearest[i];
      if (j == kNoIndex || nearest[j] != i) continue;
      if (!lexLess(pts[i], pts[j])) continue;  // each pair once, x the smaller position
      seeds.push_back({border_[i], border_[j], nearest_d2[i]});
    }
    std::sort(seeds.begin(), seeds.end(), [&](const Seed& a, const Seed& b) {
      if (a.d2 != b.d2) return a.d2 < b.d2;
      return lexLess(p_.positions[a.x], p_.positions[b.x]);
    });
    return seeds;
  }

  // Validity (see header) and quality of the face (a, b, c).
  bool evaluate(VertexId a, VertexId b, VertexId c, double& quality) {
    ++r_.candidates_tested;
    const VertexId v[3] = {a, b, c};
    for (VertexId x : v)
      if (excluded_[x.index]) return false;
    if (mesh_.checkFace(a, b, c) != AddFaceError::kNone) return false;
    HalfedgeId existing[3];
    for (int i = 0; i < 3; ++i) {
      const VertexId u = v[i], w = v[(i + 1) % 3];
      existing[i] = mesh_.findHalfedge(u, w);
      if (!existing[i].valid()) {
        if (scan(u) == scan(w)) return false;
        if (squaredDistance(pos(u), pos(w)) > max_gap2_) return false;
      }
    }
    const Vec3 &pa = pos(a), &pb = pos(b), &pc = pos(c);
    const Vec3 cr = cross(pb - pa, pc - pa);
    const double twice_area = norm(cr);
    const double longest2 =
        std::max({squaredDistance(pa, pb), squaredDistance(pb, pc), squaredDistance(pc, pa)});
    if (!(twice_area > kDegenerateRatio * longest2)) return false;
    const Vec3 n = cr / twice_area;
    for (int i = 0; i < 3; ++i) {
      if (existing[i].valid()) {
        const FaceId nb = mesh_.face(HalfedgeMesh::twin(existing[i]));
        if (nb.valid() && dot(n, meshFaceNormal(nb)) < crease_cos_) return false;
      }
      if (dot(n, vertex_normal_[v[i].index]) < crease_cos_) return false;
    }
    const OverlapTester tester(TriangleRef{pa, pb, pc}, kParallelCos, o_.min_gap);
    const Aabb q = triangleBox(pa, pb, pc).inflated(o_.min_gap);
    bool clash = false;
    grid_.forEachOverlapping(q, [&](const BoxGrid::Item& it) {
      if (clash) return;
      const uint32_t item = it.id;
      const Triangle* t;
      if (item < n_input_) {
        if (fate_[item] != FaceFate::kKept) return;
        t = &p_.faces[item];
      } else {
        if (!created_alive_[item - n_input_]) return;
        t = &created_[item - n_input_];
      }
      const TriangleRef other{p_.positions[(*t)[0]], p_.positions[(*t)[1]], p_.positions[(*t)[2]]};
      if (tester.overlaps(other)) clash = true;
    });
    if (clash) return false;
    quality = triangleQuality(pa, pb, pc, p_.sensing(a.index), p_.sensing(b.index),
                              p_.sensing(c.index), o_.quality);
    return true;
  }

  FaceId addCreated(VertexId a, VertexId b, VertexId c, CreatedKind kind) {
    const auto res = mesh_.addFace(a, b, c);
    if (!res.face.valid()) return FaceId();  // evaluate() checked; cannot happen
    const uint32_t idx = static_cast<uint32_t>(created_.size());
    created_.push_back({a.index, b.index, c.index});
    created_kind_.push_back(kind);
    created_alive_.push_back(1);
    face_source_.push_back(n_input_ + idx);
    const Vec3 &pa = pos(a), &pb = pos(b), &pc = pos(c);
    grid_.insert(n_input_ + idx, triangleBox(pa, pb, pc), kCreatedTag);
    return res.face;
  }

  FaceId placeSeed(uint32_t xi, uint32_t yi) {
    const VertexId x(xi), y(yi);
    if (mesh_.borderGapCount(x) != 1 || mesh_.borderGapCount(y) != 1) return FaceId();
    const HalfedgeId hx = mesh_.outgoing(x), hy = mesh_.outgoing(y);
    const VertexId nx = mesh_.head(hx), px = mesh_.tail(mesh_.prev(hx));
    const VertexId ny = mesh_.head(hy), py = mesh_.tail(mesh_.prev(hy));
    const std::array<VertexId, 3> cands[4] = {{x, nx, y}, {px, x, y}, {y, ny, x}, {py, y, x}};
    int best = -1;
    double best_q = -1;
    for (int k = 0; k < 4; ++k) {
      double q;
      if (evaluate(cands[k][0], cands[k][1], cands[k][2], q) && q > best_q) {
        best = k;
        best_q = q;
      }
    }
    if (best < 0) return FaceId();
    return addCreated(cands[best][0], cands[best][1], cands[best][2], CreatedKind::kSeed);
  }

  void walk(HalfedgeId h) {
    while (mesh_.isBorder(h)) {
      const VertexId s = mesh_.tail(h), t = mesh_.head(h);
      if (scan(s) == scan(t)) return;
      const HalfedgeId hn = mesh_.next(h), hp = mesh_.prev(h);
      const VertexId w = mesh_.head(hn), w2 = mesh_.tail(hp);
      double qa = -1, qb = -1;
      const bool a_ok = w != s && evaluate(s, t, w, qa);
      const bool b_ok = w2 != t && w2 != w && evaluate(w2, s, t, qb);
      if (!a_ok && !b_ok) return;
      if (a_ok && (!b_ok || qa >= qb)) {
        if (!addCreated(s, t, w, CreatedKind::kStitch).valid()) return;
        h = mesh_.findHalfedge(s, w);
      } else {
        if (!addCreated(w2, s, t, CreatedKind::kStitch).valid()) return;
        h = mesh_.findHalfedge(w2, t);
      }
      if (!h.valid()) return;
    }
  }

  // Removes created faces that leave a vertex with several fans, keeping at each such vertex
  // the fan that holds its input faces; rebuilds the half-edge mesh after each round.
  void repairBowTies() {
    while (true) {
      std::vector<uint8_t> check(p_.vertexCount(), 0);
      for (size_t i = 0; i < created_.size(); ++i)
        if (created_alive_[i])
          for (uint32_t v : created_[i]) check[v] = 1;
      // Faces around each checked vertex, from the current mesh.
      std::vector<uint32_t> drop;
      std::vector<uint32_t> incident, sources;
      std::vector<Triangle> local_faces;
      for (uint32_t v = 0; v < p_.vertexCount(); ++v) {
        if (!check[v] || excluded_[v]) continue;
        if (mesh_.borderGapCount(VertexId(v)) <= 1) continue;
        incident.clear();
        local_faces.clear();
        sources.clear();
        const HalfedgeId start = mesh_.outgoing(VertexId(v));
        HalfedgeId h = start;
        do {
          const FaceId f = mesh_.face(h);
          if (f.valid()) {
            incident.push_back(static_cast<uint32_t>(local_faces.size()));
            const auto fv = mesh_.faceVertices(f);
            local_faces.push_back({fv[0].index, fv[1].index, fv[2].index});
            sources.push_back(face_source_[f.index]);
          }
          h = mesh_.nextOutgoing(h);
        } while (h != start);
        const VertexFans fans = fansAround(v, local_faces, incident);
        std::vector<uint32_t> inputs(fans.fan_count, 0), size(fans.fan_count, 0);
        for (size_t i = 0; i < fans.faces.size(); ++i) {
          ++size[fans.fan[i]];
          if (sources[fans.faces[i]] < n_input_) ++inputs[fans.fan[i]];
        }
        uint32_t keep = 0;
        for (uint32_t k = 1; k < fans.fan_count; ++k)
          if (inputs[k] > inputs[keep] || (inputs[k] == inputs[keep] && size[k] > size[keep]))
            keep = k;
        for (size_t i = 0; i < fans.faces.size(); ++i) {
          const uint32_t src = sources[fans.faces[i]];
          if (fans.fan[i] != keep && src >= n_input_) drop.push_back(src - n_input_);
        }
      }
      if (drop.empty()) return;
      for (uint32_t c : drop) {
        if (created_alive_[c]) ++r_.removed_bow_tie;
        created_alive_[c] = 0;
      }
      rebuildWithCreated();
    }
  }

  void rebuildWithCreated() {
    buildMesh();
    for (size_t i = 0; i < created_.size(); ++i) {
      if (!created_alive_[i]) continue;
      const Triangle& t = created_[i];
      const auto res = mesh_.addFace(VertexId(t[0]), VertexId(t[1]), VertexId(t[2]));
      if (res.face.valid()) {
        face_source_.push_back(n_input_ + static_cast<uint32_t>(i));
      } else {
        created_alive_[i] = 0;
        ++r_.removed_bow_tie;
      }
    }
  }

  const FusionProblem& p_;
  const FaceFrames& frames_;
  BoxGrid& grid_;
  const std::vector<FaceFate>& fate_;
  const FusionOptions& o_;
  const uint32_t n_input_;
  const double max_gap2_, crease_cos_, normal_cos_, opposite_cos_;

  HalfedgeMesh mesh_;
  std::vector<uint32_t> face_source_;  // per mesh face: input face, or n_input + created index
  std::vector<uint8_t> excluded_;
  std::vector<Vec3> vertex_normal_;
  std::vector<uint32_t> border_;
  std::vector<Triangle> created_;
  std::vector<CreatedKind> created_kind_;
  std::vector<uint8_t> created_alive_;
  MergeResult r_;
};

}  // namespace

MergeResult mergeBorders(const FusionProblem& problem, const FaceFrames& frames, BoxGrid& grid,
                         const std::vector<FaceFate>& fate, const FusionOptions& options) {
  Merger m(problem, frames, grid, fate, options);
  return m.run();
}

}  // namespace meshfuse
