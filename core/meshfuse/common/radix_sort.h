// A stable LSD radix sort on 64-bit keys, for the large sorts of reduce and the tiled engine
// (faces by quality, corners by vertex, faces by tile): std::sort's comparisons are branches
// that the data makes unpredictable, a radix pass is a count and a scatter.
#pragma once

#include <algorithm>
#include <array>
#include <cstddef>
#include <cstdint>
#include <vector>

namespace meshfuse {

// Sorts v by key(x) ascending (a uint64_t), keeping the order of equal keys; `scratch` is
// working memory (any contents; reused across calls if the caller keeps it). 11 bits a pass;
// a digit that every key shares (the high bits of small or clustered keys) costs no pass.
// Short inputs go to std::stable_sort, which is faster there.
template <typename T, typename Key>
void radixSort(std::vector<T>& v, std::vector<T>& scratch, Key&& key) {
  const size_t n = v.size();
  if (n < 256) {
    std::stable_sort(v.begin(), v.end(), [&](const T& a, const T& b) { return key(a) < key(b); });
    return;
  }
  constexpr int kBits = 11, kPasses = 6;  // 6 x 11 >= 64
  constexpr uint32_t kBuckets = 1u << kBits;
  std::vector<std::array<uint32_t, kBuckets>> count(kPasses);
  for (auto& c : count) c.fill(0);
  for (const T& x : v) {
    const uint64_t k = key(x);
    for (int d = 0; d < kPasses; ++d) ++count[d][(k >> (d * kBits)) & (kBuckets - 1)];
  }
  scratch.resize(n);
  for (int d = 0; d < kPasses; ++d) {
    std::array<uint32_t, kBuckets>& c = count[d];
    if (*std::max_element(c.begin(), c.end()) == n) continue;  // one digit value: no-op
    uint32_t sum = 0;
    for (uint32_t& slot : c) {
      const uint32_t m = slot;
      slot = sum;
      sum += m;
    }
    for (const T& x : v) scratch[c[(key(x) >> (d * kBits)) & (kBuckets - 1)]++] = x;
    v.swap(scratch);
  }
}

}  // namespace meshfuse
