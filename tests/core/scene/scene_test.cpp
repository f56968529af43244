// The analytic hall (core/meshfuse/scene): the accelerated ray cast against the brute-force one
// (random free-space rays, rays aimed at every kind of primitive, axis-aligned rays and origins
// on grid-cell borders), and a RayFan's casts against single-ray casts; exact distances in a
// hand-built room (floor, column axis, window recess corner, the hole the window cuts in the wall,
// box top, the floor's hole around a column); relief distances against a dense sampling of the
// relief surface; hit points lying on the surface; fromJson(toJson()) giving the very same scene;
// strict JSON errors naming the field; checkFreeSpace refusals; tryHall refusing bad options by
// name.
#include "meshfuse/scene/scene.h"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <limits>
#include <nlohmann/json.hpp>
#include <numbers>
#include <random>
#include <string>
#include <tuple>
#include <vector>

#include "meshfuse/scene/relief.h"

namespace meshfuse {
namespace {

using Json = nlohmann::ordered_json;

Scene defaultHall() { return Scene::hall(HallOptions{}); }

Vec3 randomUnit(std::mt19937_64& rng) {
  std::normal_distribution<double> n(0, 1);
  while (true) {
    const Vec3 v{n(rng), n(rng), n(rng)};
    if (norm(v) > 1e-6) return normalized(v);
  }
}

// A uniform point of the room box that checkFreeSpace accepts.
Vec3 randomFreePoint(const Scene& scene, std::mt19937_64& rng) {
  const RoomDescription& room = scene.description().room;
  std::uniform_real_distribution<double> ux(0, room.length), uy(0, room.width), uz(0, room.height);
  while (true) {
    const Vec3 p{ux(rng), uy(rng), uz(rng)};
    if (scene.checkFreeSpace(p).isOk()) return p;
  }
}

// Compares the accelerated and the brute-force cast of one ray; returns false on a mismatch
// (after recording it), so callers can stop early instead of flooding the log.
bool castsAgree(const Scene& scene, const Vec3& o, const Vec3& d) {
  SceneHit fast, brute;
  const bool hf = scene.intersect(o, d, fast);
  const bool hb = scene.intersectBruteForce(o, d, brute);
  const auto where = [&] {
    return ::testing::Message() << "origin (" << o.x << ", " << o.y << ", " << o.z << ") dir ("
                                << d.x << ", " << d.y << ", " << d.z << ")";
  };
  if (hf != hb) {
    ADD_FAILURE() << where() << ": accelerated hit " << hf << ", brute force hit " << hb;
    return false;
  }
  if (!hf) return true;
  if (fast.surface != brute.surface || std::fabs(fast.t - brute.t) > 1e-9) {
    ADD_FAILURE() << where() << ": accelerated " << scene.surfaceName(fast.surface) << " at t "
                  << fast.t << ", brute force " << scene.surfaceName(brute.surface) << " at t "
                  << brute.t;
    return false;
  }
  if (std::fabs(norm(fast.normal) - 1) > 1e-9 || dot(fast.normal, d) > 1e-12 ||
      norm(fast.normal - brute.normal) > 1e-9) {
    ADD_FAILURE() << where() << ": normal (" << fast.normal.x << ", " << fast.normal.y << ", "
                  << fast.normal.z << ") not unit, not facing the origin or not the brute "
                  << "force one (" << brute.normal.x << ", " << brute.normal.y << ", "
                  << brute.normal.z << ")";
    return false;
  }
  return true;
}

// ---- the accelerated cast against brute force ----

TEST(SceneIntersect, AcceleratedEqualsBruteForceForRandomFreeSpaceRays) {
  for (uint64_t seed : {1, 7}) {
    HallOptions o;
    o.seed = seed;
    const Scene scene = Scene::hall(o);
    std::mt19937_64 rng(seed);
    int mismatches = 0;
    for (int i = 0; i < 20000 && mismatches < 5; ++i) {
      const Vec3 origin = randomFreePoint(scene, rng);
      const Vec3 dir = randomUnit(rng);
      mismatches += !castsAgree(scene, origin, dir);
      // From inside the closed room every ray hits something.
      SceneHit h;
      EXPECT_TRUE(scene.intersect(origin, dir, h));
    }
    EXPECT_EQ(mismatches, 0) << "seed " << seed;
  }
}

// Rays aimed at points of each primitive (relief patches, window recesses, columns, boxes),
// so that every path of the accelerated cast - an opening in the exit face, the grid walk
// through several cells, relief slabs inside the room - is exercised, not just the big faces.
TEST(SceneIntersect, AcceleratedEqualsBruteForceForRaysAimedAtEveryPrimitive) {
  const Scene scene = defaultHall();
  const SceneDescription& d = scene.description();
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> unit(0, 1);
  std::vector<Vec3> targets;
  for (const auto& r : d.reliefs) {
    const WallFrame f = wallFrame(d.room, r.wall);
    for (int k = 0; k < 1500; ++k)
      targets.push_back(f.toWorld({r.u0 + (r.u1 - r.u0) * unit(rng),
                                   r.v0 + (r.v1 - r.v0) * unit(rng), 0.03 * (unit(rng) - 0.5)}));
  }
  for (const auto& w : d.windows) {
    const WallFrame f = wallFrame(d.room, w.wall);
    for (int k = 0; k < 300; ++k)
      targets.push_back(f.toWorld({w.u0 + (w.u1 - w.u0) * unit(rng),
                                   w.v0 + (w.v1 - w.v0) * unit(rng), -w.depth * unit(rng)}));
  }
  for (const auto& c : d.columns)
    for (int k = 0; k < 500; ++k) {
      const double a = 2 * std::numbers::pi * unit(rng);
      targets.push_back(
          {c.x + c.radius * std::cos(a), c.y + c.radius * std::sin(a), d.room.height * unit(rng)});
    }
  for (const auto& b : d.boxes) {
    double ex, ey;
    boxFootprintExtent(b, ex, ey);
    for (int k = 0; k < 500; ++k)
      targets.push_back({b.x + ex * (2 * unit(rng) - 1), b.y + ey * (2 * unit(rng) - 1),
                         b.height * 1.05 * unit(rng)});
  }
  int mismatches = 0, hits_relief = 0, hits_window = 0;
  for (const Vec3& target : targets) {
    if (mismatches >= 5) break;
    const Vec3 origin = randomFreePoint(scene, rng);
    const Vec3 dir = normalized(target - origin);
    mismatches += !castsAgree(scene, origin, dir);
    SceneHit h;
    if (scene.intersect(origin, dir, h)) {
      const std::string& name = scene.surfaceName(h.surface);
      hits_relief += name.rfind("relief", 0) == 0;
      hits_window += name.rfind("window", 0) == 0;
    }
  }
  EXPECT_EQ(mismatches, 0);
  // The aimed rays do reach what they are aimed at (not all: others stand in the way).
  EXPECT_GT(hits_relief, 1000);
  EXPECT_GT(hits_window, 1000);
}

// Rays that pass through (or within a hair of) a corner of the floor plan's half-metre lattice -
// a corner of the grid's cells, whatever their size - just before reaching a solid: where the
// grid walk chooses between stepping in x or in y.
TEST(SceneIntersect, AcceleratedEqualsBruteForceThroughGridCorners) {
  constexpr double k_jitters[4] = {1e-6, 1e-3, 0.05, 0.3};
  const Scene scene = defaultHall();
  const SceneDescription& d = scene.description();
  std::mt19937_64 rng(17);
  std::uniform_real_distribution<double> unit(0, 1);
  std::vector<Vec3> targets;
  for (const auto& c : d.columns)
    for (int k = 0; k < 200; ++k) {
      const double a = 2 * std::numbers::pi * unit(rng);
      targets.push_back(
          {c.x + c.radius * std::cos(a), c.y + c.radius * std::sin(a), d.room.height * unit(rng)});
    }
  for (const auto& b : d.boxes)
    for (int k = 0; k < 300; ++k) {
      double ex, ey;
      boxFootprintExtent(b, ex, ey);
      targets.push_back(
          {b.x + ex * (2 * unit(rng) - 1), b.y + ey * (2 * unit(rng) - 1), b.height * unit(rng)});
    }
  int mismatches = 0, tried = 0;
  for (const Vec3& target : targets) {
    if (mismatches >= 5) break;
    // The lattice corner nearest to the target, moved by a random 0 to 30 cm (so that the ray
    // crosses the two grid lines close together, or at once), the origin beyond it: the ray
    // passes the corner and then, within a few decimetres, comes to the target.
    const double jitter = (k_jitters[tried % 4]) * unit(rng);
    const Vec3 corner{0.5 * std::round(2 * target.x) + jitter * (2 * unit(rng) - 1),
                      0.5 * std::round(2 * target.y) + jitter * (2 * unit(rng) - 1),
                      target.z + (unit(rng) - 0.5)};
    if (std::hypot(corner.x - target.x, corner.y - target.y) < 0.02) continue;
    const Vec3 o = target + (corner - target) * (2 + 10 * unit(rng));
    if (!scene.checkFreeSpace(o).isOk()) continue;
    mismatches += !castsAgree(scene, o, normalized(target - o));
    ++tried;
  }
  EXPECT_EQ(mismatches, 0);
  EXPECT_GT(tried, 1500);
}

// Degenerate directions (components exactly 0) and origins exactly on grid-cell borders and
// near walls: the slab test, the grid walk's first cell and its stepping see exact ties.
TEST(SceneIntersect, AcceleratedEqualsBruteForceForAxisAlignedRaysAndCellBorders) {
  const Scene scene = defaultHall();
  const RoomDescription& room = scene.description().room;
  std::mt19937_64 rng(11);
  std::uniform_int_distribution<int> pick(0, 2);
  int mismatches = 0;
  const double borders_x[] = {2, 4, 10, 1e-6, room.length - 1e-6};
  const double borders_y[] = {2, 8, 14, 1e-6, room.width - 1e-6};
  for (int i = 0; i < 4000 && mismatches < 5; ++i) {
    Vec3 o = randomFreePoint(scene, rng);
    if (i % 2 == 0) o.x = borders_x[i / 2 % 5];
    if (i % 3 == 0) o.y = borders_y[i / 3 % 5];
    if (!scene.checkFreeSpace(o).isOk()) continue;
    Vec3 d = randomUnit(rng);
    // Zero one or two components.
    d[pick(rng)] = 0;
    if (i % 4 == 0) d[pick(rng)] = 0;
    if (norm(d) == 0) continue;
    d = normalized(d);
    mismatches += !castsAgree(scene, o, d);
  }
  for (const Vec3& d : {Vec3{1, 0, 0}, Vec3{-1, 0, 0}, Vec3{0, 1, 0}, Vec3{0, -1, 0}, Vec3{0, 0, 1},
                        Vec3{0, 0, -1}})
    for (int i = 0; i < 200; ++i) mismatches += !castsAgree(scene, randomFreePoint(scene, rng), d);
  EXPECT_EQ(mismatches, 0);
}

// A RayFan (one origin, one azimuth, any elevation: a scanner column) gives bit for bit what
// the single-ray cast gives, for origins anywhere in the room and azimuths along the axes,
// through cell corners and at random, with elevations up to straight up and down.
TEST(SceneIntersect, FanEqualsSingleRayCasts) {
  const Scene scene = defaultHall();
  std::mt19937_64 rng(13);
  std::uniform_real_distribution<double> unit(0, 1);
  int mismatches = 0, compared = 0;
  for (int k = 0; k < 400 && mismatches < 5; ++k) {
    const Vec3 o = k % 10 == 0 ? Vec3{4, 2, 1.5} : randomFreePoint(scene, rng);  // a cell corner
    double az = 2 * std::numbers::pi * unit(rng);
    if (k % 4 == 1) az = (k / 4 % 4) * 0.5 * std::numbers::pi;  // along an axis
    if (k % 10 == 0) az = std::atan2(2.0, 4.0);  // through grid corners (2, 1), (4, 2)...
    const double ca = std::cos(az), sa = std::sin(az);
    const RayFan fan = scene.fan(o, ca, sa);
    for (int r = 0; r <= 60; ++r) {
      const double el = r == 0    ? -std::numbers::pi / 2
                        : r == 60 ? std::numbers::pi / 2
                                  : std::numbers::pi * (unit(rng) - 0.5);
      const Vec3 d{std::cos(el) * ca, std::cos(el) * sa, std::sin(el)};
      SceneHit a, b;
      const bool ha = scene.intersect(fan, d, a), hb = scene.intersect(o, d, b);
      ++compared;
      if (ha != hb || (ha && (a.t != b.t || a.surface != b.surface || !(a.normal == b.normal)))) {
        ADD_FAILURE() << "fan and single cast differ at (" << o.x << ", " << o.y << ", " << o.z
                      << "), azimuth " << az << ", elevation " << el << ": "
                      << scene.surfaceName(a.surface) << " at " << a.t << " against "
                      << scene.surfaceName(b.surface) << " at " << b.t;
        ++mismatches;
      }
      if (r % 10 == 0) mismatches += !castsAgree(scene, o, d);
    }
  }
  // Fans aimed at points of the solids (near their footprint boxes' edges too), from outside.
  const SceneDescription& sd = scene.description();
  std::vector<Vec3> targets;
  for (const auto& c : sd.columns)
    for (int k = 0; k < 100; ++k) {
      // Half of them within 10 degrees of the extreme points, where the column touches its box.
      const double a = k % 2 ? 2 * std::numbers::pi * unit(rng)
                             : 0.5 * std::numbers::pi * (k / 2 % 4) + 0.35 * (unit(rng) - 0.5);
      targets.push_back(
          {c.x + c.radius * std::cos(a), c.y + c.radius * std::sin(a), sd.room.height * unit(rng)});
    }
  for (const auto& b : sd.boxes)
    for (int k = 0; k < 100; ++k) {
      // Points of the top and of the sides near the corners.
      const double yaw = b.yaw_deg * std::numbers::pi / 180;
      const double lx =
          b.half_x * (k % 2 ? 2 * unit(rng) - 1 : (k % 4 < 2 ? 1 : -1) * (1 - 0.01 * unit(rng)));
      const double ly =
          b.half_y * (k % 2 ? 2 * unit(rng) - 1 : (k % 8 < 4 ? 1 : -1) * (1 - 0.01 * unit(rng)));
      targets.push_back({b.x + lx * std::cos(yaw) - ly * std::sin(yaw),
                         b.y + lx * std::sin(yaw) + ly * std::cos(yaw), b.height * unit(rng)});
    }
  int aimed_hits = 0;
  for (const Vec3& target : targets) {
    const Vec3 o = randomFreePoint(scene, rng);
    const Vec3 to = target - o;
    const double h = std::hypot(to.x, to.y);
    if (h < 1e-3) continue;
    const RayFan f = scene.fan(o, to.x / h, to.y / h);
    for (int r = 0; r < 5; ++r) {
      // The aimed ray, and rays a little above and below it.
      const double el = std::atan2(to.z, h) + (r == 0 ? 0 : 0.01 * (unit(rng) - 0.5));
      const Vec3 d{std::cos(el) * to.x / h, std::cos(el) * to.y / h, std::sin(el)};
      SceneHit a, b;
      const bool ha = scene.intersect(f, d, a), hb = scene.intersect(o, d, b);
      ASSERT_EQ(ha, hb);
      ASSERT_EQ(a.t, b.t) << "aimed at (" << target.x << ", " << target.y << ", " << target.z
                          << ") from (" << o.x << ", " << o.y << ", " << o.z << ")";
      ASSERT_EQ(a.surface, b.surface);
      const std::string& name = scene.surfaceName(a.surface);
      aimed_hits += name.rfind("column", 0) == 0 || name.rfind("box", 0) == 0;
    }
  }
  EXPECT_GT(aimed_hits, 2000);

  // Axis-aligned fans that graze a solid where it touches its footprint box: a column's side
  // at y = cy + r, a box's corner with the largest y.
  const SceneDescription& desc = sd;
  std::vector<std::pair<Vec3, Vec3>> grazing;  // origin, horizontal direction
  for (const auto& c : desc.columns)
    for (const double inside : {1e-3, 1e-6, 1e-9})
      grazing.push_back({{c.x - 2.5, c.y + c.radius - inside, 1.7}, {1, 0, 0}});
  for (const auto& b : desc.boxes) {
    const double yaw = b.yaw_deg * std::numbers::pi / 180;
    Vec3 top{0, -1e300, 0};
    for (const double sx : {-1.0, 1.0})
      for (const double sy : {-1.0, 1.0}) {
        const Vec3 corner{b.x + sx * b.half_x * std::cos(yaw) - sy * b.half_y * std::sin(yaw),
                          b.y + sx * b.half_x * std::sin(yaw) + sy * b.half_y * std::cos(yaw), 0};
        if (corner.y > top.y) top = corner;
      }
    for (const double inside : {1e-3, 1e-6})
      grazing.push_back({{top.x - 3, top.y - inside, 0.5 * b.height}, {1, 0, 0}});
  }
  int graze_hits = 0;
  for (const auto& [o, h] : grazing) {
    if (!scene.checkFreeSpace(o).isOk()) continue;
    const RayFan f = scene.fan(o, h.x, h.y);
    for (int r = 0; r <= 40; ++r) {
      const double el = std::numbers::pi * (r / 40.0 - 0.5) * 0.2;  // near horizontal
      const Vec3 d{std::cos(el) * h.x, std::cos(el) * h.y, std::sin(el)};
      SceneHit a, b;
      ASSERT_EQ(scene.intersect(f, d, a), scene.intersect(o, d, b));
      ASSERT_EQ(a.t, b.t);
      ASSERT_EQ(a.surface, b.surface);
      const std::string& name = scene.surfaceName(a.surface);
      graze_hits += name.rfind("column", 0) == 0 || name.rfind("box", 0) == 0;
    }
  }
  EXPECT_GT(graze_hits, 300);
  EXPECT_EQ(mismatches, 0);
  EXPECT_EQ(compared, 400 * 61);
  // From outside the room (in a window recess) a fan takes the brute-force path, like intersect.
  const auto& w = scene.description().windows[2];
  const Vec3 o = wallFrame(scene.description().room, w.wall)
                     .toWorld({0.5 * (w.u0 + w.u1), 0.5 * (w.v0 + w.v1), -0.2});
  const RayFan fan = scene.fan(o, 0, 1);
  EXPECT_FALSE(fan.inside);
  for (double el = -1.5; el < 1.5; el += 0.1) {
    SceneHit a, b;
    ASSERT_EQ(scene.intersect(fan, {0, std::cos(el), std::sin(el)}, a),
              scene.intersect(o, {0, std::cos(el), std::sin(el)}, b));
    EXPECT_EQ(a.t, b.t);
    EXPECT_EQ(a.surface, b.surface);
  }
}

TEST(SceneIntersect, HitPointsLieOnTheSurfaceTheyReport) {
  const Scene scene = defaultHall();
  std::mt19937_64 rng(5);
  double worst = 0;
  int same_surface = 0, n = 0;
  for (int i = 0; i < 5000; ++i) {
    const Vec3 o = randomFreePoint(scene, rng);
    const Vec3 dir = randomUnit(rng);
    SceneHit h;
    ASSERT_TRUE(scene.intersect(o, dir, h));
    const Vec3 p = o + dir * h.t;
    uint32_t s = 0;
    const double dist = scene.distance(p, &s);
    worst = std::max(worst, dist);
    ASSERT_LT(dist, 1e-7) << scene.surfaceName(h.surface) << " hit at (" << p.x << ", " << p.y
                          << ", " << p.z << ")";
    same_surface += s == h.surface;
    ++n;
    // The first surface along the ray: the way there is free space (checkFreeSpace knows the
    // room box only, not the window recesses behind its walls), and nothing is nearer to a
    // point on it than the hit ahead (the far side of a column would fail both).
    ASSERT_LE(scene.distance(o), h.t * (1 + 1e-12));
    const RoomDescription& room = scene.description().room;
    for (const double f : {0.1, 0.3, 0.5, 0.7, 0.9, 0.99}) {
      const Vec3 q = o + dir * (f * h.t);
      if (q.x > 0 && q.x < room.length && q.y > 0 && q.y < room.width && q.z > 0 &&
          q.z < room.height) {
        ASSERT_TRUE(scene.checkFreeSpace(q).isOk())
            << "on the way to " << scene.surfaceName(h.surface);
      }
      ASSERT_LE(scene.distance(q), (1 - f) * h.t * (1 + 1e-12));
    }
  }
  // Seams (a wall meeting the floor, a recess side meeting the wall) tie; nothing else should
  // name another surface.
  EXPECT_GT(same_surface, 0.995 * n);
}

// Rays aimed at the reliefs specifically (a small fraction of random rays hit them).
TEST(SceneIntersect, ReliefHitPointsLieOnTheRelief) {
  const Scene scene = defaultHall();
  const SceneDescription& d = scene.description();
  ASSERT_EQ(d.reliefs.size(), 3u);
  std::mt19937_64 rng(9);
  std::uniform_real_distribution<double> unit(0, 1);
  int relief_hits = 0;
  for (const auto& r : d.reliefs) {
    const WallFrame f = wallFrame(d.room, r.wall);
    for (int k = 0; k < 1000; ++k) {
      const Vec3 target =
          f.toWorld({r.u0 + (r.u1 - r.u0) * unit(rng), r.v0 + (r.v1 - r.v0) * unit(rng), 0});
      const Vec3 o = randomFreePoint(scene, rng);
      const Vec3 dir = normalized(target - o);
      SceneHit h;
      ASSERT_TRUE(scene.intersect(o, dir, h));
      if (scene.surfaceName(h.surface).rfind("relief", 0) != 0) continue;
      ++relief_hits;
      const Vec3 p = o + dir * h.t;
      // On the height field, in the wall's frame...
      const Vec3 l = f.toLocal(p);
      const ReliefField field(r);
      EXPECT_NEAR(l.z, field.height(l.x, l.y).h, 1e-9);
      // ...and at distance ~0 from the scene.
      EXPECT_LT(scene.distance(p), 1e-7);
      // The normal is the height field's, up to sign.
      const auto hh = field.height(l.x, l.y);
      const Vec3 n_world = f.dirToWorld(normalized(Vec3{-hh.hu, -hh.hv, 1}));
      EXPECT_NEAR(std::fabs(dot(n_world, h.normal)), 1, 1e-9);
    }
  }
  EXPECT_GT(relief_hits, 1500);
}

// ---- exact distances on a hand-built room ----

// Room 10 x 8 x 4; a column at (5, 4) of radius 0.5; a window in the south wall over
// x in [3, 5], z in [1, 2.5], 0.5 m deep (the recess is y in [-0.5, 0]); a box 1 x 0.6 x 0.8
// centred at (8, 5), not rotated. No reliefs.
SceneDescription tinyRoom() {
  SceneDescription s;
  s.room.length = 10;
  s.room.width = 8;
  s.room.height = 4;
  WindowDescription w;
  w.wall = WallSide::kSouth;
  w.u0 = 3;
  w.u1 = 5;
  w.v0 = 1;
  w.v1 = 2.5;
  w.depth = 0.5;
  s.windows.push_back(w);
  ColumnDescription c;
  c.x = 5;
  c.y = 4;
  c.radius = 0.5;
  s.columns.push_back(c);
  BoxDescription b;
  b.x = 8;
  b.y = 5;
  b.half_x = 0.5;
  b.half_y = 0.3;
  b.height = 0.8;
  s.boxes.push_back(b);
  return s;
}

TEST(SceneIntersect, ExactInTinyCases) {
  auto built = Scene::build(tinyRoom());
  ASSERT_TRUE(built.isOk()) << built.status().message();
  const Scene& scene = *built;
  const struct {
    Vec3 o, d;
    double t;
    const char* surface;
    Vec3 normal;
  } cases[] = {
      // Towards the column's axis: its near side at x = 4.5.
      {{2, 4, 2}, {1, 0, 0}, 2.5, "column 0", {-1, 0, 0}},
      {{5, 6, 3}, {0, -1, 0}, 1.5, "column 0", {0, 1, 0}},
      {{2, 4, 2}, {-1, 0, 0}, 2, "wall west", {1, 0, 0}},
      {{2, 4, 2}, {0, 0, 1}, 2, "ceiling", {0, 0, -1}},
      {{2, 4, 2}, {0, 0, -1}, 2, "floor", {0, 0, 1}},
      // Through the window opening to the recess's back at y = -0.5.
      {{4, 1, 1.75}, {0, -1, 0}, 1.5, "window 0 back", {0, 1, 0}},
      // Beside it, the wall.
      {{2, 1, 1.75}, {0, -1, 0}, 1, "wall south", {0, 1, 0}},
      // Into the recess at 45 degrees, onto its side x = 5 (at y = -0.4).
      {{4.4, 0.2, 2},
       {std::sqrt(0.5), -std::sqrt(0.5), 0},
       0.6 * std::sqrt(2.0),
       "window 0 sides",
       {-1, 0, 0}},
      // The box: its top from above, its side x = 7.5 from the west.
      {{8, 5, 2}, {0, 0, -1}, 1.2, "box 0", {0, 0, 1}},
      {{7, 5, 0.4}, {1, 0, 0}, 0.5, "box 0", {-1, 0, 0}},
      // Over the box to the east wall.
      {{7, 5, 0.9}, {1, 0, 0}, 3, "wall east", {-1, 0, 0}},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.surface);
    for (const bool brute : {false, true}) {
      SceneHit h;
      ASSERT_TRUE(brute ? scene.intersectBruteForce(c.o, c.d, h) : scene.intersect(c.o, c.d, h));
      EXPECT_NEAR(h.t, c.t, 1e-12);
      EXPECT_EQ(scene.surfaceName(h.surface), c.surface);
      EXPECT_NEAR(norm(h.normal - c.normal), 0, 1e-12);
    }
  }
}

TEST(SceneDistance, ExactInTinyCases) {
  auto built = Scene::build(tinyRoom());
  ASSERT_TRUE(built.isOk()) << built.status().message();
  const Scene& scene = *built;
  const struct {
    Vec3 p;
    double want;
    const char* surface;
  } cases[] = {
      // Above the floor at a known height, far from everything else.
      {{2, 6, 1.25}, 1.25, "floor"},
      {{1.5, 6.5, 0.001}, 0.001, "floor"},
      // Near the column's axis: radius - r.
      {{5.1, 4, 2}, 0.4, "column 0"},
      {{5, 4.03, 3.5}, 0.47, "column 0"},
      {{5.3, 4.4, 1}, 0.0, "column 0"},  // on the surface: r = 0.5
      // Outside the column.
      {{5.6, 4, 2}, 0.1, "column 0"},
      // In the window recess, near the corner of back, side x = 3 and sill z = 1.
      {{3.02, -0.47, 1.04}, 0.02, "window 0 sides"},
      {{3.04, -0.49, 1.03}, 0.01, "window 0 back"},
      {{3.05, -0.3, 1.01}, 0.01, "window 0 sides"},  // the sill
      // In front of the opening: the wall has a hole there, the back is nearest.
      {{4, 0.3, 1.75}, 0.8, "window 0 back"},
      // In front of the wall beside the opening.
      {{2, 0.25, 1.75}, 0.25, "wall south"},
      // In front of the opening near its border: the hole's edge, which is also the edge of
      // the recess's side (either may be named).
      {{3.1, 0.2, 1.75}, std::hypot(0.1, 0.2), nullptr},
      // Above the box top, and beside it.
      {{8.1, 5.1, 1.0}, 0.2, "box 0"},
      {{8.7, 5.0, 0.4}, 0.2, "box 0"},
      // Near a room corner: the west wall at 0.3.
      {{0.3, 0.4, 0.5}, 0.3, "wall west"},
      // Under the ceiling.
      {{7, 2, 3.9}, 0.1, "ceiling"},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(::testing::Message() << "(" << c.p.x << ", " << c.p.y << ", " << c.p.z << ")");
    uint32_t s = 0;
    EXPECT_NEAR(scene.distance(c.p, &s), c.want, 1e-12);
    if (c.surface) {
      EXPECT_EQ(scene.surfaceName(s), c.surface);
    }
  }
}

// The floor has a hole under the box, and the wall one inside the window opening: points
// inside them measure to the hole's border (or to another surface), not to the missing plane.
TEST(SceneDistance, HolesInFloorAndWallAreNotSurfaces) {
  auto built = Scene::build(tinyRoom());
  ASSERT_TRUE(built.isOk()) << built.status().message();
  const Scene& scene = *built;
  // Behind the window's back, 0.2 m beyond it and 0.3 m from the side x = 3: the back is the
  // nearest, not the wall plane (the opening is a hole) nor the recess's side.
  uint32_t s = 0;
  EXPECT_NEAR(scene.distance({3.3, -0.7, 1.75}, &s), 0.2, 1e-12);
  EXPECT_EQ(scene.surfaceName(s), "window 0 back");
  // Inside the box near its bottom centre: the top is 0.7 away, the sides y = 5 -+ 0.3 are
  // 0.3 away, the border of the floor's hole under the box hypot(0.1, 0.3).
  EXPECT_NEAR(scene.distance({8, 5, 0.1}, &s), 0.3, 1e-12);
  EXPECT_EQ(scene.surfaceName(s), "box 0");
}

// ---- relief distances against a dense sampling ----

TEST(SceneDistance, ReliefAgreesWithDenseSampling) {
  const Scene scene = defaultHall();
  const SceneDescription& d = scene.description();
  ASSERT_FALSE(d.reliefs.empty());
  std::mt19937_64 rng(21);
  std::uniform_real_distribution<double> unit(0, 1);
  int checked = 0;
  for (const auto& r : d.reliefs) {
    const ReliefField field(r);
    const WallFrame f = wallFrame(d.room, r.wall);
    const double slope = field.bounds().slope;
    // Near points (as eval measures: millimetres off) sampled finely, farther ones coarser.
    for (const auto& [offset_max, spacing, queries] :
         {std::tuple{0.003, 2e-5, 6}, std::tuple{0.02, 1e-4, 6}}) {
      for (int q = 0; q < queries; ++q) {
        // At least 0.1 m inside the patch: within the search window below, the relief is
        // then the only surface (the flat wall starts at its border).
        const double u = r.u0 + 0.1 + (r.u1 - r.u0 - 0.2) * unit(rng);
        const double v = r.v0 + 0.1 + (r.v1 - r.v0 - 0.2) * unit(rng);
        const double w = field.height(u, v).h + offset_max * (2 * unit(rng) - 1);
        const Vec3 p_local{u, v, w};
        const Vec3 p = f.toWorld(p_local);
        // Every surface point within the upper bound |w - h(u, v)| lies in this square.
        const double reach = std::fabs(w - field.height(u, v).h) + spacing;
        const int n = static_cast<int>(std::ceil(reach / spacing));
        double sampled = std::numeric_limits<double>::infinity();
        for (int i = -n; i <= n; ++i)
          for (int j = -n; j <= n; ++j) {
            const double su = u + i * spacing, sv = v + j * spacing;
            const double sh = field.height(su, sv).h;
            const double d2 = (su - u) * (su - u) + (sv - v) * (sv - v) + (sh - w) * (sh - w);
            sampled = std::min(sampled, d2);
          }
        sampled = std::sqrt(sampled);
        uint32_t s = 0;
        const double exact = scene.distance(p, &s);
        SCOPED_TRACE(::testing::Message()
                     << scene.surfaceName(s) << " local (" << u << ", " << v << ", " << w << ")");
        EXPECT_EQ(scene.surfaceName(s).rfind("relief", 0), 0u);
        // Never farther than a sample (up to rounding)...
        EXPECT_LE(exact, sampled + 1e-10);
        // ...and within the sampling resolution of the nearest sample: the true closest point
        // has a sample within spacing / sqrt(2) in (u, v), so within that times
        // sqrt(1 + slope^2) in space.
        EXPECT_GE(exact, sampled - spacing * std::sqrt(0.5 * (1 + slope * slope)));
        ++checked;
      }
    }
  }
  EXPECT_EQ(checked, 36);
}

// Farther from the surface (5-10 cm, beyond the finest bumps' radius of curvature) the squared
// distance over the patch has many local minima; the global one must still be found. Compared
// against sampling on a coarse grid refined around every coarse sample that could be near the
// minimum.
TEST(SceneDistance, ReliefGlobalMinimumFromFartherPoints) {
  const Scene scene = defaultHall();
  const SceneDescription& d = scene.description();
  std::mt19937_64 rng(23);
  std::uniform_real_distribution<double> unit(0, 1);
  for (const auto& r : d.reliefs) {
    const ReliefField field(r);
    const WallFrame f = wallFrame(d.room, r.wall);
    for (int q = 0; q < 4; ++q) {
      const double u = r.u0 + 0.3 + (r.u1 - r.u0 - 0.6) * unit(rng);
      const double v = r.v0 + 0.3 + (r.v1 - r.v0 - 0.6) * unit(rng);
      const double w = 0.05 + 0.05 * unit(rng);  // 5-10 cm in front of the wall
      const Vec3 p = f.toWorld({u, v, w});
      // Coarse pass at 1 mm, then 0.1 mm around every coarse sample that could hold the
      // minimum (a coarse sample is within c = 1 mm * sqrt((1 + G^2) / 2) of the surface's
      // closest point; every candidate within the best coarse value + c is refined).
      const double coarse = 1e-3, fine = 1e-4;
      const double c = coarse * std::sqrt(0.5 * (1 + field.bounds().slope * field.bounds().slope));
      const double reach = std::fabs(w - field.height(u, v).h) + coarse;
      const int n = static_cast<int>(std::ceil(reach / coarse));
      std::vector<std::tuple<double, double, double>> samples;
      double best_coarse = std::numeric_limits<double>::infinity();
      for (int i = -n; i <= n; ++i)
        for (int j = -n; j <= n; ++j) {
          const double su = u + i * coarse, sv = v + j * coarse;
          const double sh = field.height(su, sv).h;
          const double dist =
              std::sqrt((su - u) * (su - u) + (sv - v) * (sv - v) + (sh - w) * (sh - w));
          samples.emplace_back(dist, su, sv);
          best_coarse = std::min(best_coarse, dist);
        }
      double best_fine = best_coarse;
      const int m = static_cast<int>(coarse / fine);
      for (const auto& [dist, su, sv] : samples) {
        if (dist > best_coarse + c) continue;
        for (int i = -m; i <= m; ++i)
          for (int j = -m; j <= m; ++j) {
            const double fu = su + i * fine, fv = sv + j * fine;
            const double fh = field.height(fu, fv).h;
            best_fine = std::min(best_fine, std::sqrt((fu - u) * (fu - u) + (fv - v) * (fv - v) +
                                                      (fh - w) * (fh - w)));
          }
      }
      const double exact = scene.distance(p);
      EXPECT_LE(exact, best_fine + 1e-10);
      EXPECT_GE(exact, best_fine - fine * std::sqrt(0.5 * (1 + field.bounds().slope *
                                                                   field.bounds().slope)));
    }
  }
}

// ---- JSON ----

TEST(SceneJson, RoundTripGivesTheSameScene) {
  for (uint64_t seed : {1, 4}) {
    HallOptions o;
    o.seed = seed;
    o.relief_patches = 4;  // one on each wall
    const Scene a = Scene::hall(o);
    const std::string text = a.toJson();
    auto b = Scene::fromJson(text, "hall.scene.json");
    ASSERT_TRUE(b.isOk()) << b.status().message();
    EXPECT_EQ(b->toJson(), text);
    ASSERT_EQ(b->surfaceCount(), a.surfaceCount());
    for (uint32_t s = 0; s < a.surfaceCount(); ++s) {
      EXPECT_EQ(b->surfaceName(s), a.surfaceName(s));
      EXPECT_EQ(b->reflectance(s), a.reflectance(s));
    }
    std::mt19937_64 rng(seed);
    for (int i = 0; i < 3000; ++i) {
      const Vec3 origin = randomFreePoint(a, rng);
      const Vec3 dir = randomUnit(rng);
      SceneHit ha, hb;
      ASSERT_EQ(a.intersect(origin, dir, ha), b->intersect(origin, dir, hb));
      ASSERT_EQ(ha.t, hb.t);
      ASSERT_EQ(ha.surface, hb.surface);
      ASSERT_EQ(ha.normal, hb.normal);
      // Distances at the hit point (the relief search is the delicate one) and in free space.
      const Vec3 p = origin + dir * (ha.t * 0.999);
      uint32_t sa = 0, sb = 0;
      ASSERT_EQ(a.distance(p, &sa), b->distance(p, &sb));
      ASSERT_EQ(sa, sb);
      ASSERT_EQ(a.distance(origin), b->distance(origin));
    }
    // The generator options come back as provenance.
    ASSERT_TRUE(b->description().generator.has_value());
    EXPECT_EQ(b->description().generator->seed, seed);
    EXPECT_EQ(b->description().generator->relief_patches, 4);
  }
}

TEST(SceneJson, StationsKeyIsAllowedAndIgnored) {
  const Scene a = defaultHall();
  Json j = Json::parse(a.toJson());
  j["stations"] = Json::array({Json::array({4, 3, 1.5, 0})});
  auto b = Scene::fromJson(j.dump(2), "hall.scene.json");
  ASSERT_TRUE(b.isOk()) << b.status().message();
  EXPECT_EQ(b->toJson(), a.toJson());
}

// Reads a modified copy of the default hall's JSON; returns the error message ("" if none).
std::string errorFor(const std::function<void(Json&)>& edit) {
  Json j = Json::parse(defaultHall().toJson());
  edit(j);
  auto r = Scene::fromJson(j.dump(2), "hall.scene.json");
  return r.isOk() ? std::string() : r.status().message();
}

TEST(SceneJson, ErrorsNameTheFileAndTheField) {
  const struct {
    const char* what;
    std::function<void(Json&)> edit;
    const char* message;  // the whole message must be exactly this
  } cases[] = {
      {"missing field", [](Json& j) { j["boxes"][2].erase("height"); },
       "hall.scene.json: boxes[2].height: missing"},
      {"missing nested field", [](Json& j) { j["reliefs"][1]["waves"][3].erase("ku"); },
       "hall.scene.json: reliefs[1].waves[3].ku: missing"},
      {"missing list", [](Json& j) { j.erase("columns"); }, "hall.scene.json: columns: missing"},
      {"missing wall reflectance", [](Json& j) { j["room"]["wall_reflectance"].erase("east"); },
       "hall.scene.json: room.wall_reflectance.east: missing"},
      {"unknown field", [](Json& j) { j["room"]["lenght"] = 30; },
       "hall.scene.json: room.lenght: unknown field"},
      {"unknown top-level field", [](Json& j) { j["colums"] = Json::array(); },
       "hall.scene.json: colums: unknown field"},
      {"unknown field in a list element", [](Json& j) { j["windows"][4]["hight"] = 1; },
       "hall.scene.json: windows[4].hight: unknown field"},
      {"unknown generator option", [](Json& j) { j["generator"]["hall"]["colour"] = 1; },
       "hall.scene.json: generator.hall.colour: unknown field"},
      {"number as a string", [](Json& j) { j["columns"][1]["radius"] = "0.4"; },
       "hall.scene.json: columns[1].radius: must be a number"},
      {"object instead of a number", [](Json& j) { j["room"]["height"] = Json::object(); },
       "hall.scene.json: room.height: must be a number"},
      {"list is an object", [](Json& j) { j["boxes"] = Json::object(); },
       "hall.scene.json: boxes: must be an array"},
      {"list element not an object", [](Json& j) { j["columns"][0] = 3; },
       "hall.scene.json: columns[0]: must be an object"},
      {"bad wall name", [](Json& j) { j["windows"][0]["wall"] = "up"; },
       "hall.scene.json: windows[0].wall: must be \"south\", \"north\", \"west\" or \"east\""},
      {"negative seed", [](Json& j) { j["generator"]["hall"]["seed"] = -1; },
       "hall.scene.json: generator.hall.seed: must be an integer >= 0"},
      {"fractional count", [](Json& j) { j["generator"]["hall"]["furniture_boxes"] = 2.5; },
       "hall.scene.json: generator.hall.furniture_boxes: must be an integer in [0, 1000000]"},
      {"bad version", [](Json& j) { j["version"] = 2; },
       "hall.scene.json: version: 2 is not supported (this build reads version 1)"},
      {"version as a string", [](Json& j) { j["version"] = "1"; },
       "hall.scene.json: version: must be a number"},
      {"missing format", [](Json& j) { j.erase("format"); },
       "hall.scene.json: format: missing (not a scene file?)"},
      {"other format", [](Json& j) { j["format"] = "ply"; },
       "hall.scene.json: format: must be \"meshfuse-scene\""},
      {"valid JSON, invalid geometry", [](Json& j) { j["columns"][1]["x"] = j["columns"][0]["x"]; },
       "hall.scene.json: columns[1]: overlaps columns[0]"},
      {"negative size", [](Json& j) { j["boxes"][0]["half_y"] = -0.5; },
       "hall.scene.json: boxes[0].half_y: must be a positive number, not -0.5"},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.what);
    EXPECT_EQ(errorFor(c.edit), c.message);
  }
}

