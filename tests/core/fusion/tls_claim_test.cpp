// The paper's central claim on simulated terrestrial scans (experiments/tls_claim.h): two
// stations 20 m apart scan a hall, so every wall is seen once from near (low noise) and once from
// far (range noise 0.5 mm + 1e-5 d^2, ten times larger). Measured on the same overlap cells:
// the tls fusion is as good as a perfect per-place choice of the better scan, and clearly better
// than keeping both (the union) or fusing with the topology-only bunny weights.
#include <gtest/gtest.h>

#include "experiments/tls_claim.h"
#include "support/test_paths.h"

namespace meshfuse {
namespace {

TEST(TlsClaim, FusedOverlapKeepsTheBetterScan) {
  auto setup = experiments::defaultTlsClaimSetup(0.5, testing::scratchDir() + "/hall.ptx");
  // A coarse pattern (87 mm between points at 10 m) keeps the test quick; gaps and cells grow
  // with it so that merge can bridge and both scans have enough points per cell.
  setup.max_gap = 0.25;
  setup.cell = 1.0;
  auto r = experiments::runTlsClaim(setup);
  ASSERT_TRUE(r.isOk()) << r.status().message();
  ASSERT_EQ(r->rows.size(), 3u);
  const MeshEvaluation& uni = r->rows[0].eval;
  const MeshEvaluation& tls = r->rows[1].eval;
  const MeshEvaluation& bunny = r->rows[2].eval;
  ASSERT_EQ(r->rows[1].name, "tls");
  ASSERT_EQ(r->rows[2].name, "bunny");

  // A real overlap, seen by both scans, with a clear difference between them per place.
  ASSERT_GT(uni.overlap_cells.cells, 2000u);
  EXPECT_GT(uni.overlap_cells.multi_scan_cells, uni.overlap_cells.cells / 4);
  const double oracle = uni.overlap_cells.best_scan_rms;
  EXPECT_GT(uni.overlap_cells.worst_scan_rms, 2 * oracle);

  // tls: no worse than the better input there (5 % for the cells where the choice changes
  // scan), and every overlap cell still covered.
  EXPECT_LE(tls.overlap_cells.rms, 1.05 * oracle);
  EXPECT_EQ(tls.overlap_cells.missing_cells, 0u);
  // ... and clearly better than the naive union and than the bunny weights.
  EXPECT_LT(tls.overlap_cells.rms, 0.85 * uni.overlap_cells.rms);
  EXPECT_LT(tls.overlap_cells.rms, 0.85 * bunny.overlap_cells.rms);
  // Per vertex too (the union's vertex RMS mixes both scans everywhere).
  EXPECT_LT(tls.overlap.rms, 0.85 * uni.overlap.rms);

  // Still a fusion: redundancy removed, gaps bridged, 2-manifold.
  EXPECT_GT(r->rows[1].deleted, 10000u);
  EXPECT_GT(r->rows[1].created, 100u);
  EXPECT_EQ(tls.created_faces, r->rows[1].created);
  EXPECT_EQ(tls.stats.nonmanifold_edges, 0u);
  EXPECT_EQ(tls.stats.nonmanifold_vertices, 0u);
  EXPECT_EQ(tls.stats.inconsistent_edges, 0u);
}

}  // namespace
}  // namespace meshfuse
