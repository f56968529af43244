// lexLess against the lexicographic order of std::tuple, on points whose coordinates come from
// a small set - so most pairs tie in x or y - including -0.0 and 0.0, which compare equal; and
// floorToInt against std::floor; and the rounding to float. All are written without branches.
#include "meshfuse/geometry/vec3.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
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

// The outward rounding to float (branch-free bit steps) against std::nextafter: the nearest float
// at or below / at or above v, for values near zero (signed zeros, denormals), at float
// boundaries, exactly representable, halfway and random, of both signs.
TEST(Vec3, RoundingToFloatIsDirectedAndTight) {
  auto expectDown = [](double v) {
    float want = static_cast<float>(v);
    if (static_cast<double>(want) > v) want = std::nextafter(want, -INFINITY);
    return want;
  };
  auto expectUp = [](double v) {
    float want = static_cast<float>(v);
    if (static_cast<double>(want) < v) want = std::nextafter(want, INFINITY);
    return want;
  };
  std::vector<double> values = {0.0, -0.0, 1.0, -1.0, 0.1, -0.1, 1e-300, -1e-300, 1e-40, -1e-40};
  const float specials[] = {std::numeric_limits<float>::denorm_min(),
                            std::numeric_limits<float>::min(),
                            1.0f,
                            3.0f,
                            1e6f,
                            16777216.0f};
  for (float f : specials)
    for (float g : {f, -f}) {
      const double d = g;
      const double next = std::nextafter(g, INFINITY);
      for (double v :
           {d, std::nextafter(d, -INFINITY), std::nextafter(d, INFINITY), 0.5 * (d + next)})
        values.push_back(v);
    }
  std::mt19937_64 rng(17);
  std::uniform_real_distribution<double> u(-1e4, 1e4);
  for (int i = 0; i < 100000; ++i) values.push_back(u(rng) * std::ldexp(1.0, int(rng() % 40) - 20));
  for (double v : values) {
    SCOPED_TRACE(v);
    const float down = floatAtOrBelow(v), up = floatAtOrAbove(v);
    EXPECT_LE(static_cast<double>(down), v);
    EXPECT_GE(static_cast<double>(up), v);
    // Bitwise (so a signed zero counts): the largest float <= v and the smallest >= v, as the
    // grid's earlier branching code gave them (a zero stepped to the denormal of the step's
    // sign, an exact value kept).
    const float want_down = expectDown(v), want_up = expectUp(v);
    EXPECT_EQ(std::memcmp(&down, &want_down, 4), 0) << down << " " << want_down;
    EXPECT_EQ(std::memcmp(&up, &want_up, 4), 0) << up << " " << want_up;
  }
}

}  // namespace
}  // namespace meshfuse
