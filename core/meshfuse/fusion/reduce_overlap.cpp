#include "meshfuse/fusion/reduce_overlap.h"
#include "meshfuse/common/huge_pages.h"

#include <algorithm>
#include <cmath>
#include <numbers>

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

bool RedundancyTest::sameSide(uint32_t f, uint32_t g) const {
  if (dot(frames->normal[f], frames->normal[g]) < normal_cos) return false;
  const Sensor& sf = problem->sensors[problem->face_scan[f]];
  const Sensor& sg = problem->sensors[problem->face_scan[g]];
  if (sf.known() && sg.known() &&
      dot(sf.beam(frames->centroid[f]), sg.beam(frames->centroid[g])) < opposite_cos)
    return false;
  return true;
}

bool RedundancyTest::redundant(uint32_t f, uint32_t g) const {
  if (problem->face_scan[f] == problem->face_scan[g]) return false;
  const double reach = min_gap + frames->radius[f] + frames->radius[g];
  if (squaredDistance(frames->centroid[f], frames->centroid[g]) > reach * reach) return false;
  if (!sameSide(f, g)) return false;
  return trianglesWithin(frames->triangle(*problem, f), frames->triangle(*problem, g), min_gap);
}

namespace {

// The faces sharing a vertex with f (f included), each once; `stamp` (one entry per face,
// never holding f + 1 on entry) marks the ones listed.
void closedRing(const FusionProblem& p, const HalfedgeMesh& mesh, uint32_t f,
                std::vector<uint32_t>& stamp, std::vector<uint32_t>& out) {
  out.clear();
  for (uint32_t v : p.faces[f]) {
    const HalfedgeId start = mesh.outgoing(VertexId(v));
    if (!start.valid()) continue;
    HalfedgeId h = start;
    do {
      if (!mesh.isBorder(h)) {
        const uint32_t g = mesh.face(h).index;
        if (stamp[g] != f + 1) {
          stamp[g] = f + 1;
          out.push_back(g);
        }
      }
      h = mesh.nextOutgoing(h);
    } while (h != start);
  }
}

// quality[f] for every f of `faces`: the raw quality averaged `rings` times over closed vertex
// rings. Faces up to `rings` rings away get a raw quality first (only they are needed). Sums
// are exact in fixed point (2^-40), so the result does not depend on face numbering or on the
// order a ring is walked in. Each ring is found once and kept for the passes.
template <class Raw>
void smoothQuality(const FusionProblem& p, const HalfedgeMesh& mesh,
                   const std::vector<uint32_t>& faces, int rings, const Raw& raw,
                   std::vector<double>& quality) {
  const uint32_t n = p.faceCount();
  constexpr double kScale = 1099511627776.0;  // 2^40
  // level[g]: rings from the nearest candidate (0 for candidates), kUnseen beyond `rings`.
  constexpr uint8_t kUnseen = 255;
  std::vector<uint8_t> level(n, kUnseen);
  // Faces of level < rings in visiting order, with their rings (CSR).
  std::vector<uint32_t> inner, ring_begin{0}, ring_faces, all = faces, frontier = faces, next,
                                                               ring;
  std::vector<uint32_t> stamp(n, 0);
  ring_faces.reserve(faces.size() * 14);
  for (uint32_t f : faces) level[f] = 0;
  for (int k = 1; k <= rings; ++k) {
    next.clear();
    for (uint32_t f : frontier) {
      closedRing(p, mesh, f, stamp, ring);
      inner.push_back(f);
      ring_faces.insert(ring_faces.end(), ring.begin(), ring.end());
      ring_begin.push_back(static_cast<uint32_t>(ring_faces.size()));
      for (uint32_t g : ring)
        if (level[g] == kUnseen) {
          level[g] = static_cast<uint8_t>(k);
          next.push_back(g);
          all.push_back(g);
        }
    }
    frontier.swap(next);
  }
  std::vector<int64_t> q(n, 0), smoothed(inner.size(), 0);
  for (uint32_t f : all) q[f] = std::llround(raw(f) * kScale);
  // Pass k averages the faces within rings - k of a candidate: what the next pass reads.
  for (int pass = 1; pass <= rings; ++pass) {
    for (size_t i = 0; i < inner.size(); ++i) {
      if (level[inner[i]] > rings - pass) continue;
      int64_t sum = 0;
      for (uint32_t j = ring_begin[i]; j < ring_begin[i + 1]; ++j) sum += q[ring_faces[j]];
      const auto count = static_cast<int64_t>(ring_begin[i + 1] - ring_begin[i]);
      smoothed[i] = (sum + count / 2) / count;  // q >= 0: rounds to nearest
    }
    for (size_t i = 0; i < inner.size(); ++i)
      if (level[inner[i]] <= rings - pass) q[inner[i]] = smoothed[i];
  }
  for (uint32_t f : faces) quality[f] = static_cast<double>(q[f]) / kScale;
}

}  // namespace

