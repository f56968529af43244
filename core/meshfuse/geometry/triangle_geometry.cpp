#include "meshfuse/geometry/triangle_geometry.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace meshfuse {

namespace {

double pointEdgesSquaredDistance(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c) {
  return std::min({segmentSegmentSquaredDistance(p, p, a, b),
                   segmentSegmentSquaredDistance(p, p, b, c),
                   segmentSegmentSquaredDistance(p, p, c, a)});
}

// For a sliver: the projection onto the plane if it falls inside, else the nearest edge. The
// normal of a sliver is still accurate where its barycentric coordinates are not.
double pointSliverSquaredDistance(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c) {
  const double edges = pointEdgesSquaredDistance(p, a, b, c);
  const Vec3 n = cross(b - a, c - a);
  const double n2 = squaredNorm(n);
  if (!(n2 > 0)) return edges;
  const double h = dot(p - a, n);
  const Vec3 q = p - n * (h / n2);
  const bool inside = dot(cross(b - a, q - a), n) >= 0 && dot(cross(c - b, q - b), n) >= 0 &&
                      dot(cross(a - c, q - c), n) >= 0;
  return inside ? std::min(edges, h * h / n2) : edges;
}

}  // namespace

double pointTriangleSquaredDistance(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c) {
  const Vec3 ab = b - a, ac = c - a, ap = p - a;
  // The region tests assume a proper triangle: with two equal vertices (or three exactly
  // collinear ones) an edge region can be chosen for a zero-length edge, 0 / 0. Such a
  // triangle is its edges.
  if (!(squaredNorm(cross(ab, ac)) > 0)) return pointEdgesSquaredDistance(p, a, b, c);
  const double d1 = dot(ab, ap), d2 = dot(ac, ap);
  if (d1 <= 0 && d2 <= 0) return squaredNorm(ap);
  const Vec3 bp = p - b;
  const double d3 = dot(ab, bp), d4 = dot(ac, bp);
  if (d3 >= 0 && d4 <= d3) return squaredNorm(bp);
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) {
    const double v = d1 > 0 ? d1 / (d1 - d3) : 0.0;
    return squaredDistance(p, a + ab * v);
  }
  const Vec3 cp = p - c;
  const double d5 = dot(ab, cp), d6 = dot(ac, cp);
  if (d6 >= 0 && d5 <= d6) return squaredNorm(cp);
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) {
    const double w = d2 > 0 ? d2 / (d2 - d6) : 0.0;
    return squaredDistance(p, a + ac * w);
  }
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) {
    const double w = d4 - d3 > 0 ? (d4 - d3) / ((d4 - d3) + (d5 - d6)) : 0.0;
    return squaredDistance(p, b + (c - b) * w);
  }
  // Face region. va + vb + vc is (twice the area)^2, but each term carries rounding of the
  // size of products of edge lengths; for a sliver (twice the area below 1e-3 longest edge^2)
  // the barycentric point can be far off along the sliver: project onto the plane instead.
  const double denom = va + vb + vc;
  const double longest2 = std::max({squaredNorm(ab), squaredNorm(ac), squaredDistance(b, c)});
  if (!(denom > 1e-6 * longest2 * longest2)) return pointSliverSquaredDistance(p, a, b, c);
  const double v = vb / denom, w = vc / denom;
  return squaredDistance(p, a + ab * v + ac * w);
}

double segmentSegmentSquaredDistance(const Vec3& p1, const Vec3& q1, const Vec3& p2,
                                     const Vec3& q2) {
  const Vec3 d1 = q1 - p1, d2 = q2 - p2, r = p1 - p2;
  const double a = dot(d1, d1), e = dot(d2, d2), f = dot(d2, r);
  double s, t;
  if (a <= 0 && e <= 0) return squaredNorm(r);
  if (a <= 0) {
    s = 0;
    t = std::clamp(f / e, 0.0, 1.0);
  } else {
    const double c = dot(d1, r);
    if (e <= 0) {
      t = 0;
      s = std::clamp(-c / a, 0.0, 1.0);
    } else {
      const double b = dot(d1, d2);
      const double denom = a * e - b * b;
      s = denom > 0 ? std::clamp((b * f - c * e) / denom, 0.0, 1.0) : 0.0;
      t = (b * s + f) / e;
      if (t < 0) {
        t = 0;
        s = std::clamp(-c / a, 0.0, 1.0);
      } else if (t > 1) {
        t = 1;
        s = std::clamp((b - c) / a, 0.0, 1.0);
      }
    }
  }
  return squaredDistance(p1 + d1 * s, p2 + d2 * t);
}

