// A mesh measured against the ground truth of an analytic scene (meshfuse/scene): what
// `meshfuse eval` prints and what the accuracy tests assert.
//
// Error of a vertex = its distance to the nearest true surface. Summaries are over the vertices
// the faces use (all vertices of a mesh without faces), overall, per source scan (the
// `scan_id` vertex column, if any) and per region: "overlap" where two or more stations see the
// surface point (nothing hit before it along the beam), "single" elsewhere.
//
// Cell errors compare meshes whose vertex densities differ. The overlap is cut into cubic
// cells; a cell's error is the RMS of its vertices, and a mesh's cell RMS is the root of the
// mean over cells of the squared cell errors, so every piece of surface weighs the same however
// many vertices it has. Per cell, each scan with enough vertices there also gets its own RMS;
// the best (and worst) of those per cell, combined the same way, is what a perfect (or the
// worst) per-place choice between the inputs would give. Evaluated on the union of the inputs,
// best_scan_rms is "the better input everywhere", the bar the paper's claim sets for the fusion.
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <vector>

#include "meshfuse/geometry/vec3.h"
#include "meshfuse/mesh/mesh_stats.h"
#include "meshfuse/mesh/scan_mesh.h"
#include "meshfuse/scene/scene.h"

namespace meshfuse {

struct ErrorSummary {
  uint64_t count = 0;
  double mean = 0, rms = 0, p95 = 0, max = 0;  // metres
};
ErrorSummary summarizeErrors(std::vector<double> errors);

struct CellErrors {
  uint64_t cells = 0;             // cells with at least min_cell_vertices vertices (or reference
                                  // cells with any)
  uint64_t missing_cells = 0;     // reference cells without a vertex of the mesh
  double rms = 0;                 // over those cells, each weighing the same
  uint64_t multi_scan_cells = 0;  // cells where two or more scans have min_cell_vertices
  // Over the same cells: per cell the best (worst) RMS among the scans with min_cell_vertices
  // there (the scan with the most vertices if none has that many).
  double best_scan_rms = 0, worst_scan_rms = 0;
};

struct EvalOptions {
  std::vector<Vec3> stations;          // empty: no regions
  double visibility_tolerance = 0.02;  // metres
  double cell = 0.25;                  // metres, edge of the cells
  uint32_t min_cell_vertices = 8;
  unsigned threads = 0;                // 0: hardware concurrency
  bool keep_cells = false;             // fill MeshEvaluation::cells
  // Measure on these cells (MeshEvaluation::cell_keys of another mesh, sorted) instead of the
  // mesh's own, so that meshes of different density are compared on the same surface: a
  // reference cell counts if the mesh has any vertex there, and is missing if it has none.
  const std::vector<uint64_t>* reference_cells = nullptr;
};

// One cell's errors for one scan (scan -1: all the mesh's vertices in the cell).
struct CellRecord {
  int64_t ix = 0, iy = 0, iz = 0;  // the cell is [ix, ix + 1) * cell, ...
  int64_t scan = -1;
  uint64_t vertices = 0;
  double rms = 0;
};

struct MeshEvaluation {
  ErrorSummary all;
  bool has_regions = false;
  ErrorSummary overlap, single;
  CellErrors overlap_cells;  // the overlap's cells (all vertices' if there are no stations)
  std::vector<CellRecord> cells;  // with keep_cells, sorted by (ix, iy, iz, scan)
  std::vector<uint64_t> cell_keys;  // the cells overlap_cells is over, sorted
  std::map<int64_t, ErrorSummary> by_scan;
  MeshStats stats;
  uint64_t created_faces = 0;  // faces whose scan_id is negative
};

// vertex_scan / face_scan: the mesh's scan_id columns, or null.
MeshEvaluation evaluateMesh(const std::vector<Vec3>& positions, const std::vector<Triangle>& faces,
                            const AttributeColumn* vertex_scan, const AttributeColumn* face_scan,
                            const Scene& scene, const EvalOptions& options);

}  // namespace meshfuse
