#include "meshfuse/geometry/box_grid.h"
#include "meshfuse/common/huge_pages.h"

#include <algorithm>
#include <bit>

namespace meshfuse {

BoxGrid::Item BoxGrid::makeItem(uint32_t id, const Aabb& box, uint32_t tag) const {
  Item it;
  for (int a = 0; a < 3; ++a) {
    it.lo[a] = roundDown(box.lo[a] - origin_[a]);
    it.hi[a] = roundUp(box.hi[a] - origin_[a]);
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
  used_cells_ = 0;
  items_.clear();
  extra_.clear();
  extra_next_.clear();
  const size_t capacity = std::max<size_t>(16, std::bit_ceil(size_t{count} / 2 + 1));
  reserveHuge(cells_, capacity);
  cells_.assign(capacity, Cell{});  // reuses the memory of a previous build where it fits
  mask_ = capacity - 1;
}

void BoxGrid::layOutCells() {
  uint32_t total = 0;
  for (Cell& c : cells_) {
    if (c.key == ~0ull) continue;
    c.begin = total;
    total += c.end;
    c.end = c.begin;
  }
  reserveHuge(items_, total);
  items_.resize(total);
}

// Groups each cell's entries by tag (stable, so entries keep item order within a run).
void BoxGrid::groupRuns() {
  runs_.clear();
  for (Cell& c : cells_) {
    if (c.key == ~0ull) continue;
    // Items given in tag order (faces grouped by scan) need no sorting.
    const auto by_tag = [](const Item& a, const Item& b) { return a.tag < b.tag; };
    if (!std::is_sorted(items_.begin() + c.begin, items_.begin() + c.end, by_tag))
      std::stable_sort(items_.begin() + c.begin, items_.begin() + c.end, by_tag);
    c.run_begin = static_cast<uint32_t>(runs_.size());
    for (uint32_t k = c.begin; k < c.end; ++k)
      if (k == c.begin || items_[k].tag != items_[k - 1].tag)
        runs_.push_back({items_[k].tag, k, k + 1});
      else
        runs_.back().end = k + 1;
    c.run_count = static_cast<uint32_t>(runs_.size()) - c.run_begin;
  }
}

// A pruned item has one copy in every cell its box touches; the one in `met_key` is gone
// already.
void BoxGrid::eraseElsewhere(const Item& it, uint64_t met_key) {
  auto same = [&](const Item& o) {
    return o.id == it.id && o.lo[0] == it.lo[0] && o.lo[1] == it.lo[1] && o.lo[2] == it.lo[2] &&
           o.hi[0] == it.hi[0] && o.hi[1] == it.hi[1] && o.hi[2] == it.hi[2];
  };
  auto eraseFrom = [&](const Cell& c) {
    for (uint32_t r = c.run_begin; r < c.run_begin + c.run_count; ++r) {
      Run& run = runs_[r];
      if (run.tag != it.tag) continue;
      for (uint32_t k = run.begin; k < run.end; ++k)
        if (same(items_[k])) {
          items_[k] = items_[--run.end];
          return;
        }
    }
  };
  forEachCellKey(it, [&](uint64_t key) {
    if (key == met_key) return;
    const uint32_t slot = findSlot(key);
    if (slot != kEmpty) eraseFrom(cells_[slot]);
  });
}

void BoxGrid::insert(uint32_t id, const Aabb& box, uint32_t tag) {
  const Item it = makeItem(id, box, tag);
  forEachCellKey(it, [&](uint64_t key) {
    const uint32_t slot = findOrAddSlot(key);
    extra_.push_back(it);
    extra_next_.push_back(cells_[slot].extra);
    cells_[slot].extra = static_cast<uint32_t>(extra_.size() - 1);
    cells_[slot].addTag(tag);
  });
}

}  // namespace meshfuse
