// Validation of a scene description. The rules are what the exact queries rely on, not taste:
// solids must not overlap or touch (distance() measures to the boundary of the free space and
// treats each solid's surface on its own), windows and reliefs must not share wall area (the
// flat wall has a hole for each), recesses and relief slabs stay clear of the neighbouring walls
// (so the pieces near a corner never meet), and a relief patch must be at least two margins
// wide (then only one smootherstep ramp varies at a time, which the slope bounds assume).
#include "meshfuse/scene/scene_description.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <string>

namespace meshfuse {

namespace {

// Maxima of the smootherstep S(x) = 6x^5 - 15x^4 + 10x^3 and its derivatives on [0, 1].
constexpr double kSmoothSlope = 15.0 / 8.0;            // S'(1/2)
constexpr double kSmoothCurvature = 5.773502691896258;  // |S''| at (3 -+ sqrt 3) / 6: 10/sqrt(3)

bool finite(double v) { return std::isfinite(v); }

std::string num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.9g", v);
  return buf;
}

Status checkReflectance(double r, const std::string& where) {
  if (!(r >= 0 && r <= 1)) return Status::invalid(where + ": must be in [0, 1], not " + num(r));
  return Status::ok();
}

Status checkPositive(double v, const std::string& where) {
  if (!(finite(v) && v > 0)) return Status::invalid(where + ": must be a positive number, not " + num(v));
  return Status::ok();
}

Status checkFinite(double v, const std::string& where) {
  if (!finite(v)) return Status::invalid(where + ": must be a finite number");
  return Status::ok();
}

bool rectsTouch(double au0, double au1, double av0, double av1, double bu0, double bu1, double bv0,
                double bv1) {
  return au0 <= bu1 && bu0 <= au1 && av0 <= bv1 && bv0 <= av1;
}

struct Footprint {  // a box's footprint: centre, unit axes, half extents
  double cx, cy, ax, ay, hx, hy;  // axis 1 = (ax, ay), axis 2 = (-ay, ax)
};

Footprint footprintOf(const BoxDescription& b) {
  const double yaw = b.yaw_deg * (std::numbers::pi / 180.0);
  return {b.x, b.y, std::cos(yaw), std::sin(yaw), b.half_x, b.half_y};
}

// Separating-axis test for two rotated rectangles: true if no axis separates them by more
// than gap.
bool footprintsWithin(const Footprint& a, const Footprint& b, double gap) {
  const double axes[4][2] = {{a.ax, a.ay}, {-a.ay, a.ax}, {b.ax, b.ay}, {-b.ay, b.ax}};
  const double dx = b.cx - a.cx, dy = b.cy - a.cy;
  for (const auto& n : axes) {
    const double ra = a.hx * std::fabs(a.ax * n[0] + a.ay * n[1]) +
                      a.hy * std::fabs(-a.ay * n[0] + a.ax * n[1]);
    const double rb = b.hx * std::fabs(b.ax * n[0] + b.ay * n[1]) +
                      b.hy * std::fabs(-b.ay * n[0] + b.ax * n[1]);
    if (std::fabs(dx * n[0] + dy * n[1]) > ra + rb + gap) return false;
  }
  return true;
}

// Distance from (x, y) to a footprint (0 inside).
double footprintDistance(const Footprint& f, double x, double y) {
  const double qx = x - f.cx, qy = y - f.cy;
  const double lx = f.ax * qx + f.ay * qy, ly = -f.ay * qx + f.ax * qy;
  const double ex = std::max(0.0, std::fabs(lx) - f.hx), ey = std::max(0.0, std::fabs(ly) - f.hy);
  return std::hypot(ex, ey);
}

}  // namespace

const char* wallSideName(WallSide side) {
  switch (side) {
    case WallSide::kSouth: return "south";
    case WallSide::kNorth: return "north";
    case WallSide::kWest: return "west";
    case WallSide::kEast: return "east";
  }
  return "?";
}

