#include "meshfuse/fusion/merge_borders.h"

#include <algorithm>
#include <array>
#include <cassert>
#include <chrono>
#include <cmath>
#include <numbers>
#include <optional>

#include "meshfuse/common/seconds.h"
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
  Merger(const FusionProblem& p, const FaceFrames& frames, BoxGrid& grid, HalfedgeMesh& mesh,
         const std::vector<FaceFate>& fate, const FusionOptions& o, const MergeBounds* bounds)
      : bounds_(bounds),
        p_(p),
        frames_(frames),
        grid_(grid),
        mesh_(mesh),
        fate_(fate),
        o_(o),
        n_input_(p.faceCount()),
        max_gap2_(o.max_gap * o.max_gap),
        crease_cos_(cosDeg(o.max_crease_deg)),
        normal_cos_(cosDeg(o.normal_angle_deg)),
        opposite_cos_(cosDeg(o.opposite_angle_deg)) {}

  MergeResult run() {
    auto t = std::chrono::steady_clock::now();
    auto lap = [&t](double& acc) { acc += lapSeconds(t); };
    findBorderVertices();
    r_.border_edges_before = countBorderEdges();
    if (bounds_) findEdgeVertices();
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
        const HalfedgeId out = HalfedgeMesh::twin(h);
        if (mesh_.isBorder(out))
          walk(out, bounds_ ? created_edge_[f.index - n_input_] : Flags{0}, f.index - n_input_);
      }
    }
    lap(r_.seconds_stitch);
    repairBowTies();
    lap(r_.seconds_repair);
    for (size_t i = 0; i < created_.size(); ++i) {
      if (!alive(i)) continue;
      r_.created.push_back(created_[i]);
      r_.kind.push_back(created_kind_[i]);
      (created_kind_[i] == CreatedKind::kSeed ? r_.seeds : r_.stitched)++;
      if (bounds_) {
        r_.near_edge.push_back(static_cast<uint8_t>(created_edge_[i] & kSidesMask));
        r_.near_doubt.push_back(static_cast<uint8_t>(created_edge_[i] >> kDoubtShift));
      }
    }
    r_.border_edges_after = countBorderEdges();
    if (bounds_ && bounds_->core) r_.blind_gap = findBlindGap(*bounds_->core);
    return std::move(r_);
  }

 private:
  struct Seed {
    uint32_t x, y;
    double d2;
  };

  const Vec3& pos(VertexId v) const { return p_.positions[v.index]; }
  std::array<Vec3, 3> sortedCorners(FaceId f) const {
    const auto vs = mesh_.faceVertices(f);
    std::array<Vec3, 3> c = {pos(vs[0]), pos(vs[1]), pos(vs[2])};
    std::sort(c.begin(), c.end(), lexLess);
    return c;
  }
  static bool cornersLess(const std::array<Vec3, 3>& a, const std::array<Vec3, 3>& b) {
    for (int i = 0; i < 3; ++i) {
      if (lexLess(a[i], b[i])) return true;
      if (lexLess(b[i], a[i])) return false;
    }
    return false;
  }
  uint32_t scan(VertexId v) const { return p_.vertex_scan[v.index]; }
  // With bounds: the sides of the region that merge's reach around v leaves by, or past which
  // lies the doubt of an input face within it (findEdgeVertices).
  // Both kinds in one Flags value: the reach's sides in the low byte, the doubt's above.
  using Flags = uint16_t;
  static constexpr int kDoubtShift = 8;
  static constexpr Flags kSidesMask = MergeBounds::kAllSides;
  Flags edgeSides(uint32_t v) const { return edge_[v]; }
  static uint8_t anySides(Flags f) {
    return static_cast<uint8_t>((f | f >> kDoubtShift) & kSidesMask);
  }

  bool alive(size_t created) const {
    return !mesh_.isDeleted(FaceId(n_input_ + static_cast<uint32_t>(created)));
  }

  Vec3 meshFaceNormal(FaceId f) const {
    if (f.index < n_input_) return frames_.normal(p_, f.index);
    const Triangle& t = created_[f.index - n_input_];
    return triangleNormal(p_.positions[t[0]], p_.positions[t[1]], p_.positions[t[2]]);
  }

  // Border vertices from the border halfedges; a vertex with several gaps (a bow-tie the input
  // already had) is left alone. Normals (area-weighted, of the faces around) for those only.
  void findBorderVertices() {
    border_slot_.assign(p_.vertexCount(), kNoIndex);
    for (uint32_t h = 0; h < mesh_.halfedgeCount(); ++h) {
      const HalfedgeId he(h);
      if (mesh_.isDeleted(he) || !mesh_.isBorder(he)) continue;
      const uint32_t v = mesh_.tail(he).index;
      if (border_slot_[v] == kNoIndex) {
        border_slot_[v] = static_cast<uint32_t>(slot_vertex_.size());
        slot_vertex_.push_back(v);
        slot_gaps_.push_back(0);
      }
      uint16_t& gaps = slot_gaps_[border_slot_[v]];
      if (gaps < UINT16_MAX) ++gaps;
    }
    slot_normal_.resize(slot_vertex_.size());
    for (size_t k = 0; k < slot_vertex_.size(); ++k) {
      const VertexId v(slot_vertex_[k]);
      Vec3 n;
      const HalfedgeId start = mesh_.outgoing(v);
      HalfedgeId h = start;
      do {
        const FaceId f = mesh_.face(h);
        if (f.valid()) {
          const Triangle& t = p_.faces[f.index];
          n += cross(p_.positions[t[1]] - p_.positions[t[0]],
                     p_.positions[t[2]] - p_.positions[t[0]]);
        }
        h = mesh_.nextOutgoing(h);
      } while (h != start);
      slot_normal_[k] = normalized(n);
      if (slot_gaps_[k] == 1) border_.push_back(slot_vertex_[k]);
    }
    std::sort(border_.begin(), border_.end());
    r_.border_vertices = border_.size();
  }

  bool excluded(VertexId v) const {
    const uint32_t k = border_slot_[v.index];
    return k == kNoIndex || slot_gaps_[k] != 1;
  }
  const Vec3& vertexNormal(uint32_t v) const { return slot_normal_[border_slot_[v]]; }

  uint64_t countBorderEdges() const { return mesh_.borderHalfedgeCount(); }

  // Could x and y show the same surface? Normals within normal_angle, beams not opposite.
  bool compatible(uint32_t x, uint32_t y) const {
    if (dot(vertexNormal(x), vertexNormal(y)) < normal_cos_) return false;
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
    vgrid.build(pts, {}, 2 * o_.max_gap);  // a query (radius max_gap) meets 8 cells, not 27
    // nearest[i]: index into border_ of i's nearest compatible border vertex of another scan.
    std::vector<uint32_t> nearest(border_.size(), kNoIndex);
    std::vector<double> nearest_d2(border_.size(), 0);
    // For findBlindGap: each one's nearest border vertex of another scan within maxGap,
    // compatible or not (a walk joins vertices evaluate() accepts, compatible or not).
    const bool blind = bounds_ && bounds_->core;
    if (blind) gap_partner_.assign(border_.size(), kNoIndex);
    for (size_t i = 0; i < border_.size(); ++i) {
      const uint32_t x = border_[i];
      const Vec3& px = pts[i];
      Aabb q{px, px};
      q = q.inflated(o_.max_gap);
      uint32_t best = kNoIndex, any = kNoIndex;
      double best_d2 = max_gap2_, any_d2 = max_gap2_;
      vgrid.forEachCandidate(q, [&](uint32_t j) {
        const uint32_t y = border_[j];
        if (p_.vertex_scan[y] == p_.vertex_scan[x]) return;
        const double d2 = squaredDistance(px, pts[j]);
        if (blind && d2 <= any_d2 &&
            (any == kNoIndex || d2 < any_d2 || lexLess(pts[j], pts[any]))) {
          any = j;
          any_d2 = d2;
        }
        if (d2 > best_d2) return;
        if (best != kNoIndex && d2 == best_d2 && !lexLess(pts[j], pts[best])) return;
        if (!compatible(x, y)) return;
        best = j;
        best_d2 = d2;
      });
      nearest[i] = best;
      nearest_d2[i] = best_d2;
      if (blind) gap_partner_[i] = any;
    }
    if (blind) {
      // For findBlindGap: the border loops as they are before merge.
      loop_next_.resize(border_.size());
      for (size_t i = 0; i < border_.size(); ++i)
        loop_next_[i] = borderIndex(mesh_.head(mesh_.outgoing(VertexId(border_[i]))).index);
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
      if (excluded(x)) return false;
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
      if (dot(n, vertexNormal(v[i].index)) < crease_cos_) return false;
    }
    const OverlapTester tester(TriangleRef{pa, pb, pc}, kParallelCos, o_.min_gap);
    // What can clash: a triangle crossing the candidate (it meets the candidate's box), or one
    // within min_gap of its plane that overlaps it in the projection along the normal's
    // dominant axis k (interiorsOverlap): such a point lies within min_gap / |n_k| of the
    // candidate along axis k. So the box grows along k only, plus rounding slack.
    Aabb q = triangleBox(pa, pb, pc);
    const int k = std::abs(n.x) >= std::abs(n.y) && std::abs(n.x) >= std::abs(n.z) ? 0
                  : std::abs(n.y) >= std::abs(n.z)                                 ? 1
                                                                                   : 2;
    const double slack = 1e-9 * std::sqrt(longest2);
    for (int axis = 0; axis < 3; ++axis) {
      const double pad = (axis == k ? o_.min_gap / std::abs(n[axis]) : 0.0) + slack;
      q.lo[axis] -= pad;
      q.hi[axis] += pad;
    }
    // The faces met, then their corners, are asked for before the first test, so the cache
    // misses of all the faces met overlap rather than come two (face, then corners) per test.
    met_.clear();
    met_item_.clear();
    const bool doubt = bounds_ && bounds_->doubt;
    grid_.forEachOverlapping(q, [&](BoxGrid::Hit it) {
      const uint32_t item = it.id;
      if (item < n_input_ ? fate_[item] != FaceFate::kKept : !alive(item - n_input_)) return;
      met_.push_back(item < n_input_ ? &p_.faces[item] : &created_[item - n_input_]);
      if (doubt) met_item_.push_back(item);
      __builtin_prefetch(met_.back());
    });
    for (const Triangle* t : met_)
      for (uint32_t corner : *t) __builtin_prefetch(&p_.positions[corner]);
    auto clashes = [&](const Triangle& t) {
      return tester.overlaps(
          TriangleRef{p_.positions[t[0]], p_.positions[t[1]], p_.positions[t[2]]});
    };
    // A clash with a face of certain fate refuses the candidate here as in the whole job. With
    // faces in doubt (MergeBounds::doubt), a clash with one of them, kept here or not, may go
    // the other way there: unless a certain clash refuses it anyway, the candidate's outcome is
    // in doubt from that face's sides (clash_doubt_).
    auto doubtOf = [&](uint32_t item) -> uint8_t {  // (with doubt)
      return item < n_input_ ? (*bounds_->doubt_sides)[item] : 0;
    };
    Flags in_doubt = 0;
    for (size_t i = 0; i < met_.size(); ++i) {
      if (!clashes(*met_[i])) continue;
      const uint8_t d = doubt ? doubtOf(met_item_[i]) : 0;
      if (!d) return false;
      in_doubt = static_cast<Flags>(in_doubt | Flags{d} << kDoubtShift);
    }
    if (in_doubt) {  // refused here by a kept face in doubt
      clash_doubt_ = static_cast<Flags>(clash_doubt_ | in_doubt);
      return false;
    }
    if (doubt) {
      // Those in doubt that reduce deleted here (the kept ones were met above).
      bounds_->doubt->forEachOverlapping(q, [&](BoxGrid::Hit h) {
        if (fate_[h.id] != FaceFate::kKept && clashes(p_.faces[h.id]))
          in_doubt = static_cast<Flags>(in_doubt | Flags{doubtOf(h.id)} << kDoubtShift);
      });
      clash_doubt_ = static_cast<Flags>(clash_doubt_ | in_doubt);
    }
    quality = triangleQuality(pa, pb, pc, p_.sensing(a.index), p_.sensing(b.index),
                              p_.sensing(c.index), o_.quality);
    return true;
  }

  FaceId addCreated(VertexId a, VertexId b, VertexId c, CreatedKind kind) {
    const auto res = mesh_.addFace(a, b, c);
    if (!res.face.valid()) return FaceId();  // evaluate() checked; cannot happen
    assert(res.face.index == n_input_ + created_.size());
    const uint32_t idx = static_cast<uint32_t>(created_.size());
    created_.push_back({a.index, b.index, c.index});
    created_kind_.push_back(kind);
    if (bounds_) created_edge_.push_back(Flags{0});
    const Vec3 &pa = pos(a), &pb = pos(b), &pc = pos(c);
    grid_.insert(n_input_ + idx, triangleBox(pa, pb, pc), kCreatedTag);
    return res.face;
  }

  // The four triangles a seed of border vertices x and y could be (Fig. 3: x, y and the
  // border neighbour before or after either), or nothing if either is not a simple border
  // vertex (one gap).
  std::optional<std::array<std::array<VertexId, 3>, 4>> seedCandidates(VertexId x,
                                                                       VertexId y) const {
    if (mesh_.borderGapCount(x) != 1 || mesh_.borderGapCount(y) != 1) return std::nullopt;
    const HalfedgeId hx = mesh_.outgoing(x), hy = mesh_.outgoing(y);
    const VertexId nx = mesh_.head(hx), px = mesh_.tail(mesh_.prev(hx));
    const VertexId ny = mesh_.head(hy), py = mesh_.tail(mesh_.prev(hy));
    return std::array<std::array<VertexId, 3>, 4>{{{x, nx, y}, {px, x, y}, {y, ny, x}, {py, y, x}}};
  }

  FaceId placeSeed(uint32_t xi, uint32_t yi) {
    // A seed not placed here that leaned on doubt (MergeResult::unplaced_doubt).
    auto unplaced = [&](Flags doubt) {
      if (!bounds_ || !bounds_->core || !(doubt >> kDoubtShift)) return FaceId();
      const Aabb near_core = bounds_->core->inflated(o_.max_gap);
      if (near_core.overlaps(Aabb{p_.positions[xi], p_.positions[xi]}) ||
          near_core.overlaps(Aabb{p_.positions[yi], p_.positions[yi]}))
        r_.unplaced_doubt = static_cast<uint8_t>(r_.unplaced_doubt | doubt >> kDoubtShift);
      return FaceId();
    };
    const auto found = seedCandidates(VertexId(xi), VertexId(yi));
    if (!found)
      return bounds_ ? unplaced(static_cast<Flags>(edgeSides(xi) | edgeSides(yi))) : FaceId();
    const auto& cands = *found;
    int best = -1;
    double best_q = -1;
    clash_doubt_ = 0;
    for (int k = 0; k < 4; ++k) {
      double q;
      if (evaluate(cands[k][0], cands[k][1], cands[k][2], q) && q > best_q) {
        best = k;
        best_q = q;
      }
    }
    // The seed's flags: its clash tests' doubt and the sides of every candidate's corners.
    Flags flags = clash_doubt_;
    if (bounds_)
      for (const auto& c : cands)
        for (const VertexId v : c) flags = static_cast<Flags>(flags | edgeSides(v.index));
    if (best < 0) return unplaced(flags);
    const FaceId f = addCreated(cands[best][0], cands[best][1], cands[best][2], CreatedKind::kSeed);
    if (bounds_ && f.valid()) created_edge_.back() = flags;
    return f;
  }

  // near_edge: the sides of the bounds' region that the vertices of the walk's seed triangle
  // reach past (every triangle of the walk counts them too). A walk that comes near the
  // region's edge may be one the whole job does not make from here: the next seed along the
  // gap may lie beyond the region, and a walk from it, placed before this one, would zip the
  // same stretch from the other end. So every triangle of such a walk, from its first on,
  // counts the sides its later ones came near.
  // The doubt of the clash tests of a walk's candidates counts for all its triangles too; that
  // of a walk that made none (its first step refused or given up in doubt), for its seed
  // triangle (created index `seed`).
  void walk(HalfedgeId h, Flags near_edge, uint32_t seed) {
    const size_t first = created_.size();
    clash_doubt_ = 0;
    walkFrom(h, near_edge);
    if (!bounds_) return;
    Flags sides = clash_doubt_;
    for (size_t i = first; i < created_.size(); ++i)
      sides = static_cast<Flags>(sides | created_edge_[i]);
    for (size_t i = first; i < created_.size(); ++i) created_edge_[i] = sides;
    if (first == created_.size())
      created_edge_[seed] = static_cast<Flags>(created_edge_[seed] | sides);
  }
  void walkFrom(HalfedgeId h, Flags near_edge) {
    while (mesh_.isBorder(h)) {
      const VertexId s = mesh_.tail(h), t = mesh_.head(h);
      if (scan(s) == scan(t)) return;
      const HalfedgeId hn = mesh_.next(h), hp = mesh_.prev(h);
      const VertexId w = mesh_.head(hn), w2 = mesh_.tail(hp);
      if (bounds_)
        near_edge = static_cast<Flags>(near_edge | edgeSides(s.index) | edgeSides(t.index) |
                                       edgeSides(w.index) | edgeSides(w2.index));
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
      if (near_edge) created_edge_.back() = static_cast<Flags>(created_edge_.back() | near_edge);
      if (!h.valid()) return;
    }
  }

  // Removes created faces that leave a vertex with several fans, keeping at each such vertex
  // the fan that holds its input faces (then the larger), in rounds decided from each round's
  // start.
  void repairBowTies() {
    std::vector<uint32_t> check;
    for (size_t i = 0; i < created_.size(); ++i)
      for (uint32_t v : created_[i]) check.push_back(v);
    while (!check.empty()) {
      std::sort(check.begin(), check.end());
      check.erase(std::unique(check.begin(), check.end()), check.end());
      std::vector<uint32_t> drop;  // created indices
      for (uint32_t v : check) {
        if (excluded(VertexId(v)) || mesh_.borderGapCount(VertexId(v)) <= 1) continue;
        const auto fans = fansAt(mesh_, VertexId(v));
        // The fan with the most input faces, then the most faces, then (so that the choice
        // depends on the data, not on the order the fans are met in) the one holding the face
        // whose sorted corner positions come first.
        size_t keep = 0, keep_inputs = 0;
        std::array<Vec3, 3> keep_first{};
        for (size_t k = 0; k < fans.size(); ++k) {
          size_t inputs = 0;
          std::array<Vec3, 3> first{};
          for (size_t i = 0; i < fans[k].size(); ++i) {
            const FaceId f = fans[k][i];
            inputs += f.index < n_input_;
            const std::array<Vec3, 3> key = sortedCorners(f);
            if (i == 0 || cornersLess(key, first)) first = key;
          }
          if (k == 0 || inputs > keep_inputs ||
              (inputs == keep_inputs && fans[k].size() > fans[keep].size()) ||
              (inputs == keep_inputs && fans[k].size() == fans[keep].size() &&
               cornersLess(first, keep_first))) {
            keep = k;
            keep_inputs = inputs;
            keep_first = first;
          }
        }
        for (size_t k = 0; k < fans.size(); ++k)
          if (k != keep)
            for (FaceId f : fans[k])
              if (f.index >= n_input_) drop.push_back(f.index - n_input_);
      }
      std::sort(drop.begin(), drop.end());
      drop.erase(std::unique(drop.begin(), drop.end()), drop.end());
      check.clear();
      for (uint32_t c : drop) {
        mesh_.removeFace(FaceId(n_input_ + c));
        ++r_.removed_bow_tie;
        for (uint32_t v : created_[c]) check.push_back(v);
      }
    }
  }

  // v's index in border_ (sorted), or kNoIndex.
  uint32_t borderIndex(uint32_t v) const {
    const auto it = std::lower_bound(border_.begin(), border_.end(), v);
    return it != border_.end() && *it == v ? static_cast<uint32_t>(it - border_.begin()) : kNoIndex;
  }

  // See MergeBounds: union-find over the open gap vertices (indices into border_).
  uint8_t findBlindGap(const Aabb& core) {
    const size_t n = border_.size();
    std::vector<uint8_t> used(n, 0);
    for (size_t i = 0; i < created_.size(); ++i)
      if (alive(i))
        for (const uint32_t v : created_[i])
          if (const uint32_t k = borderIndex(v); k != kNoIndex) used[k] = 1;
    // Open: a gap vertex no created triangle uses that a walk could pass, i.e. one of the
    // four triangles a seed of it and its partner could be (placeSeed's) is valid now. (Where
    // the two borders overlap instead of leaving a gap, or meet at a crease, none is, and no
    // walk comes through.)
    const uint64_t tested = r_.candidates_tested;  // (these tests are not merge's)
    std::vector<uint8_t> walkable(n, 0);
    for (uint32_t k = 0; k < n; ++k) {
      const uint32_t j = gap_partner_[k];
      if (j == kNoIndex || used[k] || used[j]) continue;
      const auto cands = seedCandidates(VertexId(border_[k]), VertexId(border_[j]));
      if (!cands) continue;
      double q;
      for (const auto& c : *cands)
        if (evaluate(c[0], c[1], c[2], q)) {
          walkable[k] = 1;
          break;
        }
    }
    r_.candidates_tested = tested;
    auto open = [&](uint32_t k) { return k != kNoIndex && walkable[k]; };
    std::vector<uint32_t> parent(n);
    for (uint32_t k = 0; k < n; ++k) parent[k] = k;
    auto find = [&](uint32_t k) {
      while (parent[k] != k) k = parent[k] = parent[parent[k]];
      return k;
    };
    auto unite = [&](uint32_t a, uint32_t b) { parent[find(a)] = find(b); };
    for (uint32_t k = 0; k < n; ++k) {
      if (!open(k)) continue;
      if (open(loop_next_[k])) unite(k, loop_next_[k]);
      if (open(gap_partner_[k])) unite(k, gap_partner_[k]);
    }
    // Per root: the sides its vertices reach past, and whether one lies near the core.
    std::vector<uint8_t> sides(n, 0), near(n, 0);
    const double g = o_.max_gap;
    const Aabb near_core = core.inflated(g);
    for (uint32_t k = 0; k < n; ++k) {
      if (!open(k)) continue;
      const uint32_t v = border_[k], root = find(k);
      sides[root] |= anySides(edgeSides(v));
      if (near_core.overlaps(Aabb{p_.positions[v], p_.positions[v]})) near[root] = 1;
    }
    uint8_t blind = 0;
    for (uint32_t k = 0; k < n; ++k)
      if (near[k]) blind |= sides[k];
    return blind;
  }

  // edge_[v]: see edgeSides. The doubt is asked for border vertices only (merge's corners).
  void findEdgeVertices() {
    edge_.resize(p_.vertexCount());
    for (uint32_t v = 0; v < p_.vertexCount(); ++v)
      edge_[v] = sidesLeft(bounds_->region, bounds_->reach[v]);
    if (!bounds_->doubt) return;
    // A corner's border, normal and nearest partners rest on the faces at it and at the
    // border vertices within maxGap of it: faces with a corner within maxGap (a triangle
    // metres long whose box holds the vertex but whose corners lie far off changes no border
    // here).
    // A face has a corner within maxGap of v if one of its corners is: so each corner of a
    // face in doubt gathers the sides of the faces in doubt at it, and v those of the corners
    // within maxGap (a grid of points with cells of that size: a query of the faces' grid,
    // whose cells are made for min-gap, visited dozens of cells and every face in the halo's
    // doubt around a border vertex there).
    const double within = o_.max_gap * (1 + 1e-9) + 1e-12, within2 = within * within;
    const std::vector<uint8_t>& sides = *bounds_->doubt_sides;
    std::vector<uint8_t> corner_sides(p_.vertexCount(), 0);
    for (uint32_t f = 0; f < sides.size(); ++f)
      if (sides[f])
        for (uint32_t w : p_.faces[f]) corner_sides[w] |= sides[f];
    std::vector<uint32_t> corners;
    std::vector<Vec3> at;
    for (uint32_t w = 0; w < p_.vertexCount(); ++w)
      if (corner_sides[w]) {
        corners.push_back(w);
        at.push_back(p_.positions[w]);
      }
    if (corners.empty()) return;
    UniformGrid grid;
    grid.build(at, {}, within);
    at = {};
    for (uint32_t v : slot_vertex_) {
      const Vec3& q = p_.positions[v];
      uint8_t near = 0;
      grid.forEachCandidate(Aabb{q, q}.inflated(within), [&](uint32_t i) {
        const uint32_t w = corners[i];
        if (squaredNorm(p_.positions[w] - q) <= within2) near |= corner_sides[w];
      });
      edge_[v] = static_cast<Flags>(edge_[v] | Flags{near} << kDoubtShift);
    }
  }

  const MergeBounds* bounds_;
  std::vector<Flags> edge_;  // per vertex (with bounds)
  // With bounds and a core (findBlindGap), per border_ index: its nearest border vertex of
  // another scan within maxGap (a border_ index, or kNoIndex) and the next vertex
  // along its border loop (a border_ index, or kNoIndex), both before merge.
  std::vector<uint32_t> gap_partner_, loop_next_;
  std::vector<Flags> created_edge_;  // per created_ (with bounds)
  const FusionProblem& p_;
  const FaceFrames& frames_;
  BoxGrid& grid_;
  HalfedgeMesh& mesh_;
  const std::vector<FaceFate>& fate_;
  const FusionOptions& o_;
  const uint32_t n_input_;
  const double max_gap2_, crease_cos_, normal_cos_, opposite_cos_;

  // Vertices on the border at the start: slot per vertex, and per slot its gaps and normal.
  std::vector<uint32_t> border_slot_, slot_vertex_;
  std::vector<uint16_t> slot_gaps_;
  std::vector<Vec3> slot_normal_;
  std::vector<uint32_t> border_;   // the ones with exactly one gap, ascending
  std::vector<Triangle> created_;  // created_[i] is mesh face n_input + i
  std::vector<CreatedKind> created_kind_;
  std::vector<const Triangle*> met_;  // the faces evaluate() meets (a member: its buffer is reused)
  std::vector<uint32_t> met_item_;    // their grid ids (with doubt)
  // The doubt evaluate() found in the clash tests since it was last cleared: the sides of the
  // faces in doubt that could have turned a candidate's outcome (placeSeed and walk read it).
  Flags clash_doubt_ = 0;
  MergeResult r_;
};

}  // namespace

