// gallopLowerBound against std::lower_bound: every value in and around a sorted array with
// repeats, from every hint (and hints past the end), for sizes 0 to 70.
#include "meshfuse/common/gallop.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <random>
#include <vector>

namespace meshfuse {
namespace {

TEST(Gallop, MatchesStdLowerBoundFromEveryHint) {
  std::mt19937_64 rng(31);
  auto less = [](int a, int b) { return a < b; };
  size_t checks = 0;
  for (size_t n = 0; n <= 70; ++n) {
    std::vector<int> a(n);
    for (int& x : a) x = static_cast<int>(rng() % (n + 3)) * 2;  // even values, repeats
    std::sort(a.begin(), a.end());
    for (int value = -2; value <= static_cast<int>(2 * n + 8); ++value) {
      const auto expected =
          static_cast<size_t>(std::lower_bound(a.begin(), a.end(), value) - a.begin());
      for (size_t hint = 0; hint <= n + 2; ++hint) {
        ASSERT_EQ(gallopLowerBound(a.data(), n, hint, value, less), expected)
            << "n " << n << " value " << value << " hint " << hint;
        ++checks;
      }
    }
  }
  EXPECT_GT(checks, 100000u);
}

}  // namespace
}  // namespace meshfuse