double boxFootprintDistance(const BoxDescription& box, double x, double y) {
  return footprintDistance(footprintOf(box), x, y);
}
bool boxFootprintsWithin(const BoxDescription& a, const BoxDescription& b, double gap) {
  return footprintsWithin(footprintOf(a), footprintOf(b), gap);
}
void boxFootprintExtent(const BoxDescription& box, double& ex, double& ey) {
  const Footprint f = footprintOf(box);
  ex = f.hx * std::fabs(f.ax) + f.hy * std::fabs(f.ay);
  ey = f.hx * std::fabs(f.ay) + f.hy * std::fabs(f.ax);
}

double wallLength(const RoomDescription& room, WallSide side) {
  return side == WallSide::kSouth || side == WallSide::kNorth ? room.length : room.width;
}

ReliefBounds reliefBounds(const ReliefDescription& relief) {
  // h = w f with w the product of the border ramps and f the sum of waves; the bounds follow
  // from the product rule with |w| <= 1, |grad w| <= sqrt(2) S'max / m and
  // ||Hess w|| <= (S''max + S'max^2) / m^2 (row-sum norm of w's Hessian).
  double f0 = 0, f1 = 0, f2 = 0;
  for (const auto& w : relief.waves) {
    const double a = std::fabs(w.amplitude), k = std::hypot(w.ku, w.kv);
    f0 += a;
    f1 += a * k;
    f2 += a * k * k;
  }
  const double m = relief.margin;
  const double w1 = std::sqrt(2.0) * kSmoothSlope / m;
  const double w2 = (kSmoothCurvature + kSmoothSlope * kSmoothSlope) / (m * m);
  ReliefBounds b;
  b.amplitude = f0;
  b.slope = f0 * w1 + f1;
  b.curvature = f0 * w2 + 2 * w1 * f1 + f2;
  return b;
}

