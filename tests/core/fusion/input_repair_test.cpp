// repairInputMesh builds a half-edge mesh of the faces at failed stars only (checkStars). Two
// things make that the repair of the whole mesh, and both are tested here on random broken
// grids (flipped and repeated faces, fins, second fans, random faces across the grid, holes):
//  - a half-edge mesh of all the faces, in any order, takes every face whose three stars pass,
//    and decides the others exactly as a mesh of those others alone in the same order does;
//  - repairInputMesh keeps the faces the repair of the whole mesh kept (a half-edge mesh of all
//    faces in file order, then, if it refused one, in the canonical order), with its border
//    count, in an order a half-edge mesh takes whole, and the same set for any face order.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <random>
#include <vector>

#include "meshfuse/fusion/face_frames.h"
#include "meshfuse/fusion/fuse_scans.h"
#include "meshfuse/geometry/triangle_geometry.h"
#include "meshfuse/mesh/halfedge_mesh.h"
#include "meshfuse/mesh/star_check.h"

namespace meshfuse {
namespace {

// An n x n grid (z a little uneven) with quads left out, `breaks` breakages, and a few vertices
// off the grid, some at a grid vertex's position (so the canonical order meets ties).
ScanMesh brokenGrid(std::mt19937_64& rng, uint32_t n, double hole_rate, int breaks) {
  ScanMesh m;
  std::uniform_real_distribution<double> jitter(-0.1, 0.1);
  for (uint32_t y = 0; y < n; ++y)
    for (uint32_t x = 0; x < n; ++x) m.positions.push_back({double(x), double(y), jitter(rng)});
  const uint32_t grid = n * n;
  for (int k = 0; k < 4; ++k) m.positions.push_back({n * 0.5 + k, -1.0 - k, 1.0 + k});
  m.positions.push_back(m.positions[rng() % grid]);
  const auto count = static_cast<uint32_t>(m.positions.size());
  std::bernoulli_distribution hole(hole_rate);
  for (uint32_t y = 0; y + 1 < n; ++y)
    for (uint32_t x = 0; x + 1 < n; ++x) {
      if (hole(rng)) continue;
      const uint32_t a = y * n + x, b = a + 1, c = a + n + 1, d = a + n;
      if ((x + y) % 2) {
        m.triangles.push_back({a, b, c});
        m.triangles.push_back({a, c, d});
      } else {
        m.triangles.push_back({a, b, d});
        m.triangles.push_back({b, c, d});
      }
    }
  if (m.triangles.empty()) return m;
  auto pick = [&]() -> Triangle& { return m.triangles[rng() % m.triangles.size()]; };
  auto off = [&] { return grid + static_cast<uint32_t>(rng() % (count - grid)); };
  for (int b = 0; b < breaks; ++b) {
    switch (rng() % 7) {
      case 0:
        std::swap(pick()[1], pick()[2]);  // a face flipped (maybe two faces' corners mixed)
        break;
      case 1: {  // a face repeated, rotated
        const Triangle t = pick();
        m.triangles.push_back({t[1], t[2], t[0]});
        break;
      }
      case 2: {  // a face repeated, flipped
        const Triangle t = pick();
        m.triangles.push_back({t[0], t[2], t[1]});
        break;
      }
      case 3: {  // a fin on an edge: a third face, or a second one wound alike
        const Triangle t = pick();
        m.triangles.push_back({t[1], t[0], off()});
        m.triangles.push_back({t[0], t[1], off()});
        break;
      }
      case 4: {  // a second fan at a grid vertex
        const Triangle t = pick();
        const uint32_t u = off();
        uint32_t w = off();
        if (w == u) w = u == grid ? grid + 1 : grid;
        m.triangles.push_back({t[0], u, w});
        break;
      }
      case 5: {  // a face across the grid (a bow-tie at each of its corners)
        const uint32_t a = static_cast<uint32_t>(rng() % grid);
        const uint32_t e = static_cast<uint32_t>(rng() % grid);
        const uint32_t c = static_cast<uint32_t>(rng() % grid);
        if (a != e && e != c && a != c) m.triangles.push_back({a, e, c});
        break;
      }
      default: {  // two faces sharing one corner of a face and each other's edge
        const Triangle t = pick();
        const uint32_t u = off();
        m.triangles.push_back({t[0], u, t[2]});
        m.triangles.push_back({t[2], u, t[1]});
        break;
      }
    }
  }
  std::shuffle(m.triangles.begin(), m.triangles.end(), rng);
  return m;
}

// Which faces a half-edge mesh over `vertex_count` vertices takes, given in `order`.
std::vector<uint8_t> taken(uint32_t vertex_count, const std::vector<Triangle>& faces,
                           const std::vector<uint32_t>& order) {
  HalfedgeMesh mesh(vertex_count);
  std::vector<uint8_t> ok(faces.size(), 0);
  for (uint32_t f : order)
    ok[f] = mesh.addFace(VertexId(faces[f][0]), VertexId(faces[f][1]), VertexId(faces[f][2]))
                .face.valid();
  return ok;
}

std::vector<uint32_t> identity(size_t n) {
  std::vector<uint32_t> order(n);
  for (uint32_t f = 0; f < n; ++f) order[f] = f;
  return order;
}

// The repair of the whole mesh, as it was before checkStars: a half-edge mesh of all faces in
// file order; if it refuses one, again in the canonical order; the faces kept in that order.
std::vector<Triangle> wholeRepair(ScanMesh scan, uint64_t& border) {
  dropZeroAreaFaces(scan);
  const auto& P = scan.positions;
  std::vector<uint32_t> order = identity(scan.triangles.size());
  std::vector<uint8_t> ok = taken(scan.vertexCount(), scan.triangles, order);
  if (std::find(ok.begin(), ok.end(), 0) != ok.end()) {
    std::vector<Triangle> canon(scan.triangles.size());
    for (uint32_t f = 0; f < canon.size(); ++f) canon[f] = canonicalRotation(scan.triangles[f], P);
    std::sort(order.begin(), order.end(), [&](uint32_t a, uint32_t b) {
      for (int i = 0; i < 3; ++i) {
        if (lexLess(P[canon[a][i]], P[canon[b][i]])) return true;
        if (lexLess(P[canon[b][i]], P[canon[a][i]])) return false;
      }
      return a < b;
    });
    ok = taken(scan.vertexCount(), scan.triangles, order);
  }
  HalfedgeMesh mesh(scan.vertexCount());
  std::vector<Triangle> kept;
  for (uint32_t f : order)
    if (ok[f]) {
      kept.push_back(scan.triangles[f]);
      mesh.addFace(VertexId(kept.back()[0]), VertexId(kept.back()[1]), VertexId(kept.back()[2]));
    }
  border = mesh.borderHalfedgeCount();
  return kept;
}

std::vector<Triangle> sorted(std::vector<Triangle> faces) {
  std::sort(faces.begin(), faces.end());
  return faces;
}

// The faces as sorted triples of corner positions, each from its least corner: which of two
// faces at the same positions (a face repeated rotated, or on a vertex at another's position) is
// kept depends on the file order, a tie in the canonical order.
std::vector<std::array<double, 9>> geometry(const ScanMesh& m) {
  std::vector<std::array<double, 9>> out;
  for (const Triangle& t : m.triangles) {
    const Triangle r = canonicalRotation(t, m.positions);
    std::array<double, 9> g;
    for (int k = 0; k < 3; ++k) {
      const Vec3& p = m.positions[r[k]];
      g[3 * k] = p.x;
      g[3 * k + 1] = p.y;
      g[3 * k + 2] = p.z;
    }
    out.push_back(g);
  }
  std::sort(out.begin(), out.end());
  return out;
}

TEST(InputRepair, HalfedgeDecisionsAtFailedStarsDependOnThoseFacesOnly) {
  std::mt19937_64 rng(41);
  uint64_t contested_refused = 0, contested_taken = 0, free_faces = 0;
  for (int round = 0; round < 600; ++round) {
    ScanMesh m =
        brokenGrid(rng, 3 + static_cast<uint32_t>(rng() % 8), (round % 3) * 0.1, 1 + round % 6);
    dropZeroAreaFaces(m);
    SCOPED_TRACE("round " + std::to_string(round));
    const StarVerdicts stars = checkStars(m.vertexCount(), m.triangles);
    std::vector<uint8_t> contested(m.triangles.size());
    for (size_t f = 0; f < m.triangles.size(); ++f)
      for (uint32_t v : m.triangles[f]) contested[f] |= stars.failed[v];
    std::vector<uint32_t> order = identity(m.triangles.size());
    for (int k = 0; k < 4; ++k) {
      if (k > 0) std::shuffle(order.begin(), order.end(), rng);
      const std::vector<uint8_t> all = taken(m.vertexCount(), m.triangles, order);
      std::vector<uint32_t> only;
      for (uint32_t f : order)
        if (contested[f]) only.push_back(f);
      const std::vector<uint8_t> part = taken(m.vertexCount(), m.triangles, only);
      for (uint32_t f = 0; f < m.triangles.size(); ++f) {
        if (!contested[f]) {
          ASSERT_TRUE(all[f]) << "face " << f << " at passing stars refused";
          ++free_faces;
        } else {
          ASSERT_EQ(all[f], part[f]) << "face " << f << " decided otherwise";
          ++(all[f] ? contested_taken : contested_refused);
        }
      }
    }
  }
  // The rounds must exercise both outcomes at failed stars.
  EXPECT_GT(contested_refused, 2000u);
  EXPECT_GT(contested_taken, 10000u);
  EXPECT_GT(free_faces, 50000u);
}

TEST(InputRepair, KeepsWhatTheRepairOfTheWholeMeshKept) {
  std::mt19937_64 rng(42);
  int reordered = 0, untouched = 0, shuffled_refused = 0;
  for (int round = 0; round < 600; ++round) {
    const ScanMesh input =
        brokenGrid(rng, 3 + static_cast<uint32_t>(rng() % 8), (round % 3) * 0.1, round % 7);
    SCOPED_TRACE("round " + std::to_string(round));
    uint64_t want_border = 0;
    const std::vector<Triangle> want = wholeRepair(input, want_border);
    ScanMesh got = input;
    const InputRepair rep = repairInputMesh(got);
    ASSERT_EQ(sorted(got.triangles), sorted(want));
    EXPECT_EQ(rep.dropped, input.triangles.size() - want.size());
    EXPECT_EQ(rep.border_edges, want_border);
    // Taken whole in the order left, with that border.
    const std::vector<uint8_t> ok =
        taken(got.vertexCount(), got.triangles, identity(got.triangles.size()));
    ASSERT_EQ(std::count(ok.begin(), ok.end(), 1), static_cast<ptrdiff_t>(ok.size()));
    // Untouched if the file order was taken whole (zero-area faces aside). Else the same set
    // for a shuffled file whose order refuses a face too.
    ScanMesh nonzero = input;
    dropZeroAreaFaces(nonzero);
    if (want == nonzero.triangles) {
      EXPECT_EQ(got.triangles, nonzero.triangles);
      ++untouched;
      continue;
    }
    ++reordered;
    for (int k = 0; k < 3; ++k) {
      ScanMesh shuffled = nonzero;
      std::shuffle(shuffled.triangles.begin(), shuffled.triangles.end(), rng);
      uint64_t border = 0;
      const std::vector<Triangle> whole = wholeRepair(shuffled, border);
      const bool refused = whole.size() != shuffled.triangles.size();
      repairInputMesh(shuffled);
      EXPECT_EQ(sorted(shuffled.triangles), sorted(whole));
      if (refused) {
        ScanMesh kept = input;
        kept.triangles = want;
        EXPECT_EQ(geometry(shuffled), geometry(kept));
        ++shuffled_refused;
      }
    }
  }
  EXPECT_GT(shuffled_refused, 300);
  EXPECT_GT(reordered, 200);
  EXPECT_GT(untouched, 100);
}

// A small exact case: a face, its flipped twin, and a face on an edge of both. Every star but
// vertex 3's fails, and the file order refuses a twin, so the canonical order decides: it
// tries {0, 2, 1} first (its second corner (0, 1, 0) comes before (1, 0, 0)), refuses {0, 1, 2}
// as its duplicate and {1, 3, 2} as wound against it. Each file order keeps only {0, 2, 1}.
TEST(InputRepair, FlippedTwinAndANeighbourGoTheCanonicalWay) {
  ScanMesh m;
  m.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1, 1, 0}};
  const Triangle up{0, 1, 2}, down{0, 2, 1}, other{1, 3, 2};
  for (const std::vector<Triangle>& file :
       {std::vector<Triangle>{up, down, other}, std::vector<Triangle>{other, up, down}}) {
    ScanMesh s = m;
    s.triangles = file;
    const InputRepair rep = repairInputMesh(s);
    EXPECT_EQ(rep.dropped, 2u);
    EXPECT_EQ(s.triangles, std::vector<Triangle>{down});
    EXPECT_EQ(rep.border_edges, 3u);
  }
}