ReduceResult reduceOverlap(const FusionProblem& p, const FaceFrames& frames, BoxGrid& grid,
                           HalfedgeMesh& mesh, const FusionOptions& options) {
  const uint32_t n = p.faceCount();
  ReduceResult r;
  reserveHuge(r.quality, n);
  r.fate.assign(n, FaceFate::kKept);
  r.quality.assign(n, 0.0);
  const RedundancyTest test(p, frames, options);

  // Only faces with some other scan in a nearby cell can be redundant; the rest are kept
  // untouched (invariant 2) without computing anything more for them. The set is a superset
  // and only saves work: every decision below follows the priority order (sortByPriority).
  std::vector<uint32_t> order;
  for (uint32_t f = 0; f < n; ++f)
    if (grid.anyOtherTagNear(frames.box(p, f).inflated(options.min_gap), p.face_scan[f]))
      order.push_back(f);
  r.candidate_faces = order.size();
  auto rawQuality = [&](uint32_t f) {
    const Triangle& t = frames.canonical[f];
    return triangleQuality(p.positions[t[0]], p.positions[t[1]], p.positions[t[2]],
                           p.sensing(t[0]), p.sensing(t[1]), p.sensing(t[2]), options.quality);
  };
  if (options.quality_rings <= 0) {
    for (uint32_t f : order) r.quality[f] = rawQuality(f);
  } else {
    smoothQuality(p, mesh, order, options.quality_rings, rawQuality, r.quality);
  }
  sortByPriority(order, p, frames, r.quality);
  std::vector<uint32_t> rank(n, kNoIndex);
  for (uint32_t i = 0; i < order.size(); ++i) rank[order[i]] = i;

  const bool hole_free = options.reduce_rule == ReduceRule::kHoleFree;
  for (uint32_t f : order) {
    if (hole_free && r.fate[f] != FaceFate::kKept) continue;
    const uint32_t scan = p.face_scan[f];
    const uint32_t rf = rank[f];
    // Faces are decided in priority order, so a face of higher priority than f, or one already
    // deleted, matters to no later query: it is pruned from the grid when met.
    grid.pruneOverlapping(frames.box(p, f).inflated(options.min_gap), scan,
                          [&](const BoxGrid::Item& it) {
                            const uint32_t g = it.id;
                            if (rank[g] <= rf || r.fate[g] != FaceFate::kKept) return false;
                            ++r.redundant_pairs_tested;
                            if (test.redundant(f, g)) {
                              r.fate[g] = FaceFate::kRedundant;
                              ++r.deleted_redundant;
                              return false;
                            }
                            return true;
                          });
  }

  // Deleted faces leave the mesh; then vertices left with several fans keep the largest (ties:
  // the fan holding the face of best rank), in rounds decided from each round's start.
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
    if (r.fate[f] != FaceFate::kKept) {
      mesh.removeFace(FaceId(f));
      for (uint32_t v : p.faces[f]) list(v);
    }
  // Faces without a priority are far from other scans, where no bow-tie comes from reduce.
  auto repairRank = [&](FaceId f) {
    return rank[f.index] != kNoIndex ? rank[f.index] : n + f.index;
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
      uint32_t keep_rank = kNoIndex;
      for (size_t k = 0; k < fans.size(); ++k) {
        uint32_t best = kNoIndex;
        for (FaceId f : fans[k]) best = std::min(best, repairRank(f));
        if (k == 0 || fans[k].size() > fans[keep].size() ||
            (fans[k].size() == fans[keep].size() && best < keep_rank)) {
          keep = k;
          keep_rank = best;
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
  return r;
}

}  // namespace meshfuse