Status validateSceneDescription(const SceneDescription& s) {
  const RoomDescription& room = s.room;
  MESHFUSE_RETURN_IF_ERROR(checkPositive(room.length, "room.length"));
  MESHFUSE_RETURN_IF_ERROR(checkPositive(room.width, "room.width"));
  MESHFUSE_RETURN_IF_ERROR(checkPositive(room.height, "room.height"));
  if (room.length > 1e4 || room.width > 1e4 || room.height > 1e4)
    return Status::invalid("room: sizes above 10 km are not supported");
  MESHFUSE_RETURN_IF_ERROR(checkReflectance(room.floor_reflectance, "room.floor_reflectance"));
  MESHFUSE_RETURN_IF_ERROR(checkReflectance(room.ceiling_reflectance, "room.ceiling_reflectance"));
  for (int w = 0; w < 4; ++w)
    MESHFUSE_RETURN_IF_ERROR(checkReflectance(
        room.wall_reflectance[w],
        std::string("room.wall_reflectance.") + wallSideName(static_cast<WallSide>(w))));

  // Reliefs first: their amplitude is the clearance every solid keeps from the walls.
  double max_amplitude = 0;
  for (size_t i = 0; i < s.reliefs.size(); ++i) {
    const ReliefDescription& r = s.reliefs[i];
    const std::string at = "reliefs[" + std::to_string(i) + "]";
    for (double v : {r.u0, r.u1, r.v0, r.v1}) MESHFUSE_RETURN_IF_ERROR(checkFinite(v, at));
    MESHFUSE_RETURN_IF_ERROR(checkPositive(r.margin, at + ".margin"));
    MESHFUSE_RETURN_IF_ERROR(checkReflectance(r.reflectance, at + ".reflectance"));
    if (r.waves.empty() || r.waves.size() > 64)
      return Status::invalid(at + ".waves: must hold 1 to 64 waves");
    for (size_t k = 0; k < r.waves.size(); ++k) {
      const ReliefWave& w = r.waves[k];
      const std::string wat = at + ".waves[" + std::to_string(k) + "]";
      if (!(finite(w.amplitude) && w.amplitude >= 0))
        return Status::invalid(wat + ".amplitude: must be a number >= 0");
      MESHFUSE_RETURN_IF_ERROR(checkFinite(w.ku, wat + ".ku"));
      MESHFUSE_RETURN_IF_ERROR(checkFinite(w.kv, wat + ".kv"));
      MESHFUSE_RETURN_IF_ERROR(checkFinite(w.phase, wat + ".phase"));
      if (std::hypot(w.ku, w.kv) > 1e5)
        return Status::invalid(wat + ": wave number above 1e5 rad/m (features below 0.06 mm)");
    }
    if (!(r.u1 - r.u0 >= 2 * r.margin) || !(r.v1 - r.v0 >= 2 * r.margin))
      return Status::invalid(at + ": the patch must be at least two margins wide and high");
    const ReliefBounds b = reliefBounds(r);
    if (b.amplitude > 0.5) return Status::invalid(at + ".waves: amplitudes add up to more than 0.5 m");
    if (b.slope > kMaxReliefSlope)
      return Status::invalid(at + ".waves: too steep (slope bound " + num(b.slope) + " > " +
                             num(kMaxReliefSlope) + ")");
    max_amplitude = std::max(max_amplitude, b.amplitude);
  }
  for (size_t i = 0; i < s.reliefs.size(); ++i) {
    const ReliefDescription& r = s.reliefs[i];
    const std::string at = "reliefs[" + std::to_string(i) + "]";
    const double len = wallLength(room, r.wall), a = reliefBounds(r).amplitude;
    // Strictly more than every relief's amplitude from the wall's ends: relief slabs of two
    // walls meeting in a corner then never overlap.
    if (!(r.u0 > max_amplitude && r.u1 < len - max_amplitude && r.v0 > a &&
          r.v1 < room.height - a))
      return Status::invalid(at + ": the patch must lie inside the " + wallSideName(r.wall) +
                             " wall, clear of its edges");
    for (size_t j = 0; j < i; ++j) {
      const ReliefDescription& o = s.reliefs[j];
      if (o.wall == r.wall && rectsTouch(r.u0, r.u1, r.v0, r.v1, o.u0, o.u1, o.v0, o.v1))
        return Status::invalid(at + ": overlaps reliefs[" + std::to_string(j) + "]");
    }
  }

  for (size_t i = 0; i < s.windows.size(); ++i) {
    const WindowDescription& w = s.windows[i];
    const std::string at = "windows[" + std::to_string(i) + "]";
    for (double v : {w.u0, w.u1, w.v0, w.v1}) MESHFUSE_RETURN_IF_ERROR(checkFinite(v, at));
    MESHFUSE_RETURN_IF_ERROR(checkPositive(w.depth, at + ".depth"));
    MESHFUSE_RETURN_IF_ERROR(checkReflectance(w.side_reflectance, at + ".side_reflectance"));
    MESHFUSE_RETURN_IF_ERROR(checkReflectance(w.back_reflectance, at + ".back_reflectance"));
    if (!(w.u1 > w.u0)) return Status::invalid(at + ".u1: must be greater than u0");
    if (!(w.v1 > w.v0)) return Status::invalid(at + ".v1: must be greater than v0");
    const double len = wallLength(room, w.wall);
    // At least its depth from the wall's ends: recesses of two walls meeting in a corner
    // then never overlap behind it.
    if (!(w.u0 >= w.depth && w.u1 <= len - w.depth && w.v0 > 0 && w.v1 < room.height))
      return Status::invalid(at + ": the opening must lie inside the " + wallSideName(w.wall) +
                             " wall, at least its depth from the wall's ends");
    for (size_t j = 0; j < i; ++j) {
      const WindowDescription& o = s.windows[j];
      if (o.wall == w.wall && rectsTouch(w.u0, w.u1, w.v0, w.v1, o.u0, o.u1, o.v0, o.v1))
        return Status::invalid(at + ": overlaps windows[" + std::to_string(j) + "]");
    }
    for (size_t j = 0; j < s.reliefs.size(); ++j) {
      const ReliefDescription& o = s.reliefs[j];
      if (o.wall == w.wall && rectsTouch(w.u0, w.u1, w.v0, w.v1, o.u0, o.u1, o.v0, o.v1))
        return Status::invalid(at + ": overlaps reliefs[" + std::to_string(j) + "]");
    }
  }

  const double clear = max_amplitude;  // solids stay strictly farther than this from the walls
  for (size_t i = 0; i < s.columns.size(); ++i) {
    const ColumnDescription& c = s.columns[i];
    const std::string at = "columns[" + std::to_string(i) + "]";
    MESHFUSE_RETURN_IF_ERROR(checkFinite(c.x, at + ".x"));
    MESHFUSE_RETURN_IF_ERROR(checkFinite(c.y, at + ".y"));
    MESHFUSE_RETURN_IF_ERROR(checkPositive(c.radius, at + ".radius"));
    MESHFUSE_RETURN_IF_ERROR(checkReflectance(c.reflectance, at + ".reflectance"));
    if (!(c.x - c.radius > clear && c.x + c.radius < room.length - clear &&
          c.y - c.radius > clear && c.y + c.radius < room.width - clear))
      return Status::invalid(at + ": must stand inside the room, clear of the walls" +
                             (clear > 0 ? " (by more than the reliefs' amplitude)" : ""));
    for (size_t j = 0; j < i; ++j) {
      const ColumnDescription& o = s.columns[j];
      if (std::hypot(c.x - o.x, c.y - o.y) <= c.radius + o.radius)
        return Status::invalid(at + ": overlaps columns[" + std::to_string(j) + "]");
    }
  }
  for (size_t i = 0; i < s.boxes.size(); ++i) {
    const BoxDescription& b = s.boxes[i];
    const std::string at = "boxes[" + std::to_string(i) + "]";
    MESHFUSE_RETURN_IF_ERROR(checkFinite(b.x, at + ".x"));
    MESHFUSE_RETURN_IF_ERROR(checkFinite(b.y, at + ".y"));
    MESHFUSE_RETURN_IF_ERROR(checkPositive(b.half_x, at + ".half_x"));
    MESHFUSE_RETURN_IF_ERROR(checkPositive(b.half_y, at + ".half_y"));
    MESHFUSE_RETURN_IF_ERROR(checkPositive(b.height, at + ".height"));
    MESHFUSE_RETURN_IF_ERROR(checkFinite(b.yaw_deg, at + ".yaw_deg"));
    MESHFUSE_RETURN_IF_ERROR(checkReflectance(b.reflectance, at + ".reflectance"));
    if (!(b.height < room.height))
      return Status::invalid(at + ".height: must be below the ceiling (" + num(room.height) + ")");
    const Footprint f = footprintOf(b);
    double ex, ey;
    boxFootprintExtent(b, ex, ey);
    if (!(b.x - ex > clear && b.x + ex < room.length - clear && b.y - ey > clear &&
          b.y + ey < room.width - clear))
      return Status::invalid(at + ": must stand inside the room, clear of the walls" +
                             (clear > 0 ? " (by more than the reliefs' amplitude)" : ""));
    for (size_t j = 0; j < s.columns.size(); ++j) {
      const ColumnDescription& c = s.columns[j];
      if (footprintDistance(f, c.x, c.y) <= c.radius)
        return Status::invalid(at + ": overlaps columns[" + std::to_string(j) + "]");
    }
    for (size_t j = 0; j < i; ++j)
      if (footprintsWithin(f, footprintOf(s.boxes[j]), 0))
        return Status::invalid(at + ": overlaps boxes[" + std::to_string(j) + "]");
  }
  return Status::ok();
}

}  // namespace meshfuse
