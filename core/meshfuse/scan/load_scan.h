// Ingest of one scan file: PLY mesh or Stanford range grid (+ .conf registration).
#pragma once

#include <string>
#include <vector>

#include "meshfuse/common/status.h"
#include "meshfuse/io/conf_reader.h"
#include "meshfuse/io/ply_reader.h"
#include "meshfuse/mesh/scan_mesh.h"
#include "meshfuse/scan/range_grid_triangulation.h"

namespace meshfuse {

struct LoadOptions {
  const Registration* registration = nullptr;  // every input must be in it when given
  RangeGridOptions grid;
  // false: the points are all that is wanted (convert --points-only), so range grids are not
  // triangulated and a scan without triangles is no error.
  bool triangulate = true;
};

struct LoadReport {
  bool triangulated = false;  // faces came from the range grid
  RangeGridStats grid;
  double seconds_read = 0, seconds_triangulate = 0;
};

// Reads a PLY `path`; registers it if a .conf is given (p_world = R(q)^T p + t, rounded to the
// file's type); gives it a sensor (Stanford scans: a view direction); triangulates a range grid
// when the file has no faces, and drops the grid once the scan has its triangles (scan.grid is
// empty then). Fails on a file with neither faces nor a range grid (unless
// options.triangulate is false: then the grid is kept).
Result<ScanMesh> loadScan(const std::string& path, const LoadOptions& options,
                          LoadReport* report = nullptr);

// Every scan of a file: a PLY (one scan, as loadScan) or a Leica PTX (`.ptx`, any number of
// scans, each registered by its own header and triangulated as a range grid with a point
// sensor, the grid dropped afterwards; a .conf does not apply to them). One report per scan.
Result<std::vector<ScanMesh>> loadScans(const std::string& path, const LoadOptions& options,
                                        std::vector<LoadReport>* reports = nullptr);

// A PLY mesh (plyIsPlainMesh) read block by block into `sink` with the values loadScan gives
// it whole: registered if a .conf is given (the same rounding), and the columns given to
// sink.begin carry the sensor loadScan sets. Returns the faces dropped for repeating a vertex.
// Fails as loadScan does on a file missing from the .conf.
Result<uint64_t> streamScan(const std::string& path, const LoadOptions& options,
                            const PlyMeshSink& sink);

bool isPtxPath(const std::string& path);

}  // namespace meshfuse
