// A uniform hash grid over boxes, for the fixed-radius triangle queries of reduce and merge.
//
// Each item is entered in every cell its box touches. An entry is 16 bytes: the item's id and
// its box clipped to the cell, per axis as 1 + floor / 1 + ceil of the position in the cell in
// steps of 1/2^14 cell (0 and 2^14 + 1 for a box reaching past the cell's low or high side), so
// a query filters candidates on contiguous memory, four to a cache line, before the caller
// touches anything else. Boxes are first made floats relative to the grid origin, rounded
// outward; both roundings only widen (the query's too), so a query reports every overlapping
// box and maybe some that miss it by less than 2^-13 cell (plus a float ulp). Within a cell,
// entries are grouped in runs of equal tag (the scan), so reduce's queries skip their own scan's
// entries wholesale. An item met in several cells of one query is reported once: only from the
// first cell, per axis, of the cells both the item and the query touch (an entry whose low side is
// 0 started in an earlier cell). Per cell, the tag its entries share (or a flag that they have
// several) answers "is any other scan near?" without visiting items.
//
// Speed only: the caller makes every decision with exact double geometry.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <optional>
#include <span>
#include <vector>
#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "meshfuse/geometry/vec3.h"

namespace meshfuse {

class BoxGrid {
 public:
  // What a query reports.
  struct Hit {
    uint32_t id;
    uint32_t tag;
    // pruneOverlapping only: where the entry it was met by sat (for removeMet).
    uint32_t run = 0, entry = 0;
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
    // Items in tag order (faces grouped by scan, as reduce and merge give them) fill each cell
    // in tag order, so the runs are made as the entries are placed; otherwise the entries are
    // grouped afterwards (groupRuns), which needs every entry's tag.
    const bool in_tag_order = std::is_sorted(tags.begin(), tags.begin() + count);
    // Two passes over the cells each box touches: count per cell, then fill (CSR by cell). The
    // box is made again in each pass rather than kept: an array of items would be fresh memory,
    // and first touching it costs more (page faults) than computing the boxes anew.
    auto item = [&](uint32_t i) { return makeItem(ids.empty() ? i : ids[i], box_of(i), tags[i]); };
    for (uint32_t i = 0; i < count; ++i) {
      const Item it = item(i);
      forEachCell(it.lo, it.hi, [&](int64_t x, int64_t y, int64_t z) {
        Cell& c = cells_[findOrAddSlot(pack(x, y, z))];
        if (c.end++ == 0 || c.last_tag != it.tag) ++c.run_count;
        c.last_tag = it.tag;
        c.addTag(it.tag);
      });
    }
    layOutCells(in_tag_order);
    for (uint32_t i = 0; i < count; ++i) {
      const Item it = item(i);
      forEachCell(it.lo, it.hi, [&](int64_t x, int64_t y, int64_t z) {
        Cell& c = cells_[findSlot(pack(x, y, z))];
        const uint32_t k = c.end++;
        entries_[k] = makeEntry(it, {x, y, z});
        if (!in_tag_order) {
          entry_tags_[k] = it.tag;
        } else if (c.run_count > 0 && runs_[c.run_begin + c.run_count - 1].tag == it.tag) {
          runs_[c.run_begin + c.run_count - 1].end = k + 1;
        } else {
          runs_[c.run_begin + c.run_count++] = {it.tag, k, k + 1};
        }
      });
    }
    if (!in_tag_order) groupRuns();
  }
  // Empty, its memory given back (for others to use before the next build).
  void release() {
    // (Swapped with empty vectors: `v = {}` would keep the capacity.)
    std::vector<Cell>().swap(cells_);
    std::vector<Entry>().swap(entries_);
    std::vector<uint32_t>().swap(entry_tags_);
    std::vector<Run>().swap(runs_);
    std::vector<ExtraBlock>().swap(extra_);
    mask_ = 0;
    used_cells_ = extra_items_ = 0;
  }
  // An empty grid over `bounds` (its origin: bounds.lo), for items added by insert() only.
  void reset(const Aabb& bounds, double cell_size) {
    startBuild(bounds, 0, cell_size);
    layOutCells(false);
    groupRuns();
  }
  // Cells are computed from the stored (float, relative) boxes, for items and queries alike, so
  // an item is always found in the cells it was entered in.
  // Adds an item after build (merge's created triangles).
  void insert(uint32_t id, const Aabb& box, uint32_t tag);

