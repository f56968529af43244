#include "meshfuse/scan/range_grid_triangulation.h"
#include "meshfuse/common/huge_pages.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "meshfuse/geometry/triangle_geometry.h"
#include "meshfuse/mesh/fan_repair.h"

namespace meshfuse {

namespace {

double medianNeighbourSpacing(const ScanMesh& scan, const RangeGrid& g) {
  std::vector<double> d;
  d.reserve(scan.positions.size() * 2);
  for (uint32_t r = 0; r < g.rows; ++r)
    for (uint32_t c = 0; c < g.cols; ++c) {
      const uint32_t v = g.at(r, c);
      if (v == kNoIndex) continue;
      if (c + 1 < g.cols && g.at(r, c + 1) != kNoIndex)
        d.push_back(distance(scan.positions[v], scan.positions[g.at(r, c + 1)]));
      if (r + 1 < g.rows && g.at(r + 1, c) != kNoIndex)
        d.push_back(distance(scan.positions[v], scan.positions[g.at(r + 1, c)]));
    }
  if (d.empty()) return 0;
  std::nth_element(d.begin(), d.begin() + d.size() / 2, d.end());
  return d[d.size() / 2];
}

// Median angle between the beams of grid neighbours, for a scanner at `origin`.
double medianAngularStep(const ScanMesh& scan, const RangeGrid& g, const Vec3& origin) {
  std::vector<double> a;
  a.reserve(scan.positions.size() * 2);
  auto angle = [&](uint32_t u, uint32_t v) {
    const Vec3 du = scan.positions[u] - origin, dv = scan.positions[v] - origin;
    return std::atan2(norm(cross(du, dv)), dot(du, dv));
  };
  for (uint32_t r = 0; r < g.rows; ++r)
    for (uint32_t c = 0; c < g.cols; ++c) {
      const uint32_t v = g.at(r, c);
      if (v == kNoIndex) continue;
      if (c + 1 < g.cols && g.at(r, c + 1) != kNoIndex) a.push_back(angle(v, g.at(r, c + 1)));
      if (r + 1 < g.rows && g.at(r + 1, c) != kNoIndex) a.push_back(angle(v, g.at(r + 1, c)));
    }
  if (a.empty()) return 0;
  std::nth_element(a.begin(), a.begin() + a.size() / 2, a.end());
  return a[a.size() / 2];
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
  RangeGridStats st;
  st.median_spacing = medianNeighbourSpacing(scan, g);
  const bool point_sensor = scan.sensor.kind == SensorKind::kViewpoint;
  const Vec3 origin = scan.sensor.position;
  if (point_sensor) st.angular_step = medianAngularStep(scan, g, origin);
  // Fixed limit, or per triangle: factor x angular step x the farthest vertex's range.
  const bool by_range = o.max_edge <= 0 && point_sensor;
  st.max_edge =
      o.max_edge > 0 ? o.max_edge : (by_range ? 0 : o.max_edge_factor * st.median_spacing);
  const double max_edge2 = st.max_edge * st.max_edge;
  const double per_range = o.max_edge_factor * st.angular_step;
  const auto& P = scan.positions;
  st.wrapped = point_sensor && o.wrap && coversFullCircle(scan, g, origin, st.angular_step);

  // Candidate triangles, all counter-clockwise in (col, row) grid space.
  std::vector<Triangle> tris;
  reserveHuge(tris, P.size() * 2);
  auto edgesOk = [&](uint32_t a, uint32_t b, uint32_t c) {
    ++st.candidates;
    double limit2 = max_edge2;
    if (by_range) {
      const double range =
          std::max({distance(P[a], origin), distance(P[b], origin), distance(P[c], origin)});
      limit2 = per_range * range * per_range * range;
    }
    if (squaredDistance(P[a], P[b]) > limit2 || squaredDistance(P[b], P[c]) > limit2 ||
        squaredDistance(P[c], P[a]) > limit2) {
      ++st.rejected_long;
      return false;
    }
    return true;
  };
  // `gap`: the vertices whose ring of triangles may be open (only these can be bow-ties,
  // checked below). A vertex all of whose grid blocks (up to four) yield their two triangles
  // lies inside a fully triangulated square of blocks, or on its straight outer side, so its
  // faces form one fan. Marked: the corners of every block yielding fewer, and the corners of
  // triangles rejected later.
  std::vector<uint8_t> gap(P.size(), 0);
  const uint32_t last_block = st.wrapped ? g.cols : g.cols - 1;  // block c joins c and c + 1
  for (uint32_t r = 0; r + 1 < g.rows; ++r)
    for (uint32_t c = 0; c < last_block; ++c) {
      const uint32_t cn = c + 1 == g.cols ? 0 : c + 1;
      const uint32_t p00 = g.at(r, c), p01 = g.at(r, cn);
      const uint32_t p10 = g.at(r + 1, c), p11 = g.at(r + 1, cn);
      const int present =
          (p00 != kNoIndex) + (p01 != kNoIndex) + (p10 != kNoIndex) + (p11 != kNoIndex);
      auto markCorners = [&] {
        for (const uint32_t p : {p00, p01, p10, p11})
          if (p != kNoIndex) gap[p] = 1;
      };
      if (present < 4) markCorners();
      if (present < 3) continue;
      auto add = [&](uint32_t a, uint32_t b, uint32_t cc) {
        if (edgesOk(a, b, cc)) {
          tris.push_back({a, b, cc});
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

  // Orientation: one winding for the whole grid, the one facing the sensor for most triangles.
  std::vector<double> facing(tris.size(), 1.0);  // cos(normal, toward sensor)
  if (scan.sensor.known()) {
    int64_t votes = 0;
    for (size_t i = 0; i < tris.size(); ++i) {
      const Triangle& t = tris[i];
      const Vec3 n = triangleNormal(P[t[0]], P[t[1]], P[t[2]]);
      const Vec3 centroid = (P[t[0]] + P[t[1]] + P[t[2]]) / 3.0;
      facing[i] = -dot(n, scan.sensor.beam(centroid));
      votes += facing[i] > 0 ? 1 : (facing[i] < 0 ? -1 : 0);
    }
    if (votes < 0) {
      st.flipped = true;
      for (size_t i = 0; i < tris.size(); ++i) {
        std::swap(tris[i][1], tris[i][2]);
        facing[i] = -facing[i];
      }
    }
    const double min_cos = std::cos(o.max_beam_angle_deg * std::numbers::pi / 180.0);
    size_t kept = 0;
    for (size_t i = 0; i < tris.size(); ++i) {
      if (facing[i] < min_cos) {
        ++st.rejected_oblique;
        for (const uint32_t v : tris[i]) gap[v] = 1;
        continue;
      }
      tris[kept++] = tris[i];
    }
    tris.resize(kept);
  }

  // Vertex-manifold: drop fans, tie-break by grid order (the triangles' order here).
  std::vector<uint8_t> alive(tris.size(), 1);
  std::vector<uint32_t> rank(tris.size());
  for (size_t i = 0; i < tris.size(); ++i) rank[i] = static_cast<uint32_t>(i);
  st.dropped_bow_tie = dropBowTieFans(scan.vertexCount(), tris, alive, rank, gap);
  // Compacted in place and moved (a second array of triangles would be memory first touched).
  size_t kept = 0;
  for (size_t i = 0; i < tris.size(); ++i)
    if (alive[i]) tris[kept++] = tris[i];
  tris.resize(kept);
  scan.triangles = std::move(tris);
  if (stats_out) *stats_out = st;
  return Status::ok();
}

}  // namespace meshfuse
