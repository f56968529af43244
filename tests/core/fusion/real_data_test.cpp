// DESIGN's invariants on the Stanford data: the paper's split bunny (both reduce rules, with and
// without noise) and the 10 registered range scans; and invariant 5 (the output does not depend
// on the order of faces and vertices in a file, nor on the order the scans are listed in).
#include <gtest/gtest.h>

#include <algorithm>
#include <numeric>
#include <random>
#include <set>

#include "experiments/bunny_split.h"
#include "meshfuse/fusion/fuse_scans.h"
#include "meshfuse/geometry/box_grid.h"
#include "meshfuse/io/conf_reader.h"
#include "meshfuse/io/fused_ply_writer.h"
#include "meshfuse/io/ply_reader.h"
#include "meshfuse/scan/load_scan.h"
#include "support/fusion_invariants.h"
#include "support/test_paths.h"

namespace meshfuse {
namespace {

FusionOptions bunnySplitOptions(ReduceRule rule) {
  FusionOptions o;  // minGap 1 mm, maxGap 5 mm: the paper's Table I
  o.quality.weights = *qualityPreset("bunny");
  o.quality.area_edge = o.max_gap;
  o.reduce_rule = rule;
  return o;
}

struct Fused {
  std::vector<ScanMesh> inputs;  // as the fusion saw them (repaired in place)
  std::vector<FusedFace> faces;
  FuseReport report;
};

Fused fuse(std::vector<ScanMesh> scans, const FusionOptions& o) {
  Fused f;
  f.inputs = std::move(scans);
  auto r = fuseScans(f.inputs, o, f.report);
  EXPECT_TRUE(r.isOk()) << r.status().message();
  if (r.isOk()) f.faces = std::move(r).value();
  return f;
}

void checkInvariants(const Fused& f, const FusionOptions& o) {
  const std::string path = testing::scratchDir() + "/fused.ply";
  ASSERT_TRUE(writeFusedPly(path, f.inputs, f.faces, {}).isOk());
  auto back = readPly(path);
  ASSERT_TRUE(back.isOk()) << back.status().message();
  const auto counts = testing::expectFusionInvariants(f.inputs, *back, o);
  EXPECT_GT(counts.created_faces, 0u);
  EXPECT_GT(counts.redundant_pairs_checked, 0u);
}

std::optional<experiments::BunnySplit> loadSplit() {
  const std::string dir = testing::bunnyDir();
  if (dir.empty()) return std::nullopt;
  auto z = readPly(dir + "/reconstruction/bun_zipper.ply");
  EXPECT_TRUE(z.isOk()) << z.status().message();
  if (!z.isOk()) return std::nullopt;
  auto s = experiments::splitBunny(*z);
  EXPECT_TRUE(s.isOk());
  if (!s.isOk()) return std::nullopt;
  return std::move(s).value();
}

constexpr uint64_t kZipperBorderEdges =
    223;  // bun_zipper.ply's own holes (measured by the tests below)

TEST(BunnySplit, PartsAreThePapersSizes) {
  auto split = loadSplit();
  if (!split) return;
  EXPECT_EQ(split->bottom.triangles.size(), 33097u);
  EXPECT_EQ(split->top.triangles.size(), 47739u);
  // 11,385 faces in both parts: the paper's overlap.
  std::set<std::array<uint32_t, 3>> bottom;
  for (const Triangle& t : split->bottom.triangles)
    bottom.insert(
        {split->bottom_source[t[0]], split->bottom_source[t[1]], split->bottom_source[t[2]]});
  size_t shared = 0;
  for (const Triangle& t : split->top.triangles)
    shared +=
        bottom.count({split->top_source[t[0]], split->top_source[t[1]], split->top_source[t[2]]});
  EXPECT_EQ(shared, 11385u);
  // Noise: every vertex moved by 0.2 .. 0.58 mm (up to float rounding).
  double sum = 0;
  for (uint32_t v = 0; v < split->bottom.vertexCount(); ++v) {
    const double d = distance(split->bottom.positions[v], split->bottom_noisy.positions[v]);
    EXPECT_GE(d, 0.0002 - 1e-8);
    EXPECT_LE(d, 0.00058 + 1e-8);
    sum += d;
  }
  EXPECT_NEAR(sum / split->bottom.vertexCount(), 0.00039, 0.00001);
}

TEST(BunnySplit, HoleFreeFusionClosesTheSeamAndKeepsTheInvariants) {
  auto split = loadSplit();
  if (!split) return;
  for (bool noisy : {false, true}) {
    SCOPED_TRACE(noisy ? "noisy" : "noiseless");
    const FusionOptions o = bunnySplitOptions(ReduceRule::kHoleFree);
    const Fused f = fuse({noisy ? split->bottom_noisy : split->bottom, split->top}, o);
    const FuseReport& r = f.report;
    // Each of the 11,385 shared faces is an exactly redundant pair without noise: one copy goes.
    if (!noisy) {
      EXPECT_GE(r.inputs[0].deleted + r.inputs[1].deleted, 11385u);
    }
    // The seam is closed: of the border edges reduce leaves beyond the zipper's own holes,
    // merge closes at least 95 % (85 % with noise).
    ASSERT_GT(r.border_edges_before, kZipperBorderEdges);
    const double open = static_cast<double>(r.border_edges_after - kZipperBorderEdges) /
                        static_cast<double>(r.border_edges_before - kZipperBorderEdges);
    EXPECT_LT(open, noisy ? 0.15 : 0.05) << r.border_edges_after << " border edges left";
    checkInvariants(f, o);
  }
}

// Reduce ends with merge's half-edge mesh made one of two ways: from the mesh of all the
// faces, the deleted ones removed, or built anew from the kept faces (fuseScans picks by size,
// kWholeMeshFaces). Both must give the same fates, the same valid mesh and the same merge.
TEST(BunnySplit, BothWaysToTheKeptFacesMeshFuseTheSame) {
  auto split = loadSplit();
  if (!split) return;
  for (const ReduceRule rule : {ReduceRule::kHoleFree, ReduceRule::kPaper}) {
    SCOPED_TRACE(rule == ReduceRule::kPaper ? "paper" : "hole-free");
    const FusionOptions o = bunnySplitOptions(rule);
    std::vector<FaceFate> fates[2];
    std::vector<Triangle> created[2];
    uint64_t bow_ties[2] = {0, 0};
    for (int whole = 0; whole < 2; ++whole) {
      std::vector<ScanMesh> scans = {split->bottom_noisy, split->top};
      for (ScanMesh& scan : scans) dropZeroAreaFaces(scan);
      std::vector<uint32_t> offsets;
      FusionProblem p = buildProblem(scans, offsets);
      FaceFrames frames;
      frames.build(p);
      HalfedgeMesh mesh;
      const ScanChecks checks = checkScans(scans, p, frames, o, whole ? &mesh : nullptr);
      ASSERT_TRUE(checks.refusing.empty());
      EXPECT_EQ(mesh.faceCount(), whole ? p.faceCount() : 0u);
      const double cell = faceGridCell(o.min_gap, frames);
      BoxGrid grid;
      grid.buildWith(
          p.faceCount(), [&](uint32_t f) { return frames.box(p, f); }, p.face_scan, cell);
      const ReduceResult red = reduceOverlap(p, frames, grid, checks.ring_quality, mesh, o);
      ASSERT_TRUE(mesh.validate().isOk()) << mesh.validate().message();
      for (uint32_t f = 0; f < p.faceCount(); ++f)
        ASSERT_EQ(mesh.isDeleted(FaceId(f)), red.fate[f] != FaceFate::kKept) << "face " << f;
      buildKeptFaceGrid(grid, p, frames, red.fate, cell);
      const MergeResult mer = mergeBorders(p, frames, grid, mesh, red.fate, o);
      ASSERT_TRUE(mesh.validate().isOk()) << mesh.validate().message();
      fates[whole] = red.fate;
      created[whole] = mer.created;
      bow_ties[whole] = red.dropped_bow_tie;
    }
    EXPECT_EQ(fates[0], fates[1]);
    EXPECT_EQ(created[0], created[1]);
    EXPECT_EQ(bow_ties[0], bow_ties[1]);
    EXPECT_GT(created[0].size(), 1000u);
  }
}

TEST(BunnySplit, PaperRuleKeepsTheInvariantsToo) {
  auto split = loadSplit();
  if (!split) return;
  for (bool noisy : {false, true}) {
    SCOPED_TRACE(noisy ? "noisy" : "noiseless");
    const FusionOptions o = bunnySplitOptions(ReduceRule::kPaper);
    const Fused f = fuse({noisy ? split->bottom_noisy : split->bottom, split->top}, o);
    // The pairwise rule deletes at least as much as the hole-free one.
    const Fused h = fuse({noisy ? split->bottom_noisy : split->bottom, split->top},
                         bunnySplitOptions(ReduceRule::kHoleFree));
    EXPECT_GE(f.report.inputs[0].deleted + f.report.inputs[1].deleted,
              h.report.inputs[0].deleted + h.report.inputs[1].deleted);
    checkInvariants(f, o);
  }
}

TEST(BunnySplit, ZipperHasTheBorderTheTestsAssume) {
  const std::string dir = testing::bunnyDir();
  if (dir.empty()) return;
  auto z = readPly(dir + "/reconstruction/bun_zipper.ply");
  ASSERT_TRUE(z.isOk());
  const InputRepair rep = repairInputMesh(*z);
  EXPECT_EQ(rep.dropped, 0u);
  EXPECT_EQ(rep.border_edges, kZipperBorderEdges);
}

std::vector<ScanMesh> loadBunnyScans(const std::vector<std::string>& names = {}) {
  std::vector<ScanMesh> scans;
  const std::string dir = testing::bunnyDir();
  if (dir.empty()) return scans;
  auto reg = readConf(dir + "/data/bun.conf");
  EXPECT_TRUE(reg.isOk());
  if (!reg.isOk()) return scans;
  LoadOptions lo;
  lo.registration = &*reg;
  for (const auto& e : reg->entries) {
    if (!names.empty() && std::find(names.begin(), names.end(), e.file) == names.end()) continue;
    auto s = loadScan(reg->resolve(e), lo);
    EXPECT_TRUE(s.isOk()) << s.status().message();
    if (s.isOk()) scans.push_back(std::move(s).value());
  }
  return scans;
}

TEST(TenScans, FusionKeepsTheInvariants) {
  auto scans = loadBunnyScans();
  if (scans.empty()) return;
  ASSERT_EQ(scans.size(), 10u);
  const FusionOptions o;  // defaults: tls preset, minGap 1 mm, maxGap 5 mm
  const Fused f = fuse(std::move(scans), o);
  const FuseReport& r = f.report;
  uint64_t in = 0, deleted = 0;
  for (const auto& i : r.inputs) {
    in += i.triangles;
    deleted += i.deleted;
    EXPECT_GT(i.kept, 0u) << i.file << " contributes nothing";
  }
  // Every part of the bunny is seen by about three scans: most triangles are redundant.
  EXPECT_GT(deleted, in / 2);
  EXPECT_LT(r.border_edges_after, r.border_edges_before / 2);
  checkInvariants(f, o);
}

// Shuffles a scan's vertices and faces and rotates each face's vertex list; perm[old] = new.
ScanMesh shuffled(const ScanMesh& s, std::mt19937_64& rng, std::vector<uint32_t>& perm) {
  const uint32_t n = s.vertexCount();
  perm.resize(n);
  std::iota(perm.begin(), perm.end(), 0u);
  std::shuffle(perm.begin(), perm.end(), rng);
  ScanMesh out = s;
  for (uint32_t v = 0; v < n; ++v) out.positions[perm[v]] = s.positions[v];
  for (size_t a = 0; a < s.attributes.size(); ++a) {
    const size_t w = scalarSize(s.attributes[a].type);
    for (uint32_t v = 0; v < n; ++v)
      std::copy(s.attributes[a].at(v), s.attributes[a].at(v) + w,
                out.attributes[a].bytes.begin() + perm[v] * w);
  }
  out.grid.reset();
  for (Triangle& t : out.triangles) {
    for (uint32_t& v : t) v = perm[v];
    std::rotate(t.begin(), t.begin() + rng() % 3, t.end());
  }
  std::shuffle(out.triangles.begin(), out.triangles.end(), rng);
  return out;
}

// Output faces as (face scan, cyclic triple of (scan, original vertex)), vertices mapped back
// through inverse permutations when given.
std::multiset<std::pair<int32_t, std::array<uint64_t, 3>>> faceSet(
    const std::vector<FusedFace>& faces, const std::vector<std::vector<uint32_t>>& inverse = {},
    const std::vector<uint32_t>& scan_map = {}) {
  std::multiset<std::pair<int32_t, std::array<uint64_t, 3>>> out;
  for (const auto& f : faces) {
    std::array<uint64_t, 3> v;
    for (int k = 0; k < 3; ++k) {
      uint32_t s = scanOf(f.v[k]), i = vertexOf(f.v[k]);
      if (!inverse.empty()) i = inverse[s][i];
      if (!scan_map.empty()) s = scan_map[s];
      v[k] = globalVertexId(s, i);
    }
    std::rotate(v.begin(), std::min_element(v.begin(), v.end()), v.end());
    out.insert(
        {f.scan < 0 ? -1 : static_cast<int32_t>(scan_map.empty() ? f.scan : scan_map[f.scan]), v});
  }
  return out;
}

void expectPermutationInvariant(const std::vector<ScanMesh>& scans, const FusionOptions& o) {
  const Fused base = fuse(scans, o);
  std::mt19937_64 rng(7);
  std::vector<ScanMesh> mixed;
  std::vector<std::vector<uint32_t>> inverse(scans.size());
  for (size_t s = 0; s < scans.size(); ++s) {
    std::vector<uint32_t> perm;
    mixed.push_back(shuffled(scans[s], rng, perm));
    inverse[s].resize(perm.size());
    for (uint32_t v = 0; v < perm.size(); ++v) inverse[s][perm[v]] = v;
  }
  const Fused other = fuse(mixed, o);
  EXPECT_EQ(base.report.seeds, other.report.seeds);
  EXPECT_EQ(base.report.stitched, other.report.stitched);
  const auto a = faceSet(base.faces), b = faceSet(other.faces, inverse);
  EXPECT_EQ(a.size(), b.size());
  std::vector<std::pair<int32_t, std::array<uint64_t, 3>>> only_a, only_b;
  std::set_difference(a.begin(), a.end(), b.begin(), b.end(), std::back_inserter(only_a));
  std::set_difference(b.begin(), b.end(), a.begin(), a.end(), std::back_inserter(only_b));
  EXPECT_TRUE(only_a.empty() && only_b.empty())
      << only_a.size() << " faces only in the original order, " << only_b.size()
      << " only in the shuffled one";
}

TEST(Determinism, SplitBunnyDoesNotDependOnFileOrder) {
  auto split = loadSplit();
  if (!split) return;
  expectPermutationInvariant({split->bottom_noisy, split->top},
                             bunnySplitOptions(ReduceRule::kHoleFree));
  expectPermutationInvariant({split->bottom_noisy, split->top},
                             bunnySplitOptions(ReduceRule::kPaper));
}

TEST(Determinism, RangeScansDoNotDependOnFileOrderOrScanOrder) {
  auto scans = loadBunnyScans({"bun000.ply", "bun045.ply", "chin.ply"});
  if (scans.empty()) return;
  ASSERT_EQ(scans.size(), 3u);
  const FusionOptions o;
  expectPermutationInvariant(scans, o);
  // Listing the scans in reverse order gives the same mesh, scan ids renamed.
  const Fused fwd = fuse(scans, o);
  std::vector<ScanMesh> rev(scans.rbegin(), scans.rend());
  const Fused bwd = fuse(rev, o);
  const std::vector<uint32_t> to_forward = {2, 1, 0};
  EXPECT_EQ(faceSet(fwd.faces), faceSet(bwd.faces, {}, to_forward));
}

}  // namespace
}  // namespace meshfuse
