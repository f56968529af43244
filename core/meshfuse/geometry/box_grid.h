// A uniform hash grid over boxes, for the fixed-radius triangle queries of reduce and merge.
//
// Each item is entered in every cell its box touches, with a copy of its box (as floats relative
// to the grid origin, rounded outward) and a small tag (the scan), so a query filters candidates
// on contiguous memory before the caller touches anything else. An item met in several cells
// of one query is reported once: only from the first cell, per axis, of the cells both the item
// and the query touch. Per cell, a 64-bit mask of tags (tag mod 64) answers "is any other scan
// near?" without visiting items.
//
// Speed only: the caller makes every decision with exact double geometry.
#pragma once

#include <cmath>
#include <cstdint>
#include <span>
#include <vector>

#include "meshfuse/geometry/vec3.h"

namespace meshfuse {

class BoxGrid {
 public:
  struct Item {
    float lo[3], hi[3];
    uint32_t id;
    uint32_t tag;
  };

  // Item i has box boxes[i], tag tags[i] and id ids[i] (or i if ids is empty).
  void build(std::span<const Aabb> boxes, std::span<const uint32_t> tags, double cell_size,
             std::span<const uint32_t> ids = {});
  // Cells are computed from the stored (float, relative) boxes, for items and queries alike, so
  // an item is always found in the cells it was entered in.
  // Adds an item after build (merge's created triangles).
  void insert(uint32_t id, const Aabb& box, uint32_t tag);

  // f(const Item&) once for every item whose box overlaps `query`.
  template <typename F>
  void forEachOverlapping(const Aabb& query, F&& f) const {
    if (cells_.empty()) return;
    float qlo[3], qhi[3];
    int64_t c0[3], c1[3];
    for (int a = 0; a < 3; ++a) {
      qlo[a] = roundDown(query.lo[a] - origin_[a]);
      qhi[a] = roundUp(query.hi[a] - origin_[a]);
      c0[a] = floatCellCoord(qlo[a]);
      c1[a] = floatCellCoord(qhi[a]);
    }
    for (int64_t x = c0[0]; x <= c1[0]; ++x)
      for (int64_t y = c0[1]; y <= c1[1]; ++y)
        for (int64_t z = c0[2]; z <= c1[2]; ++z) {
          const uint32_t slot = findSlot(pack(x, y, z));
          if (slot == kEmpty) continue;
          // An item is reported from the first cell, per axis, that it and the query share: on
          // an axis where this is not the query's first cell, only if the item starts here.
          const bool first_x = x == c0[0], first_y = y == c0[1], first_z = z == c0[2];
          const double start_x = static_cast<double>(x), start_y = static_cast<double>(y),
                       start_z = static_cast<double>(z);
          auto visit = [&](const Item& it) {
            for (int a = 0; a < 3; ++a)
              if (it.lo[a] > qhi[a] || it.hi[a] < qlo[a]) return;
            if (!first_x && static_cast<double>(it.lo[0]) * inv_cell_ < start_x) return;
            if (!first_y && static_cast<double>(it.lo[1]) * inv_cell_ < start_y) return;
            if (!first_z && static_cast<double>(it.lo[2]) * inv_cell_ < start_z) return;
            f(it);
          };
          const Cell& c = cells_[slot];
          for (uint32_t k = c.begin; k < c.end; ++k) visit(items_[k]);
          for (uint32_t k = c.extra; k != kEmpty; k = extra_next_[k]) visit(extra_[k]);
        }
  }

