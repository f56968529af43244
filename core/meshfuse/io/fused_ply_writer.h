// Writes the fused mesh as PLY (binary little endian by default, or ascii):
//   vertex: x y z in the inputs' own types (the widest where inputs differ), every other
//           vertex property of the inputs by name, `uint scan_id` (0-based input index) and
//           `uint source_vertex` (index in that input's vertex element, or for a PTX scan the
//           point's position among its point lines: ScanMesh::sourceIndex);
//   face:   `list uchar int vertex_indices`, `int scan_id` (input index, -1 if made by merge).
// Only referenced vertices are written, ordered by (scan_id, source_vertex). An input property
// already called scan_id or source_vertex (a fused mesh fused again) is kept as prior_scan_id /
// prior_source_vertex. The file is written to a temporary name beside OUT and renamed, so a
// failed write never leaves a partial OUT.
#pragma once

#include <string>
#include <vector>

#include "meshfuse/common/status.h"
#include "meshfuse/fusion/fuse_scans.h"
#include "meshfuse/io/atomic_file.h"  // writeFileAtomically: its callers include this header
#include "meshfuse/mesh/scan_mesh.h"

namespace meshfuse {

struct PlyWriteOptions {
  bool ascii = false;
  bool all_vertices = false;  // write every input vertex, referenced or not (convert --points-only)
  std::vector<std::string> comments;
};

Status writeFusedPly(const std::string& path, const std::vector<ScanMesh>& scans,
                     const std::vector<FusedFace>& faces, const PlyWriteOptions& options,
                     uint64_t* vertices_written = nullptr);

// Writes one scan as it is held: x y z, its vertex attributes, faces as triangles (no
// provenance columns). Used for fixtures and by tools that prepare inputs.
Status writeScanPly(const std::string& path, const ScanMesh& scan, const PlyWriteOptions& options);

}  // namespace meshfuse
