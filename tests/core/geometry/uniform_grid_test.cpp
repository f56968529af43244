// UniformGrid: forEachCandidate must return a superset of the items whose boxes overlap the
// query (brute force), each item at most once, for cells much smaller and much larger than
// the boxes, far from the origin, for point items and for items inserted after build.
#include "meshfuse/geometry/uniform_grid.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <random>
#include <vector>

namespace meshfuse {
namespace {

Vec3 randomPoint(std::mt19937_64& rng, const Vec3& lo, double extent) {
  std::uniform_real_distribution<double> d(0, extent);
  return lo + Vec3{d(rng), d(rng), d(rng)};
}

// A triangle around p (p is its centroid), as merge and reduce use the grid.
Aabb triangleAround(std::mt19937_64& rng, const Vec3& p, double size) {
  const Vec3 a = randomPoint(rng, p - Vec3{size, size, size} * 0.5, size);
  const Vec3 b = randomPoint(rng, p - Vec3{size, size, size} * 0.5, size);
  const Vec3 c = p * 3 - a - b;
  return triangleBox(a, b, c);
}

struct Items {
  std::vector<Vec3> points;
  std::vector<Aabb> boxes;
};

bool overlapsQuery(const Items& s, uint32_t i, const Aabb& q) {
  if (s.boxes.empty() || s.boxes[i].empty()) return q.overlaps(Aabb{s.points[i], s.points[i]});
  return s.boxes[i].overlaps(q);
}

// Checks the candidates of one query; returns how many items truly overlap it.
size_t expectSuperset(const UniformGrid& g, const Items& s, const Aabb& q) {
  std::vector<uint32_t> got;
  g.forEachCandidate(q, [&](uint32_t i) { got.push_back(i); });
  std::sort(got.begin(), got.end());
  EXPECT_TRUE(std::adjacent_find(got.begin(), got.end()) == got.end()) << "an item twice";
  size_t overlapping = 0;
  for (uint32_t i = 0; i < s.points.size(); ++i) {
    if (!overlapsQuery(s, i, q)) continue;
    ++overlapping;
    EXPECT_TRUE(std::binary_search(got.begin(), got.end(), i)) << "missed item " << i;
  }
  for (uint32_t i : got) EXPECT_LT(i, s.points.size());
  return overlapping;
}

Aabb randomQuery(std::mt19937_64& rng, const Vec3& lo, double extent, double max_size) {
  std::uniform_real_distribution<double> size(0, max_size);
  const Vec3 p = randomPoint(rng, lo, extent);
  return {p, p + Vec3{size(rng), size(rng), size(rng)}};
}

TEST(UniformGrid, CandidatesCoverEveryOverlappingBox) {
  std::mt19937_64 rng(31);
  for (double cell : {0.03, 0.1, 1.0, 50.0}) {
    SCOPED_TRACE("cell " + std::to_string(cell));
    Items s;
    for (int i = 0; i < 3000; ++i) {
      s.points.push_back(randomPoint(rng, {-1, 2, 0}, 3));
      // Mostly small triangles, a few large ones that set the padding.
      s.boxes.push_back(triangleAround(rng, s.points.back(), i % 100 == 0 ? 0.4 : 0.1));
    }
    UniformGrid g;
    g.build(s.points, s.boxes, cell);
    EXPECT_EQ(g.cellSize(), cell);
    for (uint32_t i = 0; i < s.points.size(); ++i)
      for (int a = 0; a < 3; ++a) {
        EXPECT_GE(g.pad()[a], s.boxes[i].hi[a] - s.points[i][a]);
        EXPECT_GE(g.pad()[a], s.points[i][a] - s.boxes[i].lo[a]);
      }
    size_t total = 0;
    for (int q = 0; q < 300; ++q)
      total += expectSuperset(g, s, randomQuery(rng, {-1.5, 1.5, -0.5}, 4, 0.3));
    // The items' own boxes as queries.
    for (int q = 0; q < 100; ++q) total += expectSuperset(g, s, s.boxes[rng() % s.boxes.size()]);
    EXPECT_GT(total, 150u);
    if (HasFailure()) return;
  }
}

TEST(UniformGrid, PointItemsWithoutBoxes) {
  std::mt19937_64 rng(32);
  Items s;
  for (int i = 0; i < 4000; ++i) s.points.push_back(randomPoint(rng, {0, 0, 0}, 2));
  // Points exactly on cell boundaries too.
  for (int i = 0; i < 200; ++i)
    s.points.push_back({0.25 * double(rng() % 9), 0.25 * double(rng() % 9), 0.5});
  UniformGrid g;
  g.build(s.points, {}, 0.25);
  EXPECT_EQ(g.pad(), (Vec3{0, 0, 0}));
  size_t total = 0;
  for (int q = 0; q < 400; ++q)
    total += expectSuperset(g, s, randomQuery(rng, {-0.2, -0.2, -0.2}, 2.4, 0.3));
  // Degenerate queries: a single point on a cell boundary.
  for (int q = 0; q < 100; ++q) {
    const Vec3 p = s.points[4000 + rng() % 200];
    total += expectSuperset(g, s, Aabb{p, p});
  }
  EXPECT_GT(total, 400u);
}

// Georeferenced coordinates: 1e5..1e6 m offsets with millimetre triangles.
TEST(UniformGrid, FarFromTheOrigin) {
  std::mt19937_64 rng(33);
  const Vec3 offset{654321.0, 5432109.0, 234.0};
  for (double cell : {0.0005, 0.005, 1.0}) {
    SCOPED_TRACE("cell " + std::to_string(cell));
    Items s;
    for (int i = 0; i < 3000; ++i) {
      s.points.push_back(randomPoint(rng, offset, 0.2));
      s.boxes.push_back(triangleAround(rng, s.points.back(), 0.003));
    }
    UniformGrid g;
    g.build(s.points, s.boxes, cell);
    size_t total = 0;
    for (int q = 0; q < 300; ++q)
      total += expectSuperset(g, s, randomQuery(rng, offset, 0.2, 0.01));
    for (int q = 0; q < 100; ++q) total += expectSuperset(g, s, s.boxes[rng() % s.boxes.size()]);
    EXPECT_GT(total, 60u);
  }
}

TEST(UniformGrid, InsertedItemsAreCandidatesToo) {
  std::mt19937_64 rng(34);
  for (double cell : {0.05, 0.5}) {
    SCOPED_TRACE("cell " + std::to_string(cell));
    Items all;
    for (int i = 0; i < 2000; ++i) {
      // The inserted half reaches beyond the built extent (and below its origin) and brings
      // larger boxes, which must grow the padding.
      const bool inserted = i >= 1000;
      all.points.push_back(
          randomPoint(rng, inserted ? Vec3{-2, -2, -2} : Vec3{0, 0, 0}, inserted ? 6 : 2));
      all.boxes.push_back(
          triangleAround(rng, all.points.back(), inserted && i % 50 == 0 ? 1.0 : 0.1));
    }
    UniformGrid g;
    g.build(std::span<const Vec3>(all.points.data(), 1000),
            std::span<const Aabb>(all.boxes.data(), 1000), cell);
    for (uint32_t i = 1000; i < 2000; ++i) g.insert(i, all.points[i], all.boxes[i]);
    size_t total = 0;
    for (int q = 0; q < 400; ++q)
      total += expectSuperset(g, all, randomQuery(rng, {-2.2, -2.2, -2.2}, 6.4, 0.4));
    for (int q = 0; q < 100; ++q) total += expectSuperset(g, all, all.boxes[1000 + rng() % 1000]);
    EXPECT_GT(total, 80u);
  }
}

TEST(UniformGrid, EmptyGrids) {
  const Aabb q{{0, 0, 0}, {1, 1, 1}};
  int calls = 0;
  UniformGrid never_built;
  never_built.forEachCandidate(q, [&](uint32_t) { ++calls; });
  UniformGrid empty;
  empty.build({}, {}, 1.0);
  empty.forEachCandidate(q, [&](uint32_t) { ++calls; });
  EXPECT_EQ(calls, 0);
  // One item inserted into an empty grid is found.
  empty.insert(5, {0.5, 0.5, 0.5}, Aabb{{0.4, 0.4, 0.4}, {0.6, 0.6, 0.6}});
  std::vector<uint32_t> got;
  empty.forEachCandidate(q, [&](uint32_t i) { got.push_back(i); });
  EXPECT_EQ(got, (std::vector<uint32_t>{5}));
}

}  // namespace
}  // namespace meshfuse