TEST(SceneJson, NotJsonOrNotAnObject) {
  auto r = Scene::fromJson("{\"format\": \"meshfuse-scene\", ", "broken.scene.json");
  ASSERT_FALSE(r.isOk());
  EXPECT_EQ(r.status().message().rfind("broken.scene.json: not valid JSON: ", 0), 0u)
      << r.status().message();
  r = Scene::fromJson("", "empty.scene.json");
  ASSERT_FALSE(r.isOk());
  EXPECT_EQ(r.status().message().rfind("empty.scene.json: not valid JSON", 0), 0u)
      << r.status().message();
  r = Scene::fromJson("[1, 2]", "array.scene.json");
  ASSERT_FALSE(r.isOk());
  EXPECT_EQ(r.status().message(), "array.scene.json: the document: must be an object");
  // A valid minimal document reads (no windows, columns, boxes or reliefs).
  Json j = Json::parse(defaultHall().toJson());
  for (const char* list : {"windows", "columns", "boxes", "reliefs"}) j[list] = Json::array();
  j.erase("generator");
  j.erase("surfaces");
  r = Scene::fromJson(j.dump(), "minimal.scene.json");
  ASSERT_TRUE(r.isOk()) << r.status().message();
  EXPECT_EQ(r->surfaceCount(), 6u);
}

