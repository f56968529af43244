// lexLess against the lexicographic order of std::tuple, on points whose coordinates come from
// a small set - so most pairs tie in x or y - including -0.0 and 0.0, which compare equal; and
// floorToInt against std::floor. Both are written without branches.
#include "meshfuse/geometry/vec3.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <tuple>
#include <vector>

namespace meshfuse {
namespace {

TEST(Vec3, LexLessIsTheLexicographicOrder) {
  const double values[] = {-1.5, -0.0, 0.0, 1e-300, 0.25, 3.0};
  std::mt19937_64 rng(3);
  auto coordinate = [&] { return values[rng() % std::size(values)]; };
  for (int i = 0; i < 20000; ++i) {
    const Vec3 a{coordinate(), coordinate(), coordinate()};
    const Vec3 b{coordinate(), coordinate(), coordinate()};
    const bool want = std::tuple(a.x, a.y, a.z) < std::tuple(b.x, b.y, b.z);
    ASSERT_EQ(lexLess(a, b), want)
        << a.x << " " << a.y << " " << a.z << " / " << b.x << " " << b.y << " " << b.z;
  }
  static_assert(lexLess(Vec3{0, 0, 0}, Vec3{0, 0, 1}) && !lexLess(Vec3{0, 1, 0}, Vec3{0, 0, 1}));
}

TEST(Vec3, FloorToIntIsFloor) {
  std::mt19937_64 rng(4);
  std::uniform_real_distribution<double> u(-1e6, 1e6);
  std::vector<double> values = {0.0, -0.0, 1.0, -1.0, 0.5, -0.5, 1e-300, -1e-300, 4.0e18, -4.0e18};
  for (double v : {1.0, -1.0, 2.0, -3.0, 1e15, -1e15})
    values.insert(values.end(), {std::nextafter(v, -INFINITY), std::nextafter(v, INFINITY)});
  for (int i = 0; i < 100000; ++i) values.push_back(u(rng) * std::ldexp(1.0, int(rng() % 60) - 40));
  for (double v : values) ASSERT_EQ(floorToInt(v), static_cast<int64_t>(std::floor(v))) << v;
}

}  // namespace
}  // namespace meshfuse