  // f(Hit) once for every item whose box overlaps `query` (and maybe some that miss it by
  // less than the grid's resolution, see above).
  template <typename F>
  void forEachOverlapping(const Aabb& query, F&& f) const {
    visitOverlapping(query, false, 0, true, [&](Hit h) {
      f(h);
      return false;
    });
  }

  // True if pred(Hit) holds for some item overlapping `query` (as forEachOverlapping reports
  // them) whose tag is not skip_tag; stops at the first. pred may be asked about an item more
  // than once (once per cell it shares with the query), so it must not count.
  template <typename Pred>
  bool anyOverlapping(const Aabb& query, uint32_t skip_tag, Pred&& pred) const {
    return visitOverlapping(query, true, skip_tag, false, pred);
  }

  // Like forEachOverlapping, but skips items tagged `skip_tag`, and f returns false for an item
  // that no later query needs: its entry in the cell it was met in is then removed. Its entries
  // in other cells stay until a query meets them, so f may be asked about the same item again
  // and must answer false again (reduce's reasons to prune are final). Items added by insert()
  // are not visited.
  template <typename F>
  void pruneOverlapping(const Aabb& query, uint32_t skip_tag, F&& f) {
    if (cells_.empty()) return;
    const Query q = makeQuery(query);
    // The query's cells in batches: first every cell's slot (independent hash probes, so their
    // cache misses overlap), then a prefetch of each cell's runs, then the scans.
    constexpr int kBatch = 16;
    uint32_t slots[kBatch];
    int64_t at[kBatch][3];
    int batched = 0;
    auto scan = [&] {
      for (int i = 0; i < batched; ++i) __builtin_prefetch(&runs_[cells_[slots[i]].run_begin]);
      for (int i = 0; i < batched; ++i) {
        const QueryInCell in = q.in(at[i][0], at[i][1], at[i][2]);
        const Cell& c = cells_[slots[i]];
        Entry* e = entries_.data();
        for (uint32_t r = c.run_begin; r < c.run_begin + c.run_count; ++r) {
          Run& run = runs_[r];
          if (run.tag == skip_tag) continue;
          // The scan for the next reported entry has no call in it (registers stay put).
          uint32_t k = run.begin, end = run.end;
          while (true) {
            k = in.next(e, k, end);
            if (k == end) break;
            if (f(Hit{e[k].id, run.tag, r, k})) {
              ++k;
            } else {
              e[k] = e[--end];
              run.end = end;
            }
          }
        }
      }
      batched = 0;
    };
    for (int64_t x = q.c0[0]; x <= q.c1[0]; ++x)
      for (int64_t y = q.c0[1]; y <= q.c1[1]; ++y)
        for (int64_t z = q.c0[2]; z <= q.c1[2]; ++z) {
          const uint32_t slot = findSlot(pack(x, y, z));
          if (slot == kEmpty) continue;
          slots[batched] = slot;
          at[batched][0] = x;
          at[batched][1] = y;
          at[batched][2] = z;
          if (++batched == kBatch) scan();
        }
    scan();
  }

  // Removes the entry a pruneOverlapping hit was met by, if it is still where it was (a later
  // prune may have moved it; then it stays until a query meets it again): for an item no later
  // query needs.
  void removeMet(const Hit& h) {
    Run& run = runs_[h.run];
    if (h.entry < run.end && entries_[h.entry].id == h.id) entries_[h.entry] = entries_[--run.end];
  }

