// The options jemalloc reads at start-up, for the programs linked with it (MESHFUSE_JEMALLOC).
//
// Why: on the machines measured here a first touch of a 4 KiB page costs about 11 us (a page
// fault through the hypervisor), so a fusion that first-touches a few hundred MB spends a
// sixth of its time in the kernel. jemalloc with transparent huge pages on all of its memory
// takes one fault per 2 MiB instead, and it keeps freed memory for the next allocation rather
// than unmapping it (glibc unmaps every large block on free, and the next one faults again).
// MALLOC_CONF in the environment still overrides these.
extern "C" {
// NOLINTNEXTLINE: the name and type are jemalloc's.
extern const char* malloc_conf;
const char* malloc_conf = "thp:always,metadata_thp:always";
}