bool segmentIntersectsTriangle(const Vec3& p, const Vec3& q, const Vec3& a, const Vec3& b,
                               const Vec3& c) {
  // Moller-Trumbore on the segment parameter range [0, 1].
  const Vec3 dir = q - p;
  const Vec3 e1 = b - a, e2 = c - a;
  const Vec3 pv = cross(dir, e2);
  const double det = dot(e1, pv);
  const double scale = norm(dir) * norm(e1) * norm(e2);
  if (!(std::abs(det) > 1e-14 * scale)) return false;
  const double inv = 1.0 / det;
  const Vec3 tv = p - a;
  const double u = dot(tv, pv) * inv;
  if (u < 0 || u > 1) return false;
  const Vec3 qv = cross(tv, e1);
  const double v = dot(dir, qv) * inv;
  if (v < 0 || u + v > 1) return false;
  const double t = dot(e2, qv) * inv;
  return t >= 0 && t <= 1;
}

namespace {

// Projects onto the plane with normal n: drops n's largest coordinate.
struct Projector {
  int i0, i1;
  explicit Projector(const Vec3& n) {
    const double ax = std::abs(n.x), ay = std::abs(n.y), az = std::abs(n.z);
    if (ax >= ay && ax >= az) {
      i0 = 1;
      i1 = 2;
    } else if (ay >= az) {
      i0 = 2;
      i1 = 0;
    } else {
      i0 = 0;
      i1 = 1;
    }
  }
  void operator()(const Vec3& p, double& u, double& v) const {
    u = p[i0];
    v = p[i1];
  }
};

double orient2d(double ax, double ay, double bx, double by, double cx, double cy) {
  return (bx - ax) * (cy - ay) - (by - ay) * (cx - ax);
}

bool segments2dIntersect(const double* p, const double* q, const double* r, const double* s) {
  const double d1 = orient2d(r[0], r[1], s[0], s[1], p[0], p[1]);
  const double d2 = orient2d(r[0], r[1], s[0], s[1], q[0], q[1]);
  const double d3 = orient2d(p[0], p[1], q[0], q[1], r[0], r[1]);
  const double d4 = orient2d(p[0], p[1], q[0], q[1], s[0], s[1]);
  if (((d1 > 0 && d2 < 0) || (d1 < 0 && d2 > 0)) && ((d3 > 0 && d4 < 0) || (d3 < 0 && d4 > 0)))
    return true;
  auto onSeg = [](const double* a, const double* b, const double* c) {
    return std::min(a[0], b[0]) <= c[0] && c[0] <= std::max(a[0], b[0]) &&
           std::min(a[1], b[1]) <= c[1] && c[1] <= std::max(a[1], b[1]);
  };
  if (d1 == 0 && onSeg(r, s, p)) return true;
  if (d2 == 0 && onSeg(r, s, q)) return true;
  if (d3 == 0 && onSeg(p, q, r)) return true;
  if (d4 == 0 && onSeg(p, q, s)) return true;
  return false;
}

bool pointIn2dTriangle(const double* p, const double t[3][2]) {
  const double d0 = orient2d(t[0][0], t[0][1], t[1][0], t[1][1], p[0], p[1]);
  const double d1 = orient2d(t[1][0], t[1][1], t[2][0], t[2][1], p[0], p[1]);
  const double d2 = orient2d(t[2][0], t[2][1], t[0][0], t[0][1], p[0], p[1]);
  const bool neg = d0 < 0 || d1 < 0 || d2 < 0;
  const bool pos = d0 > 0 || d1 > 0 || d2 > 0;
  return !(neg && pos);
}

bool triangles2dOverlap(const double s[3][2], const double t[3][2]) {
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      if (segments2dIntersect(s[i], s[(i + 1) % 3], t[j], t[(j + 1) % 3])) return true;
  return pointIn2dTriangle(s[0], t) || pointIn2dTriangle(t[0], s);
}

bool coplanarTrianglesIntersect(const TriangleRef& s, const TriangleRef& t, const Vec3& n) {
  const Projector proj(n);
  double ps[3][2], pt[3][2];
  const Vec3* sv[3] = {&s.a, &s.b, &s.c};
  const Vec3* tv[3] = {&t.a, &t.b, &t.c};
  for (int i = 0; i < 3; ++i) {
    proj(*sv[i], ps[i][0], ps[i][1]);
    proj(*tv[i], pt[i][0], pt[i][1]);
  }
  return triangles2dOverlap(ps, pt);
}

TriangleRef shrunk(const TriangleRef& t, double f) {
  const Vec3 c = (t.a + t.b + t.c) / 3.0;
  return {t.a + (c - t.a) * f, t.b + (c - t.b) * f, t.c + (c - t.c) * f};
}

bool edgesCross(const TriangleRef& s, const TriangleRef& t) {
  return segmentIntersectsTriangle(s.a, s.b, t.a, t.b, t.c) ||
         segmentIntersectsTriangle(s.b, s.c, t.a, t.b, t.c) ||
         segmentIntersectsTriangle(s.c, s.a, t.a, t.b, t.c) ||
         segmentIntersectsTriangle(t.a, t.b, s.a, s.b, s.c) ||
         segmentIntersectsTriangle(t.b, t.c, s.a, s.b, s.c) ||
         segmentIntersectsTriangle(t.c, t.a, s.a, s.b, s.c);
}

}  // namespace

