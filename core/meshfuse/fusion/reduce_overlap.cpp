#include "meshfuse/fusion/reduce_overlap.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <numbers>

#include "meshfuse/common/seconds.h"
#include "meshfuse/mesh/fan_repair.h"

namespace meshfuse {

namespace {
double cosDeg(double deg) { return std::cos(deg * std::numbers::pi / 180.0); }
}  // namespace

RedundancyTest::RedundancyTest(const FusionProblem& p, const FaceFrames& f, const FusionOptions& o)
    : problem(&p),
      frames(&f),
      min_gap(o.min_gap),
      normal_cos(cosDeg(o.normal_angle_deg)),
      opposite_cos(cosDeg(o.opposite_angle_deg)) {}

RedundancyTest::Side RedundancyTest::side(uint32_t f, uint32_t scan_f) const {
  Side s;
  s.corners = FaceFrames::triangle(*problem, f);
  s.centroid = faceCentroid(s.corners);
  s.normal = faceNormal(s.corners);
  s.radius = faceRadius(s.corners, s.centroid);
  s.scan = scan_f;
  return s;
}

bool RedundancyTest::redundant(const Side& f, uint32_t g, uint32_t scan_g) const {
  if (f.scan == scan_g) return false;
  const TriangleRef tg = FaceFrames::triangle(*problem, g);
  const Vec3 centroid_g = faceCentroid(tg);
  const double reach = min_gap + f.radius + faceRadius(tg, centroid_g);
  if (squaredDistance(f.centroid, centroid_g) > reach * reach) return false;
  if (dot(f.normal, faceNormal(tg)) < normal_cos) return false;
  const Sensor& sf = problem->sensors[f.scan];
  const Sensor& sg = problem->sensors[scan_g];
  if (sf.known() && sg.known() && dot(sf.beam(f.centroid), sg.beam(centroid_g)) < opposite_cos)
    return false;
  return trianglesWithin(f.corners, tg, min_gap);
}

bool RedundancyTest::redundant(uint32_t f, uint32_t scan_f, uint32_t g, uint32_t scan_g) const {
  if (scan_f == scan_g) return false;
  return redundant(side(f, scan_f), g, scan_g);
}

bool RedundancyTest::redundant(uint32_t f, uint32_t g) const {
  return redundant(f, problem->face_scan[f], g, problem->face_scan[g]);
}

std::vector<int64_t> ringAveraged(const HalfedgeMesh& mesh, const std::vector<Triangle>& faces,
                                  std::vector<int64_t> q, int rings) {
  if (rings <= 0) return q;
  const auto n = static_cast<uint32_t>(faces.size());
  // The ring of f is the union of its three vertex fans. Summed fan by fan, a face sharing an
  // edge with f comes twice and f itself three times, so ring sum = the three vertex sums -
  // 2 q[f] - q of each edge neighbour: a face sharing two vertices with f has that edge, and
  // is f's neighbour across it (the mesh refuses an edge of three faces, and f's flipped twin,
  // the one face that could share all three). The edge neighbours are read from the mesh in
  // every pass rather than kept (12 bytes a face of memory first touched, which costs more
  // here than reading them again).
  std::vector<uint32_t> fan_size(mesh.vertexCount(), 0);
  for (const Triangle& t : faces)
    for (uint32_t v : t) ++fan_size[v];
  std::vector<int64_t> fan_sum(mesh.vertexCount()), next(n);
  for (int pass = 0; pass < rings; ++pass) {
    std::fill(fan_sum.begin(), fan_sum.end(), 0);
    for (uint32_t f = 0; f < n; ++f)
      for (uint32_t v : faces[f]) fan_sum[v] += q[f];
    for (uint32_t f = 0; f < n; ++f) {
      const Triangle& t = faces[f];
      int64_t sum = fan_sum[t[0]] + fan_sum[t[1]] + fan_sum[t[2]] - 2 * q[f];
      int64_t count = int64_t{fan_size[t[0]]} + fan_size[t[1]] + fan_size[t[2]] - 2;
      const HalfedgeId h0 = mesh.faceHalfedge(FaceId(f));
      for (const HalfedgeId h : {h0, mesh.next(h0), mesh.prev(h0)}) {
        const uint32_t g = mesh.face(HalfedgeMesh::twin(h)).index;
        if (g != kNoIndex) {
          sum -= q[g];
          --count;
        }
      }
      next[f] = (sum + count / 2) / count;
    }
    q.swap(next);
  }
  return q;
}

double rawFaceQuality(const FusionProblem& p, const FaceFrames& /*frames: built*/, uint32_t f,
                      const QualityOptions& q) {
  const Triangle& t = p.faces[f];  // (canonical: frames built)
  return triangleQuality(p.positions[t[0]], p.positions[t[1]], p.positions[t[2]], p.sensing(t[0]),
                         p.sensing(t[1]), p.sensing(t[2]), q);
}

ReduceResult reduceOverlap(const FusionProblem& p, const FaceFrames& frames, BoxGrid& grid,
                           const std::vector<int64_t>& ring_quality, HalfedgeMesh& mesh,
                           const FusionOptions& options) {
  const uint32_t n = p.faceCount();
  ReduceResult r;
  r.fate.assign(n, FaceFate::kKept);
  const RedundancyTest test(p, frames, options);
  auto clock = std::chrono::steady_clock::now();

  // Only faces with some other scan in a nearby cell can be redundant; the rest are kept
  // untouched (invariant 2) without computing anything more for them. The set is a superset
  // and only saves work: every decision below follows the priority order (sortByPriority).
  std::vector<uint32_t> order;
  order.reserve(n);  // (only the part used is touched)
  // First from the cells around a corner (one probe for most faces): the face's box, grown by
  // the min gap, lies within that much more than the other corners' offsets from it.
  for (uint32_t f = 0; f < n; ++f) {
    const uint32_t scan = p.face_scan[f];
    const TriangleRef t = FaceFrames::triangle(p, f);
    double extent = 0;
    for (int a = 0; a < 3; ++a)
      extent = std::max({extent, std::abs(t.b[a] - t.a[a]), std::abs(t.c[a] - t.a[a])});
    const auto quick = grid.otherTagNearPoint(t.a, extent + options.min_gap, scan);
    if (quick ? *quick : grid.anyOtherTagNear(frames.box(p, f).inflated(options.min_gap), scan))
      order.push_back(f);
  }
  r.candidate_faces = order.size();
  r.seconds_candidates = lapSeconds(clock);
  auto rawQuality = [&](uint32_t f) { return rawFaceQuality(p, frames, f, options.quality); };
  // Any face's quality (the bow-tie repair compares faces with and without partners).
  auto qualityOf = [&](uint32_t f) {
    return ring_quality.empty() ? rawQuality(f)
                                : static_cast<double>(ring_quality[f]) / kQualityScale;
  };
  // The candidates' qualities go straight into the sort's entries.
  std::vector<PriorityEntry> entries(order.size());
  for (size_t i = 0; i < order.size(); ++i)
    entries[i] = priorityEntry(qualityOf(order[i]), order[i]);
  r.seconds_quality = lapSeconds(clock);
  sortByPriority(entries, p, frames);
  for (size_t i = 0; i < order.size(); ++i) order[i] = entries[i].face;
  std::vector<PriorityEntry>().swap(entries);  // (memory for the mesh below)
  r.seconds_sort = lapSeconds(clock);

  // Decided in priority order: a kept face deletes its lower-priority redundant partners that
  // are still kept (hole-free; the paper's rule deletes them whatever the face's own fate).
  // `settled`, one bit per face: set once the face has had its turn, is deleted, or is no
  // candidate, i.e. once no later query needs to test it. A query prunes such a face from the
  // grid cell it was met in. A bit per face (not a rank) keeps the set in the second-level
  // cache: the faces a query meets are read at random.
  std::vector<uint64_t> settled((n + 63) / 64, ~uint64_t{0});
  auto isSettled = [&](uint32_t f) { return (settled[f >> 6] >> (f & 63)) & 1; };
  auto settle = [&](uint32_t f) { settled[f >> 6] |= uint64_t{1} << (f & 63); };
  for (uint32_t f : order) settled[f >> 6] &= ~(uint64_t{1} << (f & 63));
  const bool hole_free = options.reduce_rule == ReduceRule::kHoleFree;
  // A query first collects the unsettled faces it meets, asking for their corners' ids as it goes,
  // and tests them two queries later: in between, the next query scans the grid and the one
  // after asks for its faces' corners, so the ids' and corners' cache misses overlap with
  // other work instead of stalling the tests. A scan ahead of its face's turn is a guess: the
  // face may be deleted by the tests still pending (then its scan is dropped), and a face it
  // met may be settled by them (then it is skipped), so the tests are exactly those of
  // deciding one face at a time. (A face deleted here loses the entry it was met by, if no prune
  // has moved it since; its other entries stay until a query meets them, and until then the
  // queries whose cells hold them scan past them.)
  constexpr size_t kDepth = 3;  // scanned, corners asked for, tested
  std::array<std::vector<BoxGrid::Hit>, kDepth> met;
  std::array<bool, kDepth> scanned{};
  for (size_t i = 0; i < order.size() + kDepth - 1; ++i) {
    if (i < order.size()) {
      frames.prefetchAhead(p, order, i);  // the query faces' own data (priority order: misses)
      const uint32_t f = order[i];
      std::vector<BoxGrid::Hit>& hits = met[i % kDepth];
      hits.clear();
      // (At its turn a face is settled only if deleted.)
      scanned[i % kDepth] = !(hole_free && isSettled(f));
      if (scanned[i % kDepth])
        grid.pruneOverlapping(frames.box(p, f).inflated(options.min_gap), p.face_scan[f],
                              [&](BoxGrid::Hit it) {
                                if (isSettled(it.id)) return false;
                                __builtin_prefetch(&p.faces[it.id]);
                                hits.push_back(it);
                                return true;
                              });
    }
    if (i >= 1 && i - 1 < order.size() && scanned[(i - 1) % kDepth])
      for (const BoxGrid::Hit& it : met[(i - 1) % kDepth])
        for (const uint32_t v : p.faces[it.id]) __builtin_prefetch(&p.positions[v]);
    if (i < kDepth - 1 || !scanned[(i - 2) % kDepth]) continue;
    const uint32_t f = order[i - 2];
    if (hole_free && isSettled(f)) continue;
    settle(f);
    const std::vector<BoxGrid::Hit>& tested = met[(i - 2) % kDepth];
    if (tested.empty()) continue;
    const RedundancyTest::Side side = test.side(f, p.face_scan[f]);
    for (const BoxGrid::Hit& it : tested) {
      if (isSettled(it.id)) continue;
      ++r.redundant_pairs_tested;
      if (test.redundant(side, it.id, it.tag)) {
        settle(it.id);
        grid.removeMet(it);
        r.fate[it.id] = FaceFate::kRedundant;
        ++r.deleted_redundant;
      }
    }
  }
  r.seconds_decide = lapSeconds(clock);

  // The half-edge mesh of the faces kept. Given the mesh of all faces, the deleted ones leave
  // it. Given an empty one, it is built of the kept faces in face order (deleted ones are
  // tombstones: face ids stay face indices), rather than taken from the whole input with the
  // deleted faces removed: a third of the size for the 10 bunny scans, in memory the steps
  // above have freed. Faces of a manifold input, added in any order, are all accepted; if one
  // were refused anyway, the mesh is made the other way.
  grid.release();  // (its memory is the mesh's then; merge builds its own grid)
  const bool whole = mesh.faceCount() == n;
  bool refused = false;
  if (!whole) {
    const uint32_t kept = n - static_cast<uint32_t>(r.deleted_redundant);
    mesh.reset(p.vertexCount());
    mesh.reserve(n + kept / 4, size_t{kept} * 7 / 2);  // room for merge's faces
    for (uint32_t f = 0; f < n && !refused; ++f) {
      const Triangle& t = p.faces[f];
      if (r.fate[f] != FaceFate::kKept)
        mesh.addDeletedFace();
      else
        refused = !mesh.addFace(VertexId(t[0]), VertexId(t[1]), VertexId(t[2])).face.valid();
    }
    if (refused) {
      mesh.reset(p.vertexCount());
      for (const Triangle& t : p.faces)
        mesh.addFace(VertexId(t[0]), VertexId(t[1]), VertexId(t[2]));
    }
  }
  if (whole || refused)
    for (uint32_t f = 0; f < n; ++f)
      if (r.fate[f] != FaceFate::kKept) mesh.removeFace(FaceId(f));
  // Then vertices left with several fans keep the largest (ties:
  // the fan holding the face first in priority order, every face's quality computed for it, so
  // the choice depends on the data only - not on which faces happened to be candidates), in
  // rounds decided from each round's start.
  // `examine` lists each vertex once (marked in `listed`).
  std::vector<uint32_t> examine;
  std::vector<uint8_t> listed(p.vertexCount(), 0);
  auto list = [&](uint32_t v) {
    if (!listed[v]) {
      listed[v] = 1;
      examine.push_back(v);
    }
  };
  for (uint32_t f = 0; f < n; ++f)
    if (r.fate[f] != FaceFate::kKept)
      for (uint32_t v : p.faces[f]) list(v);
  auto before = [&](uint32_t a, uint32_t b) {
    return priorityBefore(p, frames, qualityOf(a), a, qualityOf(b), b);
  };
  std::vector<uint32_t> drop;
  while (!examine.empty()) {
    drop.clear();
    for (uint32_t v : examine) {
      listed[v] = 0;
      if (mesh.borderGapCount(VertexId(v)) < 2) continue;
      const auto fans = fansAt(mesh, VertexId(v));
      if (fans.size() < 2) continue;
      size_t keep = 0;
      uint32_t keep_best = kNoIndex;
      for (size_t k = 0; k < fans.size(); ++k) {
        uint32_t best = fans[k][0].index;
        for (FaceId f : fans[k])
          if (before(f.index, best)) best = f.index;
        if (k == 0 || fans[k].size() > fans[keep].size() ||
            (fans[k].size() == fans[keep].size() && before(best, keep_best))) {
          keep = k;
          keep_best = best;
        }
      }
      for (size_t k = 0; k < fans.size(); ++k)
        if (k != keep)
          for (FaceId f : fans[k]) drop.push_back(f.index);
    }
    std::sort(drop.begin(), drop.end());
    drop.erase(std::unique(drop.begin(), drop.end()), drop.end());
    examine.clear();
    for (uint32_t f : drop) {
      mesh.removeFace(FaceId(f));
      r.fate[f] = FaceFate::kBowTie;
      ++r.dropped_bow_tie;
      for (uint32_t v : p.faces[f]) list(v);
    }
  }
  r.seconds_repair = lapSeconds(clock);
  r.order = std::move(order);
  return r;
}

}  // namespace meshfuse