  // True if some cell touching `query` holds an item whose tag differs from `tag` (items pruned
  // since build still count: a superset).
  bool anyOtherTagNear(const Aabb& query, uint32_t tag) const {
    if (cells_.empty()) return false;
    int64_t c0[3], c1[3];
    for (int a = 0; a < 3; ++a) {
      c0[a] = floatCellCoord(floatAtOrBelow(query.lo[a] - origin_[a]));
      c1[a] = floatCellCoord(floatAtOrAbove(query.hi[a] - origin_[a]));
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

  // For any box that holds `point` and lies within `reach` of it on every axis: what
  // anyOtherTagNear(box, tag) answers, where the cells around the point tell it alone (nullopt:
  // ask anyOtherTagNear). True if the point's own cell holds another tag (every such box touches
  // that cell). False if every item in the 27 cells around it has `tag`, for a reach under a
  // cell (such a box's cells lie among those 27); that finding is memoised per cell, so a
  // query there costs one probe. For reduce's per-face test (a corner; twice the radius plus
  // the min gap). The memo is off once items are inserted.
  std::optional<bool> otherTagNearPoint(const Vec3& point, double reach, uint32_t tag) {
    if (cells_.empty()) return false;
    int64_t c[3];
    for (int a = 0; a < 3; ++a) c[a] = floorToInt((point[a] - origin_[a]) * inv_cell_);
    const uint32_t slot = findSlot(pack(c[0], c[1], c[2]));
    if (slot == kEmpty) return std::nullopt;
    Cell& home = cells_[slot];
    if (home.mixed || (home.tagged && home.tag != tag)) return true;
    if (inserted_ || !(reach + float_slack_ < 0.99 * cell_)) return std::nullopt;
    if (home.near == Near::kUnknown) home.near = neighbourhood(c, home.near_tag);
    if (home.near == Near::kOneTag && home.near_tag == tag) return false;
    return std::nullopt;
  }

  double cellSize() const { return cell_; }
  size_t cellCount() const { return used_cells_; }
  size_t entryCount() const { return entries_.size() + extra_items_; }

 private:
  static constexpr uint32_t kEmpty = 0xffffffffu;
  // The items overlapping `query`: f(Hit) for each, but not for those tagged skip_tag (if
  // `skip`), an inserted item only from the first cell it shares with the query if `once` (the
  // built entries always so); stops at the first f that returns true, and says whether it did.
  template <typename F>
  bool visitOverlapping(const Aabb& query, bool skip, uint32_t skip_tag, bool once, F&& f) const {
    if (cells_.empty()) return false;
    const Query q = makeQuery(query);
    for (int64_t x = q.c0[0]; x <= q.c1[0]; ++x)
      for (int64_t y = q.c0[1]; y <= q.c1[1]; ++y)
        for (int64_t z = q.c0[2]; z <= q.c1[2]; ++z) {
          const uint32_t slot = findSlot(pack(x, y, z));
          if (slot == kEmpty) continue;
          const QueryInCell in = q.in(x, y, z);
          const Cell& c = cells_[slot];
          const Entry* e = entries_.data();
          for (uint32_t r = c.run_begin; r < c.run_begin + c.run_count; ++r) {
            if (skip && runs_[r].tag == skip_tag) continue;
            const uint32_t end = runs_[r].end;
            for (uint32_t k = in.next(e, runs_[r].begin, end); k < end; k = in.next(e, k + 1, end))
              if (f(Hit{e[k].id, runs_[r].tag})) return true;
          }
          // Inserted items keep their float boxes.
          const int64_t cell[3] = {x, y, z};
          for (uint32_t b = c.extra; b != kEmpty; b = extra_[b].next) {
            const ExtraBlock& block = extra_[b];
            for (uint32_t j = 0; j < block.count; ++j) {
              const Item& it = block.items[j];
              if (skip && it.tag == skip_tag) continue;
              bool report = true;
              for (int a = 0; a < 3 && report; ++a)
                report = it.lo[a] <= q.hi[a] && it.hi[a] >= q.lo[a] &&
                         (!once || cell[a] == q.c0[a] || floatCellCoord(it.lo[a]) == cell[a]);
              if (report && f(Hit{it.id, it.tag})) return true;
            }
          }
        }
    return false;
  }
  static constexpr int kSteps = 1 << 14;  // quantisation steps per cell (fits int16 lanes)
  // An item's box as floats relative to the origin, rounded outward.
  struct Item {
    float lo[3], hi[3];
    uint32_t id;
    uint32_t tag;
  };
  // An item's box within one cell (see the top of this file).
  struct Entry {
    uint16_t lo[3], hi[3];
    uint32_t id;
  };
  static_assert(sizeof(Entry) == 16);
  // A query's box within one cell, quantised the same way, as bounds on an entry's eight
  // 16-bit lanes (lo x3, hi x3, id x2): an entry is reported if min <= lane <= max in every
  // lane. Per axis: lo >= 1 unless this is the query's first cell (an item is reported from
  // the first cell they share), lo <= the query's hi, hi >= the query's lo; the id is free.
  // GCC/Clang vector extensions: two compares over all lanes at once (SSE2, NEON).
  typedef int16_t Lanes __attribute__((vector_size(16)));
  struct QueryInCell {
    Lanes min, max;
    bool reports(const Entry& e) const {
      Lanes v;
      std::memcpy(&v, &e, sizeof v);
      const Lanes out = (min > v) | (v > max);
      uint64_t w[2];
      std::memcpy(w, &out, sizeof w);
      return (w[0] | w[1]) == 0;
    }
    // The first of e[k, end) reported, or end: the loop every query spends its time in (most
    // entries of a cell miss the query), four entries at a time where SSE2 is there.
    uint32_t next(const Entry* e, uint32_t k, uint32_t end) const {
#if defined(__SSE2__)
      const __m128i lo = reinterpret_cast<__m128i>(min), hi = reinterpret_cast<__m128i>(max);
      auto outside = [&](uint32_t i) {
        const __m128i v = _mm_loadu_si128(reinterpret_cast<const __m128i*>(e + i));
        return _mm_movemask_epi8(_mm_or_si128(_mm_cmpgt_epi16(lo, v), _mm_cmpgt_epi16(v, hi)));
      };
      for (; k + 4 <= end; k += 4) {
        const int m0 = outside(k), m1 = outside(k + 1), m2 = outside(k + 2), m3 = outside(k + 3);
        if ((m0 == 0) | (m1 == 0) | (m2 == 0) | (m3 == 0))
          return k + (m0 == 0 ? 0 : m1 == 0 ? 1 : m2 == 0 ? 2 : 3);
      }
#endif
      while (k < end && !reports(e[k])) ++k;
      return k;
    }
  };
  struct Query {
    float lo[3], hi[3];
    int64_t c0[3], c1[3];
    uint16_t first_lo[3], last_hi[3];  // quantised in the first and the last cell per axis
    QueryInCell in(int64_t x, int64_t y, int64_t z) const {
      const int64_t c[3] = {x, y, z};
      QueryInCell r;
      for (int a = 0; a < 3; ++a) {
        const bool first = c[a] == c0[a];
        r.min[a] = first ? 0 : 1;  // entry lo
        r.max[a] = static_cast<int16_t>(c[a] == c1[a] ? last_hi[a] : kSteps + 1);
        r.min[3 + a] = static_cast<int16_t>(first ? first_lo[a] : 0);  // entry hi
        r.max[3 + a] = kSteps + 1;
      }
      r.min[6] = r.min[7] = INT16_MIN;
      r.max[6] = r.max[7] = INT16_MAX;
      return r;
    }
  };
  Query makeQuery(const Aabb& query) const {
    Query q;
    for (int a = 0; a < 3; ++a) {
      q.lo[a] = floatAtOrBelow(query.lo[a] - origin_[a]);
      q.hi[a] = floatAtOrAbove(query.hi[a] - origin_[a]);
      q.c0[a] = floatCellCoord(q.lo[a]);
      q.c1[a] = floatCellCoord(q.hi[a]);
      q.first_lo[a] = quantLo(q.lo[a], q.c0[a]);
      q.last_hi[a] = quantHi(q.hi[a], q.c1[a]);
    }
    return q;
  }
  // Position of `rel` in cell `c` of its axis: 0 if before the cell, else 1 + floor of the
  // position in steps; quantHi: kSteps + 1 if past the cell, else 1 + ceil. Both are
  // monotone in rel, and quantLo(r) <= quantHi(r).
  uint16_t quantLo(float rel, int64_t c) const {
    if (floatCellCoord(rel) < c) return 0;
    const double u = (static_cast<double>(rel) * inv_cell_ - static_cast<double>(c)) * kSteps;
    return static_cast<uint16_t>(1 + std::min<int64_t>(static_cast<int64_t>(u), kSteps));
  }
  uint16_t quantHi(float rel, int64_t c) const {
    if (floatCellCoord(rel) > c) return kSteps + 1;
    const double u = (static_cast<double>(rel) * inv_cell_ - static_cast<double>(c)) * kSteps;
    int64_t i = static_cast<int64_t>(u);
    i += static_cast<double>(i) < u;
    return static_cast<uint16_t>(1 + std::min<int64_t>(i, kSteps));
  }
  Entry makeEntry(const Item& it, const std::array<int64_t, 3>& cell) const {
    Entry e;
    for (int a = 0; a < 3; ++a) {
      e.lo[a] = quantLo(it.lo[a], cell[a]);
      e.hi[a] = quantHi(it.hi[a], cell[a]);
    }
    e.id = it.id;
    return e;
  }
  // What the 27 cells around a cell hold (memoised by otherTagNearPoint).
  enum class Near : uint8_t { kUnknown, kOneTag, kSeveral };
  struct Cell {
    uint64_t key = ~0ull;
    // The tag of the cell's entries if they all share one (a mask of tag bits would confuse
    // tags equal mod 64, i.e. scans 0 and 64).
    uint32_t tag = 0;
    bool tagged = false, mixed = false;
    Near near = Near::kUnknown;
    uint32_t begin = 0, end = 0;  // entries in entries_ (during build: the count in `end`)
    uint32_t run_begin = 0, run_count = 0;  // runs in runs_
    uint32_t extra = kEmpty;
    uint32_t near_tag = 0;  // kOneTag: the tag
    uint32_t last_tag = 0;  // during build: the tag of the last entry counted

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
    return floorToInt(static_cast<double>(rel) * inv_cell_);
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
  // kOneTag (and the tag) if every item in the 27 cells around cell c has one tag.
  Near neighbourhood(const int64_t* c, uint32_t& tag) const;
  void rehash(size_t capacity);
  Item makeItem(uint32_t id, const Aabb& box, uint32_t tag) const;
  void startBuild(const Aabb& all, uint32_t count, double cell_size);
  // Places each cell's entries (and, if in_tag_order, its runs: one per tag change counted).
  void layOutCells(bool in_tag_order);
  void groupRuns();
  // fn(x, y, z) for every cell a (stored, relative float) box touches.
  template <typename Fn>
  void forEachCell(const float* lo, const float* hi, Fn&& fn) const {
    int64_t c0[3], c1[3];
    for (int a = 0; a < 3; ++a) {
      c0[a] = floatCellCoord(lo[a]);
      c1[a] = floatCellCoord(hi[a]);
    }
    for (int64_t x = c0[0]; x <= c1[0]; ++x)
      for (int64_t y = c0[1]; y <= c1[1]; ++y)
        for (int64_t z = c0[2]; z <= c1[2]; ++z) fn(x, y, z);
  }

  double cell_ = 1, inv_cell_ = 1;
  // Bounds a float rounding of a position relative to the origin (4 ulps of the largest).
  double float_slack_ = 0;
  bool inserted_ = false;
  Vec3 origin_;
  std::vector<Cell> cells_;
  uint64_t mask_ = 0;
  size_t used_cells_ = 0;
  std::vector<Entry> entries_;
  std::vector<uint32_t> entry_tags_;  // during build only
  std::vector<Run> runs_;
  // Items added by insert(): per cell a list of blocks (newest first), so a query walks
  // contiguous items, not one link per item.
  static constexpr uint32_t kBlockItems = 7;
  struct ExtraBlock {
    Item items[kBlockItems];
    uint32_t count = 0;
    uint32_t next = kEmpty;
  };
  std::vector<ExtraBlock> extra_;
  size_t extra_items_ = 0;
};

}  // namespace meshfuse
