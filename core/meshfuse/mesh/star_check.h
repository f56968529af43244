// Whether a triangle list is a 2-manifold with consistent winding, decided from each vertex's
// star, without building a half-edge mesh (a tenth of its memory: 8 bytes a face corner, a
// bounded number of corners at a time).
//
// The star of a vertex v is what its faces say about it: each face (p, v, n) in winding order
// gives a wedge from p to n. The faces pass if, at every vertex, the wedges name each
// neighbour at most once as p and at most once as n (no edge twice in one direction: no
// duplicate face, no face wound against its neighbour, no edge of three faces), and chained
// (a wedge's n the next one's p) they form one fan: a single open chain, or a single closed
// one of at least three wedges (two would be a face and its flipped twin). No face may repeat a
// vertex. A half-edge mesh takes faces that pass whole, in any order (HalfedgeMesh::addFace
// refuses none of them; tests check it on shuffled orders), with one border edge per open
// chain. (It may take some that do not pass too, e.g. two fans meeting at a vertex.)
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <optional>
#include <vector>

#include "meshfuse/mesh/scan_mesh.h"

namespace meshfuse {

// The number of border edges (edges with one face) if `faces` over vertices 0..vertex_count-1
// pass (see above), nullopt if not. Corners are gathered vertex range by vertex range, at most
// about chunk_corners (8 bytes each) at a time, in one pass over the faces per range. Every
// index must be below vertex_count.
std::optional<uint64_t> manifoldBorderEdges(uint32_t vertex_count,
                                            const std::vector<Triangle>& faces,
                                            size_t chunk_corners = size_t{1} << 23);

// The same over faces given block by block: faces(visit) calls visit(first, count) on every
// block, in order, once per call (a full pass; it is called once per vertex range, and once
// before to count each vertex's faces unless `degrees` gives those counts, for faces that
// repeat no vertex).
using FaceBlocks = std::function<void(const std::function<void(const Triangle*, size_t)>& visit)>;
std::optional<uint64_t> manifoldBorderEdges(uint32_t vertex_count, const FaceBlocks& faces,
                                            size_t chunk_corners = size_t{1} << 23,
                                            const uint32_t* degrees = nullptr);

// The check vertex by vertex, over every vertex (no early stop): which stars fail, and the
// faces' directed edges u -> v that no face uses as v -> u (for faces a half-edge mesh took,
// its border halfedges). A face that repeats a vertex fails that vertex.
//
// What a failed star implies (repairInputMesh relies on it; tests check it): a half-edge mesh
// refuses a face only for the state of a failed vertex of it or an edge between two, and that
// state depends only on the faces at failed vertices. So faces whose three stars pass are taken
// in any order whatever else the mesh holds, and whether the others are taken depends only on
// their own order.
struct StarVerdicts {
  std::vector<uint8_t> failed;  // per vertex: 1 if its star fails
  uint64_t failed_count = 0;
  uint64_t border_halfedges = 0;
  // Whether the face has a vertex whose star fails (the faces repairInputMesh tries).
  bool atFailed(const Triangle& t) const { return failed[t[0]] || failed[t[1]] || failed[t[2]]; }
};
StarVerdicts checkStars(uint32_t vertex_count, const FaceBlocks& faces, size_t chunk_corners,
                        const uint32_t* degrees = nullptr);
StarVerdicts checkStars(uint32_t vertex_count, const std::vector<Triangle>& faces,
                        size_t chunk_corners = size_t{1} << 23);

}  // namespace meshfuse
