// PLY reader: ascii, binary little and big endian; any vertex properties (kept with their
// types); faces as lists named `vertex_indices` or `vertex_index` with any integer count and
// index types, polygons fan-triangulated; the Stanford `range_grid` element with
// `obj_info num_cols / num_rows`. Other elements are parsed and skipped.
//
// Every failure names the file and, for ascii, the line (for binary, the element and its index):
// truncated data, counts that do not match, indices out of range, NaN or infinite coordinates.
#pragma once

#include <cstdint>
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

// A PLY mesh read block by block (streamPly): the same values readPly gives, handed over in
// file order, never the whole file or mesh in memory.
struct PlyMeshSink {
  // Once, before any vertex: the file's vertex columns (ScanMesh::file, position_type and the
  // attribute columns' names and types, no values) and how many vertices it has.
  std::function<Status(const ScanMesh& columns, uint32_t vertex_count)> begin;
  // Vertices [first, first + block.vertexCount()) in file order: their positions and attribute
  // columns (the block is reused after the call returns).
  std::function<Status(uint32_t first, const ScanMesh& block)> vertices;
  // After every vertex: the triangles in file order, polygons fan-triangulated and those that
  // repeat a vertex dropped (as readPly does), every index checked against the vertex count.
  std::function<Status(const std::vector<Triangle>& block)> triangles;
};

// Whether `path` is a PLY file whose header declares faces and no range_grid (what streamPly
// reads); false for anything else, a file that does not open or parse included (readPly then
// names the problem).
bool plyIsPlainMesh(const std::string& path);

// Reads a PLY mesh (no range_grid) into `sink`, about `block` vertices or triangles a call,
// with readPly's checks and messages; face properties besides the index list are not read.
// Returns the number of faces dropped for repeating a vertex (ScanMesh::
// dropped_degenerate_faces). A failure of the sink ends the read with its status.
Result<uint64_t> streamPly(const std::string& path, const PlyMeshSink& sink,
                           uint32_t block = 1u << 16);

// Reads a file into memory with a clear error if it cannot be read.
Result<std::string> readWholeFile(const std::string& path);

}  // namespace meshfuse
