#include "meshfuse/scan/range_grid_triangulation.h"
#include "meshfuse/common/huge_pages.h"
#include "meshfuse/common/parallel_for.h"

#include <algorithm>
#include <atomic>
#include <bit>
#include <cmath>
#include <memory>
#include <numbers>
#include <span>

#include "meshfuse/geometry/triangle_geometry.h"
#include "meshfuse/mesh/fan_repair.h"

namespace meshfuse {

namespace {

// Work per piece when the triangulation runs in parallel (RangeGridOptions::parallel).
constexpr size_t kCellsPerPiece = 1 << 16;
// A median keeps the sign, exponent and top 12 mantissa bits of the exact one: what a
// histogram of 2^12 bins per binary order of magnitude finds in one pass.
constexpr int kMedianDroppedBits = 52 - 12;

uint64_t medianKey(double v) { return std::bit_cast<uint64_t>(v) >> kMedianDroppedBits; }
double medianOfKey(uint64_t key) { return std::bit_cast<double>(key << kMedianDroppedBits); }
double truncatedMedian(double v) { return medianOfKey(medianKey(v)); }

// The truncated median of non-negative doubles added one by one, in bounded memory.
class MedianHistogram {
 public:
  void add(double v) {
    const uint64_t key = medianKey(v);
    auto& bins = high_[key >> 12];
    if (!bins) bins = std::make_unique<uint64_t[]>(4096);  // zeroed
    ++bins[key & 4095];
    ++count_;
  }
  void merge(const MedianHistogram& o) {
    for (size_t h = 0; h < high_.size(); ++h) {
      if (!o.high_[h]) continue;
      auto& bins = high_[h];
      if (!bins) bins = std::make_unique<uint64_t[]>(4096);
      for (size_t l = 0; l < 4096; ++l) bins[l] += o.high_[h][l];
    }
    count_ += o.count_;
  }
  // The bin of the (count / 2)-th smallest value (0-based), as nth_element finds it.
  double median() const {
    if (count_ == 0) return 0;
    const uint64_t k = count_ / 2;
    uint64_t below = 0;
    for (size_t h = 0; h < high_.size(); ++h) {
      if (!high_[h]) continue;
      for (size_t l = 0; l < 4096; ++l) {
        below += high_[h][l];
        if (below > k) return medianOfKey((uint64_t(h) << 12) | l);
      }
    }
    return 0;  // not reached
  }

 private:
  std::vector<std::unique_ptr<uint64_t[]>> high_ = std::vector<std::unique_ptr<uint64_t[]>>(4096);
  uint64_t count_ = 0;
};

// The angle between the beams from `origin` to two points.
double beamAngle(const Vec3& origin, const Vec3& a, const Vec3& b) {
  const Vec3 du = a - origin, dv = b - origin;
  return std::atan2(norm(cross(du, dv)), dot(du, dv));
}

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
  return truncatedMedian(d[d.size() / 2]);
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
                            out.push_back(beamAngle(origin, scan.positions[u], scan.positions[v]));
                          });
                        });
}

// Does the scan cover the full circle: are the beams of the last and the first column as close
// as those of neighbouring columns (median over the rows where both have a point)? `angles`:
// those rows' angles between the two beams (reordered).
bool coversFullCircle(uint32_t cols, std::vector<double>& angles, double step) {
  if (cols < 3 || !(step > 0)) return false;
  if (angles.size() < 3) return false;
  std::nth_element(angles.begin(), angles.begin() + angles.size() / 2, angles.end());
  return angles[angles.size() / 2] < 1.5 * step;
}

// What decides a block's triangles, and how blocks are laid out. A grid is walked in block
// lines along its major axis (rows, or columns for a column-major grid); block (i, j) joins
// lines i and i + 1 of the major axis, j and j + 1 of the minor one.
struct GridRules {
  uint32_t cols = 0, rows = 0;
  bool column_major = false;
  bool wrapped = false;  // the blocks between the last and the first column exist
  bool by_range = false;
  double max_edge2 = 0, per_range = 0;
  Vec3 origin;
  Sensor sensor;
  double min_cos = 0;
  uint32_t band_cells = 1u << 20;

  uint32_t majorCount() const { return column_major ? cols : rows; }
  uint32_t minorCount() const { return column_major ? rows : cols; }
  uint32_t blockLines() const {
    const uint32_t m = majorCount();
    return m == 0 ? 0 : (wrapped && column_major ? m : m - 1);
  }
  uint32_t blocksPerLine() const {
    const uint32_t m = minorCount();
    return m == 0 ? 0 : (wrapped && !column_major ? m : m - 1);
  }
  // Block lines per band (all of them for a row-major grid).
  uint32_t bandLines() const {
    return column_major ? rangeGridBandColumns(rows, band_cells)
                        : std::max<uint32_t>(blockLines(), 1);
  }
};

