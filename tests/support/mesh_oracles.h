// Independent oracles for mesh properties: OpenMesh for manifoldness, CGAL (exact arithmetic)
// for intersections. They share no code with what they check.
#pragma once

#include <cstdint>
#include <utility>
#include <vector>

#include "meshfuse/geometry/triangle_geometry.h"
#include "meshfuse/mesh/scan_mesh.h"

namespace meshfuse::testing {

struct ManifoldReport {
  uint64_t refused_faces = 0;         // faces OpenMesh's add_face refuses (complex edge/vertex)
  uint64_t nonmanifold_vertices = 0;  // vertices OpenMesh reports as not manifold
  uint64_t duplicate_faces = 0;       // same three vertices twice
  uint64_t degenerate_faces = 0;      // repeated index or zero area
  uint64_t border_edges = 0;
};
ManifoldReport openMeshCheck(const std::vector<Vec3>& positions,
                             const std::vector<Triangle>& faces);

// Pairs of faces (i < j), at least one with check[i] != 0, whose intersection is more than the
// vertices and edges they share (CGAL, exact predicates and constructions).
std::vector<std::pair<uint32_t, uint32_t>> intersectingPairs(const std::vector<Vec3>& positions,
                                                             const std::vector<Triangle>& faces,
                                                             const std::vector<uint8_t>& check);

// CGAL::do_intersect on two triangles, exactly.
bool cgalTrianglesIntersect(const TriangleRef& s, const TriangleRef& t);

// All pairs (i < j) of boxes within distance r of each other (box gap, brute force per cell of
// a std::unordered_map hash: independent of BoxGrid).
std::vector<std::pair<uint32_t, uint32_t>> nearBoxPairs(const std::vector<Aabb>& boxes, double r);

}  // namespace meshfuse::testing
