#include "meshfuse/geometry/uniform_grid.h"

#include <algorithm>
#include <bit>

namespace meshfuse {

void UniformGrid::growPad(const Vec3& p, const Aabb& box) {
  if (box.empty()) return;
  pad_ = componentMax(pad_, componentMax(box.hi - p, p - box.lo));
}

void UniformGrid::rehash(size_t capacity) {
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

uint32_t UniformGrid::findOrAddSlot(uint64_t key) {
  if ((used_cells_ + 1) * 2 > cells_.size()) rehash(std::max<size_t>(16, cells_.size() * 2));
  uint64_t i = hash(key) & mask_;
  while (cells_[i].key != ~0ull) {
    if (cells_[i].key == key) return static_cast<uint32_t>(i);
    i = (i + 1) & mask_;
  }
  cells_[i].key = key;
  cells_[i].begin = cells_[i].end = 0;
  ++used_cells_;
  return static_cast<uint32_t>(i);
}

void UniformGrid::build(std::span<const Vec3> points, std::span<const Aabb> boxes,
                        double cell_size) {
  cell_ = cell_size;
  inv_cell_ = 1.0 / cell_size;
  pad_ = {0, 0, 0};
  Aabb all;
  for (const Vec3& p : points) all.extend(p);
  origin_ = all.empty() ? Vec3{} : all.lo;
  items_.clear();
  extra_item_.clear();
  extra_next_.clear();
  used_cells_ = 0;
  const size_t n = points.size();
  std::vector<std::pair<uint64_t, uint32_t>> keyed(n);
  for (size_t i = 0; i < n; ++i) {
    keyed[i] = {pack(coord(points[i].x, 0), coord(points[i].y, 1), coord(points[i].z, 2)),
                static_cast<uint32_t>(i)};
    if (!boxes.empty()) growPad(points[i], boxes[i]);
  }
  std::sort(keyed.begin(), keyed.end());
  size_t distinct = 0;
  for (size_t i = 0; i < n; ++i)
    if (i == 0 || keyed[i].first != keyed[i - 1].first) ++distinct;
  cells_.clear();
  rehash(std::max<size_t>(16, std::bit_ceil(distinct * 2 + 1)));
  items_.resize(n);
  for (size_t i = 0; i < n;) {
    size_t j = i;
    while (j < n && keyed[j].first == keyed[i].first) {
      items_[j] = keyed[j].second;
      ++j;
    }
    const uint32_t slot = findOrAddSlot(keyed[i].first);
    cells_[slot].begin = static_cast<uint32_t>(i);
    cells_[slot].end = static_cast<uint32_t>(j);
    i = j;
  }
}

void UniformGrid::insert(uint32_t item, const Vec3& point, const Aabb& box) {
  growPad(point, box);
  const uint32_t slot =
      findOrAddSlot(pack(coord(point.x, 0), coord(point.y, 1), coord(point.z, 2)));
  extra_item_.push_back(item);
  extra_next_.push_back(cells_[slot].extra);
  cells_[slot].extra = static_cast<uint32_t>(extra_item_.size() - 1);
}

}  // namespace meshfuse
