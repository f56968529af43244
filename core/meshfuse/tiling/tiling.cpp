#include "meshfuse/tiling/tiling.h"

#include <algorithm>
#include <cmath>

namespace meshfuse {

namespace {
// Spreads the low 21 bits of v so bit i lands at bit 3i.
uint64_t spread(uint64_t v) {
  v &= 0x1fffff;
  v = (v | v << 32) & 0x1f00000000ffffull;
  v = (v | v << 16) & 0x1f0000ff0000ffull;
  v = (v | v << 8) & 0x100f00f00f00f00full;
  v = (v | v << 4) & 0x10c30c30c30c30c3ull;
  v = (v | v << 2) & 0x1249249249249249ull;
  return v;
}
uint64_t compact(uint64_t v) {
  v &= 0x1249249249249249ull;
  v = (v ^ (v >> 2)) & 0x10c30c30c30c30c3ull;
  v = (v ^ (v >> 4)) & 0x100f00f00f00f00full;
  v = (v ^ (v >> 8)) & 0x1f0000ff0000ffull;
  v = (v ^ (v >> 16)) & 0x1f00000000ffffull;
  v = (v ^ (v >> 32)) & 0x1fffff;
  return v;
}
}  // namespace

uint64_t mortonCode(const TileCoord& t) {
  auto u = [](int32_t c) {
    return static_cast<uint64_t>(static_cast<int64_t>(c) + kTileCoordLimit);
  };
  return spread(u(t.x)) << 2 | spread(u(t.y)) << 1 | spread(u(t.z));
}

TileCoord tileOfMorton(uint64_t code) {
  auto s = [](uint64_t v) {
    return static_cast<int32_t>(static_cast<int64_t>(v) - kTileCoordLimit);
  };
  return {s(compact(code >> 2)), s(compact(code >> 1)), s(compact(code))};
}

bool TileLattice::inRange(const Vec3& p) const {
  for (int a = 0; a < 3; ++a) {
    const double c = std::floor((p[a] - origin_[a]) / size_);
    if (!(c >= -kTileCoordLimit && c < kTileCoordLimit)) return false;
  }
  return true;
}

TileCoord TileLattice::tileOf(const Vec3& p) const {
  auto c = [&](double v) { return static_cast<int32_t>(floorToInt(v / size_)); };
  return {c(p.x - origin_.x), c(p.y - origin_.y), c(p.z - origin_.z)};
}

Aabb TileLattice::box(const TileCoord& t) const {
  Aabb b;
  b.lo = origin_ + Vec3{t.x * size_, t.y * size_, t.z * size_};
  b.hi = origin_ + Vec3{(t.x + 1) * size_, (t.y + 1) * size_, (t.z + 1) * size_};
  return b;
}

double depthInside(const Vec3& p, const Aabb& b) {
  double d = INFINITY;
  for (int a = 0; a < 3; ++a) d = std::min({d, p[a] - b.lo[a], b.hi[a] - p[a]});
  return std::max(d, 0.0);
}

}  // namespace meshfuse
