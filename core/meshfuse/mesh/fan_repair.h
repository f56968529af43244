// Vertex-manifold repair by dropping faces, never by splitting a vertex (a split vertex would
// no longer be one original measurement). A vertex whose incident faces form several fans that
// meet only at the vertex (a "bow-tie") keeps the fan with the most faces, ties going to the
// fan holding the face of lowest `rank`; the faces of the other fans are dropped. Dropping can
// create new bow-ties next door, so this runs in rounds: each round decides from the state at
// its start (independent of vertex order) until no bow-tie is left.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "meshfuse/common/parallel_for.h"
#include "meshfuse/mesh/halfedge_mesh.h"
#include "meshfuse/mesh/scan_mesh.h"

namespace meshfuse {

// faces: all faces; alive[f] != 0 for the faces taking part (updated in place: dropped faces
// are set to 0); rank[f]: tie-break (lower wins), e.g. the face's index in a canonical order.
// only_at: if non-empty, only vertices with only_at[v] != 0 are examined in the first round.
// Returns the number of faces dropped.
// parallel: runs each round's vertices in pieces, maybe in parallel (the same result).
// frozen: if non-empty, faces with frozen[f] != 0 are final (a piece of the mesh repaired
// before, next to the one repaired now): they count in the fans but are never dropped, and a
// vertex keeps the fan holding one (of several such, the one the rule above picks), whatever
// its size.
uint64_t dropBowTieFans(uint32_t vertex_count, std::span<const Triangle> faces,
                        std::span<uint8_t> alive, std::span<const uint32_t> rank,
                        std::span<const uint8_t> only_at = {}, const ParallelFor& parallel = {},
                        std::span<const uint8_t> frozen = {});

// The fans around each vertex: for a vertex with incident alive faces, which fan each
// incident face belongs to. Used by dropBowTieFans and by tests.
struct VertexFans {
  std::vector<uint32_t> faces;  // incident faces
  std::vector<uint32_t> fan;    // fan index per incident face, 0..fan_count-1
  uint32_t fan_count = 0;
};
VertexFans fansAround(uint32_t v, std::span<const Triangle> faces,
                      std::span<const uint32_t> incident);
// The same into `out`, reusing its memory and `scratch`'s (a loop over every vertex allocates
// nothing).
void fansAround(uint32_t v, std::span<const Triangle> faces, std::span<const uint32_t> incident,
                VertexFans& out, std::vector<uint32_t>& scratch);

// The fans around v in a half-edge mesh: runs of faces between border gaps, in circulation
// order (a vertex with one or no gap has one fan).
std::vector<std::vector<FaceId>> fansAt(const HalfedgeMesh& mesh, VertexId v);

}  // namespace meshfuse
