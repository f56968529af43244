// Per-face geometry that reduce and merge both need, computed once from each face's vertices in
// a canonical rotation (lexicographically smallest position first, winding kept), so every
// derived number is the same whatever order a file lists its faces and vertices in.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <vector>

#include "meshfuse/fusion/fusion_problem.h"
#include "meshfuse/geometry/triangle_geometry.h"
#include "meshfuse/geometry/vec3.h"

namespace meshfuse {

// A face's centroid and unit normal from its corners in canonical order: the same expressions
// wherever they are computed, so every caller gets the same bits.
inline Vec3 faceCentroid(const TriangleRef& t) { return (t.a + t.b + t.c) / 3.0; }
inline Vec3 faceNormal(const TriangleRef& t) { return triangleNormal(t.a, t.b, t.c); }
// A bound on a face's size for filters that only skip what is certainly too far, never a
// decision: the largest distance from the centroid to a corner, rounded up to a float.
inline float faceRadius(const TriangleRef& t, const Vec3& centroid) {
  return floatAtOrAbove(
      std::sqrt(std::max({squaredDistance(centroid, t.a), squaredDistance(centroid, t.b),
                          squaredDistance(centroid, t.c)})));
}

// Per-face geometry in canonical order. FaceFrames::build rotates each of the problem's faces
// to its canonical rotation, in place, and remembers the rotation (one byte a face), so the
// fused output can write a kept face as its input listed it. Everything else about a face
// (box, centroid, normal, radius) is computed from its corners where it is needed rather than
// stored: on the machines measured here memory first touched costs more than the arithmetic
// (a stored 16-byte frame per face was 12 MB of the 10 bunny scans' run).
struct FaceFrames {
  // The input face f is its canonical one c started at corner r = rotation[f]:
  // (c[r], c[r + 1], c[r + 2]). Empty: not built (faces taken as listed).
  std::vector<uint8_t> rotation;
  double longest_edge = 0;
  double median_edge = 0;  // of a sample; sizes the grid cells only, never a decision

  void build(FusionProblem& problem);
  Vec3 centroid(const FusionProblem& p, uint32_t f) const { return faceCentroid(triangle(p, f)); }
  Vec3 normal(const FusionProblem& p, uint32_t f) const { return faceNormal(triangle(p, f)); }
  double radius(const FusionProblem& p, uint32_t f) const {
    const TriangleRef t = triangle(p, f);
    return faceRadius(t, faceCentroid(t));
  }
  // The face as its input listed it (the same winding, maybe another first corner).
  Triangle input(const FusionProblem& p, uint32_t f) const {
    const Triangle& c = p.faces[f];
    const uint32_t r = rotation.empty() ? 0 : rotation[f];
    return {c[r], c[(r + 1) % 3], c[(r + 2) % 3]};
  }
  static Aabb box(const FusionProblem& p, uint32_t f) {
    const Triangle& t = p.faces[f];
    return triangleBox(p.positions[t[0]], p.positions[t[1]], p.positions[t[2]]);
  }
  static TriangleRef triangle(const FusionProblem& p, uint32_t f) {
    const Triangle& t = p.faces[f];
    return {p.positions[t[0]], p.positions[t[1]], p.positions[t[2]]};
  }
  // For a loop over faces in priority order (so every face and its corners are cache misses,
  // the corners waiting on the face that names them), at its step i: asks for the face of
  // order[i + 16] and the corners of order[i + 8], whose face is in by then.
  static void prefetchAhead(const FusionProblem& p, const std::vector<uint32_t>& order, size_t i) {
    constexpr size_t kAhead = 16;
    if (i + kAhead < order.size()) __builtin_prefetch(&p.faces[order[i + kAhead]]);
    if (i + kAhead / 2 < order.size())
      for (const uint32_t v : p.faces[order[i + kAhead / 2]]) __builtin_prefetch(&p.positions[v]);
  }
};

// Cell size of the face grid reduce and merge query: 2.5 x (min gap + the median edge), the
// fastest of 1.0 .. 4.0 measured with meshfuse-bench on the bunny workloads. A speed choice
// only: no decision depends on it.
inline double faceGridCell(double min_gap, const FaceFrames& frames) {
  return std::max(2.5 * (min_gap + frames.median_edge), 1e-9);
}

// The face rotated so that its lexicographically smallest vertex comes first.
Triangle canonicalRotation(const Triangle& t, const std::vector<Vec3>& positions);

// Priority order, the total order behind every tie-break: quality (higher first), then the
// sorted vertex positions, then the scan, and the face index only for geometrically identical
// faces of one scan.
//
// An entry of the priority sort: a face and its quality's order-preserving bits, inverted so
// that ascending keys are descending qualities (-0.0 keyed as 0.0: equal keys, equal
// qualities).
// Packed to 12 bytes (a third less memory first touched than 16).
#pragma pack(push, 4)
struct PriorityEntry {
  uint64_t key;
  uint32_t face;
};
#pragma pack(pop)
static_assert(sizeof(PriorityEntry) == 12);
inline PriorityEntry priorityEntry(double quality, uint32_t face) {
  uint64_t u;
  const double q = quality + 0.0;
  std::memcpy(&u, &q, sizeof u);
  // Negatives flipped whole, positives' sign bit set.
  constexpr uint64_t kSign = uint64_t{1} << 63;
  const uint64_t ascending = (u & kSign) ? ~u : (u | kSign);
  return {~ascending, face};
}
// The quality back from an entry's key (-0.0 as 0.0).
inline double priorityEntryQuality(uint64_t key) {
  constexpr uint64_t kSign = uint64_t{1} << 63;
  const uint64_t ascending = ~key;
  const uint64_t u = (ascending & kSign) ? (ascending & ~kSign) : ~ascending;
  double q;
  std::memcpy(&q, &u, sizeof q);
  return q;
}
// Sorts the entries into priority order, in place.
void sortByPriority(std::vector<PriorityEntry>& entries, const FusionProblem& problem,
                    const FaceFrames& frames);
// The same for faces, quality(f) giving face f's quality.
template <typename QualityOf>
void sortByPriority(std::vector<uint32_t>& faces, const FusionProblem& problem,
                    const FaceFrames& frames, QualityOf&& quality) {
  std::vector<PriorityEntry> entries(faces.size());
  for (size_t i = 0; i < faces.size(); ++i) entries[i] = priorityEntry(quality(faces[i]), faces[i]);
  sortByPriority(entries, problem, frames);
  for (size_t i = 0; i < faces.size(); ++i) faces[i] = entries[i].face;
}
// The same order for two faces with the given qualities.
bool priorityBefore(const FusionProblem& problem, const FaceFrames& frames, double quality_a,
                    uint32_t a, double quality_b, uint32_t b);

}  // namespace meshfuse
