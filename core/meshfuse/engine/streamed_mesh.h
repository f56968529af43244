// A large mesh file (a PLY with faces) ingested without holding it whole (TiledOptions::
// stream_mesh_bytes): its vertices and triangles are spilled to two files, the triangles'
// vertex stars are checked from the spill (checkStars, vertex range by vertex range), the faces
// at stars that fail are repaired as repairInputMesh does (a half-edge mesh of those faces
// only; if it drops some, the faces in their repaired order go to a third spill), and the
// triangles are bucketed window_faces at a time as pieces of the scan (bucketPiece, records of
// at most max_chunk_faces). The tiles get the faces and vertex records bucketScan gives them
// for the file loaded whole and repaired (engine::repairForFusion), so the fused result is the
// same.
//
// Memory: 13 bytes a vertex of the file (its degree, first face, window number and star
// verdict), up to 256 MB of the star check's wedges, the faces at failed stars and their
// half-edge mesh (about 120 bytes a face; none for a mesh whose stars all pass), a window of
// faces and their vertices, and the spills' pages in use, given back as they are passed. Disk:
// 24 bytes plus the attribute bytes a vertex and 12 bytes a triangle (24 if repaired), in
// spill_dir until the call returns.
#pragma once

#include <cstdint>
#include <functional>
#include <string>

#include "meshfuse/common/parallel_for.h"
#include "meshfuse/common/status.h"
#include "meshfuse/engine/tile_fuser.h"
#include "meshfuse/io/ply_reader.h"
#include "meshfuse/store/tile_store.h"
#include "meshfuse/tiling/tiling.h"

namespace meshfuse::engine {

// Reads the mesh file into a sink (streamScan with the file's load options); returns the faces
// dropped for repeating a vertex.
using MeshReader = std::function<Result<uint64_t>(const PlyMeshSink& sink)>;

struct MeshStreamSink {
  // Once, before any input is emitted: every k-th triangle of the repaired scan (positions of
  // its own, as chooseTiling samples a scan loaded whole) and k. It may set the lattice the
  // triangles are then bucketed on (which the caller passes by reference).
  std::function<Status(const ScanMesh& sample, double weight)> sampled;
  std::function<Status(uint64_t morton, TileInput&& input)> emit;
  // Now and then (after each block of 2^20 triangles read, each pass of the star check, the
  // repair if there is one, and each window bucketed): progress and cancellation (a failure
  // ends the ingest with it).
  std::function<Status()> tick;
};

struct StreamedMesh {
  ScanInfo info;  // the scan as ingested
};

// max_input_edge: faces with a longer edge are dropped as they are read, as repairForFusion
// drops them (FusionOptions::max_input_edge). `parallel` buckets each window in pieces
// (bucketPiece; the inputs are emitted in the same order, on the calling thread); the rest runs on
// the calling thread (gathering a window's vertices and faces in pieces too was tried: 20.9 / 20.4
// s against 21.6 / 20.9 s for a 40 M-triangle PLY on 2 threads, alternated, within the noise).
Result<StreamedMesh> ingestStreamedMesh(const MeshReader& read, const std::string& spill_dir,
                                        uint32_t scan_id, const TileLattice& lattice,
                                        const MeshStreamSink& sink, uint32_t window_faces,
                                        uint32_t max_chunk_faces, const ParallelFor& parallel = {},
                                        double max_input_edge = 0);

}  // namespace meshfuse::engine
