// meshfuse-page-bench: what first-touched memory costs on this machine, the number behind the
// programs' allocator settings (core/meshfuse/common/jemalloc_conf.cpp).
//
//   meshfuse-page-bench [--mb N] [--rounds N]
//
// Each round maps N MB of fresh anonymous memory (glibc's malloc would do the same for a large
// block), writes every byte once (first touch: the page faults and the kernel's zeroing), then
// once more (touched memory: plain write bandwidth), and unmaps it. Once in 4 KiB pages and
// once with MADV_HUGEPAGE (2 MiB pages where the kernel has them). Prints milliseconds per
// round and microseconds per 4 KiB of first touch.
#include <CLI/CLI.hpp>
#include <chrono>
#include <cstdio>
#include <cstring>

#include <sys/mman.h>

namespace {

using Clock = std::chrono::steady_clock;

double msSince(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"meshfuse-page-bench: the cost of first-touched memory, in 4 KiB and huge pages"};
  size_t mb = 200;
  int rounds = 3;
  app.add_option("--mb", mb, "MB mapped and touched per round")->check(CLI::Range(1, 65536));
  app.add_option("--rounds", rounds, "rounds per page size")->check(CLI::Range(1, 100));
  CLI11_PARSE(app, argc, argv);
  const size_t bytes = mb << 20;
  for (const bool huge : {false, true}) {
    for (int r = 0; r < rounds; ++r) {
      void* m = mmap(nullptr, bytes, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
      if (m == MAP_FAILED) {
        std::fprintf(stderr, "meshfuse-page-bench: mmap of %zu MB failed\n", mb);
        return 2;
      }
      if (huge) (void)madvise(m, bytes, MADV_HUGEPAGE);
      auto t0 = Clock::now();
      std::memset(m, 1, bytes);
      const double first = msSince(t0);
      t0 = Clock::now();
      std::memset(m, 2, bytes);
      const double again = msSince(t0);
      munmap(m, bytes);
      std::printf(
          "%-10s round %d: %zu MB first touch %8.1f ms (%6.2f us per 4 KiB), touched again %6.1f "
          "ms\n",
          huge ? "huge pages" : "4 KiB", r + 1, mb, first, first * 1e3 / double(bytes >> 12),
          again);
    }
  }
  return 0;
}
