// The out-of-core tiled engine (DESIGN "Data flow"): inputs are ingested one file at a time and
// streamed into the RocksDB tile store (triangles bucketed by owner tile), tiles are fused by
// workers that read their core + halo from the store and write back what they own (result,
// done mark and the vertices used, one atomic batch per tile), and the fused PLY is streamed
// out of the store. Memory is bounded by the largest input file (or two small ones with more
// than one thread: the next file loads while one is bucketed, TiledOptions::
// load_ahead_triangles) plus the tiles in flight, never the whole job.
//
// Resume: the same call on the same store skips inputs already ingested and tiles already
// done, and writes byte for byte the output an uninterrupted run writes. A store made for other
// inputs or options is refused (the fingerprint in its meta family).
#pragma once

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "meshfuse/common/parallel_for.h"
#include "meshfuse/common/status.h"
#include "meshfuse/engine/streamed_mesh.h"
#include "meshfuse/engine/tiled_fusion.h"
#include "meshfuse/fusion/fuse_scans.h"
#include "meshfuse/io/fused_ply_writer.h"
#include "meshfuse/mesh/scan_mesh.h"
#include "meshfuse/scan/range_grid_triangulation.h"
#include "meshfuse/store/tile_store.h"

namespace meshfuse {

struct StreamedPtxInput {
  std::string path;  // as loadScans is given it (scans are named after it)
  RangeGridOptions grid;
};

struct StreamedMeshInput {
  std::string path;
  engine::MeshReader read;
};

struct StoredInputs {
  size_t files = 0;
  // Loads input file i (every scan it holds, registered). Called once per file not yet ingested,
  // one file at a time (with load-ahead on another thread than the bucketing). `parallel` runs
  // on the engine's threads (TiledOptions::threads), for work within the file such as
  // triangulating a range grid, so loading and bucketing share one thread budget; it is empty
  // on one thread.
  std::function<Result<std::vector<ScanMesh>>(size_t file, const ParallelFor& parallel)> load;
  // Identifies the inputs (names, sizes, modification times, registration, load options); the
  // engine adds the fusion and tiling options.
  std::string fingerprint;
  // Optional: for a PTX input file, its path and triangulation options (nullopt: not a PTX
  // file). A PTX file of at least TiledOptions::stream_ptx_bytes is then not load()ed whole but
  // spilled into the store and triangulated band by band (triangulateRangeGridStream): the same
  // triangles, in a few bands' memory however large the scan.
  std::function<std::optional<StreamedPtxInput>(size_t file)> ptx;
  // Optional: for a mesh file that can be read block by block (a PLY with faces and no range
  // grid), its path and a reader of it (streamScan with the file's load options); nullopt: not
  // such a file. One of at least TiledOptions::stream_mesh_bytes is then not load()ed whole but
  // spilled, repaired if it needs it, and bucketed window by window
  // (engine::ingestStreamedMesh), to the same tile inputs.
  std::function<std::optional<StreamedMeshInput>(size_t file)> mesh;
};

struct StoredOutput {
  std::string path;       // the fused PLY; empty: none
  std::string tiles_dir;  // one PLY per tile (tile_X_Y_Z.ply, own vertex numbering); empty: none
  PlyWriteOptions ply;
  StoreCompression store_compression = StoreCompression::kLz4;  // for what the store writes
};

struct StoredReport {
  TiledReport tiles;                // tile_runs, widened, created: over every tile in the store
  std::vector<InputReport> inputs;  // per scan: vertices, triangles, repaired_dropped, kept, deleted
  uint64_t files_ingested = 0, files_resumed = 0;  // this call / found in the store
  uint64_t files_streamed = 0;  // of files_ingested: PTX files triangulated band by band
  uint64_t meshes_streamed = 0;  // of files_ingested: mesh files bucketed window by window
  uint64_t tiles_fused = 0, tiles_resumed = 0;
  uint64_t input_triangles = 0;
  uint64_t output_vertices = 0, output_faces = 0, tile_files = 0;
  double seconds_ingest = 0, seconds_tiles = 0, seconds_write = 0;
  uint64_t store_bytes = 0;  // size of the store folder at the end
  // Times the allocator was made to give back free pages (TiledOptions::release_memory_above).
  uint64_t memory_releases = 0;
  const char* compression = "";
};

// The fingerprint a store is made with: the inputs' and every option that changes the result
// (not threads or halo doublings, which do not).
std::string storedJobFingerprint(const std::string& inputs, const FusionOptions& options,
                                 const TiledOptions& tiled);

Status fuseStored(const StoredInputs& inputs, const FusionOptions& options,
                  const TiledOptions& tiled, const std::string& store_dir,
                  const StoredOutput& output, StoredReport& report,
                  const TileProgress& progress = {});

}  // namespace meshfuse
