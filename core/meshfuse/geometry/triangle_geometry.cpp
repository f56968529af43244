#include "meshfuse/geometry/triangle_geometry.h"

#include <algorithm>
#include <cmath>

namespace meshfuse {

double pointTriangleSquaredDistance(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c) {
  const Vec3 ab = b - a, ac = c - a, ap = p - a;
  const double d1 = dot(ab, ap), d2 = dot(ac, ap);
  if (d1 <= 0 && d2 <= 0) return squaredNorm(ap);
  const Vec3 bp = p - b;
  const double d3 = dot(ab, bp), d4 = dot(ac, bp);
  if (d3 >= 0 && d4 <= d3) return squaredNorm(bp);
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) {
    const double v = d1 / (d1 - d3);
    return squaredDistance(p, a + ab * v);
  }
  const Vec3 cp = p - c;
  const double d5 = dot(ab, cp), d6 = dot(ac, cp);
  if (d6 >= 0 && d5 <= d6) return squaredNorm(cp);
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) {
    const double w = d2 / (d2 - d6);
    return squaredDistance(p, a + ac * w);
  }
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) {
    const double w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
    return squaredDistance(p, b + (c - b) * w);
  }
  const double denom = va + vb + vc;
  if (!(denom > 0)) {  // degenerate triangle: distance to its edges
    return std::min({segmentSegmentSquaredDistance(p, p, a, b),
                     segmentSegmentSquaredDistance(p, p, b, c),
                     segmentSegmentSquaredDistance(p, p, c, a)});
  }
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
}  // namespace

bool trianglesWithin(const TriangleRef& s, const TriangleRef& t, double r) {
  if (beyondPlane(s, t, r) || beyondPlane(t, s, r)) return false;
  const double r2 = r * r;
  const Vec3 sv[3] = {s.a, s.b, s.c};
  const Vec3 tv[3] = {t.a, t.b, t.c};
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

bool interiorsOverlap(const TriangleRef& s0, const TriangleRef& t0, double parallel_cos,
                      double thickness) {
  const TriangleRef s = shrunk(s0, 1e-7), t = shrunk(t0, 1e-7);
  const Vec3 ns = triangleNormal(s.a, s.b, s.c);
  const Vec3 nt = triangleNormal(t.a, t.b, t.c);
  if (std::abs(dot(ns, nt)) >= parallel_cos) {
    const double da = dot(t.a - s.a, ns), db = dot(t.b - s.a, ns), dc = dot(t.c - s.a, ns);
    if (std::max({std::abs(da), std::abs(db), std::abs(dc)}) <= thickness)
      return coplanarTrianglesIntersect(s, t, ns);
  }
  return trianglesIntersect(s, t);
}

}  // namespace meshfuse
