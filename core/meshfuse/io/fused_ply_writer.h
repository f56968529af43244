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
//
// FusedPlyStream writes the same file row by row through a bounded buffer, for meshes larger
// than memory (a tiled out-of-core run); writeFusedPly is a loop over it, so the two cannot
// drift apart.
#pragma once

#include <array>
#include <cstdint>
#include <cstdio>
#include <memory>
#include <string>
#include <utility>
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

// What the fused PLY's header needs of one input scan (ScanMesh without its data).
struct ScanColumns {
  std::string file;
  std::array<ScalarType, 3> position_type{ScalarType::kFloat32, ScalarType::kFloat32,
                                          ScalarType::kFloat32};
  std::vector<std::pair<std::string, ScalarType>> attributes;  // name and type, in scan order
};
ScanColumns scanColumns(const ScanMesh& scan);
// Bytes of one vertex's attributes packed in the scan's column order (sum of scalarSize).
size_t attributeStride(const ScanColumns& scan);

// Writes a fused PLY row by row: every vertex, then every face. Memory stays bounded (the rows
// go to the file every few MB). A refused row, a failed write or wrong counts poison the stream:
// the temporary file is removed at once, later calls return the first error, and `path` is
// never touched.
class FusedPlyStream {
 public:
  // Creates a temporary file beside `path` and writes the header (the one writeFusedPly writes
  // for these scans and counts). Refuses no scans, and more vertices than a PLY `int` face
  // index can address when there are faces.
  static Result<std::unique_ptr<FusedPlyStream>> create(const std::string& path,
                                                        const std::vector<ScanColumns>& scans,
                                                        uint64_t vertex_count, uint64_t face_count,
                                                        const PlyWriteOptions& options);
  FusedPlyStream(const FusedPlyStream&) = delete;
  FusedPlyStream& operator=(const FusedPlyStream&) = delete;
  // Removes the temporary file unless finish() succeeded; `path` stays untouched.
  ~FusedPlyStream();

  // One vertex row. `attributes`: the scan's attribute values packed in its column order
  // (attributeStride(scans[scan]) bytes, native byte order), converted to the output columns as
  // writeFusedPly does (widest type per name, zero where the scan lacks a column).
  Status addVertex(uint32_t scan, const Vec3& position, const unsigned char* attributes,
                   uint32_t source_vertex);
  // One face row, after all vertex_count vertices: indices < vertex_count; scan -1 = created.
  Status addFace(const std::array<uint32_t, 3>& vertex_indices, int32_t scan);
  // Checks that exactly vertex_count vertices and face_count faces were added (else an error
  // and no output), flushes, closes and renames into place.
  Status finish();

 private:
  // Where one output attribute column comes from in a scan's packed row.
  struct ColumnFeed {
    size_t offset = 0;
    ScalarType type = ScalarType::kFloat32;
    bool present = false;
  };

  FusedPlyStream(std::string path, bool ascii) : path_(std::move(path)), ascii_(ascii) {}
  Status fail(Status status);
  Status refusal(const std::string& what);
  Status write(const char* data, size_t n);
  Status flushIfFull();
  template <bool kAscii>
  char* putVertexRow(char* p, uint32_t scan, const Vec3& position, const unsigned char* attributes,
                     uint32_t source_vertex) const;

  std::string path_;
  std::string tmp_path_;
  std::FILE* file_ = nullptr;
  bool ascii_;
  std::vector<char> buffer_;  // rows not yet written: [0, used_)
  size_t used_ = 0;
  std::array<ScalarType, 3> position_type_{};
  std::vector<ScalarType> column_types_;        // output attribute columns, in header order
  std::vector<std::vector<ColumnFeed>> feeds_;  // per scan, one per output column
  uint64_t vertex_count_ = 0, face_count_ = 0;
  uint64_t vertices_added_ = 0, faces_added_ = 0;
  Status error_;  // the first error; every later call returns it
  bool finished_ = false;
};

Status writeFusedPly(const std::string& path, const std::vector<ScanMesh>& scans,
                     const std::vector<FusedFace>& faces, const PlyWriteOptions& options,
                     uint64_t* vertices_written = nullptr);

// Writes one scan as it is held: x y z, its vertex attributes, faces as triangles (no
// provenance columns). Used for fixtures and by tools that prepare inputs.
Status writeScanPly(const std::string& path, const ScanMesh& scan, const PlyWriteOptions& options);

}  // namespace meshfuse
