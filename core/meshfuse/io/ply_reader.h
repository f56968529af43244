// PLY reader: ascii, binary little and big endian; any vertex properties (kept with their
// types); faces as lists named `vertex_indices` or `vertex_index` with any integer count and
// index types, polygons fan-triangulated; the Stanford `range_grid` element with
// `obj_info num_cols / num_rows`. Other elements are parsed and skipped.
//
// Every failure names the file and, for ascii, the line (for binary, the element and its index):
// truncated data, counts that do not match, indices out of range, NaN or infinite coordinates.
#pragma once

#include <functional>
#include <string>
#include <string_view>

#include "meshfuse/common/status.h"
#include "meshfuse/mesh/scan_mesh.h"

namespace meshfuse {

// Reads the file (a large one mapped, its pages given back as they are parsed). `path` is used
// for messages and stored in ScanMesh::file.
Result<ScanMesh> readPly(const std::string& path);
// Parses PLY bytes; `file` only names them in messages. consumed(offset), if given, is told
// now and then that the bytes before `offset` are no longer read.
Result<ScanMesh> parsePly(std::string_view bytes, const std::string& file,
                          const std::function<void(size_t)>& consumed = {});

// Reads a file into memory with a clear error if it cannot be read.
Result<std::string> readWholeFile(const std::string& path);

}  // namespace meshfuse
