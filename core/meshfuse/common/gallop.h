// Lower bound with a hint: for lookups that come in nearly sorted order (the corners of faces
// listed by index find vertices near the previous ones), an exponential search outward from
// the hint, then a binary search in the bracket found: O(log d) for an answer d places from
// the hint, where std::lower_bound over the whole range costs O(log n) scattered probes.
#pragma once

#include <algorithm>
#include <cstddef>

namespace meshfuse {

// The first i in [0, n) with !less(a[i], value), or n: the same as std::lower_bound(a, a + n,
// value, less) for any hint (a hint >= n starts from the end).
template <typename T, typename V, typename Less>
size_t gallopLowerBound(const T* a, size_t n, size_t hint, const V& value, Less less) {
  if (n == 0) return 0;
  if (hint >= n) hint = n - 1;
  size_t lo, hi;  // the answer lies in [lo, hi], and a[hi] (if hi < n) is not less than value
  if (less(a[hint], value)) {
    size_t bound = 1;
    while (hint + bound < n && less(a[hint + bound], value)) bound *= 2;
    lo = hint + bound / 2 + 1;
    hi = std::min(hint + bound, n);
  } else {
    size_t bound = 1;
    while (bound <= hint && !less(a[hint - bound], value)) bound *= 2;
    lo = bound > hint ? 0 : hint - bound + 1;
    hi = hint - bound / 2;
  }
  return static_cast<size_t>(std::lower_bound(a + lo, a + hi, value, less) - a);
}

}  // namespace meshfuse
