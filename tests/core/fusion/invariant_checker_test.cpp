// The invariant checker must catch each kind of broken output; otherwise the real-data tests
// that rely on it could not fail. Each case breaks one invariant of a correct small fusion.
#include <gtest/gtest-spi.h>
#include <gtest/gtest.h>

#include <cmath>

#include "core/fusion/tiny_cases.h"
#include "meshfuse/fusion/fuse_scans.h"
#include "meshfuse/io/fused_ply_writer.h"
#include "meshfuse/io/ply_reader.h"
#include "support/fusion_invariants.h"
#include "support/test_paths.h"

namespace meshfuse {
namespace {

struct Case {
  std::vector<ScanMesh> scans;
  ScanMesh out;
  FusionOptions o;
};

// The ladder of reduce_merge_test: strips A and B with a 0.5 gap, fused.
Case ladder() {
  Case c;
  c.scans = {testing::strip("A", 0, 0, 0, 4), testing::strip("B", 0, 1.5, 0, 4),
             testing::strip("C", 0, 10, 0, 2)};
  c.o.min_gap = 0.1;
  c.o.max_gap = 1.2;
  c.o.quality.weights = *qualityPreset("bunny");
  FuseReport rep;
  auto fused = fuseScans(c.scans, c.o, rep);
  EXPECT_TRUE(fused.isOk());
  const std::string path = testing::scratchDir() + "/ladder.ply";
  EXPECT_TRUE(writeFusedPly(path, c.scans, *fused, {}).isOk());
  c.out = std::move(readPly(path)).value();
  return c;
}

// Runs the checker, capturing its failures; passes if one of them mentions `what`.
void expectCaught(const Case& c, const std::string& what) {
  ::testing::TestPartResultArray results;
  {
    ::testing::ScopedFakeTestPartResultReporter reporter(
        ::testing::ScopedFakeTestPartResultReporter::INTERCEPT_ONLY_CURRENT_THREAD, &results);
    testing::expectFusionInvariants(c.scans, c.out, c.o);
  }
  bool found = false;
  for (int i = 0; i < results.size(); ++i)
    found |= std::string(results.GetTestPartResult(i).message()).find(what) != std::string::npos;
  EXPECT_TRUE(found) << "the checker did not report '" << what << "' (" << results.size()
                     << " other failures)";
}

int faceScan(const ScanMesh& m, size_t f) {
  return static_cast<int>(m.faceAttribute("scan_id")->value(f));
}
void setFaceScan(ScanMesh& m, size_t f, int32_t v) {
  auto* col = const_cast<AttributeColumn*>(m.faceAttribute("scan_id"));
  std::memcpy(col->bytes.data() + f * 4, &v, 4);
}

TEST(InvariantChecker, AcceptsTheCorrectOutput) {
  Case c = ladder();
  testing::expectFusionInvariants(c.scans, c.out, c.o);
}

TEST(InvariantChecker, CatchesAMovedVertex) {
  Case c = ladder();
  c.out.positions[3].x = std::nextafter(c.out.positions[3].x, 1e9);
  expectCaught(c, "coordinates differ");
}

TEST(InvariantChecker, CatchesAFaceThatIsNoInputFace) {
  Case c = ladder();
  size_t f = 0;
  while (faceScan(c.out, f) < 0) ++f;
  std::swap(c.out.triangles[f][1], c.out.triangles[f][2]);  // wound the other way
  expectCaught(c, "is not a face of that input");
}

TEST(InvariantChecker, CatchesAMissingFarFace) {
  Case c = ladder();
  // Scan C lies far from A and B: drop one of its faces.
  for (size_t f = 0; f < c.out.triangles.size(); ++f)
    if (faceScan(c.out, f) == 2) {
      c.out.triangles.erase(c.out.triangles.begin() + static_cast<long>(f));
      auto* col = const_cast<AttributeColumn*>(c.out.faceAttribute("scan_id"));
      col->bytes.erase(col->bytes.begin() + static_cast<long>(f * 4),
                       col->bytes.begin() + static_cast<long>(f * 4 + 4));
      break;
    }
  expectCaught(c, "far from other scans is missing");
}

TEST(InvariantChecker, CatchesAnIntersectingCreatedFace) {
  Case c = ladder();
  // A created face standing through A's plane (two extra vertices below and above A).
  const uint32_t n = c.out.vertexCount();
  c.out.positions.push_back({0.5, 0.5, -0.3});
  c.out.positions.push_back({0.6, 0.4, 0.3});
  for (auto& col : c.out.attributes) col.bytes.resize(col.bytes.size() + 2 * scalarSize(col.type));
  // The new vertices' provenance columns are zero (scan 0, vertex 0): wrong as well, but the
  // intersection check must fire on its own.
  c.out.triangles.push_back({n, n + 1, 5});
  auto* col = const_cast<AttributeColumn*>(c.out.faceAttribute("scan_id"));
  col->bytes.resize(col->bytes.size() + 4);
  setFaceScan(c.out, c.out.triangles.size() - 1, -1);
  expectCaught(c, "intersecting pairs");
}

TEST(InvariantChecker, CatchesARedundantPair) {
  // Two identical strips of different scans, not fused at all: every face is redundant.
  Case c;
  c.scans = {testing::strip("A", 0, 0, 0, 2), testing::strip("B", 0, 0, 0.00001, 2)};
  c.o.min_gap = 0.1;
  c.o.max_gap = 1.2;
  std::vector<FusedFace> faces;
  for (uint32_t s = 0; s < 2; ++s)
    for (const Triangle& t : c.scans[s].triangles)
      faces.push_back({{globalVertexId(s, t[0]), globalVertexId(s, t[1]), globalVertexId(s, t[2])},
                       static_cast<int32_t>(s)});
  const std::string path = testing::scratchDir() + "/both.ply";
  ASSERT_TRUE(writeFusedPly(path, c.scans, faces, {}).isOk());
  c.out = std::move(readPly(path)).value();
  expectCaught(c, "redundant pair left");
}

TEST(InvariantChecker, CatchesANonManifoldEdge) {
  Case c = ladder();
  // A third face on one of A's interior edges, wound like a created face.
  c.out.triangles.push_back({c.out.triangles[0][0], c.out.triangles[0][1], c.out.triangles[0][2]});
  auto* col = const_cast<AttributeColumn*>(c.out.faceAttribute("scan_id"));
  col->bytes.resize(col->bytes.size() + 4);
  setFaceScan(c.out, c.out.triangles.size() - 1, -1);
  expectCaught(c, "OpenMesh refuses");
}

}  // namespace
}  // namespace meshfuse
