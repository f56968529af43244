#include "meshfuse/eval/mesh_evaluation.h"

#include <algorithm>
#include <cmath>
#include <thread>
#include <tuple>
#include <unordered_map>

namespace meshfuse {

ErrorSummary summarizeErrors(std::vector<double> e) {
  ErrorSummary s;
  s.count = e.size();
  if (e.empty()) return s;
  double sum = 0, sq = 0;
  for (double x : e) {
    sum += x;
    sq += x * x;
  }
  s.mean = sum / static_cast<double>(e.size());
  s.rms = std::sqrt(sq / static_cast<double>(e.size()));
  const size_t k = std::min(e.size() - 1, e.size() * 95 / 100);
  std::nth_element(e.begin(), e.begin() + static_cast<std::ptrdiff_t>(k), e.end());
  s.p95 = e[k];
  s.max = *std::max_element(e.begin(), e.end());
  return s;
}

namespace {

enum Region : uint8_t { kUnused, kSingle, kOverlap };

struct Sums {
  double sq = 0;
  uint64_t n = 0;
};

uint64_t cellKey(const Vec3& p, double cell) {
  // 21 bits per axis: cells of 0.25 m cover +-262 km around the origin, beyond any building.
  auto axis = [cell](double v) {
    const auto c = static_cast<int64_t>(std::floor(v / cell)) + (int64_t(1) << 20);
    return static_cast<uint64_t>(std::clamp<int64_t>(c, 0, (int64_t(1) << 21) - 1));
  };
  return axis(p.x) | (axis(p.y) << 21) | (axis(p.z) << 42);
}

}  // namespace

MeshEvaluation evaluateMesh(const std::vector<Vec3>& positions, const std::vector<Triangle>& faces,
                            const AttributeColumn* vertex_scan, const AttributeColumn* face_scan,
                            const Scene& scene, const EvalOptions& options) {
  const size_t n = positions.size();
  std::vector<uint8_t> used(n, faces.empty() ? 1 : 0);
  for (const Triangle& t : faces)
    for (uint32_t v : t)
      if (v < n) used[v] = 1;

  // Per vertex: error and region, in parallel over contiguous ranges (scene queries are const).
  std::vector<double> error(n, 0);
  std::vector<uint8_t> region(n, kUnused);
  const bool regions = !options.stations.empty();
  auto work = [&](size_t begin, size_t end) {
    for (size_t v = begin; v < end; ++v) {
      if (!used[v]) continue;
      const Vec3& p = positions[v];
      error[v] = scene.distance(p);
      if (!regions) {
        region[v] = kSingle;
        continue;
      }
      int seen = 0;
      for (const Vec3& s : options.stations) {
        const Vec3 d = p - s;
        const double r = norm(d);
        if (!(r > 0)) continue;
        SceneHit hit;
        if (!scene.intersect(s, d / r, hit) || hit.t >= r - options.visibility_tolerance) ++seen;
      }
      region[v] = seen >= 2 ? kOverlap : kSingle;
    }
  };
  unsigned threads = options.threads ? options.threads : std::max(1u, std::thread::hardware_concurrency());
  threads = static_cast<unsigned>(std::min<size_t>(threads, std::max<size_t>(1, n / 4096)));
  if (threads <= 1) {
    work(0, n);
  } else {
    std::vector<std::thread> pool;
    for (unsigned t = 0; t < threads; ++t)
      pool.emplace_back(work, n * t / threads, n * (t + 1) / threads);
    for (auto& th : pool) th.join();
  }

  MeshEvaluation out;
  out.has_regions = regions;
  std::vector<double> all, overlap, single;
  std::map<int64_t, std::vector<double>> by_scan;
  // Cells of the overlap (of everything without stations): all vertices, and per scan.
  std::unordered_map<uint64_t, Sums> cell_all;
  std::unordered_map<uint64_t, std::map<int64_t, Sums>> cell_scan;
  for (size_t v = 0; v < n; ++v) {
    if (region[v] == kUnused) continue;
    const double e = error[v];
    all.push_back(e);
    const int64_t scan = vertex_scan ? static_cast<int64_t>(vertex_scan->value(v)) : 0;
    if (vertex_scan) by_scan[scan].push_back(e);
    if (regions) (region[v] == kOverlap ? overlap : single).push_back(e);
    if (!regions || region[v] == kOverlap) {
      const uint64_t key = cellKey(positions[v], options.cell);
      Sums& a = cell_all[key];
      a.sq += e * e;
      ++a.n;
      Sums& s = cell_scan[key][scan];
      s.sq += e * e;
      ++s.n;
    }
  }
  out.all = summarizeErrors(std::move(all));
  if (regions) {
    out.overlap = summarizeErrors(std::move(overlap));
    out.single = summarizeErrors(std::move(single));
  }
  for (auto& [scan, e] : by_scan) out.by_scan[scan] = summarizeErrors(std::move(e));

  CellErrors& c = out.overlap_cells;
  double mse_sum = 0, best_sum = 0, worst_sum = 0;
  if (options.reference_cells) {
    for (uint64_t key : *options.reference_cells)
      if (cell_all.count(key))
        out.cell_keys.push_back(key);
      else
        ++c.missing_cells;
  } else {
    for (const auto& [key, a] : cell_all)
      if (a.n >= options.min_cell_vertices) out.cell_keys.push_back(key);
    std::sort(out.cell_keys.begin(), out.cell_keys.end());
  }
  for (uint64_t key : out.cell_keys) {
    const Sums& a = cell_all[key];
    ++c.cells;
    mse_sum += a.sq / static_cast<double>(a.n);
    double best = INFINITY, worst = -INFINITY, most_mse = 0;
    uint64_t most = 0;
    int qualified = 0;
    for (const auto& [scan, s] : cell_scan[key]) {
      const double mse = s.sq / static_cast<double>(s.n);
      if (s.n > most) {
        most = s.n;
        most_mse = mse;
      }
      if (s.n < options.min_cell_vertices) continue;
      best = std::min(best, mse);
      worst = std::max(worst, mse);
      ++qualified;
    }
    // No scan with enough vertices alone: the cell's main scan stands for both.
    if (qualified == 0) best = worst = most_mse;
    if (qualified >= 2) ++c.multi_scan_cells;
    best_sum += best;
    worst_sum += worst;
  }
  if (options.keep_cells) {
    const auto axis = [](uint64_t key, int shift) {
      return static_cast<int64_t>((key >> shift) & ((uint64_t(1) << 21) - 1)) - (int64_t(1) << 20);
    };
    for (const auto& [key, a] : cell_all) {
      const int64_t ix = axis(key, 0), iy = axis(key, 21), iz = axis(key, 42);
      out.cells.push_back({ix, iy, iz, -1, a.n, std::sqrt(a.sq / static_cast<double>(a.n))});
      for (const auto& [scan, sc] : cell_scan[key])
        out.cells.push_back({ix, iy, iz, scan, sc.n, std::sqrt(sc.sq / static_cast<double>(sc.n))});
    }
    std::sort(out.cells.begin(), out.cells.end(), [](const CellRecord& x, const CellRecord& y) {
      return std::tie(x.ix, x.iy, x.iz, x.scan) < std::tie(y.ix, y.iy, y.iz, y.scan);
    });
  }
  if (c.cells) c.rms = std::sqrt(mse_sum / static_cast<double>(c.cells));
  if (c.cells) {
    c.best_scan_rms = std::sqrt(best_sum / static_cast<double>(c.cells));
    c.worst_scan_rms = std::sqrt(worst_sum / static_cast<double>(c.cells));
  }

  out.stats = computeMeshStats(positions, faces);
  if (face_scan)
    for (size_t f = 0; f < faces.size() && f < face_scan->size(); ++f)
      out.created_faces += face_scan->value(f) < 0;
  return out;
}

}  // namespace meshfuse
