// A uniform hash grid for fixed-radius queries (DESIGN: "a uniform hash grid with cell about the
// query radius is usually faster than a k-d tree for fixed-radius queries"; the benchmark in
// tools/ compares both). Like nanoflann's index it never owns the items: it stores, per cell,
// the ids of the items whose reference point falls in it, sorted by cell (CSR layout), plus the
// largest extent of any item around its point so box queries stay exact.
#pragma once

#include <cmath>
#include <cstdint>
#include <span>
#include <vector>

#include "meshfuse/geometry/vec3.h"

namespace meshfuse {

class UniformGrid {
 public:
  // points[i] is item i's reference point; boxes[i] its bounding box (may be empty to mean
  // "the point itself"). cell_size > 0.
  void build(std::span<const Vec3> points, std::span<const Aabb> boxes, double cell_size);

  // Adds one more item after build (used by merge for the triangles it creates). Its box must
  // be given; later queries see it.
  void insert(uint32_t item, const Vec3& point, const Aabb& box);

  // Calls f(item) for every item whose box may overlap `box` (a superset: the caller tests).
  template <typename F>
  void forEachCandidate(const Aabb& query, F&& f) const {
    const Aabb q{query.lo - pad_, query.hi + pad_};
    const int64_t x0 = coord(q.lo.x, 0), x1 = coord(q.hi.x, 0);
    const int64_t y0 = coord(q.lo.y, 1), y1 = coord(q.hi.y, 1);
    const int64_t z0 = coord(q.lo.z, 2), z1 = coord(q.hi.z, 2);
    for (int64_t x = x0; x <= x1; ++x)
      for (int64_t y = y0; y <= y1; ++y)
        for (int64_t z = z0; z <= z1; ++z) {
          const uint32_t slot = findSlot(pack(x, y, z));
          if (slot == kEmpty) continue;
          const Cell& c = cells_[slot];
          for (uint32_t k = c.begin; k < c.end; ++k) f(items_[k]);
          for (uint32_t k = c.extra; k != kEmpty; k = extra_next_[k]) f(extra_item_[k]);
        }
  }

  double cellSize() const { return cell_; }
  Vec3 pad() const { return pad_; }
  size_t cellCount() const { return used_cells_; }

 private:
  static constexpr uint32_t kEmpty = 0xffffffffu;
  struct Cell {
    uint64_t key = ~0ull;
    uint32_t begin = 0, end = 0;
    uint32_t extra = kEmpty;  // linked list of items inserted after build
  };

  int64_t coord(double v, int axis) const { return floorToInt((v - origin_[axis]) * inv_cell_); }
  static uint64_t pack(int64_t x, int64_t y, int64_t z) {
    // 21 bits per axis, offset so that the neighbourhood of the origin stays positive.
    constexpr int64_t kOff = 1 << 20;
    return (static_cast<uint64_t>((x + kOff) & 0x1fffff) << 42) |
           (static_cast<uint64_t>((y + kOff) & 0x1fffff) << 21) |
           static_cast<uint64_t>((z + kOff) & 0x1fffff);
  }
  static uint64_t hash(uint64_t k) {
    k ^= k >> 33;
    k *= 0xff51afd7ed558ccdull;
    k ^= k >> 33;
    return k;
  }
  uint32_t findSlot(uint64_t key) const {
    if (cells_.empty()) return kEmpty;
    for (uint64_t i = hash(key) & mask_;; i = (i + 1) & mask_) {
      if (cells_[i].key == key) return static_cast<uint32_t>(i);
      if (cells_[i].key == ~0ull) return kEmpty;
    }
  }
  uint32_t findOrAddSlot(uint64_t key);
  void rehash(size_t capacity);
  void growPad(const Vec3& point, const Aabb& box);

  double cell_ = 1, inv_cell_ = 1;
  Vec3 origin_;
  Vec3 pad_;
  std::vector<Cell> cells_;
  uint64_t mask_ = 0;
  size_t used_cells_ = 0;
  std::vector<uint32_t> items_;
  std::vector<uint32_t> extra_item_, extra_next_;
};

}  // namespace meshfuse