bool trianglesIntersect(const TriangleRef& s, const TriangleRef& t) {
  const Vec3 ns = cross(s.b - s.a, s.c - s.a);
  const double ls = norm(ns);
  if (ls > 0) {
    // Signed distances of t's vertices to s's plane; all on one side: no intersection.
    const Vec3 n = ns / ls;
    const double da = dot(t.a - s.a, n), db = dot(t.b - s.a, n), dc = dot(t.c - s.a, n);
    const double size =
        std::max({squaredDistance(s.a, s.b), squaredDistance(s.b, s.c), squaredDistance(s.c, s.a),
                  squaredDistance(t.a, t.b), squaredDistance(t.b, t.c), squaredDistance(t.c, t.a)});
    const double eps = 1e-12 * std::sqrt(size);
    if ((da > eps && db > eps && dc > eps) || (da < -eps && db < -eps && dc < -eps)) return false;
    if (std::abs(da) <= eps && std::abs(db) <= eps && std::abs(dc) <= eps)
      return coplanarTrianglesIntersect(s, t, n);
  }
  return edgesCross(s, t);
}

double triangleSquaredDistance(const TriangleRef& s, const TriangleRef& t) {
  if (trianglesIntersect(s, t)) return 0;
  const Vec3 sv[3] = {s.a, s.b, s.c};
  const Vec3 tv[3] = {t.a, t.b, t.c};
  double best = 1e300;
  for (int i = 0; i < 3; ++i) {
    best = std::min(best, pointTriangleSquaredDistance(sv[i], t.a, t.b, t.c));
    best = std::min(best, pointTriangleSquaredDistance(tv[i], s.a, s.b, s.c));
    for (int j = 0; j < 3; ++j)
      best = std::min(
          best, segmentSegmentSquaredDistance(sv[i], sv[(i + 1) % 3], tv[j], tv[(j + 1) % 3]));
  }
  return best;
}

namespace {
// True if all of t lies farther than r from the plane of s, on one side.
bool beyondPlane(const TriangleRef& s, const TriangleRef& t, double r) {
  const Vec3 n = cross(s.b - s.a, s.c - s.a);
  const double len = norm(n);
  if (!(len > 0)) return false;
  const double lim = r * len;
  const double da = dot(t.a - s.a, n), db = dot(t.b - s.a, n), dc = dot(t.c - s.a, n);
  return (da > lim && db > lim && dc > lim) || (da < -lim && db < -lim && dc < -lim);
}

// True if t lies entirely beyond r outside one edge of s, measured in s's plane (the edge's
// inward normal n x e): a separating axis, so the triangles are farther apart than r.
bool beyondAnEdge(const TriangleRef& s, const TriangleRef& t, double r) {
  const Vec3 n = cross(s.b - s.a, s.c - s.a);
  const Vec3* v[3] = {&s.a, &s.b, &s.c};
  for (int i = 0; i < 3; ++i) {
    const Vec3& p = *v[i];
    const Vec3 e = *v[(i + 1) % 3] - p;
    const Vec3 axis = cross(n, e);  // points into s
    const double len = norm(axis);
    if (!(len > 0)) return false;
    const double lim = -r * len;
    if (dot(t.a - p, axis) < lim && dot(t.b - p, axis) < lim && dot(t.c - p, axis) < lim)
      return true;
  }
  return false;
}

// True if t lies entirely farther than r beyond s along the axis u (any length): a separating
// axis, without a square root.
bool beyondAlong(const Vec3 (&sv)[3], const Vec3 (&tv)[3], const Vec3& u, double r) {
  const double s_hi = std::max({dot(sv[0], u), dot(sv[1], u), dot(sv[2], u)});
  const double t_lo = std::min({dot(tv[0], u), dot(tv[1], u), dot(tv[2], u)});
  const double gap = t_lo - s_hi;
  return gap > 0 && gap * gap > r * r * dot(u, u);
}
}  // namespace