struct CandidateCounts {
  uint64_t candidates = 0, rejected_long = 0;
};

// The candidate triangles of block line i, counter-clockwise in (col, row) grid space, in block
// order: add(a, b, c). cell(major, minor): the vertex there or kNoIndex; pos(v): its position;
// mark(v): v's ring may be open (the corners of a block yielding fewer than two triangles).
template <typename Cell, typename Pos, typename Add, typename Mark>
void blockLine(const GridRules& R, uint32_t i, const Cell& cell, const Pos& pos, CandidateCounts& n,
               Add&& add, Mark&& mark) {
  const uint32_t major = R.majorCount(), minor = R.minorCount(), blocks = R.blocksPerLine();
  const uint32_t in = i + 1 == major ? 0 : i + 1;
  auto edgesOk = [&](uint32_t a, uint32_t b, uint32_t c) {
    ++n.candidates;
    const Vec3 &pa = pos(a), &pb = pos(b), &pc = pos(c);
    double limit2 = R.max_edge2;
    if (R.by_range) {
      const double range =
          std::max({distance(pa, R.origin), distance(pb, R.origin), distance(pc, R.origin)});
      limit2 = R.per_range * range * R.per_range * range;
    }
    if (squaredDistance(pa, pb) > limit2 || squaredDistance(pb, pc) > limit2 ||
        squaredDistance(pc, pa) > limit2) {
      ++n.rejected_long;
      return false;
    }
    return true;
  };
  for (uint32_t j = 0; j < blocks; ++j) {
    const uint32_t jn = j + 1 == minor ? 0 : j + 1;
    uint32_t p00, p01, p10, p11;  // (row, col), (row, col + 1), (row + 1, col), (row + 1, col + 1)
    if (R.column_major) {
      p00 = cell(i, j), p01 = cell(in, j), p10 = cell(i, jn), p11 = cell(in, jn);
    } else {
      p00 = cell(i, j), p01 = cell(i, jn), p10 = cell(in, j), p11 = cell(in, jn);
    }
    const int present =
        (p00 != kNoIndex) + (p01 != kNoIndex) + (p10 != kNoIndex) + (p11 != kNoIndex);
    auto markCorners = [&] {
      for (const uint32_t p : {p00, p01, p10, p11})
        if (p != kNoIndex) mark(p);
    };
    if (present < 4) markCorners();
    if (present < 3) continue;
    auto addIfOk = [&](uint32_t a, uint32_t b, uint32_t c) {
      if (edgesOk(a, b, c)) {
        add(a, b, c);
      } else {
        markCorners();
      }
    };
    if (present == 4) {
      if (squaredDistance(pos(p00), pos(p11)) <= squaredDistance(pos(p01), pos(p10))) {
        addIfOk(p00, p01, p11);
        addIfOk(p00, p11, p10);
      } else {
        addIfOk(p00, p01, p10);
        addIfOk(p01, p11, p10);
      }
    } else if (p11 == kNoIndex) {
      addIfOk(p00, p01, p10);
    } else if (p10 == kNoIndex) {
      addIfOk(p00, p01, p11);
    } else if (p01 == kNoIndex) {
      addIfOk(p00, p11, p10);
    } else {
      addIfOk(p01, p11, p10);
    }
  }
}

// cos(normal, toward the sensor) of a candidate, as wound in grid space.
template <typename Pos>
double facingOf(const GridRules& R, const Triangle& t, const Pos& pos) {
  const Vec3 &a = pos(t[0]), &b = pos(t[1]), &c = pos(t[2]);
  const Vec3 n = triangleNormal(a, b, c);
  const Vec3 centroid = (a + b + c) / 3.0;
  return -dot(n, R.sensor.beam(centroid));
}
int vote(double facing) { return facing > 0 ? 1 : (facing < 0 ? -1 : 0); }

