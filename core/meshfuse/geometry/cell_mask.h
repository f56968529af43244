// A bit per cell of a coarse lattice: a cheap test of whether a box may meet any of the boxes
// marked so far, before a slower exact query (the tiled engine's certainty check asks it of
// every candidate face; most meet no tainted face).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "meshfuse/geometry/vec3.h"

namespace meshfuse {

// A bit per cell of a lattice over `bounds` (cells of at least `cell`, coarser if more than
// kMaxCells would be needed, whatever the bounds' shape): set for the cells a marked box, grown by
// a millionth of a cell, meets. A box meeting no set cell meets no marked box, not even one a box
// grid reports for its rounding outward (boxes beyond the bounds count in the cells at their edge,
// which errs only towards a set cell).
class CellMask {
 public:
  static constexpr double kMaxCells = 1 << 22;
  void reset(const Aabb& bounds, double cell) {
    lo_ = bounds.lo;
    const Vec3 size = bounds.hi - bounds.lo;
    // Per axis, the cells that cover the bounds (empty bounds: one), as a double (no overflow).
    auto cells = [&](int a, double c) {
      return size[a] > 0 ? std::max(std::ceil(size[a] / c), 1.0) : 1;
    };
    auto count = [&](double c) { return cells(0, c) * cells(1, c) * cells(2, c); };
    // Coarser cells until they fit: first as if the bounds were a cube, then by steps (flat or
    // long bounds, whose thin axes keep one cell, need more).
    if (count(cell) > kMaxCells) cell *= std::cbrt(count(cell) / kMaxCells);
    while (count(cell) > kMaxCells) cell *= 1.25;
    cell_ = cell;
    inv_ = 1 / cell;
    slack_ = cell * 1e-6;
    for (int a = 0; a < 3; ++a) dim_[a] = static_cast<int64_t>(cells(a, cell));
    bits_.assign(static_cast<size_t>((dim_[0] * dim_[1] * dim_[2] + 63) / 64), 0);
  }
  double cellSize() const { return cell_; }
  size_t cellCount() const { return static_cast<size_t>(dim_[0] * dim_[1] * dim_[2]); }
  void mark(const Aabb& box) {
    visit(box.inflated(slack_), [&](size_t i) {
      bits_[i >> 6] |= uint64_t{1} << (i & 63);
      return false;
    });
  }
  bool any(const Aabb& box) const {
    return visit(box, [&](size_t i) { return (bits_[i >> 6] >> (i & 63) & 1) != 0; });
  }

 private:
  template <typename F>
  bool visit(const Aabb& box, F&& f) const {
    int64_t c0[3], c1[3];
    for (int a = 0; a < 3; ++a) {
      auto at = [&](double x) {
        const double u = std::floor((x - lo_[a]) * inv_);
        return static_cast<int64_t>(std::clamp(u, 0.0, static_cast<double>(dim_[a] - 1)));
      };
      c0[a] = at(box.lo[a]);
      c1[a] = at(box.hi[a]);
    }
    for (int64_t x = c0[0]; x <= c1[0]; ++x)
      for (int64_t y = c0[1]; y <= c1[1]; ++y)
        for (int64_t z = c0[2]; z <= c1[2]; ++z)
          if (f(static_cast<size_t>((x * dim_[1] + y) * dim_[2] + z))) return true;
    return false;
  }
  Vec3 lo_;
  double cell_ = 1, inv_ = 1, slack_ = 0;
  int64_t dim_[3] = {1, 1, 1};
  std::vector<uint64_t> bits_;
};

}  // namespace meshfuse