MergeResult mergeBorders(const FusionProblem& problem, const FaceFrames& frames, BoxGrid& grid,
                         HalfedgeMesh& mesh, const std::vector<FaceFate>& fate,
                         const FusionOptions& options, const MergeBounds* bounds) {
  Merger m(problem, frames, grid, mesh, fate, options, bounds);
  return m.run();
}

std::vector<Aabb> mergeReach(const FusionProblem& problem, const FusionOptions& options) {
  const uint32_t n = problem.vertexCount();
  std::vector<double> longest2(n, options.max_gap * options.max_gap);
  std::vector<Aabb> ends(n);  // v and the other ends of its edges
  for (uint32_t v = 0; v < n; ++v) ends[v].extend(problem.positions[v]);
  for (const Triangle& t : problem.faces)
    for (int i = 0; i < 3; ++i) {
      const uint32_t a = t[i], b = t[(i + 1) % 3];
      const Vec3 &pa = problem.positions[a], &pb = problem.positions[b];
      const double d2 = squaredDistance(pa, pb);
      longest2[a] = std::max(longest2[a], d2);
      longest2[b] = std::max(longest2[b], d2);
      ends[a].extend(pb);
      ends[b].extend(pa);
    }
  const double around = std::sqrt(3.0) * options.min_gap;
  auto widen = [](double r) { return r * (1 + 1e-9) + 1e-12; };
  const double grow = widen(options.max_gap + around);
  for (uint32_t v = 0; v < n; ++v) {
    const Vec3& q = problem.positions[v];
    const double ball = widen(std::sqrt(longest2[v]) + around);
    Aabb& box = ends[v];
    for (int a = 0; a < 3; ++a) {
      box.lo[a] = std::max(q[a] - ball, box.lo[a] - grow);
      box.hi[a] = std::min(q[a] + ball, box.hi[a] + grow);
    }
  }
  return ends;
}

uint8_t sidesLeft(const Aabb& region, const Aabb& box) {
  uint8_t sides = 0;
  for (int a = 0; a < 3; ++a) {
    if (box.lo[a] < region.lo[a]) sides |= MergeBounds::kLow << a;
    if (box.hi[a] > region.hi[a]) sides |= MergeBounds::kHigh << a;
  }
  return sides;
}

}  // namespace meshfuse
