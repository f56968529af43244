#include "meshfuse/geometry/box_grid.h"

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

void BoxGrid::build(std::span<const Aabb> boxes, std::span<const uint32_t> tags, double cell_size,
                    std::span<const uint32_t> ids) {
  cell_ = cell_size;
  inv_cell_ = 1.0 / cell_size;
  Aabb all;
  for (const Aabb& b : boxes) all.extend(b);
  origin_ = all.empty() ? Vec3{} : all.lo;
  cells_.clear();
  used_cells_ = 0;
  items_.clear();
  extra_.clear();
  extra_next_.clear();
  rehash(std::max<size_t>(16, std::bit_ceil(boxes.size() / 2 + 1)));
  // Two passes over the cells each box touches: count per cell, then fill (CSR by cell).
  auto forEachCell = [&](const Item& it, auto&& fn) {
    int64_t c0[3], c1[3];
    for (int a = 0; a < 3; ++a) {
      c0[a] = floatCellCoord(it.lo[a]);
      c1[a] = floatCellCoord(it.hi[a]);
    }
    for (int64_t x = c0[0]; x <= c1[0]; ++x)
      for (int64_t y = c0[1]; y <= c1[1]; ++y)
        for (int64_t z = c0[2]; z <= c1[2]; ++z) fn(pack(x, y, z));
  };
  std::vector<Item> made(boxes.size());
  for (uint32_t i = 0; i < boxes.size(); ++i) {
    made[i] = makeItem(ids.empty() ? i : ids[i], boxes[i], tags[i]);
    forEachCell(made[i], [&](uint64_t key) {
      Cell& c = cells_[findOrAddSlot(key)];
      ++c.end;
      c.tags |= uint64_t{1} << (tags[i] & 63);
    });
  }
  uint32_t total = 0;
  for (Cell& c : cells_) {
    if (c.key == ~0ull) continue;
    c.begin = total;
    total += c.end;
    c.end = c.begin;
  }
  items_.resize(total);
  for (uint32_t i = 0; i < boxes.size(); ++i)
    forEachCell(made[i], [&](uint64_t key) { items_[cells_[findSlot(key)].end++] = made[i]; });
}

void BoxGrid::insert(uint32_t id, const Aabb& box, uint32_t tag) {
  const Item it = makeItem(id, box, tag);
  int64_t c0[3], c1[3];
  for (int a = 0; a < 3; ++a) {
    c0[a] = floatCellCoord(it.lo[a]);
    c1[a] = floatCellCoord(it.hi[a]);
  }
  for (int64_t x = c0[0]; x <= c1[0]; ++x)
    for (int64_t y = c0[1]; y <= c1[1]; ++y)
      for (int64_t z = c0[2]; z <= c1[2]; ++z) {
        const uint32_t slot = findOrAddSlot(pack(x, y, z));
        extra_.push_back(it);
        extra_next_.push_back(cells_[slot].extra);
        cells_[slot].extra = static_cast<uint32_t>(extra_.size() - 1);
        cells_[slot].tags |= uint64_t{1} << (tag & 63);
      }
}

}  // namespace meshfuse
