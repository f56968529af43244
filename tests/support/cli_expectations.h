// What every end-to-end CLI test checks: a failing command prints one line and leaves nothing.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "meshfuse/mesh/scan_mesh.h"

#include "support/test_paths.h"

namespace meshfuse::testing {

// The names in a folder, sorted.
std::vector<std::string> folderListing(const std::string& dir);
// A whole file ("" if it cannot be read).
std::string slurp(const std::string& path);
// The command line and what it printed, for failure messages.
std::string describe(const std::vector<std::string>& args, const CommandResult& r);
// A command that must fail: `code` (any non-zero if negative), nothing on stdout, exactly one
// line on stderr containing every string of `mention`, and nothing left in `out_dir` but
// `keep`.
void expectOneLineFailure(const std::vector<std::string>& args, int code,
                          const std::vector<std::string>& mention, const std::string& out_dir,
                          const std::vector<std::string>& keep = {});

// The faces of a fused PLY by provenance, sorted (a multiset): each corner as
// scan_id << 32 | source_vertex, rotated to start at the smallest, with the face's scan_id.
// Records a failure and returns nothing if the provenance columns are missing.
using ProvenanceFace = std::pair<std::array<uint64_t, 3>, int32_t>;
std::vector<ProvenanceFace> provenanceFaces(const ScanMesh& fused);

}  // namespace meshfuse::testing
