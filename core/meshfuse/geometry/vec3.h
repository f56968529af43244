// Small fixed-size vector algebra in double precision. Everything geometric in meshfuse is
// computed in double; inputs keep their own scalar type only for output (see mesh/scan_mesh.h).
#pragma once

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>

namespace meshfuse {

struct Vec3 {
  double x = 0, y = 0, z = 0;

  constexpr Vec3() = default;
  constexpr Vec3(double x_, double y_, double z_) : x(x_), y(y_), z(z_) {}

  constexpr double operator[](int i) const { return i == 0 ? x : (i == 1 ? y : z); }
  constexpr double& operator[](int i) { return i == 0 ? x : (i == 1 ? y : z); }

  constexpr Vec3 operator+(const Vec3& o) const { return {x + o.x, y + o.y, z + o.z}; }
  constexpr Vec3 operator-(const Vec3& o) const { return {x - o.x, y - o.y, z - o.z}; }
  constexpr Vec3 operator-() const { return {-x, -y, -z}; }
  constexpr Vec3 operator*(double s) const { return {x * s, y * s, z * s}; }
  constexpr Vec3 operator/(double s) const { return {x / s, y / s, z / s}; }
  constexpr Vec3& operator+=(const Vec3& o) {
    x += o.x;
    y += o.y;
    z += o.z;
    return *this;
  }
  constexpr Vec3& operator-=(const Vec3& o) {
    x -= o.x;
    y -= o.y;
    z -= o.z;
    return *this;
  }
  constexpr Vec3& operator*=(double s) {
    x *= s;
    y *= s;
    z *= s;
    return *this;
  }
  constexpr bool operator==(const Vec3& o) const = default;
};

constexpr Vec3 operator*(double s, const Vec3& v) { return v * s; }
constexpr double dot(const Vec3& a, const Vec3& b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
constexpr Vec3 cross(const Vec3& a, const Vec3& b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
constexpr double squaredNorm(const Vec3& a) { return dot(a, a); }
inline double norm(const Vec3& a) { return std::sqrt(dot(a, a)); }
inline double distance(const Vec3& a, const Vec3& b) { return norm(a - b); }
constexpr double squaredDistance(const Vec3& a, const Vec3& b) { return squaredNorm(a - b); }
inline Vec3 normalized(const Vec3& a) {
  const double n = norm(a);
  return n > 0 ? a / n : Vec3{0, 0, 0};
}
constexpr Vec3 componentMin(const Vec3& a, const Vec3& b) {
  return {std::min(a.x, b.x), std::min(a.y, b.y), std::min(a.z, b.z)};
}
constexpr Vec3 componentMax(const Vec3& a, const Vec3& b) {
  return {std::max(a.x, b.x), std::max(a.y, b.y), std::max(a.z, b.z)};
}
inline bool isFinite(const Vec3& a) {
  return std::isfinite(a.x) && std::isfinite(a.y) && std::isfinite(a.z);
}
// floor(v) as an integer, for |v| < 2^62: truncation, one less for a negative non-integer. No
// libm call (the baseline x86-64 target has no rounding instruction), no branch.
constexpr int64_t floorToInt(double v) {
  const auto i = static_cast<int64_t>(v);
  return i - (static_cast<double>(i) > v);
}
// v rounded to a float toward -inf / +inf: the largest float <= v, the smallest float >= v (for
// finite v within float's range). The grid stores boxes rounded outward with these, and face
// frames round radii up. An ulp step by hand, chosen with masks: nextafterf is a library call,
// and whether the nearest float lies above or below v is a coin toss, so a branch there is
// mispredicted about every other time.
inline float floatAtOrBelow(double v) {
  const float f = static_cast<float>(v);
  const auto bits = std::bit_cast<uint32_t>(f);
  // The float below f: +-0 -> -denorm_min; positive: one step down; negative: one step out.
  const uint32_t below = (bits & 0x7fffffffu) == 0 ? 0x80000001u
                         : (bits >> 31)            ? bits + 1
                                                   : bits - 1;
  const uint32_t m = 0u - static_cast<uint32_t>(static_cast<double>(f) > v);
  return std::bit_cast<float>((below & m) | (bits & ~m));
}
inline float floatAtOrAbove(double v) {
  const float f = static_cast<float>(v);
  const auto bits = std::bit_cast<uint32_t>(f);
  // The float above f: +-0 -> denorm_min; positive: one step out; negative: one step in.
  const uint32_t above = (bits & 0x7fffffffu) == 0 ? 0x00000001u
                         : (bits >> 31)            ? bits - 1
                                                   : bits + 1;
  const uint32_t m = 0u - static_cast<uint32_t>(static_cast<double>(f) < v);
  return std::bit_cast<float>((above & m) | (bits & ~m));
}
// Strict lexicographic order on coordinates; used to make decisions independent of the order
// in which a file lists its vertices and faces (DESIGN invariant 5).
constexpr bool lexLess(const Vec3& a, const Vec3& b) {
  // Without branches (bitwise on the comparisons): which of two nearby points comes first is
  // a coin toss, and this decides every face's canonical corner and every priority tie.
  return (a.x < b.x) | ((a.x == b.x) & ((a.y < b.y) | ((a.y == b.y) & (a.z < b.z))));
}

struct Aabb {
  Vec3 lo{1e300, 1e300, 1e300};
  Vec3 hi{-1e300, -1e300, -1e300};

  void extend(const Vec3& p) {
    lo = componentMin(lo, p);
    hi = componentMax(hi, p);
  }
  void extend(const Aabb& b) {
    lo = componentMin(lo, b.lo);
    hi = componentMax(hi, b.hi);
  }
  bool empty() const { return lo.x > hi.x; }
  Aabb inflated(double r) const { return {lo - Vec3{r, r, r}, hi + Vec3{r, r, r}}; }
  bool overlaps(const Aabb& b) const {
    return lo.x <= b.hi.x && b.lo.x <= hi.x && lo.y <= b.hi.y && b.lo.y <= hi.y && lo.z <= b.hi.z &&
           b.lo.z <= hi.z;
  }
  Vec3 size() const { return hi - lo; }
};

inline Aabb triangleBox(const Vec3& a, const Vec3& b, const Vec3& c) {
  Aabb box;
  box.extend(a);
  box.extend(b);
  box.extend(c);
  return box;
}

}  // namespace meshfuse
