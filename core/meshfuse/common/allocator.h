// How much memory the process holds, and giving the allocator's freed pages back to the system.
//
// Why: the programs run jemalloc without decay (common/jemalloc_conf.cpp says why: pages it gave
// back were faulted in again, tile after tile). But its freed memory is then kept for good, and
// over a long out-of-core run the pages held grew to about twice the bytes in use (the decoded
// tile cache lives long, between the tiles' short-lived buffers, so freed space is scattered).
// The tiled engine therefore watches the resident set and, past a threshold, has the allocator
// give back what it holds free: rarely, so the faults it costs stay few.
#pragma once

#include <cstdint>

namespace meshfuse {

// The process's resident set (/proc/self/statm), in bytes; 0 where it cannot be read.
uint64_t residentBytes();

// Returns the allocator's free pages to the system: with jemalloc (when the program links it),
// every arena's dirty and muzzy pages are purged; with glibc's malloc, malloc_trim. Returns
// false if the allocator has no way to do it.
bool releaseFreeMemory();

}  // namespace meshfuse