// repairScan, exactly: on a scan read with its faces, the cap goes first (the 5 m face), then
// repairInputMesh (the zero-area face and a repeat of a face); a range grid's own triangulation
// keeps its long face (the cap is for meshes) and loses only its zero-area face.
TEST(InputRepair, RepairScanCapsMeshesThenRepairsThemAndOnlyDropsZeroAreaFromGrids) {
  ScanMesh m;
  m.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1, 1, 0}, {5, 0, 0}, {2, 0, 0}};
  const Triangle a{0, 1, 2}, b{1, 3, 2}, repeat{1, 2, 0}, flat{0, 1, 5}, long_face{1, 4, 3};
  m.triangles = {a, b, repeat, flat, long_face};
  ScanMesh mesh = m;
  EXPECT_EQ(repairScan(mesh, 2.0), 3u);
  EXPECT_EQ(mesh.triangles.size(), 2u);
  for (const Triangle& t : mesh.triangles) EXPECT_NE(t, long_face);
  ScanMesh uncapped = m;
  EXPECT_EQ(repairScan(uncapped, 0), 2u);  // no cap: the long face stays
  EXPECT_EQ(uncapped.triangles.size(), 3u);
  ScanMesh grid = m;
  grid.triangles = {a, b, flat, long_face};
  grid.grid_manifold = true;
  EXPECT_EQ(repairScan(grid, 2.0), 1u);
  EXPECT_EQ(grid.triangles, (std::vector<Triangle>{a, b, long_face}));
}

}  // namespace
}  // namespace meshfuse
