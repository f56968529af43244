// Statistics of a triangle mesh as a user judges a fusion result: border and non-manifold
// edges, non-manifold vertices, connected components, triangle shape.
#pragma once

#include <cstdint>
#include <vector>

#include "meshfuse/geometry/vec3.h"
#include "meshfuse/mesh/scan_mesh.h"

namespace meshfuse {

struct MeshStats {
  uint64_t vertices = 0, faces = 0;       // referenced vertices only
  uint64_t edges = 0, border_edges = 0;   // undirected; border: used by one face
  uint64_t nonmanifold_edges = 0;         // used by three or more faces
  uint64_t nonmanifold_vertices = 0;      // faces around it form more than one fan
  uint64_t inconsistent_edges = 0;        // two faces using it in the same direction
  uint64_t components = 0;                // connected through shared edges
  uint64_t degenerate_faces = 0;          // repeated index or zero area
  // Pointedness: longest / shortest side, over non-degenerate faces.
  double pointedness_mean = 0, pointedness_p95 = 0, pointedness_max = 0;
};

MeshStats computeMeshStats(const std::vector<Vec3>& positions, const std::vector<Triangle>& faces);

}  // namespace meshfuse