// ---- free space and hall options ----

TEST(SceneFreeSpace, RefusesSolidsAndOutside) {
  const Scene scene = defaultHall();
  const SceneDescription& d = scene.description();
  EXPECT_TRUE(scene.checkFreeSpace({4, 3, 1.5}).isOk());
  for (size_t i = 0; i < d.columns.size(); ++i) {
    const auto& c = d.columns[i];
    const Status at_axis = scene.checkFreeSpace({c.x, c.y, 1.5});
    EXPECT_EQ(at_axis.message(), "inside column " + std::to_string(i));
    EXPECT_FALSE(scene.checkFreeSpace({c.x + 0.99 * c.radius, c.y, 7.9}).isOk());
    EXPECT_TRUE(scene.checkFreeSpace({c.x + 1.01 * c.radius, c.y, 7.9}).isOk());
  }
  for (size_t i = 0; i < d.boxes.size(); ++i) {
    const auto& b = d.boxes[i];
    EXPECT_EQ(scene.checkFreeSpace({b.x, b.y, 0.5 * b.height}).message(),
              "inside box " + std::to_string(i));
    // The corner of the rotated footprint, just inside, just below the top.
    const double yaw = b.yaw_deg * std::numbers::pi / 180;
    const double cx = 0.99 * b.half_x, cy = 0.99 * b.half_y;
    const Vec3 corner{b.x + cx * std::cos(yaw) - cy * std::sin(yaw),
                      b.y + cx * std::sin(yaw) + cy * std::cos(yaw), 0.99 * b.height};
    EXPECT_EQ(scene.checkFreeSpace(corner).message(), "inside box " + std::to_string(i));
    EXPECT_TRUE(scene.checkFreeSpace({b.x, b.y, b.height + 0.01}).isOk());
  }
  const RoomDescription& room = d.room;
  for (const Vec3& p :
       {Vec3{-0.1, 3, 1.5}, Vec3{4, -0.1, 1.5}, Vec3{4, 3, -0.1}, Vec3{room.length + 0.1, 3, 1.5},
        Vec3{4, room.width, 1.5}, Vec3{4, 3, room.height}, Vec3{4, 3, 0}, Vec3{NAN, 3, 1.5}})
    EXPECT_EQ(scene.checkFreeSpace(p).message(), "outside the hall");
  // Inside a window recess: behind the wall plane, so outside the hall's room.
  const auto& w = d.windows[0];
  const WallFrame f = wallFrame(room, w.wall);
  EXPECT_EQ(
      scene.checkFreeSpace(f.toWorld({0.5 * (w.u0 + w.u1), 0.5 * (w.v0 + w.v1), -0.1})).message(),
      "outside the hall");
  // Inside the wall behind a relief bump that stands out into the room.
  const auto& r = d.reliefs[0];
  const ReliefField field(r);
  const WallFrame rf = wallFrame(room, r.wall);
  bool found = false;
  for (double u = r.u0; u <= r.u1 && !found; u += 0.01)
    for (double v = r.v0; v <= r.v1 && !found; v += 0.01) {
      const double h = field.height(u, v).h;
      if (h < 0.005) continue;
      found = true;
      EXPECT_EQ(scene.checkFreeSpace(rf.toWorld({u, v, 0.5 * h})).message(),
                "behind relief 0 (inside the wall)");
      EXPECT_TRUE(scene.checkFreeSpace(rf.toWorld({u, v, h + 0.001})).isOk());
    }
  EXPECT_TRUE(found);
}

