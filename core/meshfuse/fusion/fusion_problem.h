// What reduce and merge work on: a soup of registered triangles from several scans, with the
// vertices' positions, scan, intensity and the scans' sensors. The in-core path builds one for
// the whole input; the tiled engine builds one per tile core + halo.
#pragma once

#include <cstdint>
#include <vector>

#include "meshfuse/fusion/quality.h"
#include "meshfuse/geometry/vec3.h"
#include "meshfuse/mesh/scan_mesh.h"

namespace meshfuse {

struct FusionProblem {
  std::vector<Vec3> positions;
  std::vector<uint32_t> vertex_scan;
  std::vector<float> vertex_intensity;  // empty, or per vertex (< 0: none)
  std::vector<Sensor> sensors;          // indexed by scan
  std::vector<Triangle> faces;
  std::vector<uint32_t> face_scan;

  uint32_t vertexCount() const { return static_cast<uint32_t>(positions.size()); }
  uint32_t faceCount() const { return static_cast<uint32_t>(faces.size()); }
  VertexSensing sensing(uint32_t v) const {
    return {&sensors[vertex_scan[v]], vertex_intensity.empty() ? -1.0 : vertex_intensity[v]};
  }
};

enum class ReduceRule : uint8_t {
  kPaper,     // every redundant pair deletes its worse member (paper II-A)
  kHoleFree,  // a triangle is deleted only if a surviving redundant partner covers it
};

struct FusionOptions {
  double min_gap = 0.001;  // metres: triangles of other scans this close may be redundant
  double max_gap = 0.005;  // metres: merge joins border vertices this close, edges at most this
  double normal_angle_deg = 60;     // redundant only if normals agree within this angle
  double opposite_angle_deg = 150;  // beams farther apart than this: "opposite directions"
  double max_crease_deg = 90;       // a created face may bend at most this much against a neighbour
  ReduceRule reduce_rule = ReduceRule::kHoleFree;
  // Reduce compares qualities averaged over this many vertex rings of each face's own scan
  // (0: each face's own quality, as in the paper). A face's noisy terms (the orientation of a
  // noisy normal, the pointedness of one triangle) then no longer decide alone where two scans
  // of about equal quality meet, so the seam is a line, not a patchwork of islands and holes.
  int quality_rings = 2;
  QualityOptions quality;
  // Metres; > 0: input triangles of meshes read with their faces (not triangulated from a
  // range grid here, which has its own limit) with an edge longer than this are dropped, in
  // core and in tiles alike, before the input repair. A triangle metres long (a mesher's fin
  // across a room) has a fate resting on every triangle along it, which makes a tile load
  // that much of the job. 0: every triangle is kept.
  double max_input_edge = 0;
};

}  // namespace meshfuse
