// Scene::hall(): draws a scene description from HallOptions.
//
// What the hall is for decides its parts: large planes at every incidence (floor, ceiling,
// walls), concave corners a scanner sees into from one side only (window recesses), occluders
// that cast scan shadows and are seen from several sides (columns, boxes at random yaw, so not
// every edge is axis-aligned), and a surface with detail near the scanner's noise level
// (reliefs: five plane-wave tiers from 0.6 m down to 1 cm wavelength, 10 mm down to 0.4 mm
// amplitude, like stucco; the finest bumps are about 5 mm wide).
//
// Layout: windows evenly along both long walls (centred in equal bays), columns evenly along
// both long walls between them, `column_wall_gap` in front of the wall so beams pass behind;
// reliefs cycle west, east, south, north walls, at random heights and positions clear of the
// windows (and, where possible, not behind a column); boxes at random sizes, yaws and positions,
// at least 0.3 m from the walls, the columns and each other. Randomness is a splitmix64 stream
// of the seed with hand-made uniform draws (std:: distributions differ between standard
// libraries), but the JSON is the scene's definition, not the seed: hall() may change, a
// `.scene.json` file keeps meaning the same surfaces.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <numbers>

#include "meshfuse/scene/scene.h"

namespace meshfuse {

namespace {

class SplitMix {
 public:
  explicit SplitMix(uint64_t seed) : state_(seed) {}
  uint64_t next() {
    uint64_t z = (state_ += 0x9e3779b97f4a7c15ull);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return z ^ (z >> 31);
  }
  double uniform(double lo, double hi) {
    return lo + (hi - lo) * (static_cast<double>(next() >> 11) * 0x1.0p-53);
  }

 private:
  uint64_t state_;
};

struct Tier {
  double amplitude, wavelength;
};
constexpr Tier kReliefTiers[] = {
    {0.010, 0.60}, {0.006, 0.20}, {0.003, 0.06}, {0.001, 0.025}, {0.0004, 0.010}};

constexpr double kSolidGap = 0.3;  // boxes keep this from walls, columns and each other

Status checkOptions(const HallOptions& o) {
  const auto positive = [](double v, const char* name) {
    return std::isfinite(v) && v > 0 ? Status::ok()
                                     : Status::invalid(std::string(name) + " must be positive");
  };
  MESHFUSE_RETURN_IF_ERROR(positive(o.length, "hall length"));
  MESHFUSE_RETURN_IF_ERROR(positive(o.width, "hall width"));
  MESHFUSE_RETURN_IF_ERROR(positive(o.height, "hall height"));
  MESHFUSE_RETURN_IF_ERROR(positive(o.column_radius, "column radius"));
  MESHFUSE_RETURN_IF_ERROR(positive(o.window_width, "window width"));
  MESHFUSE_RETURN_IF_ERROR(positive(o.window_height, "window height"));
  MESHFUSE_RETURN_IF_ERROR(positive(o.window_sill, "window sill"));
  MESHFUSE_RETURN_IF_ERROR(positive(o.window_depth, "window depth"));
  MESHFUSE_RETURN_IF_ERROR(positive(o.relief_width, "relief width"));
  MESHFUSE_RETURN_IF_ERROR(positive(o.relief_height, "relief height"));
  if (!(std::isfinite(o.column_wall_gap) && o.column_wall_gap >= 0))
    return Status::invalid("column wall gap must be >= 0");
  const auto count = [](int v, int hi, const char* name) {
    return v >= 0 && v <= hi ? Status::ok()
                             : Status::invalid(std::string(name) + " must be in [0, " +
                                               std::to_string(hi) + "]");
  };
  MESHFUSE_RETURN_IF_ERROR(count(o.columns_per_side, 1000, "columns per side"));
  MESHFUSE_RETURN_IF_ERROR(count(o.windows_per_long_wall, 1000, "windows per long wall"));
  MESHFUSE_RETURN_IF_ERROR(count(o.furniture_boxes, 1000, "furniture boxes"));
  MESHFUSE_RETURN_IF_ERROR(count(o.relief_patches, 100, "relief patches"));

  // Combinations that cannot make a hall, named by their options: otherwise validation names
  // the windows or columns they make, or placement a relief or box that then no longer fits.
  const auto num = [](double v) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.6g", v);
    return std::string(buf);
  };
  if (o.windows_per_long_wall > 0) {
    // The first window's u0, as the layout below computes it; validation wants it at least the
    // recess depth from the wall's end (and then the windows are apart, too).
    const double u0 = o.length * 0.5 / o.windows_per_long_wall - 0.5 * o.window_width;
    if (!(u0 >= o.window_depth))
      return Status::invalid("window width must be at most " +
                             num(o.length / o.windows_per_long_wall - 2 * o.window_depth) +
                             " m for " + std::to_string(o.windows_per_long_wall) +
                             " windows per long wall of a " + num(o.length) +
                             " m hall (window depth " + num(o.window_depth) + " m from the ends)");
    if (!(o.window_sill + o.window_height < o.height))
      return Status::invalid("window sill + window height must be below the hall height (" +
                             num(o.height) + " m)");
  }
  if (o.columns_per_side > 0) {
    double relief_amplitude = 0;
    if (o.relief_patches > 0)
      for (const Tier& t : kReliefTiers) relief_amplitude += t.amplitude;
    if (!(o.column_wall_gap > relief_amplitude))
      return Status::invalid("column wall gap must be more than " + num(relief_amplitude) +
                             " m (columns must not touch the walls or their reliefs)");
    if (!(2 * o.column_radius < o.length / (o.columns_per_side + 1)))
      return Status::invalid("column radius must be below " +
                             num(0.5 * o.length / (o.columns_per_side + 1)) + " m for " +
                             std::to_string(o.columns_per_side) + " columns per side of a " +
                             num(o.length) + " m hall (columns must not touch)");
    if (!(o.width - 2 * (o.column_wall_gap + o.column_radius) > 2 * o.column_radius))
      return Status::invalid("column radius and column wall gap too large for a " + num(o.width) +
                             " m wide hall: the columns along the two long walls "
                             "would touch");
  }
  return Status::ok();
}

bool rectsWithin(double au0, double au1, double av0, double av1, double bu0, double bu1,
                 double bv0, double bv1, double gap) {
  return au0 <= bu1 + gap && bu0 <= au1 + gap && av0 <= bv1 + gap && bv0 <= av1 + gap;
}

}  // namespace

