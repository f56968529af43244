// ParallelFor values for tests of code that takes one (meshfuse/common/parallel_for.h), without
// TBB: pieces on plain threads, really at the same time and in no fixed order, or on one thread
// from the last piece to the first.
#pragma once

#include <atomic>
#include <thread>
#include <vector>

#include "meshfuse/common/parallel_for.h"

namespace meshfuse::testing {

inline ParallelFor threadedPieces(int threads) {
  return [threads](size_t pieces, const std::function<void(size_t)>& piece) {
    std::atomic<size_t> next{0};
    std::vector<std::thread> pool;
    for (int t = 0; t < threads; ++t)
      pool.emplace_back([&] {
        for (size_t k = next.fetch_add(1); k < pieces; k = next.fetch_add(1)) piece(k);
      });
    for (std::thread& t : pool) t.join();
  };
}

inline ParallelFor reversedPieces() {
  return [](size_t pieces, const std::function<void(size_t)>& piece) {
    for (size_t k = pieces; k-- > 0;) piece(k);
  };
}

}  // namespace meshfuse::testing
