// The paper's central claim, measured on simulated terrestrial laser scans: the fused mesh keeps,
// everywhere, the better of the overlapping measurements.
//
// A hall is scanned by scansim from two or more stations, written as one multi-scan PTX, read
// back through the product's ingest (PTX reader, range-grid triangulation) and then:
//   union       every scan's triangles, nothing removed (what a naive merge gives)
//   tls         fused with the paper's Table II weights (distance, orientation, area, pointedness)
//   bunny       fused with the topology-only Table I weights (area, pointedness)
// each measured against the scene (meshfuse/eval): the error in the overlap, cell-weighted, so a
// mesh is not rewarded for keeping the denser scan. "best input" is the union's per-cell best
// scan: a perfect per-place choice between the inputs, the bar the claim sets.
#pragma once

#include <string>
#include <vector>

#include "meshfuse/common/progress.h"
#include "meshfuse/common/status.h"
#include "meshfuse/eval/mesh_evaluation.h"
#include "meshfuse/fusion/fuse_scans.h"
#include "meshfuse/scene/scene.h"
#include "scan_simulator.h"

namespace meshfuse::experiments {

struct TlsClaimSetup {
  HallOptions hall;
  std::vector<scansim::Station> stations;
  scansim::ScanSettings scan;
  double min_gap = 0.02, max_gap = 0.08;  // metres
  double distance_max = 30;               // metres
  double cell = 0.5;                      // metres, eval cells
  std::string ptx_path;                   // where the simulated scans are written
};

// The claim's scene, scaled by `step_deg` (the angular step of both stations): a 30 x 16 x 8 m
// hall and two stations 20 m apart, so every wall is seen from one near and one far station.
// Range noise sigma(d) = 0.5 mm + 1e-5 d^2 (0.75 mm at 5 m, 6.8 mm at 25 m).
TlsClaimSetup defaultTlsClaimSetup(double step_deg, const std::string& ptx_path);

struct TlsClaimRow {
  std::string name;  // "union", "tls", "bunny"
  MeshEvaluation eval;
  uint64_t deleted = 0, created = 0;
  double seconds = 0;  // fusion only
};

struct TlsClaimResult {
  uint64_t points = 0, returns = 0;  // simulated pixels, and those with a return
  double seconds_simulate = 0, seconds_load = 0;
  std::vector<MeshEvaluation> inputs;  // each scan alone
  std::vector<TlsClaimRow> rows;       // union, tls, bunny
  // Kept for pictures and invariant checks: the scans as the fusion saw them, and its faces.
  std::vector<ScanMesh> scans;
  std::vector<FusedFace> tls_faces;
};

Result<TlsClaimResult> runTlsClaim(const TlsClaimSetup& setup, ProgressSink* progress = nullptr);

// A fused face list as one indexed mesh (the vertices it uses, in first-use order) with
// scan_id columns: vertex (the scan) and face (the scan, -1 for created faces).
struct FlatMesh {
  std::vector<Vec3> positions;
  std::vector<Triangle> triangles;
  AttributeColumn vertex_scan, face_scan;  // int32
};
FlatMesh flattenFused(const std::vector<ScanMesh>& scans, const std::vector<FusedFace>& faces);
// Every scan's faces, nothing removed (scan k's faces have scan_id k).
FlatMesh unionOf(const std::vector<ScanMesh>& scans, int only_scan = -1);

}  // namespace meshfuse::experiments
