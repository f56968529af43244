// lexLess (written without branches) against the lexicographic order of std::tuple, on points
// whose coordinates come from a small set - so most pairs tie in x or y - including -0.0 and
// 0.0, which compare equal.
#include "meshfuse/geometry/vec3.h"

#include <gtest/gtest.h>

#include <random>
#include <tuple>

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
    ASSERT_EQ(lexLess(a, b), want) << a.x << " " << a.y << " " << a.z << " / " << b.x << " "
                                   << b.y << " " << b.z;
  }
  static_assert(lexLess(Vec3{0, 0, 0}, Vec3{0, 0, 1}) && !lexLess(Vec3{0, 1, 0}, Vec3{0, 0, 1}));
}

}  // namespace
}  // namespace meshfuse
