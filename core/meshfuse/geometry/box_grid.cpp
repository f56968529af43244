#include "meshfuse/geometry/box_grid.h"
#include "meshfuse/common/huge_pages.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <limits>

namespace meshfuse {

BoxGrid::Item BoxGrid::makeItem(uint32_t id, const Aabb& box, uint32_t tag) const {
  Item it;
  for (int a = 0; a < 3; ++a) {
    it.lo[a] = floatAtOrBelow(box.lo[a] - origin_[a]);
    it.hi[a] = floatAtOrAbove(box.hi[a] - origin_[a]);
  }
  it.id = id;
  it.tag = tag;
  return it;
}

void BoxGrid::rehash(size_t capacity) {
  std::vector<Cell> old = std::move(cells_);
  cells_.assign(capacity, Cell{});
  mask_ = capacity - 1;
  for (const Cell& c : old) {
    if (c.key == ~0ull) continue;
    uint64_t i = hash(c.key) & mask_;
    while (cells_[i].key != ~0ull) i = (i + 1) & mask_;
    cells_[i] = c;
  }
}

uint32_t BoxGrid::findOrAddSlot(uint64_t key) {
  if ((used_cells_ + 1) * 2 > cells_.size()) rehash(std::max<size_t>(16, cells_.size() * 2));
  uint64_t i = hash(key) & mask_;
  while (cells_[i].key != ~0ull) {
    if (cells_[i].key == key) return static_cast<uint32_t>(i);
    i = (i + 1) & mask_;
  }
  cells_[i] = Cell{};
  cells_[i].key = key;
  ++used_cells_;
  return static_cast<uint32_t>(i);
}

void BoxGrid::startBuild(const Aabb& all, uint32_t count, double cell_size) {
  cell_ = cell_size;
  inv_cell_ = 1.0 / cell_size;
  origin_ = all.empty() ? Vec3{} : all.lo;
  inserted_ = false;
  double extent = 0;
  if (!all.empty())
    for (int a = 0; a < 3; ++a) extent = std::max(extent, all.hi[a] - all.lo[a]);
  float_slack_ = 4 * extent * std::numeric_limits<float>::epsilon();
  used_cells_ = 0;
  entries_.clear();
  extra_.clear();
  extra_items_ = 0;
  // The table starts small and doubles as cells are added (at most half full): it holds the
  // cells in use, not one slot per item (a surface's faces share cells by the hundred), so its
  // probes stay in cache.
  const size_t capacity = std::clamp<size_t>(std::bit_ceil(size_t{count} / 2 + 1), 16, 1024);
  cells_.assign(capacity, Cell{});  // reuses the memory of a previous build where it fits
  mask_ = capacity - 1;
}

void BoxGrid::layOutCells(bool in_tag_order) {
  uint32_t total = 0, total_runs = 0;
  for (Cell& c : cells_) {
    if (c.key == ~0ull) continue;
    c.begin = total;
    total += c.end;
    c.end = c.begin;
    c.run_begin = total_runs;
    total_runs += c.run_count;
    c.run_count = 0;  // (counts the runs made while the entries are placed)
  }
  reserveHuge(entries_, total);
  entries_.resize(total);
  if (in_tag_order) {
    runs_.resize(total_runs);
    std::vector<uint32_t>().swap(entry_tags_);
  } else {
    entry_tags_.resize(total);
  }
}

// Groups each cell's entries by tag (stable, so entries keep item order within a run).
void BoxGrid::groupRuns() {
  runs_.clear();
  std::vector<uint32_t> order;
  std::vector<Entry> sorted;
  for (Cell& c : cells_) {
    if (c.key == ~0ull) continue;
    const auto tags = entry_tags_.begin();
    // Items given in tag order (faces grouped by scan) need no sorting.
    if (!std::is_sorted(tags + c.begin, tags + c.end)) {
      order.resize(c.end - c.begin);
      for (uint32_t k = 0; k < order.size(); ++k) order[k] = c.begin + k;
      std::stable_sort(order.begin(), order.end(),
                       [&](uint32_t a, uint32_t b) { return entry_tags_[a] < entry_tags_[b]; });
      sorted.clear();
      for (uint32_t k : order) sorted.push_back(entries_[k]);
      std::sort(tags + c.begin, tags + c.end);
      std::copy(sorted.begin(), sorted.end(), entries_.begin() + c.begin);
    }
    c.run_begin = static_cast<uint32_t>(runs_.size());
    for (uint32_t k = c.begin; k < c.end; ++k)
      if (k == c.begin || entry_tags_[k] != entry_tags_[k - 1])
        runs_.push_back({entry_tags_[k], k, k + 1});
      else
        runs_.back().end = k + 1;
    c.run_count = static_cast<uint32_t>(runs_.size()) - c.run_begin;
  }
  std::vector<uint32_t>().swap(entry_tags_);
}

BoxGrid::Near BoxGrid::neighbourhood(const int64_t* c, uint32_t& tag) const {
  bool any = false;
  for (int64_t x = c[0] - 1; x <= c[0] + 1; ++x)
    for (int64_t y = c[1] - 1; y <= c[1] + 1; ++y)
      for (int64_t z = c[2] - 1; z <= c[2] + 1; ++z) {
        const uint32_t slot = findSlot(pack(x, y, z));
        if (slot == kEmpty) continue;
        const Cell& n = cells_[slot];
        if (n.mixed || (n.tagged && any && n.tag != tag)) return Near::kSeveral;
        if (n.tagged && !any) {
          tag = n.tag;
          any = true;
        }
      }
  return any ? Near::kOneTag : Near::kSeveral;
}

void BoxGrid::insert(uint32_t id, const Aabb& box, uint32_t tag) {
  inserted_ = true;  // tags change: the neighbourhood memo is off
  const Item it = makeItem(id, box, tag);
  forEachCell(it.lo, it.hi, [&](int64_t x, int64_t y, int64_t z) {
    const uint32_t slot = findOrAddSlot(pack(x, y, z));
    uint32_t& head = cells_[slot].extra;
    if (head == kEmpty || extra_[head].count == kBlockItems) {
      extra_.emplace_back();
      extra_.back().next = head;
      head = static_cast<uint32_t>(extra_.size() - 1);
    }
    ExtraBlock& block = extra_[head];
    block.items[block.count++] = it;
    ++extra_items_;
    cells_[slot].addTag(tag);
  });
}

}  // namespace meshfuse
