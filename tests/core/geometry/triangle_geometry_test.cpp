// Triangle geometry against oracles: dense sampling and independent closed forms for the
// distances, CGAL's exact do_intersect for the intersection test, and hand-drawn cases for
// interiorsOverlap.
//
// Tolerance: trianglesIntersect works in floating point and treats t as coplanar with s when
// its vertices are within 1e-12 x (longest edge) of s's plane. Where the answer hinges on
// rounding, that is for triangles coplanar only up to rounding (say, both lying in a rotated
// plane) or touching at a point that is not representable (a vertex placed "on" an edge by a
// rounded interpolation), it may differ from CGAL's exact answer, and such cases are not
// generated here. Everything else must agree exactly: generic random pairs, configurations
// built with a margin of 1e-9 or more against unit-size triangles, and exact touching (shared
// vertices and edges, vertices at dyadic points of the other triangle, exactly coplanar
// triangles in an axis plane), where the implementation turns out to be exact too.
#include "meshfuse/geometry/triangle_geometry.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "support/mesh_oracles.h"

namespace meshfuse {
namespace {

using testing::cgalTrianglesIntersect;

Vec3 randomPoint(std::mt19937_64& rng, double lo, double hi) {
  std::uniform_real_distribution<double> d(lo, hi);
  return {d(rng), d(rng), d(rng)};
}
double uniform(std::mt19937_64& rng, double lo, double hi) {
  return std::uniform_real_distribution<double>(lo, hi)(rng);
}
Vec3 randomUnit(std::mt19937_64& rng) {
  while (true) {
    const Vec3 v = randomPoint(rng, -1, 1);
    const double n = norm(v);
    if (n > 0.1 && n <= 1) return v / n;
  }
}
double longestEdge(const Vec3& a, const Vec3& b, const Vec3& c) {
  return std::sqrt(std::max({squaredDistance(a, b), squaredDistance(b, c), squaredDistance(c, a)}));
}

// --- Independent closed forms -----------------------------------------------------------------

double pointSegmentSq(const Vec3& p, const Vec3& a, const Vec3& b) {
  const Vec3 d = b - a;
  const double len2 = dot(d, d);
  if (len2 == 0) return squaredDistance(p, a);
  const double t = std::clamp(dot(p - a, d) / len2, 0.0, 1.0);
  return squaredDistance(p, a + d * t);
}

// Projection onto the plane when it falls inside, else the nearest edge.
double pointTriangleOracle(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c) {
  const double edges =
      std::min({pointSegmentSq(p, a, b), pointSegmentSq(p, b, c), pointSegmentSq(p, c, a)});
  const Vec3 n = cross(b - a, c - a);
  const double n2 = dot(n, n);
  if (n2 == 0) return edges;
  const double h = dot(p - a, n);
  const Vec3 q = p - n * (h / n2);
  const bool inside = dot(cross(b - a, q - a), n) >= 0 && dot(cross(c - b, q - b), n) >= 0 &&
                      dot(cross(a - c, q - c), n) >= 0;
  return inside ? std::min(edges, h * h / n2) : edges;
}

// min over s of the distance from P(s) to segment q: convex in s, so a ternary search finds it.
double segmentSegmentOracle(const Vec3& p0, const Vec3& p1, const Vec3& q0, const Vec3& q1) {
  auto f = [&](double s) { return pointSegmentSq(p0 + (p1 - p0) * s, q0, q1); };
  double lo = 0, hi = 1;
  for (int i = 0; i < 200; ++i) {
    const double m1 = lo + (hi - lo) / 3, m2 = hi - (hi - lo) / 3;
    if (f(m1) < f(m2))
      hi = m2;
    else
      lo = m1;
  }
  return std::min({f(lo), f(hi), f(0), f(1)});
}

// --- Dense samples ----------------------------------------------------------------------------

std::vector<Vec3> sampleTriangle(const Vec3& a, const Vec3& b, const Vec3& c, int n) {
  std::vector<Vec3> out;
  out.reserve(size_t(n + 1) * size_t(n + 2) / 2);
  for (int i = 0; i <= n; ++i)
    for (int j = 0; i + j <= n; ++j)
      out.push_back(a + (b - a) * (double(i) / n) + (c - a) * (double(j) / n));
  return out;
}
std::vector<Vec3> sampleSegment(const Vec3& a, const Vec3& b, int n) {
  std::vector<Vec3> out;
  for (int i = 0; i <= n; ++i) out.push_back(a + (b - a) * (double(i) / n));
  return out;
}
// Squared distance from p to the nearest of the triangle's samples (without storing them).
double sampledPointTriangleSq(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c, int n) {
  double best = 1e300;
  for (int i = 0; i <= n; ++i)
    for (int j = 0; i + j <= n; ++j)
      best = std::min(
          best, squaredDistance(p, a + (b - a) * (double(i) / n) + (c - a) * (double(j) / n)));
  return best;
}
double minSq(const std::vector<Vec3>& xs, const std::vector<Vec3>& ys) {
  double best = 1e300;
  for (const Vec3& x : xs)
    for (const Vec3& y : ys) best = std::min(best, squaredDistance(x, y));
  return best;
}

// --- pointTriangleSquaredDistance -------------------------------------------------------------

struct PointCase {
  Vec3 p, a, b, c;
  const char* kind;
};

std::vector<PointCase> pointCases(std::mt19937_64& rng, int per_kind) {
  std::vector<PointCase> cases;
  for (int i = 0; i < per_kind; ++i) {
    const Vec3 a = randomPoint(rng, -1, 1), b = randomPoint(rng, -1, 1),
               c = randomPoint(rng, -1, 1);
    const double u = uniform(rng, -0.5, 1.5), v = uniform(rng, -0.5, 1.5);
    const Vec3 n = normalized(cross(b - a, c - a));
    cases.push_back({randomPoint(rng, -2, 2), a, b, c, "random"});
    cases.push_back({a + (b - a) * u + (c - a) * v, a, b, c, "in the plane"});
    cases.push_back(
        {a + (b - a) * u + (c - a) * v + n * uniform(rng, -1, 1), a, b, c, "above the plane"});
    const double t = uniform(rng, 0, 1);
    cases.push_back({a + (b - a) * t, a, b, c, "on edge ab"});
    cases.push_back({c + (a - c) * t, a, b, c, "on edge ca"});
    cases.push_back({b, a, b, c, "on vertex b"});
    cases.push_back({b + (c - b) * t + n * uniform(rng, -1, 1), a, b, c, "over edge bc"});
    // Degenerate triangles: two equal vertices, three collinear, all equal.
    cases.push_back({randomPoint(rng, -2, 2), a, a, c, "a == b"});
    cases.push_back({randomPoint(rng, -2, 2), a, c, c, "b == c"});
    cases.push_back(
        {randomPoint(rng, -2, 2), a, b, a + (b - a) * uniform(rng, -1, 2), "collinear"});
    cases.push_back({randomPoint(rng, -2, 2), a, a, a, "a point"});
    // Thin and tiny triangles.
    cases.push_back({randomPoint(rng, -2, 2), a, b, a + (b - a) * 0.5 + n * 1e-7, "sliver"});
    cases.push_back({a + randomPoint(rng, -1e-6, 1e-6), a, a + randomPoint(rng, -1e-6, 1e-6),
                     a + randomPoint(rng, -1e-6, 1e-6), "tiny"});
  }
  return cases;
}

TEST(PointTriangleDistance, MatchesClosedFormAndSampling) {
  std::mt19937_64 rng(11);
  const std::vector<PointCase> cases = pointCases(rng, 300);
  ASSERT_GT(cases.size(), 3000u);
  constexpr int kSamples = 120;
  for (const PointCase& k : cases) {
    SCOPED_TRACE(k.kind);
    const double d2 = pointTriangleSquaredDistance(k.p, k.a, k.b, k.c);
    ASSERT_TRUE(std::isfinite(d2) && d2 >= 0) << d2;
    const double d = std::sqrt(d2);
    const double scale = longestEdge(k.a, k.b, k.c) + norm(k.p - k.a);
    const double tol = 1e-9 * std::max(scale, 1e-6);
    EXPECT_NEAR(d, std::sqrt(pointTriangleOracle(k.p, k.a, k.b, k.c)), tol);
    const double sampled = std::sqrt(sampledPointTriangleSq(k.p, k.a, k.b, k.c, kSamples));
    EXPECT_GE(sampled, d - tol);
    EXPECT_LE(sampled, d + longestEdge(k.a, k.b, k.c) / kSamples + tol);
    if (HasFailure()) return;
  }
}

TEST(PointTriangleDistance, ExactValues) {
  const Vec3 a{0, 0, 0}, b{2, 0, 0}, c{0, 2, 0};
  EXPECT_EQ(pointTriangleSquaredDistance({0.5, 0.5, 3}, a, b, c), 9.0);  // above the interior
  EXPECT_EQ(pointTriangleSquaredDistance({-1, -1, 0}, a, b, c), 2.0);    // vertex region a
  EXPECT_EQ(pointTriangleSquaredDistance({3, 0, 1}, a, b, c), 2.0);      // vertex region b
  EXPECT_EQ(pointTriangleSquaredDistance({1, -2, 0}, a, b, c), 4.0);     // edge region ab
  EXPECT_EQ(pointTriangleSquaredDistance({2, 2, 0}, a, b, c), 2.0);      // edge region bc
  EXPECT_EQ(pointTriangleSquaredDistance({1, 0, 0}, a, b, c), 0.0);      // on edge ab
  EXPECT_EQ(pointTriangleSquaredDistance({1, 1, 0}, a, b, c), 0.0);      // on edge bc
  EXPECT_EQ(pointTriangleSquaredDistance(c, a, b, c), 0.0);
  // Degenerate: a == b, the triangle is segment a-c.
  EXPECT_EQ(pointTriangleSquaredDistance({0, 1, 1}, a, a, c), 1.0);
  EXPECT_EQ(pointTriangleSquaredDistance({1, 3, 0}, a, a, c), 2.0);
  EXPECT_EQ(pointTriangleSquaredDistance({0, 1, 1}, c, a, a), 1.0);
  // Collinear a, b, c on the x axis.
  EXPECT_EQ(pointTriangleSquaredDistance({1.5, 1, 0}, a, {1, 0, 0}, b), 1.0);
  EXPECT_EQ(pointTriangleSquaredDistance({3, 0, 0}, a, b, {1, 0, 0}), 1.0);
}

// --- segmentSegmentSquaredDistance ------------------------------------------------------------

struct SegmentCase {
  Vec3 p0, p1, q0, q1;
  const char* kind;
};

std::vector<SegmentCase> segmentCases(std::mt19937_64& rng, int per_kind) {
  std::vector<SegmentCase> cases;
  for (int i = 0; i < per_kind; ++i) {
    const Vec3 p0 = randomPoint(rng, -1, 1), p1 = randomPoint(rng, -1, 1);
    const Vec3 q0 = randomPoint(rng, -1, 1), q1 = randomPoint(rng, -1, 1);
    const Vec3 d = p1 - p0;
    cases.push_back({p0, p1, q0, q1, "random"});
    cases.push_back({p0, p0, q0, q1, "first is a point"});
    cases.push_back({p0, p1, q1, q1, "second is a point"});
    cases.push_back({p0, p0, q0, q0, "two points"});
    const Vec3 off = randomPoint(rng, -0.5, 0.5);
    const double s0 = uniform(rng, -1.5, 1.5), s1 = uniform(rng, -1.5, 1.5);
    cases.push_back({p0, p1, p0 + d * s0 + off, p0 + d * s1 + off, "parallel"});
    cases.push_back({p0, p1, p0 + d * s0, p0 + d * s1, "collinear"});
    cases.push_back({p0, p1, p1 + d * uniform(rng, 0, 1), p1 + d * 2, "collinear disjoint"});
    const Vec3 x = p0 + d * uniform(rng, 0, 1);
    const Vec3 e = randomPoint(rng, -1, 1);
    cases.push_back({p0, p1, x - e * uniform(rng, 0, 1), x + e * uniform(rng, 0, 1), "crossing"});
    cases.push_back({p0, p1, x + e * uniform(rng, 0.1, 1), x + e * uniform(rng, 1.1, 2),
                     "meeting the line outside"});
    for (double tilt : {1e-4, 1e-7, 1e-10}) {
      const Vec3 dd = d + randomUnit(rng) * (tilt * norm(d));
      const Vec3 start = p0 + d * s0 + off * uniform(rng, 0, 1);
      cases.push_back({p0, p1, start, start + dd * (s1 - s0), "nearly parallel"});
    }
    cases.push_back({p0, p1, p1, q1, "sharing an endpoint"});
  }
  return cases;
}

TEST(SegmentSegmentDistance, MatchesTernarySearchAndSampling) {
  std::mt19937_64 rng(12);
  const std::vector<SegmentCase> cases = segmentCases(rng, 250);
  ASSERT_GT(cases.size(), 3000u);
  constexpr int kSamples = 150;
  for (const SegmentCase& k : cases) {
    SCOPED_TRACE(k.kind);
    const double d2 = segmentSegmentSquaredDistance(k.p0, k.p1, k.q0, k.q1);
    ASSERT_TRUE(std::isfinite(d2) && d2 >= 0) << d2;
    const double d = std::sqrt(d2);
    const double tol = 1e-9 * (1 + norm(k.p1 - k.p0) + norm(k.q1 - k.q0));
    EXPECT_NEAR(d, std::sqrt(segmentSegmentOracle(k.p0, k.p1, k.q0, k.q1)), tol);
    // The distance is symmetric in the two segments and in their directions.
    EXPECT_NEAR(d, std::sqrt(segmentSegmentSquaredDistance(k.q1, k.q0, k.p0, k.p1)), tol);
    const double sampled =
        std::sqrt(minSq(sampleSegment(k.p0, k.p1, kSamples), sampleSegment(k.q0, k.q1, kSamples)));
    EXPECT_GE(sampled, d - tol);
    EXPECT_LE(sampled, d + (norm(k.p1 - k.p0) + norm(k.q1 - k.q0)) / kSamples + tol);
    if (HasFailure()) return;
  }
}

TEST(SegmentSegmentDistance, ExactValues) {
  const Vec3 o{0, 0, 0}, x{1, 0, 0};
  EXPECT_EQ(segmentSegmentSquaredDistance(o, x, {0.5, -1, 2}, {0.5, 1, 2}), 4.0);  // skew
  EXPECT_EQ(segmentSegmentSquaredDistance(o, x, {0.5, -1, 0}, {0.5, 1, 0}), 0.0);  // crossing
  EXPECT_EQ(segmentSegmentSquaredDistance(o, x, {0, 1, 0}, {1, 1, 0}), 1.0);       // parallel
  EXPECT_EQ(segmentSegmentSquaredDistance(o, x, {2, 0, 0}, {3, 0, 0}), 1.0);       // collinear gap
  EXPECT_EQ(segmentSegmentSquaredDistance(o, x, {0.5, 0, 0}, {3, 0, 0}), 0.0);     // overlap
  EXPECT_EQ(segmentSegmentSquaredDistance(o, x, {3, 0, 0}, {2, 0, 0}), 1.0);
  EXPECT_EQ(segmentSegmentSquaredDistance(o, o, {0, 2, 0}, {1, 2, 0}), 4.0);  // point
  EXPECT_EQ(segmentSegmentSquaredDistance(o, o, x, x), 1.0);                  // two points
  EXPECT_EQ(segmentSegmentSquaredDistance(o, x, {2, 1, 0}, {3, 5, 0}), 2.0);  // endpoints
}

// --- segmentIntersectsTriangle ----------------------------------------------------------------

TEST(SegmentIntersectsTriangle, HandCases) {
  const Vec3 a{0, 0, 0}, b{4, 0, 0}, c{0, 4, 0};
  EXPECT_TRUE(segmentIntersectsTriangle({1, 1, -1}, {1, 1, 1}, a, b, c));
  EXPECT_TRUE(segmentIntersectsTriangle({1, 1, 1}, {1, 1, -1}, a, b, c));
  EXPECT_TRUE(segmentIntersectsTriangle({1, 1, 0}, {1, 1, 1}, a, b, c));  // endpoint touches
  EXPECT_FALSE(segmentIntersectsTriangle({1, 1, 0.5}, {1, 1, 1}, a, b, c));
  EXPECT_FALSE(segmentIntersectsTriangle({3, 3, -1}, {3, 3, 1}, a, b, c));  // beside the face
  EXPECT_FALSE(segmentIntersectsTriangle({-1, 1, 0}, {5, 1, 0}, a, b, c));  // in the plane
}

// --- trianglesIntersect vs CGAL ---------------------------------------------------------------

struct Pair {
  TriangleRef s, t;
};

Pair randomPair(std::mt19937_64& rng) {
  return {{randomPoint(rng, 0, 1), randomPoint(rng, 0, 1), randomPoint(rng, 0, 1)},
          {randomPoint(rng, 0, 1), randomPoint(rng, 0, 1), randomPoint(rng, 0, 1)}};
}

// A point of s at barycentric (u, v, 1 - u - v).
Vec3 at(const TriangleRef& s, double u, double v) { return s.a * u + s.b * v + s.c * (1 - u - v); }
Vec3 normalOf(const TriangleRef& s) { return triangleNormal(s.a, s.b, s.c); }

// Well-shaped random triangle around the origin, unit size.
TriangleRef randomFatTriangle(std::mt19937_64& rng) {
  while (true) {
    const TriangleRef s{randomPoint(rng, -1, 1), randomPoint(rng, -1, 1), randomPoint(rng, -1, 1)};
    const double area2 = norm(cross(s.b - s.a, s.c - s.a));
    if (area2 > 0.3 * std::pow(longestEdge(s.a, s.b, s.c), 2)) return s;
  }
}

// Configurations with a clear answer, built around a well-shaped s.
std::vector<Pair> clearPairs(std::mt19937_64& rng, int per_kind) {
  std::vector<Pair> out;
  for (int i = 0; i < per_kind; ++i) {
    const TriangleRef s = randomFatTriangle(rng);
    const Vec3 n = normalOf(s);
    // t hovering over s by a margin, or dipping through s's interior by a margin.
    for (double margin : {1e-3, 1e-6, 1e-9}) {
      const Vec3 p = at(s, uniform(rng, 0.15, 0.7), uniform(rng, 0.15, 0.3));
      const Vec3 l1 = randomUnit(rng) * 0.3, l2 = randomUnit(rng) * 0.3;
      const Vec3 up1 = n * uniform(rng, 0.3, 1), up2 = n * uniform(rng, 0.3, 1);
      out.push_back({s, {p + n * margin, p + n * margin + l1 + up1, p + n * margin + l2 + up2}});
      // Dipping: the crossing stays within ~margin of p, far inside s.
      out.push_back({s, {p - n * margin, p + l1 * 0.01 + up1, p + l2 * 0.01 + up2}});
      // Both sides flipped.
      out.push_back({s, {p - n * margin, p - n * margin + l1 - up1, p - n * margin + l2 - up2}});
    }
    // A vertex of t dipping just inside or just outside one edge of s (in-plane margin 1e-5,
    // depth 1e-9: the crossing moves by ~1e-9 only).
    for (double side : {-1.0, 1.0}) {
      const Vec3 e0 = s.a, e1 = s.b;
      const Vec3 q = e0 + (e1 - e0) * uniform(rng, 0.2, 0.8);
      Vec3 out_dir = normalized(cross(e1 - e0, n));  // in-plane, away from s (s is CCW about n)
      if (dot(out_dir, s.c - q) > 0) out_dir = -out_dir;
      const Vec3 p = q + out_dir * (1e-5 * side);
      const Vec3 l1 = out_dir * 0.3 + randomUnit(rng) * 0.05, l2 = out_dir * 0.3 - n * 0.01;
      out.push_back({s, {p - n * 1e-9, p + l1 + n * 0.5, p + l2 + n * 0.4}});
      // An edge of t crossing s's plane just inside / outside edge e0-e1, the rest outward.
      const Vec3 w = n * uniform(rng, 0.1, 0.5);
      const Vec3 along = normalized(e1 - e0) * uniform(rng, -0.2, 0.2);
      out.push_back(
          {s, {p + w + along, p - w - along, q + out_dir * 0.8 + n * uniform(rng, -0.3, 0.3)}});
    }
    // Coplanar (exactly: the z = 0.25 plane), overlapping or disjoint; and triangles in the
    // planes x = -0.5 and y = 0.75 so that every projection axis is used.
    for (int axis = 0; axis < 3; ++axis) {
      const double level = axis == 0 ? -0.5 : (axis == 1 ? 0.75 : 0.25);
      auto flat = [&]() {
        Vec3 v = randomPoint(rng, -1, 1);
        v[axis] = level;
        return v;
      };
      out.push_back({{flat(), flat(), flat()}, {flat(), flat(), flat()}});
    }
  }
  return out;
}

TEST(TrianglesIntersect, AgreesWithCgalOnRandomPairs) {
  std::mt19937_64 rng(13);
  int hits = 0;
  for (int i = 0; i < 4000; ++i) {
    const Pair p = randomPair(rng);
    const bool expected = cgalTrianglesIntersect(p.s, p.t);
    hits += expected;
    ASSERT_EQ(trianglesIntersect(p.s, p.t), expected) << "pair " << i;
    ASSERT_EQ(trianglesIntersect(p.t, p.s), expected) << "pair " << i << " swapped";
  }
  // Both answers occur often.
  EXPECT_GT(hits, 400);
  EXPECT_LT(hits, 3600);
}

TEST(TrianglesIntersect, AgreesWithCgalOnClearNearMisses) {
  std::mt19937_64 rng(14);
  const std::vector<Pair> pairs = clearPairs(rng, 250);
  ASSERT_GT(pairs.size(), 3000u);
  int hits = 0;
  for (size_t i = 0; i < pairs.size(); ++i) {
    const Pair& p = pairs[i];
    const bool expected = cgalTrianglesIntersect(p.s, p.t);
    hits += expected;
    ASSERT_EQ(trianglesIntersect(p.s, p.t), expected) << "pair " << i;
    ASSERT_EQ(trianglesIntersect(p.t, p.s), expected) << "pair " << i << " swapped";
    // Vertex order and orientation do not matter either.
    ASSERT_EQ(trianglesIntersect({p.s.c, p.s.b, p.s.a}, {p.t.b, p.t.c, p.t.a}), expected) << i;
  }
  EXPECT_GT(hits, static_cast<int>(pairs.size() / 4));
  EXPECT_LT(hits, static_cast<int>(pairs.size() * 3 / 4));
}

// Exactly touching configurations with small integer coordinates, by hand.
TEST(TrianglesIntersect, ExactTouchingCases) {
  const TriangleRef s{{0, 0, 0}, {4, 0, 0}, {0, 4, 0}};
  const std::vector<TriangleRef> touching = {
      {{0, 0, 0}, {-4, 1, 3}, {-1, -4, 2}},  // shared vertex, not coplanar
      {{0, 0, 0}, {-4, 0, 0}, {0, -4, 0}},   // shared vertex, coplanar
      {{4, 0, 0}, {0, 0, 0}, {2, 1, 4}},     // shared edge, folded up
      {{4, 0, 0}, {0, 0, 0}, {2, -2, 0}},    // shared edge, side by side
      {{2, 0, 0}, {3, -2, 1}, {1, -2, 3}},   // t's vertex on s's edge
      {{1, 1, 0}, {2, 2, 3}, {0, 3, 2}},     // t's vertex inside s
      {{2, 2, 0}, {5, 5, 1}, {5, 2, -1}},    // t's vertex on the hypotenuse, t crossing down
      {{2, 2, 0}, {2, 2, 4}, {6, 6, 0}},     // t's edge touching the hypotenuse, t upright
      {{1, 1, 0}, {1, 1, 4}, {-3, 2, 0}},    // an upright t crossing s's edge x = 0
      {{-2, 2, 0}, {2, -2, 0}, {0, 0, 4}},   // t's edge in s's plane, through a vertex of s
  };
  for (size_t i = 0; i < touching.size(); ++i) {
    ASSERT_TRUE(cgalTrianglesIntersect(s, touching[i])) << "case " << i << " is not touching";
    EXPECT_TRUE(trianglesIntersect(s, touching[i])) << "case " << i;
    EXPECT_TRUE(trianglesIntersect(touching[i], s)) << "case " << i << " swapped";
    EXPECT_EQ(triangleSquaredDistance(s, touching[i]), 0.0) << i;
  }
  // Clear separations built on the same s.
  const std::vector<TriangleRef> apart = {
      {{-1, -1, 0}, {-4, 1, 3}, {-1, -4, 2}}, {{5, 0, 0}, {6, 1, 0}, {6, -1, 0}},
      {{1, 1, 1}, {2, 1, 1}, {1, 2, 1}},      {{3, 3, 0}, {5, 5, 0}, {5, 3, 0}},
      {{3, 3, -1}, {3, 3, 1}, {5, 5, 0}},
  };
  for (size_t i = 0; i < apart.size(); ++i) {
    ASSERT_FALSE(cgalTrianglesIntersect(s, apart[i])) << "case " << i;
    EXPECT_FALSE(trianglesIntersect(s, apart[i])) << "case " << i;
    EXPECT_GT(triangleSquaredDistance(s, apart[i]), 0.1) << i;
  }
}

// Random exactly touching pairs: shared vertices and edges at random doubles; and coordinates
// on the 1/8 lattice, where midpoints and quarter points are exact: coplanar pairs in z = 0,
// and a vertex of t at an edge midpoint or an interior dyadic point of s.
TEST(TrianglesIntersect, AgreesWithCgalOnExactTouching) {
  std::mt19937_64 rng(17);
  auto lattice = [&]() { return static_cast<double>(static_cast<int>(rng() % 17) - 8) / 8.0; };
  auto latticePoint = [&](bool flat) { return Vec3{lattice(), lattice(), flat ? 0.0 : lattice()}; };
  auto proper = [](const TriangleRef& t) { return squaredNorm(cross(t.b - t.a, t.c - t.a)) > 0; };
  std::vector<Pair> pairs;
  for (int i = 0; i < 600; ++i) {
    const TriangleRef s{randomPoint(rng, -1, 1), randomPoint(rng, -1, 1), randomPoint(rng, -1, 1)};
    pairs.push_back({s, {s.a, randomPoint(rng, -1, 1), randomPoint(rng, -1, 1)}});
    pairs.push_back({s, {s.b, s.a, randomPoint(rng, -1, 1)}});
    pairs.push_back({s, {s.b, s.a, s.a + s.b - s.c}});  // folded-out neighbour, nearly coplanar
    const TriangleRef f{latticePoint(true), latticePoint(true), latticePoint(true)};
    pairs.push_back({f, {latticePoint(true), latticePoint(true), latticePoint(true)}});
    pairs.push_back({f, {(f.a + f.b) * 0.5, latticePoint(true), latticePoint(true)}});
    pairs.push_back({f, {(f.a + f.b) * 0.5, latticePoint(false), latticePoint(false)}});
    pairs.push_back({f, {(f.a + f.b + f.c * 2) * 0.25, latticePoint(false), latticePoint(false)}});
  }
  int checked = 0, hits = 0;
  for (size_t i = 0; i < pairs.size(); ++i) {
    const Pair& p = pairs[i];
    if (!proper(p.s) || !proper(p.t)) continue;
    ++checked;
    const bool expected = cgalTrianglesIntersect(p.s, p.t);
    hits += expected;
    EXPECT_EQ(trianglesIntersect(p.s, p.t), expected) << "pair " << i;
    EXPECT_EQ(trianglesIntersect(p.t, p.s), expected) << "pair " << i << " swapped";
    if (HasFailure()) return;
  }
  EXPECT_GT(checked, 3500);
  EXPECT_GT(hits, checked / 2);
}

// --- triangleSquaredDistance and trianglesWithin ----------------------------------------------

std::vector<Pair> distancePairs(std::mt19937_64& rng, int per_kind) {
  std::vector<Pair> out;
  for (int i = 0; i < per_kind; ++i) {
    out.push_back(randomPair(rng));
    const TriangleRef s = randomFatTriangle(rng);
    const Vec3 n = normalOf(s);
    const Vec3 shift = randomUnit(rng) * uniform(rng, 0.01, 2);
    out.push_back({s, {s.a + shift, s.b + shift, s.c + shift}});  // parallel copy
    const TriangleRef t = randomFatTriangle(rng);
    out.push_back({s, {t.a * 0.3 + shift * 2, t.b * 0.3 + shift * 2, t.c * 0.3 + shift * 2}});
    // Coplanar and apart (moved in the plane).
    const Vec3 in_plane = normalized(cross(n, randomUnit(rng))) * uniform(rng, 2.5, 4);
    out.push_back({s, {s.a + in_plane, s.c + in_plane, s.b + in_plane}});
    // Edge-to-edge closest features: t is an edge-on triangle near an edge of s.
    const Vec3 m = at(s, 0.5, 0.5) + n * uniform(rng, -0.2, 0.2) + (s.a + s.b - s.c * 2) * 0.05;
    out.push_back({s, {m + randomUnit(rng) * 0.5, m - randomUnit(rng) * 0.5, m + n}});
    // Corner to corner: s mirrored through its corner a, then moved away from s's centroid
    // (and a little off the plane), so the closest features are often two corners.
    const Vec3 away = normalized(s.a - (s.a + s.b + s.c) / 3.0) * uniform(rng, 0.01, 1) +
                      n * uniform(rng, -0.1, 0.1);
    out.push_back({s, {s.a * 2 - s.a + away, s.a * 2 - s.c + away, s.a * 2 - s.b + away}});
  }
  return out;
}

TEST(TriangleDistance, MatchesSamplingAndCgal) {
  std::mt19937_64 rng(15);
  const std::vector<Pair> pairs = distancePairs(rng, 200);
  constexpr int kCoarse = 24, kFine = 90;
  int separated = 0, intersecting = 0;
  for (size_t i = 0; i < pairs.size(); ++i) {
    const Pair& p = pairs[i];
    const double d2 = triangleSquaredDistance(p.s, p.t);
    ASSERT_TRUE(std::isfinite(d2) && d2 >= 0);
    EXPECT_NEAR(d2, triangleSquaredDistance(p.t, p.s), 1e-12 * (1 + d2)) << i;
    const bool cgal = cgalTrianglesIntersect(p.s, p.t);
    if (cgal) {
      ++intersecting;
      EXPECT_EQ(d2, 0.0) << "pair " << i << " intersects";
      continue;
    }
    ++separated;
    EXPECT_GT(d2, 0.0) << "pair " << i << " is apart";
    const double d = std::sqrt(d2);
    const double hs = longestEdge(p.s.a, p.s.b, p.s.c), ht = longestEdge(p.t.a, p.t.b, p.t.c);
    const double tol = 1e-9 * (1 + hs + ht);
    // Both triangles sampled: never closer than the exact distance, and close to it.
    const double both = std::sqrt(minSq(sampleTriangle(p.s.a, p.s.b, p.s.c, kCoarse),
                                        sampleTriangle(p.t.a, p.t.b, p.t.c, kCoarse)));
    EXPECT_GE(both, d - tol) << i;
    EXPECT_LE(both, d + (hs + ht) / kCoarse + tol) << i;
    // One triangle sampled finely, exact point distance to the other: a tighter upper bound.
    double one = 1e300;
    for (const Vec3& x : sampleTriangle(p.s.a, p.s.b, p.s.c, kFine))
      one = std::min(one, pointTriangleOracle(x, p.t.a, p.t.b, p.t.c));
    for (const Vec3& y : sampleTriangle(p.t.a, p.t.b, p.t.c, kFine))
      one = std::min(one, pointTriangleOracle(y, p.s.a, p.s.b, p.s.c));
    EXPECT_GE(std::sqrt(one), d - tol) << i;
    EXPECT_LE(std::sqrt(one), d + std::min(hs, ht) / kFine + tol) << i;
    if (HasFailure()) return;
  }
  EXPECT_GT(separated, 500);
  EXPECT_GT(intersecting, 50);
}

TEST(TrianglesWithin, AgreesWithDistanceNearTheThreshold) {
  std::mt19937_64 rng(16);
  const std::vector<Pair> pairs = distancePairs(rng, 400);
  int within = 0, beyond = 0;
  for (size_t i = 0; i < pairs.size(); ++i) {
    const Pair& p = pairs[i];
    const double d2 = triangleSquaredDistance(p.s, p.t);
    const double d = std::sqrt(d2);
    std::vector<double> radii = {
        d * (1 + 1e-6), d * (1 - 1e-6), d * 1.01, d * 0.99, d * uniform(rng, 0, 2), 0.0, d + 1e-3};
    for (double r : radii) {
      const bool expected = d2 <= r * r;
      within += expected;
      beyond += !expected;
      EXPECT_EQ(trianglesWithin(p.s, p.t, r), expected) << "pair " << i << " r/d " << r / d;
      EXPECT_EQ(trianglesWithin(p.t, p.s, r), expected) << "pair " << i << " swapped";
    }
    if (d > 0) {
      EXPECT_TRUE(trianglesWithin(p.s, p.t, d * (1 + 1e-6)));
      EXPECT_FALSE(trianglesWithin(p.s, p.t, d * (1 - 1e-6)));
    }
    if (HasFailure()) return;
  }
  EXPECT_GT(within, 1000);
  EXPECT_GT(beyond, 1000);
}

// --- interiorsOverlap -------------------------------------------------------------------------

constexpr double kParallelCos = 0.984807753012208;  // cos(10 deg), as merge uses
constexpr double kThickness = 0.01;

// Symmetric in the two triangles for these cases: answers for (s, t) and (t, s) must agree.
#define EXPECT_OVERLAP(s, t, expected)                                     \
  do {                                                                     \
    EXPECT_EQ(interiorsOverlap(s, t, kParallelCos, kThickness), expected); \
    EXPECT_EQ(interiorsOverlap(t, s, kParallelCos, kThickness), expected); \
  } while (0)

TEST(InteriorsOverlap, HandCases) {
  const TriangleRef s{{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  // Touching only at a shared vertex.
  EXPECT_OVERLAP(s, (TriangleRef{{0, 0, 0}, {-1, 0, 0.3}, {0, -1, 0.5}}), false);
  EXPECT_OVERLAP(s, (TriangleRef{{0, 0, 0}, {-1, 0, 0}, {0, -1, 0}}), false);  // and coplanar
  EXPECT_OVERLAP(s, (TriangleRef{{0, 0, 0}, {-1, -0.2, 0}, {-0.2, -1, 0.001}}), false);
  // Sharing an edge side by side in one plane (and nearly so).
  EXPECT_OVERLAP(s, (TriangleRef{{1, 0, 0}, {0, 0, 0}, {0.5, -1, 0}}), false);
  EXPECT_OVERLAP(s, (TriangleRef{{1, 0, 0}, {0, 0, 0}, {0.5, -1, 0.005}}), false);
  // Sharing an edge, bent up steeply: no overlap.
  EXPECT_OVERLAP(s, (TriangleRef{{1, 0, 0}, {0, 0, 0}, {0.3, 0.6, 0.6}}), false);
  // Folded onto s across the shared edge: overlap, flat or within the thickness.
  EXPECT_OVERLAP(s, (TriangleRef{{1, 0, 0}, {0, 0, 0}, {0.3, 0.6, 0}}), true);
  EXPECT_OVERLAP(s, (TriangleRef{{0, 0, 0}, {1, 0, 0}, {0.3, 0.6, 0}}), true);
  EXPECT_OVERLAP(s, (TriangleRef{{1, 0, 0}, {0, 0, 0}, {0.3, 0.6, 0.005}}), true);
  // Hovering parallel over s with overlapping projection: within thickness yes, beyond no.
  EXPECT_OVERLAP(s, (TriangleRef{{0.2, 0.2, 0.005}, {1.2, 0.2, 0.005}, {0.2, 1.2, 0.005}}), true);
  EXPECT_OVERLAP(s, (TriangleRef{{0.2, 0.2, -0.009}, {0.2, 1.2, -0.009}, {1.2, 0.2, -0.009}}),
                 true);
  EXPECT_OVERLAP(s, (TriangleRef{{0.1, 0.1, 0.002}, {0.5, 0.1, 0.004}, {0.1, 0.5, 0.003}}), true);
  // The thickness is measured from the first triangle's plane: t is within 0.01 of s's plane,
  // but s's far corner (1, 0, 0) is 0.015 from t's tilted plane, so the answer is one-sided.
  const TriangleRef tilted{{0.1, 0.1, 0.002}, {0.5, 0.1, 0.008}, {0.1, 0.5, 0.004}};
  EXPECT_TRUE(interiorsOverlap(s, tilted, kParallelCos, kThickness));
  EXPECT_FALSE(interiorsOverlap(tilted, s, kParallelCos, kThickness));
  EXPECT_OVERLAP(s, (TriangleRef{{0.2, 0.2, 0.02}, {1.2, 0.2, 0.02}, {0.2, 1.2, 0.02}}), false);
  EXPECT_OVERLAP(s, (TriangleRef{{0.2, 0.2, -0.5}, {1.2, 0.2, -0.5}, {0.2, 1.2, -0.5}}), false);
  // Hovering within thickness but projections apart.
  EXPECT_OVERLAP(s, (TriangleRef{{0.6, 0.6, 0.005}, {1.6, 0.6, 0.005}, {0.6, 1.6, 0.005}}), false);
  // Within thickness but tilted beyond the parallel angle, not crossing.
  EXPECT_OVERLAP(s, (TriangleRef{{0.2, 0.2, 0.001}, {0.25, 0.2, 0.009}, {0.2, 0.25, 0.009}}),
                 false);
  // Crossing.
  EXPECT_OVERLAP(s, (TriangleRef{{0.2, 0.2, -0.5}, {0.3, 0.3, 0.5}, {0.2, 0.4, 0.5}}), true);
  EXPECT_OVERLAP(s, (TriangleRef{{0.25, -0.5, -0.5}, {0.25, 1, -0.5}, {0.25, 0.25, 0.5}}), true);
  // Crossing while nearly parallel and within thickness.
  EXPECT_OVERLAP(s, (TriangleRef{{0.1, 0.1, -0.004}, {0.6, 0.1, 0.004}, {0.1, 0.6, -0.004}}), true);
}

}  // namespace
}  // namespace meshfuse