  // Like forEachOverlapping, but f returns false for an item that no later query needs: it is
  // then removed from the cell it was met in (reduce prunes faces it is done with). Items added
  // by insert() are never removed.
  template <typename F>
  void pruneOverlapping(const Aabb& query, F&& f) {
    if (cells_.empty()) return;
    float qlo[3], qhi[3];
    int64_t c0[3], c1[3];
    for (int a = 0; a < 3; ++a) {
      qlo[a] = roundDown(query.lo[a] - origin_[a]);
      qhi[a] = roundUp(query.hi[a] - origin_[a]);
      c0[a] = floatCellCoord(qlo[a]);
      c1[a] = floatCellCoord(qhi[a]);
    }
    for (int64_t x = c0[0]; x <= c1[0]; ++x)
      for (int64_t y = c0[1]; y <= c1[1]; ++y)
        for (int64_t z = c0[2]; z <= c1[2]; ++z) {
          const uint32_t slot = findSlot(pack(x, y, z));
          if (slot == kEmpty) continue;
          const bool first_x = x == c0[0], first_y = y == c0[1], first_z = z == c0[2];
          const double start_x = static_cast<double>(x), start_y = static_cast<double>(y),
                       start_z = static_cast<double>(z);
          Cell& c = cells_[slot];
          for (uint32_t k = c.begin; k < c.end;) {
            const Item& it = items_[k];
            bool report = true;
            for (int a = 0; a < 3; ++a)
              if (it.lo[a] > qhi[a] || it.hi[a] < qlo[a]) report = false;
            if (report && ((!first_x && static_cast<double>(it.lo[0]) * inv_cell_ < start_x) ||
                           (!first_y && static_cast<double>(it.lo[1]) * inv_cell_ < start_y) ||
                           (!first_z && static_cast<double>(it.lo[2]) * inv_cell_ < start_z)))
              report = false;
            if (report && !f(it)) {
              items_[k] = items_[--c.end];
              continue;
            }
            ++k;
          }
        }
  }

  // True if some cell touching `query` holds an item whose tag differs from `tag` (mod 64).
  bool anyOtherTagNear(const Aabb& query, uint32_t tag) const {
    if (cells_.empty()) return false;
    int64_t c0[3], c1[3];
    for (int a = 0; a < 3; ++a) {
      c0[a] = floatCellCoord(roundDown(query.lo[a] - origin_[a]));
      c1[a] = floatCellCoord(roundUp(query.hi[a] - origin_[a]));
    }
    const uint64_t own = uint64_t{1} << (tag & 63);
    for (int64_t x = c0[0]; x <= c1[0]; ++x)
      for (int64_t y = c0[1]; y <= c1[1]; ++y)
        for (int64_t z = c0[2]; z <= c1[2]; ++z) {
          const uint32_t slot = findSlot(pack(x, y, z));
          if (slot != kEmpty && (cells_[slot].tags & ~own)) return true;
        }
    return false;
  }

  double cellSize() const { return cell_; }
  size_t cellCount() const { return used_cells_; }
  size_t entryCount() const { return items_.size() + extra_.size(); }

 private:
  static constexpr uint32_t kEmpty = 0xffffffffu;
  struct Cell {
    uint64_t key = ~0ull;
    uint64_t tags = 0;
    uint32_t begin = 0, end = 0;
    uint32_t extra = kEmpty;
  };

  int64_t floatCellCoord(float rel) const {
    return static_cast<int64_t>(std::floor(static_cast<double>(rel) * inv_cell_));
  }
  static float roundDown(double v) {
    float f = static_cast<float>(v);
    return static_cast<double>(f) > v ? std::nextafter(f, -INFINITY) : f;
  }
  static float roundUp(double v) {
    float f = static_cast<float>(v);
    return static_cast<double>(f) < v ? std::nextafter(f, INFINITY) : f;
  }
  static uint64_t pack(int64_t x, int64_t y, int64_t z) {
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
    for (uint64_t i = hash(key) & mask_;; i = (i + 1) & mask_) {
      if (cells_[i].key == key) return static_cast<uint32_t>(i);
      if (cells_[i].key == ~0ull) return kEmpty;
    }
  }
  uint32_t findOrAddSlot(uint64_t key);
  void rehash(size_t capacity);
  Item makeItem(uint32_t id, const Aabb& box, uint32_t tag) const;

  double cell_ = 1, inv_cell_ = 1;
  Vec3 origin_;
  std::vector<Cell> cells_;
  uint64_t mask_ = 0;
  size_t used_cells_ = 0;
  std::vector<Item> items_;
  std::vector<Item> extra_;
  std::vector<uint32_t> extra_next_;
};

}  // namespace meshfuse
