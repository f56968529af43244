// Spatial tiles (DESIGN "Tiling rules"): cubes of a fixed size on a lattice anchored at a fixed
// origin (a job's, chosen once: engine::chooseTiling), so a triangle's tile depends only on its
// centroid and the lattice, never on what else is in the job. Tiles are named by the Morton code of
// their integer coordinates, the order keys and work follow (neighbouring tiles are mostly near
// each other in it).
#pragma once

#include <compare>
#include <cstdint>

#include "meshfuse/geometry/vec3.h"

namespace meshfuse {

struct TileCoord {
  int32_t x = 0, y = 0, z = 0;
  auto operator<=>(const TileCoord&) const = default;
};

// Tile coordinates in [-2^20, 2^20) per axis: with 1 m tiles, +-1000 km around the origin.
inline constexpr int32_t kTileCoordLimit = 1 << 20;

// Interleaved bits of (x, y, z) + 2^20, z lowest: a 63-bit code, increasing along each axis.
uint64_t mortonCode(const TileCoord& t);
TileCoord tileOfMorton(uint64_t code);

class TileLattice {
 public:
  explicit TileLattice(double size, const Vec3& origin = {}) : size_(size), origin_(origin) {}
  double size() const { return size_; }
  // Tile (0, 0, 0) spans [origin, origin + size) on every axis.
  const Vec3& origin() const { return origin_; }
  // The tile holding p (a point on a boundary belongs to the tile above it). ok() is false if
  // p lies outside the coordinate limit.
  TileCoord tileOf(const Vec3& p) const;
  bool inRange(const Vec3& p) const;
  Aabb box(const TileCoord& t) const;

 private:
  double size_;
  Vec3 origin_;
};

// Distance from p to the outside of box b (0 if p is outside or on the boundary).
double depthInside(const Vec3& p, const Aabb& b);

}  // namespace meshfuse
