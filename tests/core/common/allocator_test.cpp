// residentBytes and releaseFreeMemory, with the allocator this test is linked with: glibc's
// malloc (allocator_test), jemalloc with the programs' settings (allocator_jemalloc_test, when
// the build links the programs with it), or the sanitizer's.
#include "meshfuse/common/allocator.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <cstring>
#include <memory>
#include <vector>

namespace meshfuse {
namespace {

constexpr size_t kMiB = size_t{1} << 20;

TEST(Allocator, ResidentBytesCountTouchedPages) {
  const uint64_t before = residentBytes();
  ASSERT_GT(before, 0u);
  std::unique_ptr<char[]> block(new char[64 * kMiB]);
  std::memset(block.get(), 1, 64 * kMiB);
  const uint64_t after = residentBytes();
  EXPECT_GE(after, before + 60 * kMiB) << before << " -> " << after;
}

TEST(Allocator, FreedPagesKeptByTheAllocatorAreGivenBack) {
  // 128 MiB of small blocks, all freed but the last, which keeps glibc's heap from shrinking by
  // itself; jemalloc without decay keeps the pages too. A release hands most of them back.
  std::vector<char*> blocks(32768);
  for (char*& b : blocks) {
    b = static_cast<char*>(std::malloc(4000));
    ASSERT_NE(b, nullptr);
    std::memset(b, 1, 4000);
  }
  for (size_t k = 0; k + 1 < blocks.size(); ++k) std::free(blocks[k]);
  const uint64_t held = residentBytes();
#if defined(__SANITIZE_ADDRESS__)
  // The sanitizer's allocator holds freed blocks in quarantine: nothing to give back.
  EXPECT_FALSE(releaseFreeMemory());
#else
  ASSERT_TRUE(releaseFreeMemory());
  const uint64_t released = residentBytes();
  EXPECT_LE(released + 64 * kMiB, held) << held << " -> " << released;
#endif
  std::free(blocks.back());
}

}  // namespace
}  // namespace meshfuse