Result<SceneDescription> Scene::hallDescription(const HallOptions& o) {
  MESHFUSE_RETURN_IF_ERROR(checkOptions(o));
  SceneDescription s;
  s.generator = o;
  s.room.length = o.length;
  s.room.width = o.width;
  s.room.height = o.height;
  SplitMix rng(o.seed);

  for (WallSide side : {WallSide::kSouth, WallSide::kNorth})
    for (int j = 0; j < o.windows_per_long_wall; ++j) {
      WindowDescription w;
      w.wall = side;
      const double uc = o.length * (j + 0.5) / o.windows_per_long_wall;
      w.u0 = uc - 0.5 * o.window_width;
      w.u1 = uc + 0.5 * o.window_width;
      w.v0 = o.window_sill;
      w.v1 = o.window_sill + o.window_height;
      w.depth = o.window_depth;
      s.windows.push_back(w);
    }
  for (WallSide side : {WallSide::kSouth, WallSide::kNorth})
    for (int i = 0; i < o.columns_per_side; ++i) {
      ColumnDescription c;
      c.radius = o.column_radius;
      c.x = o.length * (i + 1) / (o.columns_per_side + 1);
      const double off = o.column_wall_gap + o.column_radius;
      c.y = side == WallSide::kSouth ? off : o.width - off;
      s.columns.push_back(c);
    }

  const WallSide relief_walls[4] = {WallSide::kWest, WallSide::kEast, WallSide::kSouth,
                                    WallSide::kNorth};
  double max_amplitude = 0;
  for (int j = 0; j < o.relief_patches; ++j) {
    ReliefDescription r;
    r.wall = relief_walls[j % 4];
    r.margin = std::min(0.25, 0.25 * std::min(o.relief_width, o.relief_height));
    double amplitude = 0;
    for (const Tier& t : kReliefTiers) {
      const double k = 2 * std::numbers::pi / t.wavelength;
      const double dir = rng.uniform(0, std::numbers::pi);
      r.waves.push_back({t.amplitude, k * std::cos(dir), k * std::sin(dir),
                         rng.uniform(0, 2 * std::numbers::pi)});
      amplitude += t.amplitude;
    }
    max_amplitude = std::max(max_amplitude, amplitude);
    const double len = wallLength(s.room, r.wall);
    const double edge = std::max(0.3, amplitude + 0.05);
    const double u_lo = edge + 0.5 * o.relief_width, u_hi = len - edge - 0.5 * o.relief_width;
    const double v_lo = std::max(0.5, amplitude + 0.05);
    const double v_hi = std::min(2.5, o.height - edge - o.relief_height);
    bool placed = false;
    for (int attempt = 0; attempt < 1000 && !placed && u_lo <= u_hi && v_lo <= v_hi; ++attempt) {
      const double uc = rng.uniform(u_lo, u_hi);
      r.u0 = uc - 0.5 * o.relief_width;
      r.u1 = uc + 0.5 * o.relief_width;
      r.v0 = rng.uniform(v_lo, v_hi);
      r.v1 = r.v0 + o.relief_height;
      placed = true;
      for (const auto& w : s.windows)
        if (w.wall == r.wall && rectsWithin(r.u0, r.u1, r.v0, r.v1, w.u0, w.u1, w.v0, w.v1, 0.1))
          placed = false;
      for (const auto& q : s.reliefs)
        if (q.wall == r.wall && rectsWithin(r.u0, r.u1, r.v0, r.v1, q.u0, q.u1, q.v0, q.v1, 0.1))
          placed = false;
      // The first half of the attempts also keep the patch out of the columns' shadow.
      if (attempt < 500 && (r.wall == WallSide::kSouth || r.wall == WallSide::kNorth))
        for (const auto& c : s.columns)
          if (r.u0 < c.x + c.radius + 0.2 && c.x - c.radius - 0.2 < r.u1) placed = false;
    }
    if (!placed)
      return Status::invalid("relief patch " + std::to_string(j) + " does not fit on the " +
                             wallSideName(r.wall) + " wall");
    s.reliefs.push_back(std::move(r));
  }

  const double wall_clear = std::max(kSolidGap, max_amplitude + 0.05);
  for (int b = 0; b < o.furniture_boxes; ++b) {
    bool placed = false;
    BoxDescription box;
    for (int attempt = 0; attempt < 2000 && !placed; ++attempt) {
      box.half_x = rng.uniform(0.3, 1.0);
      box.half_y = rng.uniform(0.25, 0.6);
      box.height = std::min(rng.uniform(0.45, 1.3), 0.9 * o.height);
      box.yaw_deg = rng.uniform(0, 90);
      box.reflectance = rng.uniform(0.15, 0.85);
      double ex, ey;
      boxFootprintExtent(box, ex, ey);
      if (o.length - 2 * (wall_clear + ex) <= 0 || o.width - 2 * (wall_clear + ey) <= 0)
        continue;
      box.x = rng.uniform(wall_clear + ex, o.length - wall_clear - ex);
      box.y = rng.uniform(wall_clear + ey, o.width - wall_clear - ey);
      placed = true;
      for (const auto& c : s.columns)
        if (boxFootprintDistance(box, c.x, c.y) <= c.radius + kSolidGap) placed = false;
      for (const auto& q : s.boxes)
        if (boxFootprintsWithin(box, q, kSolidGap)) placed = false;
    }
    if (!placed)
      return Status::invalid("furniture box " + std::to_string(b) +
                             " does not fit in the hall (too small or too full)");
    s.boxes.push_back(box);
  }
  const Status st = validateSceneDescription(s);
  if (!st.isOk()) return st.withContext("these hall options make no valid hall");
  return s;
}

Result<Scene> Scene::tryHall(const HallOptions& options) {
  auto d = hallDescription(options);
  if (!d.isOk()) return d.status();
  return build(*d);
}

Scene Scene::hall(const HallOptions& options) {
  auto scene = tryHall(options);
  if (!scene.isOk()) {  // a caller contract violation: user options go through tryHall()
    std::fprintf(stderr, "Scene::hall: %s\n", scene.status().message().c_str());
    std::abort();
  }
  return std::move(scene).value();
}

}  // namespace meshfuse