// Candidates of block lines [i0, i1), in order, in pieces of lines; line_begin[i - i0]: the
// index of line i's first candidate (i1 - i0 + 1 entries).
template <typename Cell, typename Pos, typename Mark>
void candidates(const GridRules& R, uint32_t i0, uint32_t i1, const Cell& cell, const Pos& pos,
                Mark&& mark, const ParallelFor& parallel, std::vector<Triangle>& tris,
                std::vector<size_t>& line_begin, CandidateCounts& counts, size_t expected) {
  const uint32_t lines = i1 - i0;
  const size_t pieces =
      piecesFor(parallel, size_t(lines) * std::max<uint32_t>(R.blocksPerLine(), 1), kCellsPerPiece);
  line_begin.assign(size_t(lines) + 1, 0);
  tris.clear();
  if (pieces == 1) {
    reserveHuge(tris, expected);
    for (uint32_t i = i0; i < i1; ++i) {
      line_begin[i - i0] = tris.size();
      blockLine(
          R, i, cell, pos, counts,
          [&](uint32_t a, uint32_t b, uint32_t c) {
            tris.push_back({a, b, c});
          },
          mark);
    }
    line_begin[lines] = tris.size();
    return;
  }
  struct Piece {
    std::vector<Triangle> tris;
    std::vector<size_t> line_size;
    CandidateCounts counts;
  };
  std::vector<Piece> part(pieces);
  forPieces(parallel, pieces, [&](size_t k) {
    const auto [a, b] = pieceRange(lines, pieces, k);
    Piece& p = part[k];
    p.tris.reserve(expected / pieces + 16);
    for (size_t i = a; i < b; ++i) {
      const size_t before = p.tris.size();
      blockLine(
          R, static_cast<uint32_t>(i0 + i), cell, pos, p.counts,
          [&](uint32_t x, uint32_t y, uint32_t z) {
            p.tris.push_back({x, y, z});
          },
          mark);
      p.line_size.push_back(p.tris.size() - before);
    }
  });
  size_t total = 0;
  for (const Piece& p : part) total += p.tris.size();
  reserveHuge(tris, total);
  size_t line = 0;
  for (Piece& p : part) {
    for (const size_t n : p.line_size) {
      line_begin[line + 1] = line_begin[line] + n;
      ++line;
    }
    tris.insert(tris.end(), p.tris.begin(), p.tris.end());
    std::vector<Triangle>().swap(p.tris);
    counts.candidates += p.counts.candidates;
    counts.rejected_long += p.counts.rejected_long;
  }
}

// Flips (if `flipped`) and beam-tests candidates [b, e) of `tris`: alive[i] = 0 for a rejected
// one, whose corners are marked. Returns the number rejected.
template <typename Pos, typename Mark>
uint64_t orientAndTest(const GridRules& R, bool flipped, std::span<Triangle> tris,
                       std::span<uint8_t> alive, const Pos& pos, Mark&& mark,
                       const ParallelFor& parallel) {
  const size_t pieces = piecesFor(parallel, tris.size(), kCellsPerPiece);
  std::vector<uint64_t> oblique(pieces, 0);
  forPieces(parallel, pieces, [&](size_t k) {
    const auto [b, e] = pieceRange(tris.size(), pieces, k);
    for (size_t i = b; i < e; ++i) {
      double facing = facingOf(R, tris[i], pos);
      if (flipped) {
        std::swap(tris[i][1], tris[i][2]);
        facing = -facing;
      }
      alive[i] = !(facing < R.min_cos);
      if (!alive[i]) {
        ++oblique[k];
        for (const uint32_t v : tris[i]) mark(v);
      }
    }
  });
  uint64_t n = 0;
  for (const uint64_t o : oblique) n += o;
  return n;
}

// A band's repair: faces = [context, band), the first `context` frozen (final faces next to
// the band), in `slots` vertex numbers; only_at marks the band's vertices whose ring may be
// open. Returns the faces dropped.
uint64_t repairBand(uint32_t slots, std::span<const Triangle> faces, size_t context,
                    std::span<uint8_t> alive, std::span<const uint8_t> only_at,
                    const ParallelFor& parallel) {
  std::vector<uint32_t> rank(faces.size());
  for (size_t i = 0; i < rank.size(); ++i) rank[i] = static_cast<uint32_t>(i);
  std::vector<uint8_t> frozen;
  if (context > 0) {
    frozen.assign(faces.size(), 0);
    std::fill(frozen.begin(), frozen.begin() + static_cast<std::ptrdiff_t>(context), 1);
  }
  return dropBowTieFans(slots, faces, alive, rank, only_at, parallel, frozen);
}

GridRules rulesFor(uint32_t cols, uint32_t rows, bool column_major, const Sensor& sensor,
                   const RangeGridOptions& o, RangeGridStats& st) {
  GridRules R;
  R.cols = cols;
  R.rows = rows;
  R.column_major = column_major;
  R.sensor = sensor;
  R.origin = sensor.position;
  const bool point_sensor = sensor.kind == SensorKind::kViewpoint;
  R.by_range = o.max_edge <= 0 && point_sensor;
  st.max_edge =
      o.max_edge > 0 ? o.max_edge : (R.by_range ? 0 : o.max_edge_factor * st.median_spacing);
  R.max_edge2 = st.max_edge * st.max_edge;
  R.per_range = o.max_edge_factor * st.angular_step;
  R.min_cos = std::cos(o.max_beam_angle_deg * std::numbers::pi / 180.0);
  R.band_cells = o.band_cells;
  return R;
}

}  // namespace

