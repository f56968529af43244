// Radix sorts on 64-bit keys, for the large sorts of reduce and the tiled engine (faces by
// quality, corners by vertex, faces by tile): std::sort's comparisons are branches that the
// data makes unpredictable, a radix pass is a count and a scatter. radixSort is a stable LSD
// sort with a scratch array; radixSortInPlace an unstable MSD one without (for a sort whose
// equal keys are ordered afterwards anyway, where the scratch array would be memory first
// touched).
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

namespace radix_detail {

// Sorts [a, a + n) by the key bits below `hi` (the bits above are equal in the range): 8 bits
// a level, in place by cycling each element to its bucket (American flag sort), then each
// bucket on the next 8 bits. The bits every key in the range shares are skipped first.
template <typename T, typename Key>
void msdSort(T* a, size_t n, const Key& key, int hi) {
  if (n < 64) {
    for (size_t i = 1; i < n; ++i) {  // insertion sort
      T x = a[i];
      const uint64_t k = key(x);
      size_t j = i;
      for (; j > 0 && key(a[j - 1]) > k; --j) a[j] = a[j - 1];
      a[j] = x;
    }
    return;
  }
  const uint64_t k0 = key(a[0]);
  uint64_t differ = 0;
  for (size_t i = 1; i < n; ++i) differ |= key(a[i]) ^ k0;
  if (hi < 64) differ &= (uint64_t{1} << hi) - 1;
  if (differ == 0) return;
  hi = 64 - __builtin_clzll(differ);
  const int lo = std::max(hi - 8, 0);
  const uint64_t mask = (uint64_t{1} << (hi - lo)) - 1;
  auto digit = [&](const T& x) { return static_cast<uint32_t>((key(x) >> lo) & mask); };
  std::array<size_t, 257> start{};
  for (size_t i = 0; i < n; ++i) ++start[digit(a[i]) + 1];
  for (int b = 0; b < 256; ++b) start[b + 1] += start[b];
  std::array<size_t, 256> next;
  std::copy(start.begin(), start.end() - 1, next.begin());
  for (uint32_t b = 0; b < 256; ++b)
    while (next[b] < start[b + 1]) {
      T x = a[next[b]];
      for (uint32_t d = digit(x); d != b; d = digit(x)) std::swap(x, a[next[d]++]);
      a[next[b]++] = x;
    }
  if (lo == 0) return;
  for (uint32_t b = 0; b < 256; ++b)
    if (start[b + 1] - start[b] > 1) msdSort(a + start[b], start[b + 1] - start[b], key, lo);
}

}  // namespace radix_detail

// Sorts v by key(x) ascending (a uint64_t) in place; equal keys end up in no particular order.
template <typename T, typename Key>
void radixSortInPlace(std::vector<T>& v, Key&& key) {
  radix_detail::msdSort(v.data(), v.size(), key, 64);
}

}  // namespace meshfuse
