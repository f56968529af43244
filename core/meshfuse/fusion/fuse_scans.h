// The in-core fusion pipeline: scans -> input repair -> FusionProblem -> reduce -> merge ->
// the fused face list. Fusion is N-way: all scans are reduced against each other at once and
// merged at once, so the result does not depend on the order the scans are listed in (up to
// exact ties), unlike the paper's sequential production run.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "meshfuse/common/progress.h"
#include "meshfuse/common/status.h"
#include "meshfuse/fusion/face_frames.h"
#include "meshfuse/fusion/fusion_problem.h"
#include "meshfuse/fusion/merge_borders.h"
#include "meshfuse/fusion/reduce_overlap.h"
#include "meshfuse/mesh/halfedge_mesh.h"
#include "meshfuse/mesh/scan_mesh.h"

namespace meshfuse {

struct InputReport {
  std::string file;
  uint64_t vertices = 0;
  uint64_t triangles = 0;         // after triangulation / fan splitting and input repair
  uint64_t repaired_dropped = 0;  // faces dropped at load: degenerate, duplicate, non-manifold
  uint64_t deleted = 0;           // deleted by reduce as redundant
  uint64_t dropped_bow_tie = 0;   // dropped after reduce to keep vertices manifold
  uint64_t kept = 0;
};

struct FuseReport {
  std::vector<InputReport> inputs;
  uint64_t candidate_faces = 0, redundant_pairs_tested = 0;
  uint64_t border_vertices = 0, seed_pairs = 0, seeds = 0, stitched = 0, removed_bow_tie = 0;
  uint64_t border_edges_input = 0, border_edges_before = 0, border_edges_after = 0;
  uint64_t merge_candidates_tested = 0;
  // Scans the half-edge mesh refused and repairInputMesh repaired (their faces may be in
  // another order than given, even if none was dropped).
  uint32_t scans_repaired = 0;
  double seconds_prepare = 0, seconds_reduce = 0, seconds_merge = 0;
  // Parts of prepare: the problem and each input's half-edge mesh (checkScans: input repair,
  // ring-averaged qualities), per-face frames, the face grid.
  double seconds_mesh = 0, seconds_frames = 0, seconds_index = 0;
  // Parts of reduce (ReduceResult).
  double seconds_candidates = 0, seconds_quality = 0, seconds_sort = 0, seconds_decide = 0,
         seconds_repair = 0;
};

// A face of the fused mesh: vertex ids are global ((scan, source vertex) pairs packed by
// ScanIndex below); scan is the input's index or -1 for a face created by merge.
struct FusedFace {
  std::array<uint64_t, 3> v;
  int32_t scan;
};

inline uint64_t globalVertexId(uint32_t scan, uint32_t vertex) {
  return (static_cast<uint64_t>(scan) << 32) | vertex;
}
inline uint32_t scanOf(uint64_t gid) { return static_cast<uint32_t>(gid >> 32); }
inline uint32_t vertexOf(uint64_t gid) { return static_cast<uint32_t>(gid); }

// Drops the faces a fusion cannot use and says how many: zero-area faces, duplicates (same
// three vertices) and faces that would make the scan non-manifold (an edge with a third face,
// or a face wound against its neighbour). Only faces at a vertex whose star fails
// (checkStars) can go; those are tried in a half-edge mesh in file order, and if any is
// refused, in a canonical order instead (acceptContested), so which ones go does not depend on
// the file's face order. If some went, the faces left are those of passing stars in file
// order, then the others in the order they were taken, so building a half-edge mesh from them
// in that order accepts every one. fuseScans does the same (cheaper when nothing is refused);
// tests use this to see the inputs as the fusion saw them.
struct InputRepair {
  uint64_t dropped = 0;
  uint64_t border_edges = 0;  // of the repaired scan
};
InputRepair repairInputMesh(ScanMesh& scan);

// repairInputMesh's half-edge step for the faces at a failed star (`contested`, in file order;
// `position` gives a vertex's position, asked only if the order changes, once a vertex, in
// ascending order). reordered: a face was refused in file order, so the canonical order
// decided, and `taken` holds the faces it took, in the order taken; otherwise every face is
// taken in file order and `taken` is empty.
struct ContestedFaces {
  std::vector<Triangle> taken;
  bool reordered = false;
};
ContestedFaces acceptContested(const std::vector<Triangle>& contested,
                               const std::function<Vec3(uint32_t)>& position);
uint64_t dropZeroAreaFaces(ScanMesh& scan);
// Drops the faces of a scan read with its faces (not ScanMesh::grid_manifold) that have an
// edge longer than max_edge (FusionOptions::max_input_edge; nothing for max_edge <= 0), in
// order; returns how many went.
uint64_t dropLongInputFaces(ScanMesh& scan, double max_edge);
// The input repair of one scan on its own, as the tiled engines and `meshfuse convert` apply
// it: the faces over max_input_edge (dropLongInputFaces), then for a range grid's own
// triangulation (ScanMesh::grid_manifold: edge-manifold and wound alike whatever is dropped
// from it) its zero-area faces only, for any other scan repairInputMesh. Returns how many
// faces went (not counting ScanMesh::dropped_degenerate_faces, which went at read). fuseScans
// drops the same faces, building the half-edge meshes only once.
uint64_t repairScan(ScanMesh& scan, double max_input_edge);
// The error for an input with no triangles once `dropped` of them went before fusing (zero
// area, not manifold, or an edge over FusionOptions::max_input_edge).
Status noTrianglesLeft(const std::string& file, uint64_t dropped);

// Builds the problem (global vertex numbering: scan offsets in input order).
FusionProblem buildProblem(const std::vector<ScanMesh>& scans, std::vector<uint32_t>& offsets);
// What fusion needs of each input's own half-edge mesh, scan by scan (scans share no vertex;
// one mesh object is reused, so its memory is first touched once, for the largest scan): the
// scans whose faces it refuses (not manifold: they need repairInputMesh), the inputs' border
// halfedges, and, with options.quality_rings > 0, every face's ring-averaged quality for
// reduceOverlap (the ring of a face lies within its scan). problem and frames: built from
// `scans` (buildProblem, FaceFrames::build). With `whole`, all scans go into *whole instead
// (face ids = face indices, unless some scan refuses), for reduceOverlap to take.
struct ScanChecks {
  std::vector<uint32_t> refusing;  // scan indices
  uint64_t border_halfedges = 0;
  std::vector<int64_t> ring_quality;  // per problem face; empty without rings
  double seconds_quality = 0;         // of the above (reduce's work, done here)
};
// The grid merge queries: the faces reduce kept (item ids = face indices, tags = scans), built
// in `grid`'s memory.
void buildKeptFaceGrid(BoxGrid& grid, const FusionProblem& problem, const FaceFrames& frames,
                       const std::vector<FaceFate>& fate, double cell);

// Up to this many faces, fusion keeps the half-edge mesh of all of them for reduce, which
// removes the faces it deletes (cheaper than building the kept faces' mesh anew when most
// faces are kept, as in the split bunny: its reduce 3 ms faster). Above, each scan's mesh is
// built in turn and reduce builds the kept faces' mesh: the whole mesh would be memory first
// touched (about 38 MB on the 10 bunny scans: 16 bytes a halfedge), and there most faces go.
inline constexpr uint32_t kWholeMeshFaces = 1u << 18;
ScanChecks checkScans(const std::vector<ScanMesh>& scans, const FusionProblem& problem,
                      const FaceFrames& frames, const FusionOptions& options,
                      HalfedgeMesh* whole = nullptr);

Result<std::vector<FusedFace>> fuseScans(std::vector<ScanMesh>& scans, const FusionOptions& options,
                                         FuseReport& report, ProgressSink* progress = nullptr);

// What fuseScans works out, for callers that need more than the fused faces (the tiled engine
// checks which decisions it can trust): the problem (vertex v of scan s is problem vertex
// offsets[s] + v, faces in scan order), its frames, reduce's fates and priority order, and
// merge's created triangles (problem vertex ids).
struct FusionRun {
  FusionProblem problem;
  std::vector<uint32_t> offsets;
  FaceFrames frames;
  ReduceResult reduce;
  MergeResult merge;
  // The fused faces with global ids, as fuseScans returns them.
  std::vector<FusedFace> fused() const;
};
// before_merge, if given, is called between reduce and merge: returning false ends the run
// there (no merge; the report's merge and per-input counts are left out); it may point
// `bounds` at MergeBounds for merge. `kept` is the grid merge queries (buildKeptFaceGrid: the
// faces reduce kept, not those the bow-tie repair then dropped), built before the call. The
// tiled engine checks reduce's decisions there, with that grid, and skips the merge of a tile
// it must fuse again anyway.
using BeforeMerge =
    std::function<bool(const FusionRun& run, const BoxGrid& kept, const MergeBounds*& bounds)>;
Result<FusionRun> runFusion(std::vector<ScanMesh>& scans, const FusionOptions& options,
                            FuseReport& report, ProgressSink* progress = nullptr,
                            const BeforeMerge& before_merge = {});

}  // namespace meshfuse
