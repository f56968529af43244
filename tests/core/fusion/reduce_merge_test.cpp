// Tiny exact cases for reduce (II-A) and merge (II-B): inputs drawn by hand, expected deleted
// and created sets derived by hand from the rules in reduce_overlap.h and merge_borders.h.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <set>
#include <string>
#include <tuple>

#include "core/fusion/tiny_cases.h"
#include "meshfuse/fusion/face_frames.h"
#include "meshfuse/fusion/fuse_scans.h"
#include "meshfuse/fusion/merge_borders.h"
#include "meshfuse/fusion/quality.h"
#include "meshfuse/fusion/reduce_overlap.h"
#include "meshfuse/geometry/box_grid.h"
#include "meshfuse/io/fused_ply_writer.h"
#include "meshfuse/io/ply_reader.h"
#include "support/fusion_invariants.h"
#include "support/test_paths.h"

namespace meshfuse {
namespace {

using testing::strip;

// Faces as sets of (scan, vertex) triples in cyclic order starting at the smallest.
using FaceKey = std::array<uint64_t, 3>;
FaceKey key(const std::array<uint64_t, 3>& v) {
  FaceKey k = v;
  std::rotate(k.begin(), std::min_element(k.begin(), k.end()), k.end());
  return k;
}
std::set<FaceKey> facesOf(const std::vector<FusedFace>& faces, bool created) {
  std::set<FaceKey> out;
  for (const auto& f : faces)
    if ((f.scan < 0) == created) out.insert(key(f.v));
  return out;
}
FaceKey inputFace(uint32_t scan, const Triangle& t) {
  return key({globalVertexId(scan, t[0]), globalVertexId(scan, t[1]), globalVertexId(scan, t[2])});
}

FusionOptions unitOptions(double min_gap, double max_gap) {
  FusionOptions o;
  o.min_gap = min_gap;
  o.max_gap = max_gap;
  o.quality.weights = *qualityPreset("bunny");
  o.quality.area_edge = max_gap;
  return o;
}

// Writes and re-reads the result and checks DESIGN's invariants on it.
void expectInvariants(std::vector<ScanMesh>& scans, const std::vector<FusedFace>& fused,
                      const FusionOptions& o) {
  const std::string path = testing::scratchDir() + "/fused.ply";
  ASSERT_TRUE(writeFusedPly(path, scans, fused, {}).isOk());
  auto back = readPly(path);
  ASSERT_TRUE(back.isOk()) << back.status().message();
  testing::expectFusionInvariants(scans, *back, o);
}

TEST(Reduce, OverlappingStripsDeleteTheWorseCopyAndMergeClosesTheGap) {
  // A: unit squares x in [0, 4]; B: x in [3, 7], 0.0002 above. Equal shapes give equal
  // quality, so the tie goes to the lexicographically smaller vertex positions: A (lower z at
  // equal x, y, and smaller x elsewhere). Triangle distance counts touching, so B's squares
  // [3,4] (over A) and [4,5] (touching A's square [3,4] along x = 4) are redundant with A and
  // deleted; B's square [5,6] is 1 away. Merge then bridges x = 4 .. 5 with two triangles.
  std::vector<ScanMesh> scans = {strip("A", 0, 0, 0, 4), strip("B", 3, 0, 0.0002, 4)};
  const auto A = scans[0], B = scans[1];
  const FusionOptions o = unitOptions(0.3, 1.5);
  FuseReport rep;
  auto fused = fuseScans(scans, o, rep);
  ASSERT_TRUE(fused.isOk()) << fused.status().message();
  std::set<FaceKey> expect_kept;
  for (const Triangle& t : A.triangles) expect_kept.insert(inputFace(0, t));
  for (size_t f = 4; f < B.triangles.size(); ++f) expect_kept.insert(inputFace(1, B.triangles[f]));
  EXPECT_EQ(facesOf(*fused, false), expect_kept);
  EXPECT_EQ(rep.inputs[0].deleted, 0u);
  EXPECT_EQ(rep.inputs[1].deleted, 4u);
  // Created: the square between A's x = 4 border ((4,0) = A4, (4,1) = A9) and B's new x = 5
  // border ((5,0) = B2, (5,1) = B7), split on one diagonal.
  const auto created = facesOf(*fused, true);
  ASSERT_EQ(created.size(), 2u);
  double area = 0;
  for (const auto& f : created) {
    std::set<uint64_t> allowed = {globalVertexId(0, 4), globalVertexId(0, 9), globalVertexId(1, 2),
                                  globalVertexId(1, 7)};
    for (uint64_t v : f) EXPECT_TRUE(allowed.count(v)) << "created face uses an unexpected vertex";
    const Vec3 p[3] = {scans[scanOf(f[0])].positions[vertexOf(f[0])],
                       scans[scanOf(f[1])].positions[vertexOf(f[1])],
                       scans[scanOf(f[2])].positions[vertexOf(f[2])]};
    const Vec3 n = cross(p[1] - p[0], p[2] - p[0]);
    EXPECT_GT(n.z, 0) << "created faces keep the inputs' orientation";
    area += norm(n) / 2;
  }
  EXPECT_NEAR(area, 1.0, 1e-6) << "the two created faces tile the unit gap exactly";
  EXPECT_EQ(rep.seeds + rep.stitched, 2u);
  // Border after: the outline of the union [0, 7] x [0, 1] with 7 unit edges top and bottom
  // and one at each end = 16 border halfedges.
  EXPECT_EQ(rep.border_edges_after, 16u);
  expectInvariants(scans, *fused, o);
}

TEST(Reduce, QualityRingsLetAFaceBeJudgedWithItsNeighbours) {
  // Scan B: two equilateral faces b1, b2 and a poorly shaped neighbour b3 sharing vertices with
  // both. Scan A: one small face a1 just above b3 only. Per face, a1 beats b3; averaged over
  // b3's closed vertex ring (b1, b2, b3) B's surface beats a1.
  ScanMesh B;
  B.file = "B";
  B.position_type = {ScalarType::kFloat64, ScalarType::kFloat64, ScalarType::kFloat64};
  B.positions = {{0, 0, 0}, {1, 0, 0}, {0.5, 0.866, 0}, {1.5, 0.866, 0}, {3, 0.3, 0}};
  B.triangles = {{0, 1, 2}, {1, 3, 2}, {1, 4, 3}};
  ScanMesh A;
  A.file = "A";
  A.position_type = B.position_type;
  A.positions = {{2.2, 0.2, 0.0001}, {2.6, 0.25, 0.0001}, {2.4, 0.45, 0.0001}};
  A.triangles = {{0, 1, 2}};
  FusionOptions o = unitOptions(0.2, 0.5);
  const VertexSensing none{};
  auto quality = [&](const ScanMesh& s, const Triangle& t) {
    return triangleQuality(s.positions[t[0]], s.positions[t[1]], s.positions[t[2]], none, none,
                           none, o.quality);
  };
  const double qa = quality(A, A.triangles[0]), qb3 = quality(B, B.triangles[2]);
  const double ring_b3 =
      (quality(B, B.triangles[0]) + quality(B, B.triangles[1]) + qb3) / 3;  // all share vertex 1
  ASSERT_GT(qa, qb3);
  ASSERT_GT(ring_b3, qa);

  for (int rings : {0, 1}) {
    std::vector<ScanMesh> scans = {A, B};
    o.quality_rings = rings;
    FuseReport rep;
    auto fused = fuseScans(scans, o, rep);
    ASSERT_TRUE(fused.isOk());
    const auto kept = facesOf(*fused, false);
    EXPECT_TRUE(kept.count(inputFace(1, B.triangles[0])));
    EXPECT_TRUE(kept.count(inputFace(1, B.triangles[1])));
    EXPECT_EQ(kept.count(inputFace(1, B.triangles[2])), rings == 0 ? 0u : 1u) << rings;
    EXPECT_EQ(kept.count(inputFace(0, A.triangles[0])), rings == 0 ? 1u : 0u) << rings;
  }
}

TEST(Reduce, PaperRuleCanOpenAHoleTheHoleFreeRuleDoesNot) {
  // Three triangles, all near each other: b1 and b2 from scan B (sharing an edge), a1 from
  // scan A lying just above both. Shapes are chosen so quality(b1) > quality(a1) > quality(b2).
  //  - hole-free: b1 is kept and deletes a1; b2 has no surviving better partner: kept.
  //  - paper: every redundant pair deletes its worse member: (b1, a1) deletes a1, (a1, b2)
  //    deletes b2, although a1 is gone too: nothing covers b2's place any more.
  ScanMesh B;
  B.file = "B";
  B.position_type = {ScalarType::kFloat64, ScalarType::kFloat64, ScalarType::kFloat64};
  B.positions = {{0, 0, 0}, {1, 0, 0}, {0.5, 0.866, 0}, {1.5, 0.1, 0}};
  B.triangles = {{0, 1, 2}, {1, 3, 2}};  // b1 equilateral, b2 a sliver-ish neighbour
  ScanMesh A;
  A.file = "A";
  A.position_type = B.position_type;
  A.positions = {{0.3, 0.1, 0.0001}, {1.3, 0.2, 0.0001}, {0.8, 0.7, 0.0001}};
  A.triangles = {{0, 1, 2}};
  FusionOptions o = unitOptions(0.2, 0.5);
  o.quality_rings = 0;  // the rules compare each triangle's own quality here
  const QualityOptions& q = o.quality;
  const VertexSensing none{};
  auto quality = [&](const ScanMesh& s, const Triangle& t) {
    return triangleQuality(s.positions[t[0]], s.positions[t[1]], s.positions[t[2]], none, none,
                           none, q);
  };
  ASSERT_GT(quality(B, B.triangles[0]), quality(A, A.triangles[0]));
  ASSERT_GT(quality(A, A.triangles[0]), quality(B, B.triangles[1]));

  for (ReduceRule rule : {ReduceRule::kHoleFree, ReduceRule::kPaper}) {
    std::vector<ScanMesh> scans = {A, B};
    o.reduce_rule = rule;
    FuseReport rep;
    auto fused = fuseScans(scans, o, rep);
    ASSERT_TRUE(fused.isOk());
    const auto kept = facesOf(*fused, false);
    EXPECT_FALSE(kept.count(inputFace(0, A.triangles[0])));
    EXPECT_TRUE(kept.count(inputFace(1, B.triangles[0])));
    if (rule == ReduceRule::kHoleFree) {
      EXPECT_TRUE(kept.count(inputFace(1, B.triangles[1]))) << "hole-free keeps b2";
      EXPECT_EQ(rep.inputs[1].deleted, 0u);
    } else {
      EXPECT_FALSE(kept.count(inputFace(1, B.triangles[1]))) << "the paper's rule deletes b2";
      EXPECT_EQ(rep.inputs[1].deleted, 1u);
    }
    EXPECT_EQ(rep.inputs[0].deleted, 1u);
  }
}

TEST(Reduce, FacesOfOneScanAreNeverRedundantWithEachOther) {
  // A folded strip of one scan lies within minGap of itself; nothing may be deleted.
  ScanMesh s = strip("A", 0, 0, 0, 3);
  ScanMesh t = strip("A2", 0, 0, 0.0001, 3);
  for (Vec3& p : t.positions) p.x += 10;  // far away: the other scan does not overlap
  s.positions.insert(s.positions.end(), t.positions.begin(), t.positions.end());
  std::vector<ScanMesh> scans = {s, strip("B", 20, 0, 0, 2)};
  FuseReport rep;
  auto fused = fuseScans(scans, unitOptions(0.5, 1.0), rep);
  ASSERT_TRUE(fused.isOk());
  EXPECT_EQ(rep.inputs[0].deleted + rep.inputs[1].deleted, 0u);
  EXPECT_EQ(rep.seeds + rep.stitched, 0u);
}

TEST(Reduce, OppositeFacingSurfacesAreNotRedundant) {
  // Two sheets 0.0001 apart with opposite normals (a thin wall seen from both sides).
  ScanMesh a = strip("A", 0, 0, 0, 3);
  ScanMesh b = strip("B", 0, 0, 0.0001, 3);
  for (Triangle& tri : b.triangles) std::swap(tri[1], tri[2]);
  std::vector<ScanMesh> scans = {a, b};
  FuseReport rep;
  auto fused = fuseScans(scans, unitOptions(0.5, 1.0), rep);
  ASSERT_TRUE(fused.isOk());
  EXPECT_EQ(rep.inputs[0].deleted + rep.inputs[1].deleted, 0u);
}

TEST(InputRepair, NonManifoldAndFlippedFacesAreDroppedNotFatal) {
  // Strip A with a third face on one of its interior edges (non-manifold edge), a face wound
  // against its neighbours, and an exact duplicate; strip B overlaps it. Fusion drops what does
  // not fit a 2-manifold, says how many, and the result keeps every invariant.
  ScanMesh a = testing::strip("A", 0, 0, 0, 4);
  const uint32_t apex = a.vertexCount();
  a.positions.push_back({1.5, 0.5, 0.7});
  a.triangles.push_back({1, 6, apex});  // edge 1-6 already has two faces
  a.triangles.push_back({a.triangles[5][0], a.triangles[5][2], a.triangles[5][1]});  // flipped copy
  a.triangles.push_back(a.triangles[0]);                                             // duplicate
  std::vector<ScanMesh> scans = {a, testing::strip("B", 3, 0, 0.0002, 4)};
  const FusionOptions o = unitOptions(0.3, 1.5);
  FuseReport rep;
  auto fused = fuseScans(scans, o, rep);
  ASSERT_TRUE(fused.isOk()) << fused.status().message();
  EXPECT_EQ(rep.inputs[0].repaired_dropped, 3u);
  EXPECT_EQ(rep.inputs[0].triangles, 8u);
  EXPECT_EQ(rep.inputs[1].repaired_dropped, 0u);
  // Which faces go must not depend on the file's face order: reversed, the same faces remain.
  ScanMesh reversed = a;
  std::reverse(reversed.triangles.begin(), reversed.triangles.end());
  std::vector<ScanMesh> scans2 = {reversed, testing::strip("B", 3, 0, 0.0002, 4)};
  FuseReport rep2;
  auto fused2 = fuseScans(scans2, o, rep2);
  ASSERT_TRUE(fused2.isOk());
  EXPECT_EQ(facesOf(*fused, false), facesOf(*fused2, false));
  expectInvariants(scans, *fused, o);
}

// checkScans both ways - one mesh of all faces, or each scan's in turn (what fuseScans does
// above kWholeMeshFaces) - refuses the same scans and gives the same border count and ring
// qualities.
TEST(InputChecks, EachScanOnItsOwnAgreesWithOneMeshOfAll) {
  // Strips with their corners moved about, so that qualities differ from face to face.
  auto jittered = [](ScanMesh s, uint32_t seed) {
    for (uint32_t v = 0; v < s.vertexCount(); ++v) {
      s.positions[v].x += 0.04 * ((v * 7 + seed) % 5);
      s.positions[v].z += 0.03 * ((v * 3 + seed) % 4);
    }
    return s;
  };
  ScanMesh bad = testing::strip("A", 0, 0, 0, 4);
  const uint32_t apex = bad.vertexCount();
  bad.positions.push_back({1.5, 0.5, 0.7});
  bad.triangles.push_back({1, 6, apex});  // a third face on edge 1-6
  const FusionOptions o = unitOptions(0.3, 1.5);
  for (const bool with_bad : {false, true}) {
    SCOPED_TRACE(with_bad ? "a scan to repair" : "all manifold");
    std::vector<ScanMesh> scans = {jittered(testing::strip("B", 3, 0, 0.2, 4), 1),
                                   with_bad ? bad : jittered(testing::strip("A", 0, 0, 0, 4), 2),
                                   jittered(testing::strip("C", 1, 0.5, 0.1, 5), 3)};
    std::vector<uint32_t> offsets;
    FusionProblem p = buildProblem(scans, offsets);
    FaceFrames frames;
    frames.build(p);
    HalfedgeMesh whole;
    const ScanChecks one = checkScans(scans, p, frames, o, &whole);
    const ScanChecks each = checkScans(scans, p, frames, o);
    EXPECT_EQ(one.refusing, each.refusing);
    EXPECT_EQ(each.refusing, with_bad ? std::vector<uint32_t>{1} : std::vector<uint32_t>{});
    if (with_bad) continue;
    EXPECT_EQ(whole.faceCount(), p.faceCount());
    EXPECT_EQ(one.border_halfedges, each.border_halfedges);
    EXPECT_EQ(one.border_halfedges, 2u * (2 * 4 + 2) + (2 * 5 + 2));  // a strip of n: 2n + 2
    ASSERT_EQ(each.ring_quality.size(), p.faceCount());
    EXPECT_EQ(one.ring_quality, each.ring_quality);
    std::set<int64_t> distinct(each.ring_quality.begin(), each.ring_quality.end());
    EXPECT_GT(distinct.size(), p.faceCount() / 2);
  }
}

TEST(Merge, LadderAcrossAGapIsClosedWithSeedsAndStitches) {
  // A: [0,4] x [0,1]; B: [0,4] x [1.5,2.5]; gap 0.5 between y = 1 and y = 1.5. Every top
  // vertex of A and the vertex right above it in B are mutual nearest: 5 seeds. The four
  // seed candidates are congruent right triangles (equal quality, first valid one wins); the
  // 4 squares of the gap need 8 triangles, so 5 seeds and 3 stitched. Max gap 1.2 admits the
  // diagonals (sqrt(1.25) = 1.118).
  std::vector<ScanMesh> scans = {strip("A", 0, 0, 0, 4), strip("B", 0, 1.5, 0, 4)};
  const FusionOptions o = unitOptions(0.1, 1.2);
  FuseReport rep;
  auto fused = fuseScans(scans, o, rep);
  ASSERT_TRUE(fused.isOk());
  EXPECT_EQ(rep.inputs[0].deleted + rep.inputs[1].deleted, 0u);
  EXPECT_EQ(rep.seed_pairs, 5u);
  EXPECT_EQ(rep.seeds, 5u);
  EXPECT_EQ(rep.stitched, 3u);
  const auto created = facesOf(*fused, true);
  ASSERT_EQ(created.size(), 8u);
  double area = 0;
  for (const auto& f : created) {
    for (uint64_t v : f) {
      const Vec3& p = scans[scanOf(v)].positions[vertexOf(v)];
      EXPECT_TRUE(p.y == 1.0 || p.y == 1.5) << "created faces use only the two facing borders";
    }
    const Vec3 p0 = scans[scanOf(f[0])].positions[vertexOf(f[0])];
    const Vec3 p1 = scans[scanOf(f[1])].positions[vertexOf(f[1])];
    const Vec3 p2 = scans[scanOf(f[2])].positions[vertexOf(f[2])];
    const Vec3 n = cross(p1 - p0, p2 - p0);
    EXPECT_GT(n.z, 0);
    area += norm(n) / 2;
  }
  EXPECT_NEAR(area, 2.0, 1e-9);
  EXPECT_EQ(rep.border_edges_before, 2u * (2 * 4 + 2));
  EXPECT_EQ(rep.border_edges_after, 2u * 4 + 2 * 3);
  expectInvariants(scans, *fused, o);
}

TEST(Merge, GapWiderThanMaxGapStaysOpen) {
  std::vector<ScanMesh> scans = {strip("A", 0, 0, 0, 4), strip("B", 0, 2.2, 0, 4)};
  FuseReport rep;
  auto fused = fuseScans(scans, unitOptions(0.1, 1.0), rep);
  ASSERT_TRUE(fused.isOk());
  EXPECT_EQ(rep.seeds + rep.stitched, 0u);
  EXPECT_EQ(rep.border_edges_after, rep.border_edges_before);
}

TEST(Merge, NewEdgesNeverExceedMaxGap) {
  // A gap of 0.9 with max gap 1.0: straight rungs fit (0.9) but diagonals (sqrt(1.81) = 1.35)
  // do not, so no triangle can be made and the gap stays open.
  std::vector<ScanMesh> scans = {strip("A", 0, 0, 0, 4), strip("B", 0, 1.9, 0, 4)};
  FuseReport rep;
  auto fused = fuseScans(scans, unitOptions(0.1, 1.0), rep);
  ASSERT_TRUE(fused.isOk());
  EXPECT_EQ(rep.seeds + rep.stitched, 0u);
  EXPECT_EQ(rep.seed_pairs, 5u);
}

TEST(Merge, DoesNotBridgeSurfacesFacingAway) {
  // B is A's mirror image facing -z across the gap: no seed is compatible.
  ScanMesh b = strip("B", 0, 1.5, 0, 4);
  for (Triangle& t : b.triangles) std::swap(t[1], t[2]);
  std::vector<ScanMesh> scans = {strip("A", 0, 0, 0, 4), b};
  FuseReport rep;
  auto fused = fuseScans(scans, unitOptions(0.1, 1.0), rep);
  ASSERT_TRUE(fused.isOk());
  EXPECT_EQ(rep.seed_pairs, 0u);
  EXPECT_EQ(rep.seeds + rep.stitched, 0u);
}

// Merge on a piece of a larger job (MergeBounds): the piece's faces are all there are, its
// region [x_lo, x_hi] along x (wide in y and z), and the core the caller keeps; doubt: per
// face index of the problem, the sides of the doubt of its decision (empty: none).
MergeResult mergeInPiece(std::vector<ScanMesh>& scans, const FusionOptions& o, double x_lo,
                         double x_hi, const Aabb& core, const std::vector<uint8_t>& doubt = {}) {
  MergeBounds bounds;
  BoxGrid doubt_grid;
  FuseReport rep;
  auto run = runFusion(scans, o, rep, nullptr,
                       [&](const FusionRun& r, const BoxGrid&, const MergeBounds*& b) {
                         bounds.region = Aabb{{x_lo, -10, -10}, {x_hi, 10, 10}};
                         bounds.reach = mergeReach(r.problem, o);
                         bounds.core = core;
                         std::vector<uint32_t> ids;
                         for (uint32_t f = 0; f < doubt.size(); ++f)
                           if (doubt[f]) ids.push_back(f);
                         if (!ids.empty()) {
                           const std::vector<uint32_t> tags(ids.size(), 0);
                           doubt_grid.buildWith(
                               static_cast<uint32_t>(ids.size()),
                               [&](uint32_t i) { return r.frames.box(r.problem, ids[i]); }, tags,
                               faceGridCell(o.min_gap, r.frames), ids);
                           bounds.doubt = &doubt_grid;
                           bounds.doubt_sides = &doubt;
                         }
                         b = &bounds;
                         return true;
                       });
  EXPECT_TRUE(run.isOk()) << run.status().message();
  return run.isOk() ? std::move(run->merge) : MergeResult{};
}

// mergeReach, exactly (the sides of a region it leaves): a vertex reaches max(maxGap, its longest
// edge) + sqrt(3) minGap around it, and no farther than its edges' far ends + maxGap + sqrt(3)
// minGap: a triangle 20 m long from the middle of a 2 m region reaches past its high x side only,
// where a ball of its length would leave by all six; a short triangle reaches past the side it lies
// within maxGap + sqrt(3) minGap (0.08 + 0.035) of, and one in the middle past none.
TEST(Merge, ReachSidesFollowLongEdgesTheirWayOnly) {
  ScanMesh s;
  s.positions = {{0, 0, 0},     {20, 0, 0},     {20, 0.1, 0},     // the long one
                 {0.9, 0.5, 0}, {0.89, 0.5, 0}, {0.9, 0.51, 0},   // 0.1 from x = 1
                 {0.8, 0.5, 0}, {0.79, 0.5, 0}, {0.8, 0.51, 0}};  // 0.2 from x = 1
  s.triangles = {{0, 1, 2}, {3, 4, 5}, {6, 7, 8}};
  std::vector<uint32_t> offsets;
  const FusionProblem p = buildProblem({s}, offsets);
  FusionOptions o = unitOptions(0.02, 0.08);
  const Aabb region{{-1, -1, -1}, {1, 1, 1}};
  auto sidesOf = [&](const FusionProblem& problem, const Aabb& box) {
    std::vector<uint8_t> sides;
    for (const Aabb& reach : mergeReach(problem, o)) sides.push_back(sidesLeft(box, reach));
    return sides;
  };
  const std::vector<uint8_t> sides = sidesOf(p, region);
  const uint8_t high_x = MergeBounds::kHigh << 0;
  EXPECT_EQ(sides, (std::vector<uint8_t>{high_x, high_x, high_x, high_x, high_x, high_x, 0, 0, 0}));
  // Without the long triangle's far ends the ball decides: the same vertex 0 with edges of
  // 0.9 m every way reaches past every side of a region 1.4 m wide.
  ScanMesh star;
  star.positions = {{0, 0, 0},    {0.9, 0, 0}, {0, 0.9, 0}, {-0.9, 0, 0},
                    {0, -0.9, 0}, {0, 0, 0.9}, {0, 0, -0.9}};
  star.triangles = {{0, 1, 2}, {0, 3, 4}, {0, 5, 1}, {0, 6, 3}};
  const FusionProblem q = buildProblem({star}, offsets);
  EXPECT_EQ(sidesOf(q, Aabb{{-0.7, -0.7, -0.7}, {0.7, 0.7, 0.7}})[0], MergeBounds::kAllSides);
}

TEST(Merge, NearEdgeNamesTheSideOfThePieceAWalkCameNear) {
  // The ladder of LadderAcrossAGap... A vertex's reach is maxGap (1.2) or its longest edge
  // (the diagonal, 1.414, at every gap vertex but the two ends of B's) plus sqrt(3) minGap
  // (0.173): 1.59. With the region ending at x = 3.5, the gap vertices at x = 2, 3, 4 reach
  // past its high x side (2 + 1.59 > 3.5), those at x = 0, 1 past none; ending at x = 0.5 on
  // the low side instead, those at x = 0, 1, 2.
  const FusionOptions o = unitOptions(0.1, 1.2);
  const Aabb core{{0, 0, -1}, {4, 2.5, 1}};
  const uint8_t high_x = MergeBounds::kHigh << 0, low_x = MergeBounds::kLow << 0;
  for (const auto& [x_lo, x_hi, side, beyond] :
       {std::tuple{-10.0, 3.5, high_x, 2.0}, std::tuple{0.5, 10.0, low_x, -2.0}}) {
    std::vector<ScanMesh> scans = {strip("A", 0, 0, 0, 4), strip("B", 0, 1.5, 0, 4)};
    const MergeResult m = mergeInPiece(scans, o, x_lo, x_hi, core);
    ASSERT_EQ(m.created.size(), 8u);
    ASSERT_EQ(m.near_edge.size(), 8u);
    bool some = false;
    for (size_t i = 0; i < m.created.size(); ++i) {
      bool corner_beyond = false;  // a corner at x >= 2 (high side), x <= 2 (low side)
      for (uint32_t v : m.created[i]) {
        const double x = v < scans[0].positions.size()
                             ? scans[0].positions[v].x
                             : scans[1].positions[v - scans[0].positions.size()].x;
        corner_beyond |= beyond > 0 ? x >= beyond : x <= -beyond;
      }
      EXPECT_TRUE(m.near_edge[i] == 0 || m.near_edge[i] == side) << int{m.near_edge[i]};
      if (corner_beyond) {
        EXPECT_EQ(m.near_edge[i], side) << "triangle " << i;
      }
      some |= m.near_edge[i] != 0;
    }
    EXPECT_TRUE(some);
    EXPECT_EQ(m.blind_gap, 0) << "the gap is closed";
  }
  // The whole ladder inside the region: no side.
  std::vector<ScanMesh> scans = {strip("A", 0, 0, 0, 4), strip("B", 0, 1.5, 0, 4)};
  const MergeResult m = mergeInPiece(scans, o, -10, 10, core);
  ASSERT_EQ(m.near_edge.size(), 8u);
  for (const uint8_t e : m.near_edge) EXPECT_EQ(e, 0);
}

// A scan of one triangle.
ScanMesh oneTriangle(const std::string& name, const std::vector<Vec3>& corners) {
  ScanMesh s;
  s.file = name;
  s.position_type = {ScalarType::kFloat64, ScalarType::kFloat64, ScalarType::kFloat64};
  s.positions = corners;
  s.triangles = {{0, 1, 2}};
  return s;
}

// Doubt reaches a created triangle through its corners: one within maxGap (1.2) of a corner
// of a face in doubt is in doubt, with that face's sides. The ladder of LadderAcrossAGap...,
// the whole of it in the region, and a third scan of one triangle 40 m long, 1.1 above the
// ladder (farther than minGap, so reduce keeps all) with its corners far from every gap vertex
// (the nearest, (0, 4, 1.1), 1.86 from B's (0, 2.5)): its box holds the whole ladder, but its
// doubt changes no border there, so nothing is in doubt. In doubt instead, A's face (3, 0)
// (4, 0) (4, 1): the gap vertices within 1.2 of its corners are A's (3, 1) and (4, 1) and B's
// (3, 1.5) and (4, 1.5), and every triangle using one of them is in doubt (others may be too,
// as a walk's triangles all get its doubt).
TEST(Merge, NearDoubtComesFromFacesWithACornerWithinMaxGap) {
  const FusionOptions o = unitOptions(0.1, 1.2);
  const Aabb core{{0, 0, -1}, {4, 2.5, 1}};
  const ScanMesh fin = oneTriangle("C", {{-20, -1, 1.1}, {20, -1, 1.1}, {0, 4, 1.1}});
  const uint8_t low_y = MergeBounds::kLow << 1;
  // Problem faces: A's 8, B's 8, the fin (16); vertices: A's 10, B's 10, the fin's 3.
  std::vector<uint8_t> fin_doubt(17, 0), face_doubt(17, 0);
  fin_doubt[16] = low_y;
  face_doubt[6] = low_y;  // A's (3, 0) (4, 0) (4, 1): strip's triangle {c, c + 1, w + c + 1}, c = 3
  for (const auto* doubt : {&fin_doubt, &face_doubt}) {
    std::vector<ScanMesh> scans = {strip("A", 0, 0, 0, 4), strip("B", 0, 1.5, 0, 4), fin};
    ASSERT_EQ(scans[0].triangles[6], (Triangle{3, 4, 9}));
    const MergeResult m = mergeInPiece(scans, o, -100, 100, core, *doubt);
    ASSERT_EQ(m.created.size(), 8u);
    ASSERT_EQ(m.near_doubt.size(), 8u);
    for (const uint8_t e : m.near_edge) EXPECT_EQ(e, 0);
    bool some = false;
    for (size_t i = 0; i < m.created.size(); ++i) {
      bool near = false;  // a corner among A's 3 and 4 (top row: 8, 9), B's 13 and 14 (10 + 3, 4)
      for (uint32_t v : m.created[i]) near |= v == 8 || v == 9 || v == 13 || v == 14;
      if (doubt == &fin_doubt) {
        EXPECT_EQ(m.near_doubt[i], 0) << "triangle " << i;
        continue;
      }
      EXPECT_TRUE(m.near_doubt[i] == 0 || m.near_doubt[i] == low_y) << int{m.near_doubt[i]};
      if (near) {
        EXPECT_EQ(m.near_doubt[i], low_y) << "triangle " << i;
      }
      some |= near;
    }
    EXPECT_EQ(some, doubt == &face_doubt);
  }
}

// Doubt reaches a created triangle through the clash tests too: a face in doubt that a
// candidate's clash test meets may be kept in the whole job where it is deleted here, or the
// other way. The ladder again, and a third scan of one upright sliver in the plane x = 2.5,
// (2.5, -20, -1) (2.5, 20, -1) (2.5, 20, 1): it crosses the gap's square between x = 2 and 3,
// so no triangle of the gap crosses x = 2.5, and its corners lie 18 m or more from every gap
// vertex (not near any corner). The seeds at x = 2 and 3 each try a candidate across that
// square (seedCandidates: one with either border neighbour of each seed vertex), refused by
// the sliver: with the sliver in doubt, those seeds' triangles are in doubt; without, none.
TEST(Merge, NearDoubtComesFromTheFacesAClashTestMeets) {
  const FusionOptions o = unitOptions(0.1, 1.2);
  const Aabb core{{0, 0, -1}, {4, 2.5, 1}};
  const ScanMesh sliver = oneTriangle("C", {{2.5, -20, -1}, {2.5, 20, -1}, {2.5, 20, 1}});
  const uint8_t low_y = MergeBounds::kLow << 1;
  std::vector<uint8_t> doubt(17, 0);
  doubt[16] = low_y;
  for (const bool in_doubt : {true, false}) {
    std::vector<ScanMesh> scans = {strip("A", 0, 0, 0, 4), strip("B", 0, 1.5, 0, 4), sliver};
    const MergeResult m =
        mergeInPiece(scans, o, -100, 100, core, in_doubt ? doubt : std::vector<uint8_t>{});
    auto x = [&](uint32_t v) {
      return v < 10 ? scans[0].positions[v].x : scans[1].positions[v - 10].x;
    };
    ASSERT_GE(m.created.size(), 4u);
    bool seed2 = false, seed3 = false;  // the seeds (A, B) at x = 2 and at x = 3
    for (size_t i = 0; i < m.created.size(); ++i) {
      const Triangle& t = m.created[i];
      for (uint32_t v : t) ASSERT_LT(v, 20u) << "created triangles join A and B only";
      const double lo = std::min({x(t[0]), x(t[1]), x(t[2])});
      const double hi = std::max({x(t[0]), x(t[1]), x(t[2])});
      EXPECT_TRUE(hi <= 2 || lo >= 3) << "triangle " << i << " crosses the sliver";
      if (!in_doubt) {
        EXPECT_EQ(m.near_doubt[i], 0) << "triangle " << i;
        continue;
      }
      EXPECT_TRUE(m.near_doubt[i] == 0 || m.near_doubt[i] == low_y) << int{m.near_doubt[i]};
      const bool has_a2 = std::count(t.begin(), t.end(), 7u),
                 has_b2 = std::count(t.begin(), t.end(), 12u);
      const bool has_a3 = std::count(t.begin(), t.end(), 8u),
                 has_b3 = std::count(t.begin(), t.end(), 13u);
      if (m.kind[i] == CreatedKind::kSeed && has_a2 && has_b2) {
        seed2 = true;
        EXPECT_EQ(m.near_doubt[i], low_y) << "the seed at x = 2";
      }
      if (m.kind[i] == CreatedKind::kSeed && has_a3 && has_b3) {
        seed3 = true;
        EXPECT_EQ(m.near_doubt[i], low_y) << "the seed at x = 3";
      }
    }
    if (in_doubt) {
      EXPECT_TRUE(seed2);
      EXPECT_TRUE(seed3);
    }
  }
}

// A seed that a face in doubt keeps from being placed leaves no triangle to carry the doubt:
// MergeResult::unplaced_doubt names it. The ladder, and a third scan of one sliver 40 m long
// lying in the gap 0.05 above it, (-20, 1.2, 0.05) (20, 1.2, 0.05) (20, 1.3, 0.05): within
// minGap of every candidate across the gap (so each clash test refuses it) and 0.2 from A and B
// in y (farther than minGap: reduce keeps all). No seed is placed. With the sliver in doubt,
// unplaced_doubt has its sides; without, or with the core far from the seeds, none.
TEST(Merge, SeedsRefusedByAFaceInDoubtAreNamed) {
  const FusionOptions o = unitOptions(0.1, 1.2);
  const uint8_t low_y = MergeBounds::kLow << 1;
  std::vector<uint8_t> doubt(17, 0);
  doubt[16] = low_y;
  const Aabb near{{0, 0, -1}, {4, 2.5, 1}}, far{{50, 0, -1}, {54, 2.5, 1}};
  for (const auto& [in_doubt, core, expected] :
       {std::tuple{true, near, low_y}, std::tuple{false, near, uint8_t{0}},
        std::tuple{true, far, uint8_t{0}}}) {
    std::vector<ScanMesh> scans = {
        strip("A", 0, 0, 0, 4), strip("B", 0, 1.5, 0, 4),
        oneTriangle("C", {{-20, 1.2, 0.05}, {20, 1.2, 0.05}, {20, 1.3, 0.05}})};
    const MergeResult m =
        mergeInPiece(scans, o, -100, 100, core, in_doubt ? doubt : std::vector<uint8_t>{});
    EXPECT_EQ(m.created.size(), 0u);
    EXPECT_EQ(m.unplaced_doubt, expected) << in_doubt;
  }
}

TEST(Merge, BlindGapNamesTheSidesAnUnstitchedGapComesInBy) {
  // The ladder with B turned 70 degrees about its lower edge (y = 1.5, z = 0): its normal and
  // A's are 70 degrees apart, more than the 60 a seed allows, so merge makes nothing here; but
  // a flat triangle across the gap bends only 70 degrees against B (at most 90 allowed), so a
  // walk from a seed elsewhere could zip the gap. Cut by the region's side, that gap is blind
  // to the piece if it comes within maxGap of the core.
  auto scans = [] {
    std::vector<ScanMesh> s = {strip("A", 0, 0, 0, 4), strip("B", 0, 1.5, 0, 4)};
    const double turn = 70 * std::acos(-1.0) / 180;
    for (Vec3& p : s[1].positions) {
      const double r = p.y - 1.5;
      p = {p.x, 1.5 + r * std::cos(turn), r * std::sin(turn)};
    }
    return s;
  };
  const FusionOptions o = unitOptions(0.1, 1.2);
  {
    std::vector<ScanMesh> whole = scans();
    FuseReport rep;
    ASSERT_TRUE(fuseScans(whole, o, rep).isOk());
    ASSERT_EQ(rep.seed_pairs, 0u);
    ASSERT_EQ(rep.seeds + rep.stitched, 0u);
  }
  const Aabb at_left{{0, 0, -1}, {1, 1, 1}}, at_right{{3, 0, -1}, {4, 1, 1}};
  const Aabb far{{0, -5, -1}, {4, -4, 1}};  // 5 from the gap: farther than maxGap
  const uint8_t low_x = MergeBounds::kLow << 0, high_x = MergeBounds::kHigh << 0;
  struct Case {
    double x_lo, x_hi;
    Aabb core;
    uint8_t blind;
  };
  for (const Case& c : {Case{-10, 3.5, at_left, high_x}, Case{0.5, 10, at_right, low_x},
                        Case{1.5, 2.5, at_left, uint8_t(low_x | high_x)}, Case{-10, 3.5, far, 0},
                        Case{-10, 10, at_left, 0}}) {
    std::vector<ScanMesh> s = scans();
    const MergeResult m = mergeInPiece(s, o, c.x_lo, c.x_hi, c.core);
    EXPECT_TRUE(m.created.empty());
    EXPECT_EQ(m.blind_gap, c.blind) << "region x in [" << c.x_lo << ", " << c.x_hi << "]";
  }
}

// A noisy height field patch: (nx + 1) x (ny + 1) vertices `step` apart from (x0, y0), every
// coordinate jittered, two triangles per square wound to face +z.
ScanMesh noisyPatch(const std::string& name, double x0, double y0, int nx, int ny, double step,
                    std::mt19937_64& rng) {
  std::uniform_real_distribution<double> jitter(-0.3, 0.3);
  ScanMesh s;
  s.file = name;
  s.position_type = {ScalarType::kFloat64, ScalarType::kFloat64, ScalarType::kFloat64};
  for (int r = 0; r <= ny; ++r)
    for (int c = 0; c <= nx; ++c)
      s.positions.push_back(
          {x0 + (c + jitter(rng)) * step, y0 + (r + jitter(rng)) * step, jitter(rng) * step});
  const auto w = static_cast<uint32_t>(nx + 1);
  for (uint32_t r = 0; r < static_cast<uint32_t>(ny); ++r)
    for (uint32_t c = 0; c < static_cast<uint32_t>(nx); ++c) {
      const uint32_t v = r * w + c;
      s.triangles.push_back({v, v + 1, v + w + 1});
      s.triangles.push_back({v, v + w + 1, v + w});
    }
  return s;
}

// Deciding (which reduce does with grid queries, pruning and queries scanned ahead of their
// turn) against its definition, one face at a time over every pair: in priority order a face
// kept at its turn (any face, for the paper's rule) deletes every lower-priority redundant
// partner. Four overlapping noisy patches, so decisions chain.
TEST(Reduce, DecidingEqualsTheGreedyRuleOverAllPairs) {
  for (const ReduceRule rule : {ReduceRule::kHoleFree, ReduceRule::kPaper})
    for (uint64_t seed = 1; seed <= 3; ++seed) {
      SCOPED_TRACE(::testing::Message() << "rule " << static_cast<int>(rule) << " seed " << seed);
      std::mt19937_64 rng(seed);
      std::uniform_real_distribution<double> shift(0.0, 3.0);
      std::vector<ScanMesh> scans;
      for (int k = 0; k < 4; ++k)
        scans.push_back(
            noisyPatch("patch" + std::to_string(k), shift(rng), shift(rng), 14, 12, 1.0, rng));
      FusionOptions o = unitOptions(0.25, 1.5);
      o.reduce_rule = rule;
      FuseReport report;
      auto run = runFusion(scans, o, report);
      ASSERT_TRUE(run.isOk()) << run.status().message();
      const FusionProblem& p = run->problem;
      const std::vector<uint32_t>& order = run->reduce.order;
      const RedundancyTest test(p, run->frames, o);
      std::vector<uint8_t> deleted(p.faceCount(), 0);
      for (size_t i = 0; i < order.size(); ++i) {
        const uint32_t f = order[i];
        if (rule == ReduceRule::kHoleFree && deleted[f]) continue;
        for (size_t j = i + 1; j < order.size(); ++j)
          if (test.redundant(f, order[j])) deleted[order[j]] = 1;
      }
      size_t want = 0;
      for (uint32_t f = 0; f < p.faceCount(); ++f) {
        want += deleted[f];
        EXPECT_EQ(deleted[f] != 0, run->reduce.fate[f] == FaceFate::kRedundant) << "face " << f;
      }
      EXPECT_EQ(run->reduce.deleted_redundant, want);
      EXPECT_GT(want, 50u);  // the patches do overlap
    }
}

}  // namespace
}  // namespace meshfuse
