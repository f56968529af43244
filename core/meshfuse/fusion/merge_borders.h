// Merge (paper II-B): close the gaps reduce left between scans with new triangles on existing
// vertices only.
//
//  1. Seeds: pairs (X, Y) of border vertices of different scans that are each other's nearest
//     such vertex within maxGap, skipping pairs measured from opposite directions or facing
//     different ways. Computed once on the reduced borders, without the paper's "already used"
//     flag, so no processing order enters (DESIGN "core choices").
//  2. Seed triangles: of the four candidates of Fig. 3 (X, Y and one of P(X), N(X), P(Y), N(Y)),
//     the valid one of best quality; seeds are placed in a fixed order (shorter first, then by
//     position).
//  3. Stitching: from each seed triangle, along both cross edges, the active border halfedge h
//     offers two candidates, (h, next(h)) and (prev(h), h) - the paper's N and P - and the valid
//     one of better quality is added, until none is valid or the gap is closed. A walk stops by
//     itself at the next seed triangle: the border loop it shrinks ends there.
//  4. Created triangles that leave a vertex with two separate fans are removed again (rounds,
//     order-free), so the result is vertex-manifold.
//
// A candidate is valid if the half-edge mesh accepts it (no non-manifold edge, consistent
// orientation), its new edges join different scans and are at most maxGap long, it is not
// degenerate, it bends at most max_crease against its edge neighbours and its vertices'
// normals, and its interior meets no nearby triangle (no crossing, no folding onto nearly
// parallel surface within minGap).
#pragma once

#include <cstdint>
#include <optional>
#include <vector>

#include "meshfuse/fusion/face_frames.h"
#include "meshfuse/fusion/fusion_problem.h"
#include "meshfuse/fusion/reduce_overlap.h"
#include "meshfuse/geometry/box_grid.h"
#include "meshfuse/mesh/halfedge_mesh.h"

namespace meshfuse {

enum class CreatedKind : uint8_t { kSeed, kStitch };

struct MergeResult {
  std::vector<Triangle> created;
  std::vector<CreatedKind> kind;
  uint64_t border_vertices = 0;      // manifold border vertices of the reduced mesh
  uint64_t seed_pairs = 0;           // mutual-nearest pairs found
  uint64_t seeds = 0, stitched = 0;  // created triangles that remain, by kind
  uint64_t removed_bow_tie = 0;      // created triangles removed by the final repair
  uint64_t border_edges_before = 0, border_edges_after = 0;
  uint64_t candidates_tested = 0;
  // With MergeBounds, per created triangle: the sides of the bounds' region (MergeBounds::kLow,
  // kHigh) that the vertices its seed placement or walk used, up to and including it, reach
  // past; 0 if none does.
  std::vector<uint8_t> near_edge;
  // With MergeBounds::doubt, per created triangle: the sides of the doubt of the input faces
  // its seed placement or walk leaned on, up to and including it (0: none).
  std::vector<uint8_t> near_doubt;
  // With MergeBounds::core: the sides of the region past which a stretch of gap that this
  // merge left unstitched reaches, for the stretches that run to within maxGap of the core
  // (see MergeBounds); 0 if none does.
  uint8_t blind_gap = 0;
  // With MergeBounds::doubt and core: the sides of the doubt behind the seeds not placed here
  // (no valid candidate, or a vertex not a simple border vertex) that leaned on faces in doubt
  // (at their corners, or in a refused candidate's clash test) and have a vertex within maxGap
  // of the core: the whole job may place them, and no triangle here carries that doubt.
  uint8_t unplaced_doubt = 0;
  // Seconds spent: collecting border vertices, finding seeds, placing seeds and stitching,
  // removing bow-ties.
  double seconds_setup = 0, seconds_seeds = 0, seconds_stitch = 0, seconds_repair = 0;
};

// For a merge run on a piece of a larger job (a tile and its halo): the space in which the
// piece has every face (every face meeting it), and per vertex the box merge looks at around it
// when it uses it as a corner (mergeReach). A created triangle whose seed placement or walk, up
// to that triangle, used a vertex whose reach leaves the space may differ from the whole job's
// (the walk there may have needed more than the piece holds); MergeResult::near_edge says which
// sides. So may one with a corner within maxGap of a corner of an input face whose reduce
// decision the piece cannot vouch for (`doubt`: a grid of those faces, id = face index, with the
// sides of the region the doubt comes from in doubt_sides): a vertex's border, normal and nearest
// partners rest on the faces around it and around the border vertices within maxGap of it;
// so may the triangles of a seed or walk that tried a candidate whose clash test met such a
// face (kept or not; unless a face of certain fate refused it anyway), for that face may be
// the other way in the whole job; MergeResult::near_doubt says which sides. A walk that comes near
// the edge counts as near it from its first triangle on (a walk from a seed beyond the region may
// zip the same stretch first). A walk the piece does not see at all (its seed lies beyond the
// region: along a gap whose border vertices are too far apart in normal to seed, at a crease say,
// one walk from a far seed may zip the whole gap) is caught where it would enter: with `core`
// given, MergeResult::blind_gap says whether a stretch of open gap vertices - border vertices with
// a border vertex of another scan within maxGap, used by no created triangle, where a seed of the
// two would be valid - connected along their border loops and across the gap, holds both a vertex
// whose reach leaves the region and one within maxGap of the core (where a created triangle using
// it could lie). (Not followed: clash tests between one walk's triangles and another's, and a walk
// entering along vertices that could not seed: see the README, "Tiles".)
struct MergeBounds {
  // A side of the region as a bit: kLow << axis for the side at region.lo[axis], kHigh << axis
  // for the one at region.hi[axis].
  static constexpr uint8_t kLow = 1, kHigh = 8, kAllSides = 63;
  Aabb region;
  std::vector<Aabb> reach;    // per vertex (mergeReach)
  std::optional<Aabb> core;   // the part the caller keeps, for blind_gap
  const BoxGrid* doubt = nullptr;                     // may be null: no doubt
  const std::vector<uint8_t>* doubt_sides = nullptr;  // per face index
};
// Where merge looks around a vertex v it uses as a corner: a candidate's other corners are
// joined to v by edges of the mesh or by new ones of at most maxGap, so they lie in the box of
// v and the other ends of its edges grown by maxGap, and within max(maxGap, the longest edge at
// v) of v; around that, the sqrt(3) minGap its clash test looks across, and a little for
// rounding. Returns per vertex the box of both bounds (a box, not a ball: a triangle metres
// long reaches far along itself, not every way).
std::vector<Aabb> mergeReach(const FusionProblem& problem, const FusionOptions& options);
// The sides of `region` (MergeBounds' side bits) that `box` reaches past; 0 if inside.
uint8_t sidesLeft(const Aabb& region, const Aabb& box);

// grid: over the kept input faces (tag = scan, id = face index); merge adds the faces it
// creates to it. mesh: the reduced half-edge mesh (face ids = face indices); merge adds the
// faces it creates (ids from problem.faceCount() on, in creation order) and removes those its
// final repair drops. bounds: see MergeBounds (nullptr: a whole job).
MergeResult mergeBorders(const FusionProblem& problem, const FaceFrames& frames, BoxGrid& grid,
                         HalfedgeMesh& mesh, const std::vector<FaceFate>& fate,
                         const FusionOptions& options, const MergeBounds* bounds = nullptr);

}  // namespace meshfuse