uint32_t rangeGridBandColumns(uint32_t rows, uint32_t band_cells) {
  return std::max<uint32_t>(1, band_cells / std::max<uint32_t>(rows, 1));
}

Status triangulateRangeGrid(ScanMesh& scan, const RangeGridOptions& o, RangeGridStats* stats_out) {
  if (!scan.grid) return Status::invalid(scan.file + ": no range grid to triangulate");
  const RangeGrid& g = *scan.grid;
  const ParallelFor& parallel = o.parallel;
  RangeGridStats st;
  st.median_spacing = medianNeighbourSpacing(scan, g, parallel);
  const bool point_sensor = scan.sensor.kind == SensorKind::kViewpoint;
  const Vec3 origin = scan.sensor.position;
  if (point_sensor) st.angular_step = medianAngularStep(scan, g, origin, parallel);
  GridRules R = rulesFor(g.cols, g.rows, g.column_major, scan.sensor, o, st);
  const auto& P = scan.positions;
  if (point_sensor && o.wrap && g.cols >= 3) {
    std::vector<double> angles;
    for (uint32_t r = 0; r < g.rows; ++r) {
      const uint32_t u = g.at(r, g.cols - 1), v = g.at(r, 0);
      if (u != kNoIndex && v != kNoIndex) angles.push_back(beamAngle(origin, P[u], P[v]));
    }
    st.wrapped = coversFullCircle(g.cols, angles, st.angular_step);
  }
  R.wrapped = st.wrapped;

  // `gap`: the vertices whose ring of triangles may be open (only these can be bow-ties,
  // checked below). A vertex all of whose grid blocks (up to four) yield their two triangles
  // lies inside a fully triangulated square of blocks, or on its straight outer side, so its
  // faces form one fan. Marked: the corners of every block yielding fewer, and the corners of
  // triangles rejected later. (Pieces share their boundary line's vertices: the marks are
  // atomic stores of the same value.)
  std::vector<uint8_t> gap(P.size(), 0);
  auto mark = [&gap](uint32_t v) {
    std::atomic_ref<uint8_t>(gap[v]).store(1, std::memory_order_relaxed);
  };
  auto cell = [&](uint32_t i, uint32_t j) { return g.column_major ? g.at(j, i) : g.at(i, j); };
  auto pos = [&P](uint32_t v) -> const Vec3& { return P[v]; };
  const uint32_t lines = R.blockLines();
  std::vector<Triangle> tris;
  std::vector<size_t> line_begin;
  CandidateCounts counts;
  candidates(R, 0, lines, cell, pos, mark, parallel, tris, line_begin, counts, P.size() * 2);
  st.candidates = counts.candidates;
  st.rejected_long = counts.rejected_long;

  // Orientation: one winding for the whole grid, the one facing the sensor for most triangles.
  std::vector<uint8_t> alive(tris.size(), 1);
  if (scan.sensor.known()) {
    const size_t pieces = piecesFor(parallel, tris.size(), kCellsPerPiece);
    std::vector<int64_t> votes(pieces, 0);
    forPieces(parallel, pieces, [&](size_t k) {
      const auto [b, e] = pieceRange(tris.size(), pieces, k);
      for (size_t i = b; i < e; ++i) votes[k] += vote(facingOf(R, tris[i], pos));
    });
    int64_t sum = 0;
    for (const int64_t v : votes) sum += v;
    st.flipped = sum < 0;
    // Flipped or not, a triangle too oblique to the beam is rejected (its corners: gaps).
    st.rejected_oblique = orientAndTest(R, st.flipped, tris, alive, pos, mark, parallel);
  }

  // Vertex-manifold, band by band: drop fans, tie-break by grid order (the triangles' order).
  const uint32_t band_lines = R.bandLines();
  for (uint32_t i0 = 0; i0 < lines; i0 += band_lines) {
    const uint32_t i1 = std::min(lines, i0 + band_lines);
    const size_t b = line_begin[i0], e = line_begin[i1];
    const size_t cb = i0 > 0 ? line_begin[i0 - 1] : b;  // the block line before: final
    // The band closing a full circle meets block line 0 too (if not next to it already).
    const bool closing = R.wrapped && R.column_major && i1 == lines && i0 > 1;
    if (!closing) {
      st.dropped_bow_tie += repairBand(scan.vertexCount(), std::span(tris).subspan(cb, e - cb),
                                       b - cb, std::span(alive).subspan(cb, e - cb), gap, parallel);
      continue;
    }
    std::vector<Triangle> faces;
    std::vector<uint8_t> live;
    for (size_t f = 0; f < line_begin[1]; ++f)
      if (alive[f]) faces.push_back(tris[f]);
    for (size_t f = cb; f < b; ++f)
      if (alive[f]) faces.push_back(tris[f]);
    const size_t context = faces.size();
    live.assign(context, 1);
    faces.insert(faces.end(), tris.begin() + static_cast<std::ptrdiff_t>(b),
                 tris.begin() + static_cast<std::ptrdiff_t>(e));
    live.insert(live.end(), alive.begin() + static_cast<std::ptrdiff_t>(b),
                alive.begin() + static_cast<std::ptrdiff_t>(e));
    st.dropped_bow_tie += repairBand(scan.vertexCount(), faces, context, live, gap, parallel);
    std::copy(live.begin() + static_cast<std::ptrdiff_t>(context), live.end(),
              alive.begin() + static_cast<std::ptrdiff_t>(b));
  }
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

namespace {

// Columns of a GridColumnSource in memory: a few disjoint ranges (a band's, and for a full
// circle the first or the last columns), looked up by column and by vertex number. Slots number
// the window's vertices: range after range, points in order.
class Window {
 public:
  explicit Window(uint32_t rows) : rows_(rows) {}
  Status add(GridColumnSource& source, uint32_t c0, uint32_t c1) {
    if (c0 >= c1) return Status::ok();
    for (const GridColumns& p : parts_)
      if (c0 < p.c1 && p.c0 < c1) {  // overlaps: read what is not there yet
        const uint32_t p0 = p.c0, p1 = p.c1;  // (adding parts moves them)
        if (c0 < p0) MESHFUSE_RETURN_IF_ERROR(add(source, c0, p0));
        if (p1 < c1) MESHFUSE_RETURN_IF_ERROR(add(source, p1, c1));
        return Status::ok();
      }
    GridColumns cols;
    MESHFUSE_RETURN_IF_ERROR(source.read(c0, c1, cols));
    base_.push_back(slots_);
    slots_ += static_cast<uint32_t>(cols.positions.size());
    parts_.push_back(std::move(cols));
    return Status::ok();
  }
  // The vertex at (column c, row r), or kNoIndex; c must be in the window.
  uint32_t cell(uint32_t c, uint32_t r) const {
    for (const GridColumns& p : parts_)
      if (c >= p.c0 && c < p.c1) {
        const uint32_t v = p.cell[size_t(c - p.c0) * rows_ + r];
        return v == kNoIndex ? kNoIndex : p.first_vertex + v;
      }
    return kNoIndex;
  }
  uint32_t slot(uint32_t v) const {
    for (size_t k = 0; k < parts_.size(); ++k) {
      const GridColumns& p = parts_[k];
      if (v >= p.first_vertex && v - p.first_vertex < p.positions.size())
        return base_[k] + (v - p.first_vertex);
    }
    return kNoIndex;
  }
  const Vec3& pos(uint32_t v) const {
    for (const GridColumns& p : parts_)
      if (v >= p.first_vertex && v - p.first_vertex < p.positions.size())
        return p.positions[v - p.first_vertex];
    return parts_.front().positions.front();  // not reached for a vertex of the window
  }
  uint32_t slots() const { return slots_; }
  std::vector<GridColumns>& parts() { return parts_; }

 private:
  uint32_t rows_;
  std::vector<GridColumns> parts_;
  std::vector<uint32_t> base_;
  uint32_t slots_ = 0;
};

// One band of block lines [i0, i1) once repaired: its final faces (scan vertex numbers).
struct Band {
  uint32_t i0 = 0, i1 = 0;
  uint64_t first_face = 0;  // the scan's number of kept[0]
  uint64_t kept_count = 0;
  std::vector<Triangle> repaired_first, repaired_last;  // of the first / last block line
  std::vector<Triangle> kept;  // all, zero-area faces dropped (until the band's piece is out)
  std::vector<Triangle> kept_first, kept_last;  // of kept: the first / last block line's
};

}  // namespace

Result<StreamedGrid> triangulateRangeGridStream(GridColumnSource& source, const Sensor& sensor,
                                                const RangeGridOptions& o,
                                                const GridStreamSink& sink) {
  const uint32_t cols = source.cols(), rows = source.rows();
  const ParallelFor& parallel = o.parallel;
  StreamedGrid out;
  RangeGridStats& st = out.stats;
  out.vertices = source.firstVertex(cols);
  const uint32_t band = rangeGridBandColumns(rows, o.band_cells);
  const bool point_sensor = sensor.kind == SensorKind::kViewpoint;
  const Vec3 origin = sensor.position;

  // Pass 1: the medians (histograms, by pieces of columns) and the full circle.
  {
    MedianHistogram spacing, angle;
    std::vector<Vec3> first(rows), last(rows);
    std::vector<uint8_t> has_first(rows, 0), has_last(rows, 0);
    for (uint32_t c0 = 0; c0 < cols; c0 += band) {
      const uint32_t c1 = std::min(cols, c0 + band);
      GridColumns g;
      MESHFUSE_RETURN_IF_ERROR(source.read(c0, std::min(c1 + 1, cols), g));
      auto at = [&](uint32_t c, uint32_t r) { return g.cell[size_t(c - c0) * rows + r]; };
      const size_t pieces = piecesFor(parallel, size_t(c1 - c0) * rows, kCellsPerPiece);
      std::vector<MedianHistogram> ps(pieces), pa(pieces);
      forPieces(parallel, pieces, [&](size_t k) {
        const auto [a, b] = pieceRange(c1 - c0, pieces, k);
        for (auto c = static_cast<uint32_t>(c0 + a); c < c0 + b; ++c)
          for (uint32_t r = 0; r < rows; ++r) {
            const uint32_t v = at(c, r);
            if (v == kNoIndex) continue;
            const Vec3& p = g.positions[v];
            auto pair = [&](uint32_t w) {
              if (w == kNoIndex) return;
              ps[k].add(distance(p, g.positions[w]));
              if (point_sensor) pa[k].add(beamAngle(origin, p, g.positions[w]));
            };
            if (c + 1 < cols) pair(at(c + 1, r));
            if (r + 1 < rows) pair(at(c, r + 1));
          }
      });
      for (size_t k = 0; k < pieces; ++k) {
        spacing.merge(ps[k]);
        angle.merge(pa[k]);
      }
      for (uint32_t r = 0; r < rows; ++r) {
        if (c0 == 0 && at(0, r) != kNoIndex) first[r] = g.positions[at(0, r)], has_first[r] = 1;
        if (c1 == cols && at(cols - 1, r) != kNoIndex)
          last[r] = g.positions[at(cols - 1, r)], has_last[r] = 1;
      }
    }
    st.median_spacing = spacing.median();
    if (point_sensor) st.angular_step = angle.median();
    if (point_sensor && o.wrap && cols >= 3) {
      std::vector<double> angles;
      for (uint32_t r = 0; r < rows; ++r)
        if (has_first[r] && has_last[r]) angles.push_back(beamAngle(origin, last[r], first[r]));
      st.wrapped = coversFullCircle(cols, angles, st.angular_step);
    }
  }
  GridRules R = rulesFor(cols, rows, true, sensor, o, st);
  R.wrapped = st.wrapped;
  const uint32_t lines = R.blockLines();
  auto noMark = [](uint32_t) {};
  // The columns block lines [i0, i1) need (and more).
  auto bandWindow = [&](Window& w, uint32_t c0, uint32_t c1, bool circle) -> Status {
    MESHFUSE_RETURN_IF_ERROR(w.add(source, c0, std::min(c1, cols)));
    if (circle && R.wrapped) {
      MESHFUSE_RETURN_IF_ERROR(w.add(source, 0, std::min<uint32_t>(2, cols)));
      MESHFUSE_RETURN_IF_ERROR(w.add(source, cols - 1, cols));
    }
    return Status::ok();
  };

  // Pass 2: the winding vote, and the sample.
  {
    const uint64_t stride = std::max<uint64_t>(1, uint64_t{out.vertices} * 2 / 65536);
    ScanMesh sample;
    int64_t votes = 0;
    uint64_t seen = 0;
    std::vector<Triangle> tris;
    std::vector<size_t> line_begin;
    for (uint32_t i0 = 0; i0 < lines; i0 += band) {
      const uint32_t i1 = std::min(lines, i0 + band);
      Window w(rows);
      MESHFUSE_RETURN_IF_ERROR(bandWindow(w, i0, i1 + 1, i1 == cols));
      auto cell = [&w](uint32_t i, uint32_t j) { return w.cell(i, j); };
      auto pos = [&w](uint32_t v) -> const Vec3& { return w.pos(v); };
      CandidateCounts unused;
      candidates(R, i0, i1, cell, pos, noMark, parallel, tris, line_begin, unused,
                 size_t(i1 - i0) * rows * 2);
      if (sensor.known())
        for (const Triangle& t : tris) votes += vote(facingOf(R, t, pos));
      for (const Triangle& t : tris) {
        if (seen++ % stride != 0) continue;
        const auto v = sample.vertexCount();
        for (const uint32_t c : t) sample.positions.push_back(w.pos(c));
        sample.triangles.push_back({v, v + 1, v + 2});
      }
    }
    st.flipped = sensor.known() && votes < 0;
    if (sink.sampled) MESHFUSE_RETURN_IF_ERROR(sink.sampled(sample, static_cast<double>(stride)));
  }

  // Pass 3: band by band, repaired next to the bands before; a band's piece goes out once the
  // bands on both sides of it are repaired (for the degrees of its vertices).
  const uint32_t bands = lines == 0 ? 0 : (lines + band - 1) / band;
  std::vector<std::unique_ptr<Band>> held(bands);
  auto emit = [&](uint32_t k) -> Status {
    Band& b = *held[k];
    // Faces that may touch the piece's vertices, in the scan's order: those of the band, of
    // the block lines next to it and, for a full circle, of the first and last block lines.
    struct Segment {
      const std::vector<Triangle>* faces;
      uint64_t first;  // the scan's number of (*faces)[0]
    };
    std::vector<Segment> segs;
    auto want = [&](uint32_t j, bool first_line, bool last_line) {
      if (j >= bands || !held[j]) return;
      const Band& h = *held[j];
      if (j == k) {
        segs.push_back({&h.kept, h.first_face});
        return;
      }
      if (first_line && !h.kept_first.empty()) segs.push_back({&h.kept_first, h.first_face});
      if (last_line && !h.kept_last.empty())
        segs.push_back({&h.kept_last, h.first_face + h.kept_count - h.kept_last.size()});
    };
    want(k, false, false);
    if (k > 0) want(k - 1, false, true);
    if (k + 1 < bands) want(k + 1, true, false);
    if (R.wrapped && bands > 1) {
      if (k != 0) want(0, true, false);
      if (k != bands - 1) want(bands - 1, false, true);
    }
    std::sort(segs.begin(), segs.end(),
              [](const Segment& x, const Segment& y) { return x.first < y.first; });
    // A band of one block line gives the same line twice.
    segs.erase(std::unique(segs.begin(), segs.end(),
                           [](const Segment& x, const Segment& y) { return x.first == y.first; }),
               segs.end());
    Window w(rows);
    MESHFUSE_RETURN_IF_ERROR(bandWindow(w, b.i0 > 0 ? b.i0 - 1 : 0, b.i1 + 2, true));
    ScanPiece piece;
    piece.index = k;
    piece.first_face = b.first_face;
    piece.degree.assign(w.slots(), 0);
    piece.first_face_of.assign(w.slots(), Triangle{kNoIndex, kNoIndex, kNoIndex});
    auto slotsOf = [&](const Triangle& t) -> Result<Triangle> {
      Triangle s{w.slot(t[0]), w.slot(t[1]), w.slot(t[2])};
      if (s[0] == kNoIndex || s[1] == kNoIndex || s[2] == kNoIndex)
        return Status::internal("range grid stream: a face beyond its band's window");
      return s;
    };
    for (const Segment& seg : segs)
      for (const Triangle& face : *seg.faces) {
        auto t = slotsOf(face);
        if (!t.isOk()) return t.status();
        for (const uint32_t v : *t) {
          ++piece.degree[v];
          if (piece.first_face_of[v][0] == kNoIndex) piece.first_face_of[v] = *t;
        }
      }
    piece.mesh.triangles.reserve(b.kept.size());
    for (const Triangle& t : b.kept) {
      auto s = slotsOf(t);
      if (!s.isOk()) return s.status();
      piece.mesh.triangles.push_back(*s);
    }
    ScanMesh& m = piece.mesh;
    m.positions.reserve(w.slots());
    m.source_index.reserve(w.slots());
    piece.vertex.reserve(w.slots());
    for (GridColumns& p : w.parts()) {
      for (uint32_t v = 0; v < p.positions.size(); ++v) piece.vertex.push_back(p.first_vertex + v);
      m.positions.insert(m.positions.end(), p.positions.begin(), p.positions.end());
      m.source_index.insert(m.source_index.end(), p.source.begin(), p.source.end());
      if (m.attributes.empty()) {
        m.attributes = std::move(p.attributes);
      } else {
        for (size_t a = 0; a < m.attributes.size(); ++a)
          m.attributes[a].bytes.insert(m.attributes[a].bytes.end(), p.attributes[a].bytes.begin(),
                                       p.attributes[a].bytes.end());
      }
      p = GridColumns{};
    }
    std::vector<Triangle>().swap(b.kept);
    return sink.piece(std::move(piece));
  };

  uint64_t next_face = 0;
  std::vector<Triangle> tris, faces;
  std::vector<size_t> line_begin;
  std::vector<uint8_t> alive, live;
  for (uint32_t k = 0; k < bands; ++k) {
    auto b = std::make_unique<Band>();
    b->i0 = k * band;
    b->i1 = std::min(lines, b->i0 + band);
    const uint32_t i0 = b->i0, i1 = b->i1;
    const bool closing = R.wrapped && i1 == lines && i0 > 1;
    Window w(rows);
    MESHFUSE_RETURN_IF_ERROR(bandWindow(w, i0 > 0 ? i0 - 1 : 0, i1 + 1, i1 == cols));
    auto cell = [&w](uint32_t i, uint32_t j) { return w.cell(i, j); };
    auto pos = [&w](uint32_t v) -> const Vec3& { return w.pos(v); };
    std::vector<uint8_t> gap(w.slots(), 0);
    auto mark = [&](uint32_t v) {
      std::atomic_ref<uint8_t>(gap[w.slot(v)]).store(1, std::memory_order_relaxed);
    };
    CandidateCounts counts;
    candidates(R, i0, i1, cell, pos, mark, parallel, tris, line_begin, counts,
               size_t(i1 - i0) * rows * 2);
    st.candidates += counts.candidates;
    st.rejected_long += counts.rejected_long;
    alive.assign(tris.size(), 1);
    if (sensor.known())
      st.rejected_oblique += orientAndTest(R, st.flipped, tris, alive, pos, mark, parallel);
    // The columns on the band's sides: their rings reach into other bands.
    for (uint32_t r = 0; r < rows; ++r)
      for (const uint32_t c : {i0, i1 == cols ? 0u : i1})
        if (const uint32_t v = w.cell(c, r); v != kNoIndex) mark(v);
    faces.clear();
    if (closing) faces = held[0]->repaired_first;
    if (k > 0)
      faces.insert(faces.end(), held[k - 1]->repaired_last.begin(),
                   held[k - 1]->repaired_last.end());
    const size_t context = faces.size();
    faces.insert(faces.end(), tris.begin(), tris.end());
    for (Triangle& t : faces)
      for (uint32_t& v : t) v = w.slot(v);
    live.assign(context, 1);
    live.insert(live.end(), alive.begin(), alive.end());
    st.dropped_bow_tie += repairBand(w.slots(), faces, context, live, gap, parallel);
    // Final: the band's faces, its first and last block line's, and those of non-zero area.
    const size_t first_end = line_begin[1], last_start = line_begin[i1 - i0 - 1];
    for (size_t i = 0; i < tris.size(); ++i) {
      if (!live[context + i]) continue;
      const Triangle& t = tris[i];
      if (i < first_end) b->repaired_first.push_back(t);
      if (i >= last_start) b->repaired_last.push_back(t);
      if (zeroArea(pos(t[0]), pos(t[1]), pos(t[2]))) {
        ++out.zero_area_dropped;
        continue;
      }
      b->kept.push_back(t);
      if (i < first_end) b->kept_first.push_back(t);
      if (i >= last_start) b->kept_last.push_back(t);
    }
    b->kept_count = b->kept.size();
    if (k > 0) std::vector<Triangle>().swap(b->repaired_first);  // only band 0's is used
    b->first_face = next_face;
    next_face += b->kept.size();
    held[k] = std::move(b);
    if (k > 0) std::vector<Triangle>().swap(held[k - 1]->repaired_last);  // used
    // Piece k - 1 is complete now, unless it is a full circle's first (it meets the last band).
    if (k > 0 && (k - 1 > 0 || !R.wrapped)) MESHFUSE_RETURN_IF_ERROR(emit(k - 1));
    // Band k - 2's lines served pieces k - 3 and k - 1, both out; but a full circle's first
    // piece, last out, still needs band 0 and band 1's first line.
    if (k >= 2 && (k - 2 > 0 || !R.wrapped)) {
      Band& old = *held[k - 2];
      std::vector<Triangle>().swap(old.kept_last);
      if (k - 2 != 1 || !R.wrapped) std::vector<Triangle>().swap(old.kept_first);
    }
  }
  if (bands > 0) MESHFUSE_RETURN_IF_ERROR(emit(bands - 1));
  if (bands > 1 && R.wrapped) MESHFUSE_RETURN_IF_ERROR(emit(0));
  out.triangles = next_face;
  return out;
}

}  // namespace meshfuse
