// Distances and intersection tests between triangles (DESIGN "core choices": exact
// triangle-to-triangle distance from segment/segment and point/triangle pairs, with a cheap
// box reject first).
#pragma once

#include "meshfuse/geometry/vec3.h"

namespace meshfuse {

struct TriangleRef {
  Vec3 a, b, c;
};

// Squared distance from p to the closest point of triangle (a, b, c) (Ericson, RTCD 5.1.5).
double pointTriangleSquaredDistance(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c);
// Squared distance between segments [p0, p1] and [q0, q1] (Ericson, RTCD 5.1.9).
double segmentSegmentSquaredDistance(const Vec3& p0, const Vec3& p1, const Vec3& q0,
                                     const Vec3& q1);
// True if segment [p, q] meets triangle (a, b, c), touching included. Parallel segments miss.
bool segmentIntersectsTriangle(const Vec3& p, const Vec3& q, const Vec3& a, const Vec3& b,
                               const Vec3& c);
// True if the two triangles share a point (non-coplanar case by edge crossing; coplanar by 2D).
bool trianglesIntersect(const TriangleRef& s, const TriangleRef& t);
// Exact squared distance between two triangles (0 when they intersect).
double triangleSquaredDistance(const TriangleRef& s, const TriangleRef& t);
// distance(s, t) <= r, faster than computing it: a pair of corners within r, then separating
// axes (the closest corners' direction, the planes, the edge normals), and only then the exact
// distances, stopping at the first witness.
bool trianglesWithin(const TriangleRef& s, const TriangleRef& t, double r);

// Zero area in floating point: the edge vectors' cross product is exactly zero (what input
// repair drops, dropZeroAreaFaces, and the mesh statistics count as degenerate).
inline bool zeroArea(const Vec3& a, const Vec3& b, const Vec3& c) {
  return cross(b - a, c - a) == Vec3{0, 0, 0};
}

// Whether an edge of the triangle is longer than max_edge (false for max_edge <= 0: no limit).
// FusionOptions::max_input_edge drops such input faces.
inline bool edgeLongerThan(const Vec3& a, const Vec3& b, const Vec3& c, double max_edge) {
  if (!(max_edge > 0)) return false;
  const double m2 = max_edge * max_edge;
  return squaredNorm(b - a) > m2 || squaredNorm(c - b) > m2 || squaredNorm(a - c) > m2;
}

// Triangle normal, unit length (zero for a degenerate triangle).
inline Vec3 triangleNormal(const Vec3& a, const Vec3& b, const Vec3& c) {
  return normalized(cross(b - a, c - a));
}

// The interiors of the two triangles, shrunk by a relative 1e-7 toward their centroids so that
// shared vertices and edges do not count, overlap: they cross in 3D, or they are nearly
// parallel (normals within `parallel_cos`, either orientation), t lies within `thickness` of
// s's plane, and their projections onto that plane overlap. The second case catches a face that
// folds onto existing surface without piercing it.
bool interiorsOverlap(const TriangleRef& s, const TriangleRef& t, double parallel_cos,
                      double thickness);

// interiorsOverlap(s, t, ...) for one s against many t: s's shrunk copy, plane and projection
// are computed once, and most t are rejected by plane distances and a projected box.
class OverlapTester {
 public:
  OverlapTester(const TriangleRef& s, double parallel_cos, double thickness);
  bool overlaps(const TriangleRef& t) const;

 private:
  TriangleRef s_;
  Vec3 n_;
  int i0_, i1_;  // projection: the two coordinates kept
  double lo_[2], hi_[2];
  double parallel_cos_, thickness_, eps_;
};

}  // namespace meshfuse