bool trianglesWithin(const TriangleRef& s, const TriangleRef& t, double r) {
  const double r2 = r * r;
  const Vec3 sv[3] = {s.a, s.b, s.c};
  const Vec3 tv[3] = {t.a, t.b, t.c};
  // Two corners within r settle it (scans of one surface: most pairs that are within r).
  double closest = std::numeric_limits<double>::infinity();
  int cs = 0, ct = 0;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) {
      const double d2 = squaredDistance(sv[i], tv[j]);
      if (d2 <= r2) return true;
      if (d2 < closest) {
        closest = d2;
        cs = i;
        ct = j;
      }
    }
  // Then separating axes, cheapest first. The direction between the closest corners separates
  // the pairs whose closest features are two corners (side by side on one surface, apart
  // diagonally), which no plane or edge normal does; on the 10 bunny scans most of the pairs
  // that reached the exact distances below before it now stop here.
  if (beyondAlong(sv, tv, tv[ct] - sv[cs], r)) return false;
  if (beyondPlane(s, t, r) || beyondPlane(t, s, r)) return false;
  if (beyondAnEdge(s, t, r) || beyondAnEdge(t, s, r)) return false;
  for (int i = 0; i < 3; ++i) {
    if (pointTriangleSquaredDistance(sv[i], t.a, t.b, t.c) <= r2) return true;
    if (pointTriangleSquaredDistance(tv[i], s.a, s.b, s.c) <= r2) return true;
  }
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      if (segmentSegmentSquaredDistance(sv[i], sv[(i + 1) % 3], tv[j], tv[(j + 1) % 3]) <= r2)
        return true;
  return trianglesIntersect(s, t);
}

OverlapTester::OverlapTester(const TriangleRef& s, double parallel_cos, double thickness)
    : s_(shrunk(s, 1e-7)), parallel_cos_(parallel_cos), thickness_(thickness) {
  n_ = triangleNormal(s_.a, s_.b, s_.c);
  const Projector proj(n_);
  i0_ = proj.i0;
  i1_ = proj.i1;
  lo_[0] = std::min({s_.a[i0_], s_.b[i0_], s_.c[i0_]});
  hi_[0] = std::max({s_.a[i0_], s_.b[i0_], s_.c[i0_]});
  lo_[1] = std::min({s_.a[i1_], s_.b[i1_], s_.c[i1_]});
  hi_[1] = std::max({s_.a[i1_], s_.b[i1_], s_.c[i1_]});
  const double size =
      std::max({squaredDistance(s.a, s.b), squaredDistance(s.b, s.c), squaredDistance(s.c, s.a)});
  eps_ = 1e-9 * std::sqrt(size);
}

bool OverlapTester::overlaps(const TriangleRef& t0) const {
  // Quick rejects on t as given; they also hold for its shrunk copy, which lies inside it.
  {
    const double u0 = std::min({t0.a[i0_], t0.b[i0_], t0.c[i0_]}),
                 u1 = std::max({t0.a[i0_], t0.b[i0_], t0.c[i0_]});
    const double v0 = std::min({t0.a[i1_], t0.b[i1_], t0.c[i1_]}),
                 v1 = std::max({t0.a[i1_], t0.b[i1_], t0.c[i1_]});
    if (u1 < lo_[0] || u0 > hi_[0] || v1 < lo_[1] || v0 > hi_[1]) return false;
    const double da = dot(t0.a - s_.a, n_), db = dot(t0.b - s_.a, n_), dc = dot(t0.c - s_.a, n_);
    if ((da > thickness_ && db > thickness_ && dc > thickness_) ||
        (da < -thickness_ && db < -thickness_ && dc < -thickness_))
      return false;
  }
  const TriangleRef t = shrunk(t0, 1e-7);
  const double da = dot(t.a - s_.a, n_), db = dot(t.b - s_.a, n_), dc = dot(t.c - s_.a, n_);
  const double dmax = std::max({std::abs(da), std::abs(db), std::abs(dc)});
  // Strictly on one side of s's plane: no crossing; only the parallel fold test can fire, and
  // only within `thickness`.
  const bool one_side =
      (da > eps_ && db > eps_ && dc > eps_) || (da < -eps_ && db < -eps_ && dc < -eps_);
  if (one_side && dmax > thickness_) return false;
  // Projected boxes apart: neither a crossing nor a projected overlap is possible.
  const double u0 = std::min({t.a[i0_], t.b[i0_], t.c[i0_]}),
               u1 = std::max({t.a[i0_], t.b[i0_], t.c[i0_]});
  const double v0 = std::min({t.a[i1_], t.b[i1_], t.c[i1_]}),
               v1 = std::max({t.a[i1_], t.b[i1_], t.c[i1_]});
  if (u1 < lo_[0] || u0 > hi_[0] || v1 < lo_[1] || v0 > hi_[1]) return false;
  const Vec3 nt = triangleNormal(t.a, t.b, t.c);
  if (std::abs(dot(n_, nt)) >= parallel_cos_ && dmax <= thickness_)
    return coplanarTrianglesIntersect(s_, t, n_);
  if (one_side) return false;
  return trianglesIntersect(s_, t);
}

bool interiorsOverlap(const TriangleRef& s, const TriangleRef& t, double parallel_cos,
                      double thickness) {
  return OverlapTester(s, parallel_cos, thickness).overlaps(t);
}

}  // namespace meshfuse