TEST(SceneHall, DefaultOptionsMakeTheDocumentedHall) {
  auto scene = Scene::tryHall(HallOptions{});
  ASSERT_TRUE(scene.isOk()) << scene.status().message();
  const SceneDescription& d = scene->description();
  EXPECT_EQ(d.windows.size(), 10u);
  EXPECT_EQ(d.columns.size(), 8u);
  EXPECT_EQ(d.boxes.size(), 6u);
  EXPECT_EQ(d.reliefs.size(), 3u);
  EXPECT_TRUE(validateSceneDescription(d).isOk());
  // The same options give the same hall; another seed another one.
  EXPECT_EQ(Scene::hall(HallOptions{}).toJson(), scene->toJson());
  HallOptions other;
  other.seed = 2;
  EXPECT_NE(Scene::hall(other).toJson(), scene->toJson());
}

TEST(SceneHall, TryHallRefusesBadOptionsByName) {
  // The limits named below are real: just inside them the hall is built.
  for (const auto& edit : std::vector<std::function<void(HallOptions&)>>{
           [](HallOptions& o) {
             o.window_width = 4.99;
             o.relief_patches = 2;  // the long walls are all windows: reliefs on the others
           },
           [](HallOptions& o) { o.column_radius = 1.4; },
           [](HallOptions& o) { o.column_wall_gap = 0.03; },
           [](HallOptions& o) { o.window_sill = 5.4; }}) {
    HallOptions o;
    edit(o);
    auto r = Scene::tryHall(o);
    EXPECT_TRUE(r.isOk()) << r.status().message();
  }
  const struct {
    std::function<void(HallOptions&)> edit;
    const char* names;  // the message must contain this
  } cases[] = {
      {[](HallOptions& o) { o.length = -1; }, "hall length"},
      {[](HallOptions& o) { o.width = 0; }, "hall width"},
      {[](HallOptions& o) { o.height = NAN; }, "hall height"},
      {[](HallOptions& o) { o.height = INFINITY; }, "hall height"},
      {[](HallOptions& o) { o.column_radius = 0; }, "column radius"},
      {[](HallOptions& o) { o.column_wall_gap = -0.1; }, "column wall gap"},
      {[](HallOptions& o) { o.window_width = -1; }, "window width"},
      {[](HallOptions& o) { o.window_height = 0; }, "window height"},
      {[](HallOptions& o) { o.window_sill = 0; }, "window sill"},
      {[](HallOptions& o) { o.window_depth = 0; }, "window depth"},
      {[](HallOptions& o) { o.relief_width = 0; }, "relief width"},
      {[](HallOptions& o) { o.relief_height = -2; }, "relief height"},
      {[](HallOptions& o) { o.columns_per_side = -1; }, "columns per side"},
      {[](HallOptions& o) { o.windows_per_long_wall = 1001; }, "windows per long wall"},
      {[](HallOptions& o) { o.furniture_boxes = -3; }, "furniture boxes"},
      {[](HallOptions& o) { o.relief_patches = 101; }, "relief patches"},
      // Options each valid on its own that do not make a hall.
      {[](HallOptions& o) { o.furniture_boxes = 400; }, "furniture box"},
      {[](HallOptions& o) { o.window_width = 5.01; }, "window width must be at most 5 m"},
      {[](HallOptions& o) { o.window_depth = 2.5; }, "window depth 2.5 m"},
      {[](HallOptions& o) { o.window_sill = 6; }, "window sill + window height"},
      {[](HallOptions& o) { o.window_height = 7; }, "window sill + window height"},
      {[](HallOptions& o) { o.column_radius = 3; }, "column radius must be below 3 m"},
      {[](HallOptions& o) {
         o.width = 6;
         o.column_radius = 1.2;
       },
       "column radius and column wall gap"},
      {[](HallOptions& o) { o.column_wall_gap = 0; }, "column wall gap"},
      {[](HallOptions& o) { o.relief_width = 40; }, "relief"},
  };
  for (const auto& c : cases) {
    HallOptions o;
    c.edit(o);
    auto r = Scene::tryHall(o);
    ASSERT_FALSE(r.isOk()) << c.names;
    EXPECT_NE(r.status().message().find(c.names), std::string::npos)
        << "'" << r.status().message() << "' does not name " << c.names;
    EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument);
  }
}

}  // namespace
}  // namespace meshfuse
