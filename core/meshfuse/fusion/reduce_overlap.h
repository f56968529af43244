// Reduce (paper II-A, "Mesh reduction"): for each triangle, every triangle of every other scan
// within minGap (true triangle-to-triangle distance) that shows the same surface - normals
// within normal_angle, beams not (nearly) opposite - is redundant with it; the one of lower
// quality is deleted.
//
// Deviation from the paper (DESIGN "core choices"): by default a triangle is deleted only when a
// redundant partner that itself survives covers it (rule kHoleFree). Triangles are decided in
// descending priority (quality, then canonical ids); a kept triangle deletes its
// lower-priority redundant partners that are still alive. The paper's rule (kPaper) deletes the
// worse member of every redundant pair, which can delete both copies of a surface (a hole).
//
// Afterwards vertices left with several separate fans ("bow-ties") are repaired by dropping the
// smaller fans (mesh/fan_repair.h); merge needs a 2-manifold border.
#pragma once

#include <cstdint>
#include <vector>

#include "meshfuse/fusion/face_frames.h"
#include "meshfuse/fusion/fusion_problem.h"
#include "meshfuse/geometry/box_grid.h"
#include "meshfuse/mesh/halfedge_mesh.h"

namespace meshfuse {

enum class FaceFate : uint8_t {
  kKept = 0,
  kRedundant,  // deleted by reduce
  kBowTie,     // dropped by the bow-tie repair after reduce
};

struct ReduceResult {
  std::vector<FaceFate> fate;    // per face
  std::vector<uint32_t> order;   // the candidate faces in priority order (highest first)
  uint64_t candidate_faces = 0;  // faces with another scan's face in a nearby grid cell
  uint64_t redundant_pairs_tested = 0;
  uint64_t deleted_redundant = 0, dropped_bow_tie = 0;
  // Wall-clock parts: candidate faces, their quality, priority sort, the decisions in priority
  // order, and the kept faces' half-edge mesh with the bow-tie repair.
  double seconds_candidates = 0, seconds_quality = 0, seconds_sort = 0, seconds_decide = 0,
         seconds_repair = 0;
};

// The redundancy predicate, shared with the tests that check invariant 4.
struct RedundancyTest {
  const FusionProblem* problem;
  const FaceFrames* frames;
  double min_gap, normal_cos, opposite_cos;

  // What the test reads of one face, for a face tested against many (a query's).
  struct Side {
    TriangleRef corners;  // canonical order
    Vec3 centroid, normal;
    double radius;
    uint32_t scan;
  };

  RedundancyTest(const FusionProblem& p, const FaceFrames& f, const FusionOptions& o);
  // Same surface seen by two scans: close, facing the same way, not measured from opposite sides.
  bool redundant(uint32_t f, uint32_t g) const;
  // The same for faces f and g of scans scan_f and scan_g (known to the caller: one memory
  // access fewer per test).
  bool redundant(uint32_t f, uint32_t scan_f, uint32_t g, uint32_t scan_g) const;
  // The same with f's side gathered once.
  Side side(uint32_t f, uint32_t scan_f) const;
  bool redundant(const Side& f, uint32_t g, uint32_t scan_g) const;
};

// Fixed-point qualities (units of kQualityScale^-1) averaged `rings` times over closed vertex
// rings: the ring of a face is every face of `mesh` sharing a vertex with it, itself included,
// each once. Pass k sets every face to the mean of its ring's values after pass k - 1, rounded
// to nearest (q >= 0). Integer sums, so the result does not depend on face numbering or on the
// order anything is visited in. q: one value per face of `faces` (face id = index; every face
// must be in `mesh`, none deleted); q[f] < 2^56.
std::vector<int64_t> ringAveraged(const HalfedgeMesh& mesh, const std::vector<Triangle>& faces,
                                  std::vector<int64_t> q, int rings);
inline constexpr double kQualityScale = 1099511627776.0;  // 2^40

// Face f's quality before any ring averaging, from its canonical corners.
double rawFaceQuality(const FusionProblem& problem, const FaceFrames& frames, uint32_t f,
                      const QualityOptions& quality);

// grid: built over the faces' boxes with tag = scan. Reduce prunes it as it goes (faces it is done
// with leave their cells) and releases it when done (BoxGrid::release). ring_quality: with
// quality_rings > 0, every face's ring-averaged quality (ringAveraged of rawFaceQuality x
// kQualityScale, rounded; checkScans in fuse_scans.h makes it), else empty. mesh: the half-edge
// mesh of all the faces (face ids = face indices), or an empty one; either way it ends as the
// mesh of the faces reduce keeps (the faces it deletes or drops are deleted in it), for merge.
ReduceResult reduceOverlap(const FusionProblem& problem, const FaceFrames& frames, BoxGrid& grid,
                           const std::vector<int64_t>& ring_quality, HalfedgeMesh& mesh,
                           const FusionOptions& options);

}  // namespace meshfuse
