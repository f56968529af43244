// Large buffers ask the kernel for transparent huge pages before they are first touched.
//
// Why: a fusion run fills a few hundred MB of fresh memory (mesh, per-face frames, grid). With
// 4 KiB pages that is tens of thousands of page faults; on the virtual machines measured here
// they took a quarter of the 10-scan demo, and huge pages cut the preparation phase 4x (see
// README, Performance). Where the kernel has no THP, or the buffer is small, nothing happens.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

namespace meshfuse {

// madvise(MADV_HUGEPAGE) on the whole pages inside [data, data + bytes), if bytes is large.
void adviseHugePages(const void* data, size_t bytes);

// v.reserve(n), then advice for the new buffer (call before writing to it).
template <typename T, typename A>
void reserveHuge(std::vector<T, A>& v, size_t n) {
  if (n <= v.capacity()) return;
  v.reserve(n);
  adviseHugePages(v.data(), v.capacity() * sizeof(T));
}
inline void reserveHuge(std::string& s, size_t n) {
  if (n <= s.capacity()) return;
  s.reserve(n);
  adviseHugePages(s.data(), s.capacity());
}

}  // namespace meshfuse
