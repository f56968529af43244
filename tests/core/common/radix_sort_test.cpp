// radixSort against std::stable_sort: the same permutation (stability included) for keys that
// share high digits, low digits or none, with many or no duplicates, across the short-input
// cut-over, and for records carrying a payload. radixSortInPlace (unstable) against the same
// oracle: the same keys in order, and the same multiset of records.
#include "meshfuse/common/radix_sort.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <functional>
#include <random>
#include <utility>
#include <vector>

namespace meshfuse {
namespace {

using Record = std::pair<uint64_t, uint32_t>;  // (key, original position)

std::vector<Record> sortedByStd(std::vector<Record> v) {
  std::stable_sort(v.begin(), v.end(),
                   [](const Record& a, const Record& b) { return a.first < b.first; });
  return v;
}

// Key generators: full 64-bit; small (shared high digits); clustered high bits with a shared
// low digit; few distinct values (long runs of equal keys); all equal; keys differing in one
// low bit only; keys spread over every bit width (buckets of every size at every level).
std::vector<std::function<uint64_t()>> keyShapes(std::mt19937_64& rng) {
  return {
      [&] { return rng(); },
      [&] { return rng() % 5000; },
      [&] { return (uint64_t{0xabc} << 40) | ((rng() % 100000) << 11); },
      [&] { return rng() % 7 * 0x0123456789ull; },
      [&] { return uint64_t{42}; },
      [&] { return (uint64_t{1} << 63) | (rng() & 1); },
      [&] { return rng() >> (rng() % 64); },
  };
}

TEST(RadixSort, MatchesStableSortOnManyKeyShapes) {
  std::mt19937_64 rng(5);
  const auto shapes = keyShapes(rng);
  for (size_t s = 0; s < shapes.size(); ++s)
    for (size_t n : {0, 1, 2, 255, 256, 257, 1000, 50000}) {
      SCOPED_TRACE(testing::Message() << "shape " << s << " n " << n);
      std::vector<Record> v(n), scratch;
      for (size_t i = 0; i < n; ++i) v[i] = {shapes[s](), static_cast<uint32_t>(i)};
      const std::vector<Record> want = sortedByStd(v);
      radixSort(v, scratch, [](const Record& r) { return r.first; });
      EXPECT_EQ(v, want);
    }
}

TEST(RadixSortInPlace, SortsTheKeysAndKeepsEveryRecordOnManyKeyShapes) {
  std::mt19937_64 rng(6);
  const auto shapes = keyShapes(rng);
  for (size_t s = 0; s < shapes.size(); ++s)
    for (size_t n : {0, 1, 2, 63, 64, 65, 1000, 50000}) {
      SCOPED_TRACE(testing::Message() << "shape " << s << " n " << n);
      std::vector<Record> v(n);
      for (size_t i = 0; i < n; ++i) v[i] = {shapes[s](), static_cast<uint32_t>(i)};
      const std::vector<Record> want = sortedByStd(v);
      radixSortInPlace(v, [](const Record& r) { return r.first; });
      for (size_t i = 0; i < n; ++i) ASSERT_EQ(v[i].first, want[i].first) << "at " << i;
      std::sort(v.begin(), v.end());
      std::vector<Record> want_set = want;
      std::sort(want_set.begin(), want_set.end());
      EXPECT_EQ(v, want_set);
    }
}

TEST(RadixSort, ScratchMayHoldAnythingAndBeReused) {
  std::mt19937_64 rng(9);
  std::vector<uint64_t> scratch(3, 77);
  for (int round = 0; round < 4; ++round) {
    std::vector<uint64_t> v(3000 + round * 1000);
    for (uint64_t& x : v) x = rng() >> (round * 13);
    std::vector<uint64_t> want = v;
    std::sort(want.begin(), want.end());
    radixSort(v, scratch, [](uint64_t k) { return k; });
    EXPECT_EQ(v, want);
  }
}

}  // namespace
}  // namespace meshfuse
