#include "bunny_split.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <numbers>
#include <numeric>

namespace meshfuse::experiments {

namespace {

// splitmix64: a portable, well-mixed generator (std:: distributions differ across libraries).
struct SplitMix64 {
  uint64_t state;
  uint64_t next() {
    uint64_t z = (state += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  double uniform() { return static_cast<double>(next() >> 11) * 0x1.0p-53; }  // [0, 1)
};

ScanMesh extract(const ScanMesh& src, const std::vector<uint32_t>& faces, const char* name,
                 std::vector<uint32_t>& source) {
  std::vector<uint32_t> remap(src.vertexCount(), kNoIndex);
  for (uint32_t f : faces)
    for (uint32_t v : src.triangles[f]) remap[v] = 0;
  ScanMesh out;
  out.file = name;
  out.position_type = src.position_type;
  source.clear();
  for (uint32_t v = 0; v < src.vertexCount(); ++v)
    if (remap[v] == 0) {
      remap[v] = static_cast<uint32_t>(source.size());
      source.push_back(v);
    }
  out.positions.reserve(source.size());
  for (uint32_t v : source) out.positions.push_back(src.positions[v]);
  for (const auto& col : src.attributes) {
    AttributeColumn c{col.name, col.type, {}};
    const size_t n = scalarSize(col.type);
    for (uint32_t v : source) c.bytes.insert(c.bytes.end(), col.at(v), col.at(v) + n);
    out.attributes.push_back(std::move(c));
  }
  for (uint32_t f : faces) {
    const Triangle& t = src.triangles[f];
    out.triangles.push_back({remap[t[0]], remap[t[1]], remap[t[2]]});
  }
  return out;
}

}  // namespace

Result<BunnySplit> splitBunny(const ScanMesh& z, uint64_t noise_seed) {
  const uint32_t n = static_cast<uint32_t>(z.triangles.size());
  if (n < kBottomFaces || n < kTopFaces || kBottomFaces + kTopFaces <= n)
    return Status::invalid(z.file + ": has " + std::to_string(n) +
                           " faces; the bunny split needs bun_zipper.ply (69,451 faces)");
  std::vector<double> cy(n);
  for (uint32_t f = 0; f < n; ++f) {
    const Triangle& t = z.triangles[f];
    cy[f] = (z.positions[t[0]].y + z.positions[t[1]].y + z.positions[t[2]].y) / 3.0;
  }
  std::vector<uint32_t> order(n);
  std::iota(order.begin(), order.end(), 0u);
  std::stable_sort(order.begin(), order.end(),
                   [&](uint32_t a, uint32_t b) { return cy[a] < cy[b]; });
  std::vector<uint32_t> bottom(order.begin(), order.begin() + kBottomFaces);
  std::vector<uint32_t> top(order.end() - kTopFaces, order.end());
  BunnySplit s;
  s.bottom = extract(z, bottom, "bottom.ply", s.bottom_source);
  s.top = extract(z, top, "top.ply", s.top_source);
  s.bottom_noisy = s.bottom;
  s.bottom_noisy.file = "bottom_noisy.ply";
  SplitMix64 rng{noise_seed};
  for (Vec3& p : s.bottom_noisy.positions) {
    const double zc = 2 * rng.uniform() - 1;
    const double phi = 2 * std::numbers::pi * rng.uniform();
    const double r = std::sqrt(std::max(0.0, 1 - zc * zc));
    const Vec3 dir{r * std::cos(phi), r * std::sin(phi), zc};
    const double d = 0.0002 + 0.00038 * rng.uniform();
    Vec3 q = p + dir * d;
    for (int a = 0; a < 3; ++a)
      if (s.bottom_noisy.position_type[a] == ScalarType::kFloat32) q[a] = static_cast<float>(q[a]);
    p = q;
  }
  return s;
}

std::string findDataDir() {
  namespace fs = std::filesystem;
  if (const char* env = std::getenv("MESHFUSE_DATA"); env && *env) {
    if (fs::exists(fs::path(env) / "stanford-bunny")) return env;
    return "";
  }
  std::error_code ec;
  fs::path dir = fs::current_path(ec);
  for (int up = 0; up < 6 && !dir.empty(); ++up) {
    const fs::path cand = dir / ".." / "shared" / "data";
    if (fs::exists(cand / "stanford-bunny", ec)) return fs::weakly_canonical(cand, ec).string();
    if (dir == dir.parent_path()) break;
    dir = dir.parent_path();
  }
  return "";
}

}  // namespace meshfuse::experiments
