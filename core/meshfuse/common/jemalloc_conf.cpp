// The options jemalloc reads at start-up, for the programs linked with it (MESHFUSE_JEMALLOC).
//
// Why: on the machines measured here a first touch of a 4 KiB page costs about 9 us (a page fault
// through the hypervisor; meshfuse-page-bench measures it), so a fusion that first-touches a few
// hundred MB spends a sixth of its time in the kernel. jemalloc with transparent huge pages on all
// of its memory takes one fault per 2 MiB instead, and it keeps freed memory for the next
// allocation rather than unmapping it (glibc unmaps every large block on free, and the next one
// faults again). Freed memory is not given back by time (no decay; the out-of-core engine asks
// for it past a resident threshold, common/allocator.h): by default jemalloc returns freed
// pages over 10 s, and the tiled engine, which frees and allocates a tile's worth of memory per
// tile, then faulted them in again (twice glibc's system time, 10-14% slower on the 10 M hall). One
// arena for all threads: with no decay, an arena per thread kept each thread's freed memory apart
// and the 10 M hall's peak RSS grew from 1.1-1.2 to 1.5-1.6 GiB; with one it matches glibc's.
// No separate arena for blocks over 8 MiB (oversize_threshold:0): jemalloc's default puts them
// in an arena of their own, so the memory of a freed big block (the reduce grid's entries) was
// never reused for the smaller blocks allocated after it (the kept faces' half-edge mesh) and
// those were first touched afresh: peak RSS of the 10 bunny scans 145 -> 123 MB
// (/usr/bin/time).
// MALLOC_CONF in the environment still overrides these.
extern "C" {
// NOLINTNEXTLINE: the name and type are jemalloc's.
extern const char* malloc_conf;
const char* malloc_conf =
    "thp:always,metadata_thp:always,narenas:1,dirty_decay_ms:-1,muzzy_decay_ms:-1,"
    "oversize_threshold:0";
}
