// Output that appears whole or not at all: bytes go to a temporary file beside the target
// (same folder, so the rename stays on one file system), which is renamed over the target only
// once complete. A failed or abandoned write removes the temporary file and leaves the target
// as it was.
#pragma once

#include <cstdio>
#include <string>

#include "meshfuse/common/status.h"

namespace meshfuse {

// Writes `bytes` to path via a temporary file in the same folder and an atomic rename.
Status writeFileAtomically(const std::string& path, const std::string& bytes);

// The pieces, for writers that stream (FusedPlyStream, PtxWriter). Messages name `path`.
// Creates `.NAME.tmp.PID.N` beside path (N counts within the process, so two writes of one path
// never share a temporary file), unbuffered: the callers write large blocks.
Status openTemporary(const std::string& path, std::string& tmp, std::FILE*& f);
Status writeAll(const std::string& path, std::FILE* f, const char* data, size_t n);
// Closes f and renames tmp to path; on failure tmp is removed.
Status commitTemporary(const std::string& path, const std::string& tmp, std::FILE* f);
// Closes f and removes tmp.
void discardTemporary(const std::string& tmp, std::FILE* f);

}  // namespace meshfuse
