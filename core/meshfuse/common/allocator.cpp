#include "meshfuse/common/allocator.h"

#include <cstdio>
#include <cstdlib>

#if defined(__GLIBC__)
#include <malloc.h>
#endif
#include <unistd.h>

// jemalloc's control interface, if the program links jemalloc (its programs do, with
// MESHFUSE_JEMALLOC; the tests do not): a weak reference, null otherwise.
extern "C" int mallctl(const char* name, void* oldp, size_t* oldlenp, void* newp, size_t newlen)
    __attribute__((weak));

namespace meshfuse {

uint64_t residentBytes() {
  FILE* f = std::fopen("/proc/self/statm", "r");
  if (!f) return 0;
  unsigned long long size = 0, resident = 0;
  const int n = std::fscanf(f, "%llu %llu", &size, &resident);
  std::fclose(f);
  if (n != 2) return 0;
  return static_cast<uint64_t>(resident) * static_cast<uint64_t>(sysconf(_SC_PAGESIZE));
}

bool releaseFreeMemory() {
#if defined(__SANITIZE_ADDRESS__)
  return false;  // the sanitizer's allocator, which keeps freed blocks in quarantine
#else
  if (mallctl != nullptr) {
    // MALLCTL_ARENAS_ALL (4096): every arena.
    return mallctl("arena.4096.purge", nullptr, nullptr, nullptr, 0) == 0;
  }
#if defined(__GLIBC__)
  malloc_trim(0);
  return true;
#else
  return false;
#endif
#endif
}

}  // namespace meshfuse
