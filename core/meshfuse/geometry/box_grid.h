// A uniform hash grid over boxes, for the fixed-radius triangle queries of reduce and merge.
//
// Each item is entered in every cell its box touches, with a copy of its box (as floats relative
// to the grid origin, rounded outward) and a small tag (the scan), so a query filters candidates
// on contiguous memory before the caller touches anything else. Within a cell, entries are
// grouped in runs of equal tag, so reduce's queries skip their own scan's entries wholesale. An
// item met in several cells of one query is reported once: only from the first cell, per axis, of
// the cells both the item and the query touch. Per cell, the tag its entries share (or a flag that
// they have several) answers "is any other scan near?" without visiting items.
//
// Speed only: the caller makes every decision with exact double geometry.
#pragma once

#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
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
             std::span<const uint32_t> ids = {}) {
    buildWith(
        static_cast<uint32_t>(boxes.size()), [&](uint32_t i) { return boxes[i]; }, tags, cell_size,
        ids);
  }
  // The same with item i's box given by box_of(i) (no array of boxes needed). Building again
  // reuses the grid's memory.
  template <typename BoxOf>
  void buildWith(uint32_t count, BoxOf&& box_of, std::span<const uint32_t> tags, double cell_size,
                 std::span<const uint32_t> ids = {}) {
    Aabb all;
    for (uint32_t i = 0; i < count; ++i) all.extend(box_of(i));
    startBuild(all, count, cell_size);
    // Two passes over the cells each box touches: count per cell, then fill (CSR by cell).
    for (uint32_t i = 0; i < count; ++i) {
      const Item it = makeItem(ids.empty() ? i : ids[i], box_of(i), tags[i]);
      forEachCellKey(it, [&](uint64_t key) {
        Cell& c = cells_[findOrAddSlot(key)];
        ++c.end;
        c.addTag(it.tag);
      });
    }
    layOutCells();
    for (uint32_t i = 0; i < count; ++i) {
      const Item it = makeItem(ids.empty() ? i : ids[i], box_of(i), tags[i]);
      forEachCellKey(it, [&](uint64_t key) { items_[cells_[findSlot(key)].end++] = it; });
    }
    groupRuns();
  }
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
          for (uint32_t r = c.run_begin; r < c.run_begin + c.run_count; ++r)
            for (uint32_t k = runs_[r].begin; k < runs_[r].end; ++k) visit(items_[k]);
          for (uint32_t k = c.extra; k != kEmpty; k = extra_next_[k]) visit(extra_[k]);
        }
  }

  // Like forEachOverlapping, but skips items tagged `skip_tag`, and f returns false for an item
  // that no later query needs: it is then removed from the grid, from every cell it was entered
  // in, so no later query reports it (reduce prunes faces it is done with). Items added by
  // insert() are not visited.
  template <typename F>
  void pruneOverlapping(const Aabb& query, uint32_t skip_tag, F&& f) {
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
          const Cell& c = cells_[slot];
          for (uint32_t r = c.run_begin; r < c.run_begin + c.run_count; ++r) {
            Run& run = runs_[r];
            if (run.tag == skip_tag) continue;
            for (uint32_t k = run.begin; k < run.end;) {
              const Item& it = items_[k];
              if (it.lo[0] > qhi[0] || it.hi[0] < qlo[0] || it.lo[1] > qhi[1] ||
                  it.hi[1] < qlo[1] || it.lo[2] > qhi[2] || it.hi[2] < qlo[2] ||
                  (!first_x && static_cast<double>(it.lo[0]) * inv_cell_ < start_x) ||
                  (!first_y && static_cast<double>(it.lo[1]) * inv_cell_ < start_y) ||
                  (!first_z && static_cast<double>(it.lo[2]) * inv_cell_ < start_z)) {
                ++k;
                continue;
              }
              if (!f(it)) {
                const Item gone = it;
                items_[k] = items_[--run.end];
                eraseElsewhere(gone, pack(x, y, z));
                continue;
              }
              ++k;
            }
          }
        }
  }

  // True if some cell touching `query` holds an item whose tag differs from `tag` (items pruned
  // since build still count: a superset).
  bool anyOtherTagNear(const Aabb& query, uint32_t tag) const {
    if (cells_.empty()) return false;
    int64_t c0[3], c1[3];
    for (int a = 0; a < 3; ++a) {
      c0[a] = floatCellCoord(roundDown(query.lo[a] - origin_[a]));
      c1[a] = floatCellCoord(roundUp(query.hi[a] - origin_[a]));
    }
    for (int64_t x = c0[0]; x <= c1[0]; ++x)
      for (int64_t y = c0[1]; y <= c1[1]; ++y)
        for (int64_t z = c0[2]; z <= c1[2]; ++z) {
          const uint32_t slot = findSlot(pack(x, y, z));
          if (slot == kEmpty) continue;
          const Cell& c = cells_[slot];
          if (c.mixed || (c.tagged && c.tag != tag)) return true;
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
    // The tag of the cell's entries if they all share one (a mask of tag bits would confuse
    // tags equal mod 64, i.e. scans 0 and 64).
    uint32_t tag = 0;
    bool tagged = false, mixed = false;
    uint32_t begin = 0, end = 0;            // entries in items_ (during build: the count in `end`)
    uint32_t run_begin = 0, run_count = 0;  // runs in runs_
    uint32_t extra = kEmpty;

    void addTag(uint32_t t) {
      if (!tagged) {
        tag = t;
        tagged = true;
      } else if (t != tag) {
        mixed = true;
      }
    }
  };
  struct Run {
    uint32_t tag, begin, end;
  };

  int64_t floatCellCoord(float rel) const {
    // floor() without a libm call (the baseline x86-64 target has no rounding instruction).
    const double v = static_cast<double>(rel) * inv_cell_;
    const int64_t i = static_cast<int64_t>(v);
    return i - (static_cast<double>(i) > v);
  }
  // v rounded to a float toward -inf / +inf (boxes are stored rounded outward). One ulp step by
  // hand: nextafterf is a library call, and this is on every query's path. Coordinates here are
  // relative to the grid origin, finite and far from float's range limits.
  static float stepFloat(float f, bool up) {
    if (f == 0.0f)
      return up ? std::numeric_limits<float>::denorm_min()
                : -std::numeric_limits<float>::denorm_min();
    uint32_t bits;
    std::memcpy(&bits, &f, 4);
    bits += ((f > 0) == up) ? 1 : -1;
    std::memcpy(&f, &bits, 4);
    return f;
  }
  static float roundDown(double v) {
    const float f = static_cast<float>(v);
    return static_cast<double>(f) > v ? stepFloat(f, false) : f;
  }
  static float roundUp(double v) {
    const float f = static_cast<float>(v);
    return static_cast<double>(f) < v ? stepFloat(f, true) : f;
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
  void startBuild(const Aabb& all, uint32_t count, double cell_size);
  void layOutCells();
  void groupRuns();
  // fn(cell key) for every cell the item's (stored) box touches.
  template <typename Fn>
  void forEachCellKey(const Item& it, Fn&& fn) const {
    int64_t c0[3], c1[3];
    for (int a = 0; a < 3; ++a) {
      c0[a] = floatCellCoord(it.lo[a]);
      c1[a] = floatCellCoord(it.hi[a]);
    }
    for (int64_t x = c0[0]; x <= c1[0]; ++x)
      for (int64_t y = c0[1]; y <= c1[1]; ++y)
        for (int64_t z = c0[2]; z <= c1[2]; ++z) fn(pack(x, y, z));
  }
  void eraseElsewhere(const Item& it, uint64_t met_key);

  double cell_ = 1, inv_cell_ = 1;
  Vec3 origin_;
  std::vector<Cell> cells_;
  uint64_t mask_ = 0;
  size_t used_cells_ = 0;
  std::vector<Item> items_;
  std::vector<Run> runs_;
  std::vector<Item> extra_;
  std::vector<uint32_t> extra_next_;
};

}  // namespace meshfuse
