// DESIGN's five invariants, checked on a fused output against its inputs. Used by the tests on
// tiny cases and on the Stanford data.
#pragma once

#include <cstddef>
#include <vector>

#include "meshfuse/fusion/fusion_problem.h"
#include "meshfuse/mesh/scan_mesh.h"

namespace meshfuse::testing {

struct InvariantCounts {
  size_t vertices = 0, kept_faces = 0, created_faces = 0;
  size_t far_input_faces = 0;  // input faces farther than minGap + maxGap from other scans
  size_t redundant_pairs_checked = 0;
};

// inputs: the scans as the fusion saw them (loaded, registered, triangulated and repaired with
// repairInputMesh). output: the fused PLY read back with readPly. Records a gtest failure for
// every broken invariant (the first few instances of each).
InvariantCounts expectFusionInvariants(const std::vector<ScanMesh>& inputs, const ScanMesh& output,
                                       const FusionOptions& options);

// Faces of `faces` farther than r from every face of another scan (exact distance).
std::vector<uint8_t> facesFarFromOtherScans(const std::vector<Vec3>& positions,
                                            const std::vector<Triangle>& faces,
                                            const std::vector<uint32_t>& face_scan, double r);

}  // namespace meshfuse::testing
