// BoxGrid against brute force. The grid keeps each box as floats relative to its origin,
// rounded outward, and within each cell in steps of 2^-14 cell, rounded outward again, so for
// arbitrary doubles it may also report a box that misses the query by less than a float ulp of
// the relative coordinates plus two steps. Coordinates on a dyadic lattice, with power-of-two
// cells, are exact both ways, and there the reported set must equal the brute-force one
// exactly (touching boxes included, as Aabb::overlaps counts them).
#include "meshfuse/geometry/box_grid.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <map>
#include <optional>
#include <random>
#include <set>
#include <vector>

namespace meshfuse {
namespace {

struct Scene {
  std::vector<Aabb> boxes;
  std::vector<uint32_t> tags;
};

// Coordinates on the lattice 2^-lattice_bits, offset by `offset` (exact in double).
double onLattice(std::mt19937_64& rng, double lo, double hi, int lattice_bits) {
  const double step = std::ldexp(1.0, -lattice_bits);
  const auto n = static_cast<int64_t>((hi - lo) / step);
  return lo +
         step * static_cast<double>(static_cast<int64_t>(rng() % static_cast<uint64_t>(n + 1)));
}

Aabb latticeBox(std::mt19937_64& rng, const Vec3& offset, double extent, double max_size,
                int bits) {
  Aabb b;
  for (int a = 0; a < 3; ++a) {
    b.lo[a] = offset[a] + onLattice(rng, 0, extent, bits);
    b.hi[a] = b.lo[a] + onLattice(rng, 0, max_size, bits);
  }
  return b;
}

Aabb randomBox(std::mt19937_64& rng, const Vec3& offset, double extent, double max_size) {
  std::uniform_real_distribution<double> pos(0, extent), size(0, max_size);
  Aabb b;
  for (int a = 0; a < 3; ++a) {
    b.lo[a] = offset[a] + pos(rng);
    b.hi[a] = b.lo[a] + size(rng);
  }
  return b;
}

std::vector<uint32_t> bruteOverlapping(const std::vector<Aabb>& boxes, const Aabb& q) {
  std::vector<uint32_t> out;
  for (uint32_t i = 0; i < boxes.size(); ++i)
    if (boxes[i].overlaps(q)) out.push_back(i);
  return out;
}

// Ids reported by forEachOverlapping, sorted; fails the test if one is reported twice.
std::vector<uint32_t> reported(const BoxGrid& g, const Aabb& q) {
  std::vector<uint32_t> ids;
  g.forEachOverlapping(q, [&](BoxGrid::Hit it) { ids.push_back(it.id); });
  std::sort(ids.begin(), ids.end());
  EXPECT_TRUE(std::adjacent_find(ids.begin(), ids.end()) == ids.end()) << "an item twice";
  return ids;
}

// Exact lattice scenes: the reported set equals brute force, for cells much smaller and much
// larger than the boxes.
TEST(BoxGrid, ForEachOverlappingIsExactOnLatticeCoordinates) {
  std::mt19937_64 rng(21);
  const Vec3 origin_offset{-3, 1, 2};
  for (double cell : {1.0 / 32, 1.0 / 8, 1.0, 16.0}) {
    SCOPED_TRACE("cell " + std::to_string(cell));
    Scene s;
    for (int i = 0; i < 2000; ++i) {
      s.boxes.push_back(latticeBox(rng, origin_offset, 3.0, 0.3, 8));
      s.tags.push_back(static_cast<uint32_t>(rng() % 5));
    }
    BoxGrid g;
    g.build(s.boxes, s.tags, cell);
    EXPECT_EQ(g.cellSize(), cell);
    size_t total = 0;
    for (int q = 0; q < 400; ++q) {
      // Queries: random lattice boxes, some reaching outside the scene, and the items' own
      // boxes (every item touches itself).
      const Aabb query = q % 4 == 0 ? s.boxes[rng() % s.boxes.size()]
                                    : latticeBox(rng, origin_offset - Vec3{1, 1, 1}, 5.0, 0.6, 8);
      const std::vector<uint32_t> expected = bruteOverlapping(s.boxes, query);
      total += expected.size();
      ASSERT_EQ(reported(g, query), expected) << "query " << q;
    }
    EXPECT_GT(total, 400u);
  }
}

TEST(BoxGrid, ReportedItemsCarryIdAndTag) {
  std::mt19937_64 rng(22);
  Scene s;
  std::vector<uint32_t> ids;
  for (uint32_t i = 0; i < 500; ++i) {
    s.boxes.push_back(randomBox(rng, {10, 20, 30}, 5, 0.5));
    s.tags.push_back(i % 7);
    ids.push_back(1000 + 3 * i);
  }
  BoxGrid g;
  g.build(s.boxes, s.tags, 0.4, ids);
  for (uint32_t i = 0; i < s.boxes.size(); ++i) {
    int seen = 0;
    g.forEachOverlapping(s.boxes[i], [&](BoxGrid::Hit it) {
      ASSERT_EQ((it.id - 1000) % 3, 0u);
      EXPECT_EQ(it.tag, s.tags[(it.id - 1000) / 3]);
      seen += it.id == ids[i];
    });
    EXPECT_EQ(seen, 1) << "item " << i;
  }
}

// Arbitrary doubles: a superset of brute force, each item once, and anything extra misses
// the query by less than float rounding of the relative coordinates plus two 2^-14 cell steps.
TEST(BoxGrid, ForEachOverlappingOnRandomDoublesMissesNothing) {
  std::mt19937_64 rng(23);
  for (double cell : {0.02, 0.2, 3.0}) {
    SCOPED_TRACE("cell " + std::to_string(cell));
    Scene s;
    for (int i = 0; i < 2000; ++i) {
      s.boxes.push_back(randomBox(rng, {0, 0, 0}, 2.5, 0.2));
      s.tags.push_back(0);
    }
    BoxGrid g;
    g.build(s.boxes, s.tags, cell);
    // Relative coordinates below 4 (float ulp), and a step each for the box and the query.
    const double slack = 4.0 * std::ldexp(1.0, -23) + 2 * cell * std::ldexp(1.0, -14);
    size_t extra = 0, total = 0;
    for (int q = 0; q < 300; ++q) {
      const Aabb query = randomBox(rng, {-0.5, -0.5, -0.5}, 3.5, 0.5);
      const std::vector<uint32_t> expected = bruteOverlapping(s.boxes, query);
      const std::vector<uint32_t> got = reported(g, query);
      total += expected.size();
      EXPECT_TRUE(std::includes(got.begin(), got.end(), expected.begin(), expected.end()))
          << "query " << q << " missed an item";
      for (uint32_t id : got)
        if (!std::binary_search(expected.begin(), expected.end(), id)) {
          ++extra;
          EXPECT_TRUE(s.boxes[id].inflated(slack).overlaps(query)) << "far item " << id;
        }
    }
    EXPECT_GT(total, 400u);
    EXPECT_LE(extra, total / 100) << "extras beyond rounding should be rare";
  }
}

// Georeferenced coordinates: 1e5..1e6 m offsets, millimetre boxes. The grid works relative to
// its origin, so lattice coordinates (2^-12 m) are still exact.
TEST(BoxGrid, FarFromTheOriginTinyBoxesStayExact) {
  std::mt19937_64 rng(24);
  const Vec3 offset{512345.0, 4321987.0, 123456.0};
  for (double cell : {1.0 / 512, 1.0 / 16, 2.0}) {
    SCOPED_TRACE("cell " + std::to_string(cell));
    Scene s;
    for (int i = 0; i < 3000; ++i) {
      s.boxes.push_back(latticeBox(rng, offset, 0.1, 0.004, 12));
      s.tags.push_back(static_cast<uint32_t>(i % 3));
    }
    BoxGrid g;
    g.build(s.boxes, s.tags, cell);
    size_t total = 0;
    for (int q = 0; q < 500; ++q) {
      const Aabb query = q % 3 == 0 ? s.boxes[rng() % s.boxes.size()].inflated(0.001)
                                    : latticeBox(rng, offset, 0.1, 0.02, 12);
      const std::vector<uint32_t> expected = bruteOverlapping(s.boxes, query);
      total += expected.size();
      ASSERT_EQ(reported(g, query), expected) << "query " << q;
    }
    EXPECT_GT(total, 1000u);
  }
  // Random doubles there: a box 1e-6 m away from the query is never reported (float rounding
  // relative to the origin is ~1e-8 m here, not the ~0.06 m of absolute floats; a step of the
  // 0.01 m cells is 6e-7 m).
  Scene s;
  for (int i = 0; i < 2000; ++i) {
    s.boxes.push_back(randomBox(rng, offset, 0.1, 0.001));
    s.tags.push_back(0);
  }
  BoxGrid g;
  g.build(s.boxes, s.tags, 0.01);
  size_t far_total = 0;
  for (int q = 0; q < 300; ++q) {
    const Aabb query = randomBox(rng, offset, 0.1, 0.01);
    const std::vector<uint32_t> expected = bruteOverlapping(s.boxes, query);
    far_total += expected.size();
    const std::vector<uint32_t> got = reported(g, query);
    EXPECT_TRUE(std::includes(got.begin(), got.end(), expected.begin(), expected.end()));
    for (uint32_t id : got) EXPECT_TRUE(s.boxes[id].inflated(1e-6).overlaps(query)) << id;
  }
  EXPECT_GT(far_total, 50u);
}

// 1500 lattice boxes tagged i % 4: the first 1000 built into a grid of `cell`, the rest
// inserted after build, some inside the built extent, every fifth far outside it (also below
// the origin, with negative relative coordinates).
struct InsertedScene {
  std::vector<Aabb> all;
  std::vector<uint32_t> tags;
  BoxGrid grid;
  size_t built_entries = 0;
};
InsertedScene insertedScene(std::mt19937_64& rng, double cell) {
  InsertedScene s;
  for (int i = 0; i < 1500; ++i) {
    s.all.push_back(latticeBox(rng, {0, 0, 0}, 4.0, 0.3, 8));
    s.tags.push_back(static_cast<uint32_t>(i % 4));
  }
  s.grid.build(std::span<const Aabb>(s.all.data(), 1000),
               std::span<const uint32_t>(s.tags.data(), 1000), cell);
  s.built_entries = s.grid.entryCount();
  for (uint32_t i = 1000; i < 1500; ++i) {
    if (i % 5 == 0) s.all[i] = latticeBox(rng, {-9, -3, 2}, 20.0, 0.5, 8);
    s.grid.insert(i, s.all[i], s.tags[i]);
  }
  return s;
}

TEST(BoxGrid, InsertedItemsAreFoundToo) {
  std::mt19937_64 rng(25);
  for (double cell : {0.05, 0.5, 10.0}) {
    SCOPED_TRACE("cell " + std::to_string(cell));
    InsertedScene scene = insertedScene(rng, cell);
    const std::vector<Aabb>& all = scene.all;
    const BoxGrid& g = scene.grid;
    EXPECT_GT(g.entryCount(), scene.built_entries);
    for (int q = 0; q < 400; ++q) {
      const Aabb query =
          q % 4 == 0 ? all[1000 + rng() % 500] : latticeBox(rng, {-9, -3, -1}, 20.0, 1.0, 8);
      ASSERT_EQ(reported(g, query), bruteOverlapping(all, query)) << "query " << q;
    }
  }
}

// anyOverlapping(query, skip_tag, pred) against brute force on exact lattice scenes, built and
// inserted items alike: true exactly when some overlapping item of another tag passes pred.
TEST(BoxGrid, AnyOverlappingIsExactOnLatticeCoordinates) {
  std::mt19937_64 rng(28);
  for (double cell : {0.05, 0.5, 10.0}) {
    SCOPED_TRACE("cell " + std::to_string(cell));
    InsertedScene scene = insertedScene(rng, cell);
    const std::vector<Aabb>& all = scene.all;
    const std::vector<uint32_t>& tags = scene.tags;
    const BoxGrid& g = scene.grid;
    int yes = 0, no = 0;
    for (int q = 0; q < 600; ++q) {
      const Aabb query =
          q % 4 == 0 ? all[rng() % all.size()] : latticeBox(rng, {-0.5, -0.5, -0.5}, 4.5, 0.6, 8);
      const uint32_t skip = static_cast<uint32_t>(rng() % 5);
      const uint32_t modulus = 1 + static_cast<uint32_t>(rng() % 6);  // pred: id % modulus == 0
      bool expected = false;
      for (uint32_t i : bruteOverlapping(all, query))
        expected |= tags[i] != skip && i % modulus == 0;
      const bool got = g.anyOverlapping(query, skip, [&](BoxGrid::Hit h) {
        EXPECT_NE(h.tag, skip);
        EXPECT_EQ(h.tag, tags[h.id]);
        return h.id % modulus == 0;
      });
      ASSERT_EQ(got, expected) << "query " << q;
      (got ? yes : no)++;
    }
    EXPECT_GT(yes, 100);
    EXPECT_GT(no, 100);
  }
}

TEST(BoxGrid, EmptyGridsReportNothing) {
  const Aabb q{{0, 0, 0}, {1, 1, 1}};
  BoxGrid never_built;
  EXPECT_TRUE(reported(never_built, q).empty());
  EXPECT_FALSE(never_built.anyOtherTagNear(q, 0));
  BoxGrid empty;
  empty.build({}, {}, 1.0);
  EXPECT_TRUE(reported(empty, q).empty());
  EXPECT_FALSE(empty.anyOtherTagNear(q, 0));
  EXPECT_EQ(empty.entryCount(), 0u);
}

TEST(BoxGrid, AnyOtherTagNearNeverMissesAnOverlappingOtherTag) {
  std::mt19937_64 rng(26);
  for (double cell : {0.05, 0.5, 5.0}) {
    SCOPED_TRACE("cell " + std::to_string(cell));
    Scene s;
    for (int i = 0; i < 1500; ++i) {
      s.boxes.push_back(randomBox(rng, {0, 0, 0}, 4, 0.2));
      // Tags beyond 64 too: 0, 1, 64, 65, 130 (pairs equal mod 64).
      const uint32_t choices[] = {0, 1, 64, 65, 130};
      s.tags.push_back(choices[rng() % 5]);
    }
    BoxGrid g;
    g.build(s.boxes, s.tags, cell);
    int positives = 0, negatives = 0;
    for (int q = 0; q < 600; ++q) {
      const Aabb query = randomBox(rng, {-0.2, -0.2, -0.2}, 4.4, 0.3);
      const uint32_t tag = std::array<uint32_t, 5>{0, 1, 64, 65, 130}[rng() % 5];
      bool other = false;
      for (uint32_t i : bruteOverlapping(s.boxes, query)) other |= s.tags[i] != tag;
      const bool near = g.anyOtherTagNear(query, tag);
      if (other) {
        EXPECT_TRUE(near) << "query " << q << " tag " << tag;
      }
      positives += other;
      negatives += !near;
    }
    EXPECT_GT(positives, 100);
    if (cell < 1) {
      EXPECT_GT(negatives, 10);  // and it is not always true
    }
  }
  // One tag only: never "another" for that tag, always for a different one nearby.
  std::vector<Aabb> boxes = {{{0, 0, 0}, {1, 1, 1}}, {{0.5, 0.5, 0.5}, {2, 2, 2}}};
  std::vector<uint32_t> tags = {64, 64};
  BoxGrid g;
  g.build(boxes, tags, 0.5);
  EXPECT_FALSE(g.anyOtherTagNear({{0, 0, 0}, {3, 3, 3}}, 64));
  EXPECT_TRUE(g.anyOtherTagNear({{0, 0, 0}, {0.1, 0.1, 0.1}}, 0));
  EXPECT_TRUE(g.anyOtherTagNear({{0, 0, 0}, {0.1, 0.1, 0.1}}, 128));
  EXPECT_FALSE(g.anyOtherTagNear({{5, 5, 5}, {6, 6, 6}}, 0));  // no cell there
  // Inserted items count as well.
  g.insert(7, {{10, 10, 10}, {10.2, 10.2, 10.2}}, 3);
  EXPECT_TRUE(g.anyOtherTagNear({{10.1, 10.1, 10.1}, {10.1, 10.1, 10.1}}, 64));
  EXPECT_FALSE(g.anyOtherTagNear({{10.1, 10.1, 10.1}, {10.1, 10.1, 10.1}}, 3));
}

// otherTagNearPoint(point, reach, tag), where it answers, must answer as anyOtherTagNear does
// for every box holding the point within reach of it (and "false" must be true to brute force):
// on a scene whose tags hold separate regions (so both quick answers are often taken) and meet
// in a band.
TEST(BoxGrid, OtherTagNearPointAnswersAsAnyOtherTagNear) {
  std::mt19937_64 rng(27);
  for (double cell : {0.25, 0.5}) {
    SCOPED_TRACE("cell " + std::to_string(cell));
    Scene s;
    for (int i = 0; i < 3000; ++i) {
      const Aabb b = randomBox(rng, {0, 0, 0}, 4, 0.15);
      s.boxes.push_back(b);
      s.tags.push_back(b.lo.x < 1.8   ? 0
                       : b.lo.x > 2.2 ? 65
                                      : static_cast<uint32_t>(rng() % 2) * 65);
    }
    BoxGrid g;
    g.build(s.boxes, s.tags, cell);
    int yes = 0, no = 0, unsure = 0;
    std::uniform_real_distribution<double> pos(-0.3, 4.3), unit(0, 1);
    for (int q = 0; q < 4000; ++q) {
      const Vec3 point{pos(rng), pos(rng), pos(rng)};
      const double reach = unit(rng) * 1.1 * cell;
      const uint32_t tag = std::array<uint32_t, 3>{0, 65, 1}[rng() % 3];
      const std::optional<bool> quick = g.otherTagNearPoint(point, reach, tag);
      if (!quick) {
        ++unsure;
        continue;
      }
      (*quick ? yes : no)++;
      if (!*quick) {
        EXPECT_LT(reach, cell);
      }
      for (int k = 0; k < 4; ++k) {  // boxes holding the point within reach: the full one, random
        Aabb box;
        for (int a = 0; a < 3; ++a) {
          box.lo[a] = point[a] - reach * (k == 0 ? 1 : unit(rng));
          box.hi[a] = point[a] + reach * (k == 0 ? 1 : unit(rng));
        }
        ASSERT_EQ(g.anyOtherTagNear(box, tag), *quick) << "query " << q;
        if (!*quick) {
          for (uint32_t i : bruteOverlapping(s.boxes, box)) {
            ASSERT_EQ(s.tags[i], tag) << "query " << q << ": item " << i << " of another tag";
          }
        }
      }
    }
    EXPECT_GT(yes, 400);
    EXPECT_GT(no, 400);
    EXPECT_GT(unsure, 400);
  }
  // Inserting items turns the memo off: a sure "no" before, unsure after; "yes" still holds.
  std::vector<Aabb> boxes = {{{0, 0, 0}, {1, 1, 1}}};
  std::vector<uint32_t> tags = {4};
  BoxGrid g;
  g.build(boxes, tags, 2.0);
  EXPECT_EQ(g.otherTagNearPoint({0.5, 0.5, 0.5}, 0.5, 4), std::optional<bool>(false));
  EXPECT_EQ(g.otherTagNearPoint({0.5, 0.5, 0.5}, 0.5, 5), std::optional<bool>(true));
  EXPECT_EQ(g.otherTagNearPoint({0.5, 0.5, 0.5}, 2.5, 4), std::nullopt);  // reach over a cell
  EXPECT_EQ(g.otherTagNearPoint({9, 9, 9}, 0.5, 4), std::nullopt);        // no cell there
  g.insert(9, {{0.6, 0.6, 0.6}, {0.7, 0.7, 0.7}}, 5);
  EXPECT_EQ(g.otherTagNearPoint({0.5, 0.5, 0.5}, 0.5, 4), std::optional<bool>(true));
  g.insert(10, {{3.0, 3.0, 3.0}, {3.1, 3.1, 3.1}}, 4);  // a cell of tag 4 only, memo off
  EXPECT_EQ(g.otherTagNearPoint({3.05, 3.05, 3.05}, 0.5, 4), std::nullopt);
}

// pruneOverlapping(query, skip_tag, f): reports the overlapping items built into the grid
// whose tag is not skip_tag. An item f declines (returns false for) loses the entry it was met
// in; its entries in other cells stay until a query meets them, so a later query may report it
// again - at most once per further cell it spans - and f declines it again. Everything not
// declined is still reported. Items added by insert() are not visited by pruneOverlapping
// (box_grid.h) but plain queries still find them.
TEST(BoxGrid, PrunedItemsLoseTheirEntriesAsTheyAreMet) {
  std::mt19937_64 rng(27);
  constexpr uint32_t kBuilt = 1200, kAll = 1500, kNoTag = 99;
  for (double cell : {1.0 / 32, 1.0 / 4, 4.0}) {
    SCOPED_TRACE("cell " + std::to_string(cell));
    std::vector<Aabb> boxes;
    std::vector<uint32_t> tags;
    for (uint32_t i = 0; i < kAll; ++i) {
      boxes.push_back(latticeBox(rng, {0, 0, 0}, 3.0, 0.4, 8));
      tags.push_back(static_cast<uint32_t>(rng() % 3));
    }
    Aabb built_all;
    for (uint32_t i = 0; i < kBuilt; ++i) built_all.extend(boxes[i]);
    // Cells item i spans (the grid's origin is the low corner of the built boxes).
    auto cellsOf = [&](uint32_t i) {
      size_t n = 1;
      for (int a = 0; a < 3; ++a)
        n *= static_cast<size_t>(std::floor((boxes[i].hi[a] - built_all.lo[a]) / cell) -
                                 std::floor((boxes[i].lo[a] - built_all.lo[a]) / cell) + 1);
      return n;
    };
    BoxGrid g;
    g.build(std::span<const Aabb>(boxes.data(), kBuilt),
            std::span<const uint32_t>(tags.data(), kBuilt), cell);
    for (uint32_t i = kBuilt; i < kAll; ++i) g.insert(i, boxes[i], tags[i]);
    std::set<uint32_t> declined;
    std::map<uint32_t, size_t> met_again;  // reports of an item after it was declined
    size_t reports = 0, multi_cell_declined = 0;
    for (int q = 0; q < 600; ++q) {
      SCOPED_TRACE("query " + std::to_string(q));
      const Aabb query = latticeBox(rng, {-0.2, -0.2, -0.2}, 3.4, 0.5, 8);
      const bool plain = q % 3 == 2;
      const uint32_t skip = q % 4 == 0 ? kNoTag : static_cast<uint32_t>(rng() % 3);
      std::vector<uint32_t> expected;
      for (uint32_t i : bruteOverlapping(boxes, query)) {
        if (declined.count(i)) continue;
        if (!plain && (i >= kBuilt || tags[i] == skip)) continue;
        expected.push_back(i);
      }
      std::vector<uint32_t> got;
      if (plain) {
        for (uint32_t id : reported(g, query))
          if (!declined.count(id)) got.push_back(id);
      } else {
        std::vector<uint32_t> all;
        g.pruneOverlapping(query, skip, [&](BoxGrid::Hit it) {
          all.push_back(it.id);
          EXPECT_NE(it.tag, skip);
          if (declined.count(it.id)) {
            ++met_again[it.id];
            return false;
          }
          got.push_back(it.id);
          // Decline about one item in three, by a fixed rule on id and query.
          if ((it.id * 7 + static_cast<uint32_t>(q)) % 3 != 0) return true;
          declined.insert(it.id);
          multi_cell_declined += cellsOf(it.id) > 1;
          return false;
        });
        std::sort(all.begin(), all.end());
        EXPECT_TRUE(std::adjacent_find(all.begin(), all.end()) == all.end()) << "an item twice";
        std::sort(got.begin(), got.end());
      }
      reports += got.size();
      ASSERT_EQ(got, expected);
    }
    EXPECT_GT(declined.size(), 100u);
    EXPECT_GT(reports, 1000u);
    for (const auto& [id, n] : met_again) EXPECT_LT(n, cellsOf(id)) << "item " << id;
    if (cell < 1) {
      EXPECT_GT(multi_cell_declined, 20u);  // declined items that span several cells
      EXPECT_GT(met_again.size(), 5u);      // and were met again in another
    }
  }
}

// Items given in tag order make their cells' runs as they are placed (no regrouping); the
// queries answer the same as for the same items in scattered tag order, and as brute force.
TEST(BoxGrid, ItemsInTagOrderAnswerAsScatteredOnes) {
  std::mt19937_64 rng(28);
  for (double cell : {1.0 / 16, 1.0 / 2, 4.0}) {
    SCOPED_TRACE("cell " + std::to_string(cell));
    std::vector<Aabb> boxes;
    std::vector<uint32_t> tags;
    for (uint32_t i = 0; i < 1500; ++i) {
      boxes.push_back(latticeBox(rng, {0, 0, 0}, 3.0, 0.4, 8));
      tags.push_back(static_cast<uint32_t>(rng() % 5));
    }
    // The same items in tag order, ids kept.
    std::vector<uint32_t> order(boxes.size());
    for (uint32_t i = 0; i < order.size(); ++i) order[i] = i;
    std::stable_sort(order.begin(), order.end(),
                     [&](uint32_t a, uint32_t b) { return tags[a] < tags[b]; });
    std::vector<Aabb> sorted_boxes;
    std::vector<uint32_t> sorted_tags;
    for (uint32_t i : order) {
      sorted_boxes.push_back(boxes[i]);
      sorted_tags.push_back(tags[i]);
    }
    BoxGrid scattered, in_order;
    scattered.build(boxes, tags, cell);
    in_order.build(sorted_boxes, sorted_tags, cell, order);
    EXPECT_EQ(scattered.entryCount(), in_order.entryCount());
    for (int q = 0; q < 300; ++q) {
      const Aabb query = latticeBox(rng, {-0.2, -0.2, -0.2}, 3.4, 0.6, 8);
      const uint32_t skip = static_cast<uint32_t>(rng() % 6);  // 5: no tag skipped
      std::vector<uint32_t> expected;
      for (uint32_t i : bruteOverlapping(boxes, query))
        if (tags[i] != skip) expected.push_back(i);
      for (BoxGrid* g : {&scattered, &in_order}) {
        std::vector<uint32_t> got;
        g->pruneOverlapping(query, skip, [&](BoxGrid::Hit it) {
          EXPECT_EQ(it.tag, tags[it.id]);
          got.push_back(it.id);
          return true;
        });
        std::sort(got.begin(), got.end());
        ASSERT_EQ(got, expected) << "query " << q << (g == &in_order ? " in tag order" : "");
      }
    }
  }
}

// removeMet takes out the entry a hit came from, unless a prune moved it meanwhile; in one
// cell per item (a cell larger than the scene), a removed item is never reported again.
TEST(BoxGrid, RemoveMetTakesOutTheEntryAHitCameFrom) {
  std::mt19937_64 rng(29);
  std::vector<Aabb> boxes;
  std::vector<uint32_t> tags;
  for (uint32_t i = 0; i < 600; ++i) {
    boxes.push_back(latticeBox(rng, {0, 0, 0}, 1.0, 0.2, 8));
    tags.push_back(i < 300 ? 0 : 1);
  }
  BoxGrid g;
  g.build(boxes, tags, 4.0);
  std::set<uint32_t> removed;
  size_t stale = 0;
  for (int q = 0; q < 200; ++q) {
    const Aabb query = latticeBox(rng, {-0.1, -0.1, -0.1}, 1.1, 0.3, 8);
    std::vector<BoxGrid::Hit> hits;
    std::vector<uint32_t> got;
    g.pruneOverlapping(query, 0, [&](BoxGrid::Hit it) {
      EXPECT_FALSE(removed.count(it.id)) << "removed item " << it.id << " reported";
      got.push_back(it.id);
      // Every other hit is declined (pruned: the entries after it move).
      if (it.id % 2 == 0) {
        removed.insert(it.id);
        return false;
      }
      hits.push_back(it);
      return true;
    });
    std::vector<uint32_t> expected;
    for (uint32_t i : bruteOverlapping(boxes, query))
      if (tags[i] == 1 && !removed.count(i)) expected.push_back(i);
    std::vector<uint32_t> kept_got;
    for (uint32_t id : got)
      if (id % 2 == 1) kept_got.push_back(id);
    std::sort(kept_got.begin(), kept_got.end());
    ASSERT_EQ(kept_got, expected) << "query " << q;
    // Remove every third kept hit (in reverse order, so earlier positions stay valid).
    for (auto it = hits.rbegin(); it != hits.rend(); ++it)
      if (it->id % 3 == 0) {
        g.removeMet(*it);
        removed.insert(it->id);
      }
    // A hit whose entry a later removal moved is stale: removing it again does nothing.
    for (const BoxGrid::Hit& h : hits)
      if (h.id % 3 == 0) {
        g.removeMet(h);
        ++stale;
      }
  }
  EXPECT_GT(removed.size(), 100u);
  EXPECT_GT(stale, 20u);
}

}  // namespace
}  // namespace meshfuse
