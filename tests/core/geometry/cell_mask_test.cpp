// CellMask against brute force: a box that meets a marked box (touching included) always finds
// a set cell, and one more than two cells from every marked box finds none - also when the
// bounds would need more cells than the mask keeps, and for boxes beyond the bounds.
#include "meshfuse/geometry/cell_mask.h"

#include <gtest/gtest.h>

#include <random>

namespace meshfuse {
namespace {

double gapBetween(const Aabb& a, const Aabb& b) {
  double gap = 0;
  for (int k = 0; k < 3; ++k)
    gap = std::max({gap, a.lo[k] - b.hi[k], b.lo[k] - a.hi[k]});
  return gap;
}

TEST(CellMask, FindsEveryMarkedBoxItMeetsAndNoneFarOff) {
  struct Case {
    double extent, cell;
  };
  // 10 m in 0.1 m cells (10^6 cells), and 10 km in 1 cm cells (coarsened to 2^22 cells).
  for (const Case c : {Case{10, 0.1}, Case{1e4, 0.01}}) {
    SCOPED_TRACE(c.extent);
    std::mt19937_64 rng(7);
    // Marked boxes within the bounds and beyond (a query is far only from those within), the
    // queries over both.
    std::uniform_real_distribution<double> at(-0.1 * c.extent, 1.1 * c.extent);
    std::uniform_real_distribution<double> size(0, 3 * c.cell);
    auto box = [&] {
      const Vec3 lo{at(rng), at(rng), at(rng)};
      return Aabb{lo, lo + Vec3{size(rng), size(rng), size(rng)}};
    };
    auto within = [&](const Aabb& b, double margin) {
      return std::min({b.lo.x, b.lo.y, b.lo.z}) >= margin &&
             std::max({b.hi.x, b.hi.y, b.hi.z}) <= c.extent - margin;
    };
    CellMask mask;
    mask.reset(Aabb{{0, 0, 0}, {c.extent, c.extent, c.extent}}, c.cell);
    std::vector<Aabb> marked;
    for (int i = 0; i < 200; ++i) {
      marked.push_back(box());
      mask.mark(marked.back());
    }
    // The mask's cells: the given ones, or coarser to stay within 2^22.
    const double cell = mask.cellSize();
    EXPECT_GE(cell, c.cell);
    EXPECT_LE(mask.cellCount(), size_t{1} << 22);
    if (c.extent / c.cell <= 100) {
      EXPECT_EQ(cell, c.cell);
    }
    int met = 0, far = 0;
    for (int i = 0; i < 20000; ++i) {
      Aabb q = box();
      if (i % 4 == 0) {  // touching a marked box exactly, corner to corner
        const Aabb& m = marked[i % marked.size()];
        q = Aabb{m.hi, m.hi + (q.hi - q.lo)};
      }
      double nearest = 1e300;
      for (const Aabb& m : marked) nearest = std::min(nearest, gapBetween(q, m));
      if (nearest <= 0) {
        ++met;
        EXPECT_TRUE(mask.any(q)) << "query " << i;
      } else if (nearest > 2.01 * cell && within(q, 2.01 * cell)) {
        ++far;
        EXPECT_FALSE(mask.any(q)) << "query " << i;
      }
    }
    EXPECT_GT(met, 4000);
    EXPECT_GT(far, 1000);
  }
}

// Flat and long bounds, whose thin axes keep one cell, stay within the cap too (scaling as
// for a cube would leave a 100 km line in 1 cm cells 35 M cells long).
TEST(CellMask, FlatAndLongBoundsStayWithinTheCap) {
  for (const Vec3 size : {Vec3{1e5, 0, 0}, Vec3{1000, 1000, 0}, Vec3{1e6, 1e-3, 1e-3}}) {
    CellMask mask;
    mask.reset(Aabb{{0, 0, 0}, size}, 0.01);
    EXPECT_LE(mask.cellCount(), size_t{1} << 22) << size.x << " " << size.y;
    EXPECT_GT(mask.cellCount(), size_t{1} << 19) << size.x << " " << size.y;  // not far coarser
    mask.mark(Aabb{size * 0.5, size * 0.5});
    EXPECT_TRUE(mask.any(Aabb{size * 0.5, size * 0.5}));
    EXPECT_FALSE(mask.any(Aabb{{0, 0, 0}, {0, 0, 0}}));
  }
}

TEST(CellMask, EmptyBoundsAndNothingMarked) {
  CellMask mask;
  mask.reset(Aabb{}, 0.1);  // no candidates: empty bounds
  EXPECT_FALSE(mask.any(Aabb{{0, 0, 0}, {1, 1, 1}}));
  mask.mark(Aabb{{5, 5, 5}, {6, 6, 6}});
  EXPECT_TRUE(mask.any(Aabb{{0, 0, 0}, {1, 1, 1}}));  // one cell: everything meets it
}

}  // namespace
}  // namespace meshfuse
