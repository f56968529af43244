#include "meshfuse/scan/range_grid_triangulation.h"
#include "meshfuse/common/huge_pages.h"
#include "meshfuse/common/parallel_for.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <numbers>

#include "meshfuse/geometry/triangle_geometry.h"
#include "meshfuse/mesh/fan_repair.h"

namespace meshfuse {

namespace {

// Work per piece when the triangulation runs in parallel (RangeGridOptions::parallel).
constexpr size_t kCellsPerPiece = 1 << 16;

// The median of the values each piece of grid rows gives (collect(r0, r1, out) appends those of
// rows r0..r1-1; about `expected` in all); the k-th smallest value does not depend on the order
// they come in.
template <typename Collect>
double medianOverRows(const RangeGrid& g, size_t expected, const ParallelFor& parallel,
                      Collect&& collect) {
  const size_t pieces = piecesFor(parallel, size_t(g.rows) * g.cols, kCellsPerPiece);
  std::vector<double> d;
  if (pieces == 1) {
    d.reserve(expected);
    collect(0, g.rows, d);
  } else {
    std::vector<std::vector<double>> part(pieces);
    forPieces(parallel, pieces, [&](size_t k) {
      const auto [r0, r1] = pieceRange(g.rows, pieces, k);
      part[k].reserve(expected / pieces + 16);
      collect(static_cast<uint32_t>(r0), static_cast<uint32_t>(r1), part[k]);
    });
    size_t total = 0;
    for (const auto& v : part) total += v.size();
    d.reserve(total);
    for (auto& v : part) {
      d.insert(d.end(), v.begin(), v.end());
      std::vector<double>().swap(v);
    }
  }
  if (d.empty()) return 0;
  std::nth_element(d.begin(), d.begin() + d.size() / 2, d.end());
  return d[d.size() / 2];
}

// Calls f(v, w) for every pair of grid neighbours (along a row, then down a column) in rows
// r0..r1-1 (the pairs down a column: from those rows to the next).
template <typename F>
void forNeighbours(const RangeGrid& g, uint32_t r0, uint32_t r1, F&& f) {
  for (uint32_t r = r0; r < r1; ++r)
    for (uint32_t c = 0; c < g.cols; ++c) {
      const uint32_t v = g.at(r, c);
      if (v == kNoIndex) continue;
      if (c + 1 < g.cols && g.at(r, c + 1) != kNoIndex) f(v, g.at(r, c + 1));
      if (r + 1 < g.rows && g.at(r + 1, c) != kNoIndex) f(v, g.at(r + 1, c));
    }
}

double medianNeighbourSpacing(const ScanMesh& scan, const RangeGrid& g,
                              const ParallelFor& parallel) {
  return medianOverRows(g, scan.positions.size() * 2, parallel,
                        [&](uint32_t r0, uint32_t r1, std::vector<double>& out) {
                          forNeighbours(g, r0, r1, [&](uint32_t v, uint32_t w) {
                            out.push_back(distance(scan.positions[v], scan.positions[w]));
                          });
                        });
}

// Median angle between the beams of grid neighbours, for a scanner at `origin`.
double medianAngularStep(const ScanMesh& scan, const RangeGrid& g, const Vec3& origin,
                         const ParallelFor& parallel) {
  return medianOverRows(g, scan.positions.size() * 2, parallel,
                        [&](uint32_t r0, uint32_t r1, std::vector<double>& out) {
                          forNeighbours(g, r0, r1, [&](uint32_t u, uint32_t v) {
                            const Vec3 du = scan.positions[u] - origin,
                                       dv = scan.positions[v] - origin;
                            out.push_back(std::atan2(norm(cross(du, dv)), dot(du, dv)));
                          });
                        });
}

// Does the scan cover the full circle: are the beams of the last and the first column as close
// as those of neighbouring columns (median over the rows where both have a point)?
bool coversFullCircle(const ScanMesh& scan, const RangeGrid& g, const Vec3& origin, double step) {
  if (g.cols < 3 || !(step > 0)) return false;
  std::vector<double> a;
  for (uint32_t r = 0; r < g.rows; ++r) {
    const uint32_t u = g.at(r, g.cols - 1), v = g.at(r, 0);
    if (u == kNoIndex || v == kNoIndex) continue;
    const Vec3 du = scan.positions[u] - origin, dv = scan.positions[v] - origin;
    a.push_back(std::atan2(norm(cross(du, dv)), dot(du, dv)));
  }
  if (a.size() < 3) return false;
  std::nth_element(a.begin(), a.begin() + a.size() / 2, a.end());
  return a[a.size() / 2] < 1.5 * step;
}

}  // namespace

Status triangulateRangeGrid(ScanMesh& scan, const RangeGridOptions& o, RangeGridStats* stats_out) {
  if (!scan.grid) return Status::invalid(scan.file + ": no range grid to triangulate");
  const RangeGrid& g = *scan.grid;
  const ParallelFor& parallel = o.parallel;
  RangeGridStats st;
  st.median_spacing = medianNeighbourSpacing(scan, g, parallel);
  const bool point_sensor = scan.sensor.kind == SensorKind::kViewpoint;
  const Vec3 origin = scan.sensor.position;
  if (point_sensor) st.angular_step = medianAngularStep(scan, g, origin, parallel);
  // Fixed limit, or per triangle: factor x angular step x the farthest vertex's range.
  const bool by_range = o.max_edge <= 0 && point_sensor;
  st.max_edge =
      o.max_edge > 0 ? o.max_edge : (by_range ? 0 : o.max_edge_factor * st.median_spacing);
  const double max_edge2 = st.max_edge * st.max_edge;
  const double per_range = o.max_edge_factor * st.angular_step;
  const auto& P = scan.positions;
  st.wrapped = point_sensor && o.wrap && coversFullCircle(scan, g, origin, st.angular_step);

  // `gap`: the vertices whose ring of triangles may be open (only these can be bow-ties,
  // checked below). A vertex all of whose grid blocks (up to four) yield their two triangles
  // lies inside a fully triangulated square of blocks, or on its straight outer side, so its
  // faces form one fan. Marked: the corners of every block yielding fewer, and the corners of
  // triangles rejected later. (Pieces of rows share their boundary row's vertices: the marks
  // are atomic stores of the same value.)
  std::vector<uint8_t> gap(P.size(), 0);
  auto mark = [&gap](uint32_t v) {
    std::atomic_ref<uint8_t>(gap[v]).store(1, std::memory_order_relaxed);
  };
  const uint32_t last_block = st.wrapped ? g.cols : g.cols - 1;  // block c joins c and c + 1
  // Candidate triangles, all counter-clockwise in (col, row) grid space, block row by block row;
  // in pieces of block rows, put together in row order.
  struct Piece {
    std::vector<Triangle> tris;
    uint64_t candidates = 0, rejected_long = 0;
  };
  auto blockRows = [&](uint32_t r0, uint32_t r1, Piece& out) {
    auto edgesOk = [&](uint32_t a, uint32_t b, uint32_t c) {
      ++out.candidates;
      double limit2 = max_edge2;
      if (by_range) {
        const double range =
            std::max({distance(P[a], origin), distance(P[b], origin), distance(P[c], origin)});
        limit2 = per_range * range * per_range * range;
      }
      if (squaredDistance(P[a], P[b]) > limit2 || squaredDistance(P[b], P[c]) > limit2 ||
          squaredDistance(P[c], P[a]) > limit2) {
        ++out.rejected_long;
        return false;
      }
      return true;
    };
    for (uint32_t r = r0; r < r1; ++r)
      for (uint32_t c = 0; c < last_block; ++c) {
        const uint32_t cn = c + 1 == g.cols ? 0 : c + 1;
        const uint32_t p00 = g.at(r, c), p01 = g.at(r, cn);
        const uint32_t p10 = g.at(r + 1, c), p11 = g.at(r + 1, cn);
        const int present =
            (p00 != kNoIndex) + (p01 != kNoIndex) + (p10 != kNoIndex) + (p11 != kNoIndex);
        auto markCorners = [&] {
          for (const uint32_t p : {p00, p01, p10, p11})
            if (p != kNoIndex) mark(p);
        };
        if (present < 4) markCorners();
        if (present < 3) continue;
        auto add = [&](uint32_t a, uint32_t b, uint32_t cc) {
          if (edgesOk(a, b, cc)) {
            out.tris.push_back({a, b, cc});
          } else {
            markCorners();
          }
        };
        if (present == 4) {
          if (squaredDistance(P[p00], P[p11]) <= squaredDistance(P[p01], P[p10])) {
            add(p00, p01, p11);
            add(p00, p11, p10);
          } else {
            add(p00, p01, p10);
            add(p01, p11, p10);
          }
        } else if (p11 == kNoIndex) {
          add(p00, p01, p10);
        } else if (p10 == kNoIndex) {
          add(p00, p01, p11);
        } else if (p01 == kNoIndex) {
          add(p00, p11, p10);
        } else {
          add(p01, p11, p10);
        }
      }
  };
  std::vector<Triangle> tris;
  const uint32_t block_rows = g.rows > 0 ? g.rows - 1 : 0;
  const size_t row_pieces = piecesFor(parallel, size_t(block_rows) * g.cols, kCellsPerPiece);
  if (row_pieces == 1) {
    Piece all;
    reserveHuge(all.tris, P.size() * 2);
    blockRows(0, block_rows, all);
    tris = std::move(all.tris);
    st.candidates = all.candidates;
    st.rejected_long = all.rejected_long;
  } else {
    std::vector<Piece> pieces(row_pieces);
    forPieces(parallel, row_pieces, [&](size_t k) {
      const auto [r0, r1] = pieceRange(block_rows, row_pieces, k);
      pieces[k].tris.reserve(P.size() * 2 / row_pieces + 16);
      blockRows(static_cast<uint32_t>(r0), static_cast<uint32_t>(r1), pieces[k]);
    });
    size_t total = 0;
    for (const Piece& piece : pieces) total += piece.tris.size();
    reserveHuge(tris, total);
    for (Piece& piece : pieces) {
      tris.insert(tris.end(), piece.tris.begin(), piece.tris.end());
      std::vector<Triangle>().swap(piece.tris);
      st.candidates += piece.candidates;
      st.rejected_long += piece.rejected_long;
    }
  }
  const size_t tri_pieces = piecesFor(parallel, tris.size(), kCellsPerPiece);
  auto forTriangles = [&](auto&& f) {  // f(begin, end, piece)
    forPieces(parallel, tri_pieces, [&](size_t k) {
      const auto [b, e] = pieceRange(tris.size(), tri_pieces, k);
      f(b, e, k);
    });
  };

  // Orientation: one winding for the whole grid, the one facing the sensor for most triangles.
  if (scan.sensor.known()) {
    std::vector<double> facing(tris.size());  // cos(normal, toward sensor)
    std::vector<int64_t> votes(tri_pieces, 0);
    forTriangles([&](size_t b, size_t e, size_t k) {
      for (size_t i = b; i < e; ++i) {
        const Triangle& t = tris[i];
        const Vec3 n = triangleNormal(P[t[0]], P[t[1]], P[t[2]]);
        const Vec3 centroid = (P[t[0]] + P[t[1]] + P[t[2]]) / 3.0;
        facing[i] = -dot(n, scan.sensor.beam(centroid));
        votes[k] += facing[i] > 0 ? 1 : (facing[i] < 0 ? -1 : 0);
      }
    });
    int64_t vote = 0;
    for (const int64_t v : votes) vote += v;
    st.flipped = vote < 0;
    const double min_cos = std::cos(o.max_beam_angle_deg * std::numbers::pi / 180.0);
    // Flipped or not, a triangle too oblique to the beam is rejected (its corners: gaps).
    std::vector<uint64_t> oblique(tri_pieces, 0);
    forTriangles([&](size_t b, size_t e, size_t k) {
      for (size_t i = b; i < e; ++i) {
        if (st.flipped) {
          std::swap(tris[i][1], tris[i][2]);
          facing[i] = -facing[i];
        }
        if (facing[i] < min_cos) {
          ++oblique[k];
          for (const uint32_t v : tris[i]) mark(v);
        }
      }
    });
    size_t kept = 0;
    for (size_t i = 0; i < tris.size(); ++i)
      if (!(facing[i] < min_cos)) tris[kept++] = tris[i];
    tris.resize(kept);
    for (const uint64_t n : oblique) st.rejected_oblique += n;
  }

  // Vertex-manifold: drop fans, tie-break by grid order (the triangles' order here).
  std::vector<uint8_t> alive(tris.size(), 1);
  std::vector<uint32_t> rank(tris.size());
  for (size_t i = 0; i < tris.size(); ++i) rank[i] = static_cast<uint32_t>(i);
  st.dropped_bow_tie = dropBowTieFans(scan.vertexCount(), tris, alive, rank, gap, parallel);
  // Compacted in place and moved (a second array of triangles would be memory first touched).
  size_t kept = 0;
  for (size_t i = 0; i < tris.size(); ++i)
    if (alive[i]) tris[kept++] = tris[i];
  tris.resize(kept);
  scan.triangles = std::move(tris);
  // Every cell its own vertex: the blocks tile the grid (a cylinder, if wrapped) and every
  // triangle is wound alike in it, so no edge of these triangles, or of any subset of them, has a
  // third face, two faces wound alike or a duplicate, and no fan closes around a vertex that
  // has faces outside it.
  std::vector<uint8_t> seen(P.size(), 0);
  scan.grid_manifold = true;
  for (const uint32_t v : g.cell_vertex) {
    if (v == kNoIndex) continue;
    if (v >= seen.size() || seen[v]) {
      scan.grid_manifold = false;
      break;
    }
    seen[v] = 1;
  }
  if (stats_out) *stats_out = st;
  return Status::ok();
}

}  // namespace meshfuse
