// Scene: primitives, the accelerated ray cast and the exact distance.
//
// Acceleration. A general 3D structure (BVH, 3D grid) pays for the hall's six huge faces on
// every ray, yet every ray that starts in the room leaves the room box through exactly one
// face, found in closed form by a slab test. So the accelerated cast is
//   1. the room box's exit face; if the exit point lies in a window opening, the ray goes on
//      into that recess (its five rectangles are tried), if it lies in a relief patch, the
//      relief is searched; otherwise the face is the candidate hit;
//   2. everything that stands in the room - columns, boxes, and the in-room part of the relief
//      slabs - is a vertical prism over a footprint, so a 2D uniform grid over the floor plan
//      (each cell lists the objects whose footprint box overlaps it) is walked along the ray's
//      projection (Amanatides-Woo) until the next cell starts beyond the best hit so far.
// A ray thus tests the few objects near its path and one face, whatever the scene's size.
// The walk keeps a mailbox of the objects it tried: an object spans several cells, and a relief
// search is costly. A scanner column's rays share their floor-plan line, so a RayFan finds the
// objects along it once, ordered by where the line enters their footprints; its rays then go
// down that short list instead of walking the grid, and get the same answers (intersectFan).
// Origins outside the room (inside a recess, behind a wall) are rare and take the brute-force
// path, which tries every primitive and is also the oracle the tests compare against. Both
// paths call the same primitive functions, so they agree to the bit.
//
// Distance. The scene has tens of primitives, so distance() computes each one's box distance
// (a lower bound), visits them in increasing order and stops at the first bound beyond the best
// exact distance; the relief's branch and bound gets that best as its search radius.
#include "meshfuse/scene/scene.h"

#include <algorithm>
#include <array>
#include <cassert>
#include <cmath>
#include <limits>
#include <numbers>
#include <tuple>

#include "meshfuse/scene/relief.h"

namespace meshfuse {

namespace {

constexpr double kMinT = 1e-9;
constexpr uint32_t kNoPrimitive = 0xffffffffu;
constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kGridCell = 2.0;  // metres; on the default hall 2-4 m cells cast 10-30% faster than 0.5-1 m

enum class Kind : uint8_t { kFace, kRecess, kColumn, kBox, kRelief };

// An axis-aligned closed rectangle: coordinate `coord` on `axis`, [lo1, hi1] x [lo2, hi2] on
// the other two axes a1 < a2.
struct AxisRect {
  int axis = 0, a1 = 1, a2 = 2;
  double coord = 0, lo1 = 0, hi1 = 0, lo2 = 0, hi2 = 0;
};

AxisRect makeRect(int axis, double coord, double lo1, double hi1, double lo2, double hi2) {
  AxisRect r;
  r.axis = axis;
  r.a1 = axis == 0 ? 1 : 0;
  r.a2 = axis == 2 ? 1 : 2;
  r.coord = coord;
  r.lo1 = lo1;
  r.hi1 = hi1;
  r.lo2 = lo2;
  r.hi2 = hi2;
  return r;
}

inline bool hitRect(const AxisRect& r, const Vec3& o, const Vec3& d, double tmin, double tmax,
                    double& t, double& x1, double& x2) {
  const double da = d[r.axis];
  if (da == 0) return false;
  const double tt = (r.coord - o[r.axis]) / da;
  if (!(tt > tmin && tt < tmax)) return false;
  x1 = o[r.a1] + tt * d[r.a1];
  x2 = o[r.a2] + tt * d[r.a2];
  if (x1 < r.lo1 || x1 > r.hi1 || x2 < r.lo2 || x2 > r.hi2) return false;
  t = tt;
  return true;
}

inline Vec3 axisNormal(int axis, double da) {
  Vec3 n;
  n[axis] = da > 0 ? -1 : 1;
  return n;
}

inline double outside(double x, double lo, double hi) {
  return x < lo ? lo - x : (x > hi ? x - hi : 0);
}

inline double rectSquared(const AxisRect& r, const Vec3& p) {
  const double s = p[r.axis] - r.coord;
  const double e1 = outside(p[r.a1], r.lo1, r.hi1), e2 = outside(p[r.a2], r.lo2, r.hi2);
  return s * s + e1 * e1 + e2 * e2;
}

inline double boxSquared(const Aabb& b, const Vec3& p) {
  const double ex = outside(p.x, b.lo.x, b.hi.x), ey = outside(p.y, b.lo.y, b.hi.y),
               ez = outside(p.z, b.lo.z, b.hi.z);
  return ex * ex + ey * ey + ez * ez;
}

// A window opening or a relief patch in a wall face, in the face's (a1, a2) coordinates; the
// primitive that takes over behind it.
struct Opening {
  double lo1, hi1, lo2, hi2;
  uint32_t primitive;
  bool strictlyInside(double x1, double x2) const {
    return x1 > lo1 && x1 < hi1 && x2 > lo2 && x2 < hi2;
  }
};

struct RoomFace {
  AxisRect rect;
  uint32_t surface = 0;
  std::vector<Opening> openings;
};

struct Recess {
  std::array<AxisRect, 5> faces;  // [0] the back, then the four sides
  uint32_t side_surface = 0, back_surface = 0;
};

struct Column {
  double cx, cy, r, height;
  uint32_t surface;
};

struct Box {
  double cx, cy, c, s, hx, hy, h;  // c, s: cos and sin of the yaw
  uint32_t surface;
  // World -> box frame (x, y only; z is shared).
  void toLocal(double x, double y, double& lx, double& ly) const {
    const double qx = x - cx, qy = y - cy;
    lx = c * qx + s * qy;
    ly = -s * qx + c * qy;
  }
};

struct Relief {
  ReliefField field;
  WallFrame frame;
  uint32_t surface;
};

struct Primitive {
  Kind kind;
  uint32_t index;
  Aabb box;
};

}  // namespace

struct Scene::Impl {
  SceneDescription desc;
  std::vector<std::string> names;
  std::vector<float> reflectances;
  std::array<RoomFace, 6> faces;  // floor, ceiling, south, north, west, east
  std::vector<Recess> recesses;
  std::vector<Column> columns;
  std::vector<Box> boxes;
  std::vector<Relief> reliefs;
  std::vector<Primitive> primitives;
  Aabb bounds;

  // The floor-plan grid: cell (ix, iy) lists grid_items[grid_start[c] .. grid_start[c + 1]).
  int nx = 1, ny = 1;
  double cell_x = 1, cell_y = 1, inv_cell_x = 1, inv_cell_y = 1;
  std::vector<uint32_t> grid_start, grid_items;

  explicit Impl(const SceneDescription& d);
  uint32_t addSurface(std::string name, double reflectance) {
    names.push_back(std::move(name));
    reflectances.push_back(static_cast<float>(reflectance));
    return static_cast<uint32_t>(names.size() - 1);
  }
  bool hitPrimitive(uint32_t prim, const Vec3& o, const Vec3& d, SceneHit& best) const;
  bool intersectAll(const Vec3& o, const Vec3& d, SceneHit& hit) const;
  bool castExit(const Vec3& o, const Vec3& d, SceneHit& best, uint32_t& opening) const;
  bool intersectFast(const Vec3& o, const Vec3& d, SceneHit& hit) const;
  bool intersectFan(const RayFan& fan, const Vec3& d, SceneHit& hit) const;
  double squaredDistance(uint32_t prim, const Vec3& p, double upper, uint32_t& surface) const;
  double faceSquared(int face, const Vec3& p) const;
};

Scene::Impl::Impl(const SceneDescription& d) : desc(d) {
  const RoomDescription& room = d.room;
  const double L = room.length, W = room.width, H = room.height;
  const char* face_names[6] = {"floor", "ceiling", "wall south", "wall north", "wall west",
                               "wall east"};
  const double face_refl[6] = {room.floor_reflectance, room.ceiling_reflectance,
                               room.wall_reflectance[0], room.wall_reflectance[1],
                               room.wall_reflectance[2], room.wall_reflectance[3]};
  const AxisRect face_rects[6] = {makeRect(2, 0, 0, L, 0, W), makeRect(2, H, 0, L, 0, W),
                                  makeRect(1, 0, 0, L, 0, H), makeRect(1, W, 0, L, 0, H),
                                  makeRect(0, 0, 0, W, 0, H), makeRect(0, L, 0, W, 0, H)};
  for (int f = 0; f < 6; ++f) {
    faces[f].rect = face_rects[f];
    faces[f].surface = addSurface(face_names[f], face_refl[f]);
    primitives.push_back({Kind::kFace, static_cast<uint32_t>(f),
                          Aabb{Vec3{f == 5 ? L : 0, f == 3 ? W : 0, f == 1 ? H : 0},
                               Vec3{f == 4 ? 0 : L, f == 2 ? 0 : W, f == 0 ? 0 : H}}});
  }
  const auto wall_face = [](WallSide s) { return 2 + static_cast<int>(s); };

  for (size_t i = 0; i < d.windows.size(); ++i) {
    const WindowDescription& w = d.windows[i];
    const WallFrame fr = wallFrame(room, w.wall);
    const double n_back = fr.plane - fr.inward * w.depth;
    const double n_lo = std::min(fr.plane, n_back), n_hi = std::max(fr.plane, n_back);
    Recess r;
    r.faces[0] = makeRect(fr.normal_axis, n_back, w.u0, w.u1, w.v0, w.v1);
    r.faces[1] = makeRect(fr.u_axis, w.u0, n_lo, n_hi, w.v0, w.v1);
    r.faces[2] = makeRect(fr.u_axis, w.u1, n_lo, n_hi, w.v0, w.v1);
    if (fr.u_axis == 0) {  // sill and lintel: (x, y) = (u, normal)
      r.faces[3] = makeRect(2, w.v0, w.u0, w.u1, n_lo, n_hi);
      r.faces[4] = makeRect(2, w.v1, w.u0, w.u1, n_lo, n_hi);
    } else {  // (x, y) = (normal, u)
      r.faces[3] = makeRect(2, w.v0, n_lo, n_hi, w.u0, w.u1);
      r.faces[4] = makeRect(2, w.v1, n_lo, n_hi, w.u0, w.u1);
    }
    const std::string base = "window " + std::to_string(i);
    r.side_surface = addSurface(base + " sides", w.side_reflectance);
    r.back_surface = addSurface(base + " back", w.back_reflectance);
    Aabb box;
    Vec3 lo, hi;
    lo[fr.u_axis] = w.u0;
    hi[fr.u_axis] = w.u1;
    lo[fr.normal_axis] = n_lo;
    hi[fr.normal_axis] = n_hi;
    lo.z = w.v0;
    hi.z = w.v1;
    box.extend(lo);
    box.extend(hi);
    const auto prim = static_cast<uint32_t>(primitives.size());
    primitives.push_back({Kind::kRecess, static_cast<uint32_t>(recesses.size()), box});
    recesses.push_back(r);
    faces[wall_face(w.wall)].openings.push_back({w.u0, w.u1, w.v0, w.v1, prim});
  }

  std::vector<uint32_t> grid_objects;  // primitives in the floor-plan grid
  for (size_t i = 0; i < d.columns.size(); ++i) {
    const ColumnDescription& c = d.columns[i];
    const uint32_t s = addSurface("column " + std::to_string(i), c.reflectance);
    grid_objects.push_back(static_cast<uint32_t>(primitives.size()));
    primitives.push_back({Kind::kColumn, static_cast<uint32_t>(columns.size()),
                          Aabb{Vec3{c.x - c.radius, c.y - c.radius, 0},
                               Vec3{c.x + c.radius, c.y + c.radius, H}}});
    columns.push_back({c.x, c.y, c.radius, H, s});
  }
  for (size_t i = 0; i < d.boxes.size(); ++i) {
    const BoxDescription& b = d.boxes[i];
    const double yaw = b.yaw_deg * (std::numbers::pi / 180.0);
    Box box{b.x, b.y, std::cos(yaw), std::sin(yaw), b.half_x, b.half_y, b.height, 0};
    box.surface = addSurface("box " + std::to_string(i), b.reflectance);
    const double ex = box.hx * std::fabs(box.c) + box.hy * std::fabs(box.s);
    const double ey = box.hx * std::fabs(box.s) + box.hy * std::fabs(box.c);
    grid_objects.push_back(static_cast<uint32_t>(primitives.size()));
    primitives.push_back({Kind::kBox, static_cast<uint32_t>(boxes.size()),
                          Aabb{Vec3{b.x - ex, b.y - ey, 0}, Vec3{b.x + ex, b.y + ey, b.height}}});
    boxes.push_back(box);
  }
  for (size_t i = 0; i < d.reliefs.size(); ++i) {
    const ReliefDescription& rd = d.reliefs[i];
    Relief r{ReliefField(rd), wallFrame(room, rd.wall), 0};
    r.surface = addSurface("relief " + std::to_string(i), rd.reflectance);
    const double a = r.field.bounds().amplitude;
    Vec3 lo, hi;
    lo[r.frame.u_axis] = rd.u0;
    hi[r.frame.u_axis] = rd.u1;
    lo[r.frame.normal_axis] = r.frame.plane - a;
    hi[r.frame.normal_axis] = r.frame.plane + a;
    lo.z = rd.v0;
    hi.z = rd.v1;
    const auto prim = static_cast<uint32_t>(primitives.size());
    grid_objects.push_back(prim);
    primitives.push_back({Kind::kRelief, static_cast<uint32_t>(reliefs.size()), Aabb{lo, hi}});
    reliefs.push_back(std::move(r));
    faces[wall_face(rd.wall)].openings.push_back({rd.u0, rd.u1, rd.v0, rd.v1, prim});
  }
  for (const auto& p : primitives) bounds.extend(p.box);

  // The floor-plan grid, over the room's footprint (the walk only runs inside the room).
  nx = std::clamp(static_cast<int>(std::ceil(L / kGridCell)), 1, 1024);
  ny = std::clamp(static_cast<int>(std::ceil(W / kGridCell)), 1, 1024);
  cell_x = L / nx;
  cell_y = W / ny;
  inv_cell_x = 1 / cell_x;
  inv_cell_y = 1 / cell_y;
  std::vector<std::vector<uint32_t>> cells(static_cast<size_t>(nx) * ny);
  for (uint32_t prim : grid_objects) {
    const Aabb& b = primitives[prim].box;
    const double pad = 1e-9 * std::max(L, W);  // a hit on a cell border is listed on both sides
    const int x0 = std::clamp(static_cast<int>(std::floor((b.lo.x - pad) * inv_cell_x)), 0, nx - 1);
    const int x1 = std::clamp(static_cast<int>(std::floor((b.hi.x + pad) * inv_cell_x)), 0, nx - 1);
    const int y0 = std::clamp(static_cast<int>(std::floor((b.lo.y - pad) * inv_cell_y)), 0, ny - 1);
    const int y1 = std::clamp(static_cast<int>(std::floor((b.hi.y + pad) * inv_cell_y)), 0, ny - 1);
    for (int iy = y0; iy <= y1; ++iy)
      for (int ix = x0; ix <= x1; ++ix) cells[static_cast<size_t>(iy) * nx + ix].push_back(prim);
  }
  grid_start.assign(cells.size() + 1, 0);
  for (size_t c = 0; c < cells.size(); ++c) {
    grid_start[c + 1] = grid_start[c] + static_cast<uint32_t>(cells[c].size());
    grid_items.insert(grid_items.end(), cells[c].begin(), cells[c].end());
  }
}

// Tries one primitive; on a hit closer than best.t, overwrites best and returns true.
bool Scene::Impl::hitPrimitive(uint32_t prim, const Vec3& o, const Vec3& d, SceneHit& best) const {
  const Primitive& P = primitives[prim];
  double t, x1, x2;
  switch (P.kind) {
    case Kind::kFace: {
      const RoomFace& f = faces[P.index];
      if (!hitRect(f.rect, o, d, kMinT, best.t, t, x1, x2)) return false;
      for (const Opening& op : f.openings)
        if (op.strictlyInside(x1, x2)) return false;
      best = {t, axisNormal(f.rect.axis, d[f.rect.axis]), f.surface};
      return true;
    }
    case Kind::kRecess: {
      const Recess& r = recesses[P.index];
      bool hit = false;
      for (int k = 0; k < 5; ++k)
        if (hitRect(r.faces[k], o, d, kMinT, best.t, t, x1, x2)) {
          best = {t, axisNormal(r.faces[k].axis, d[r.faces[k].axis]),
                  k == 0 ? r.back_surface : r.side_surface};
          hit = true;
        }
      return hit;
    }
    case Kind::kColumn: {
      const Column& c = columns[P.index];
      const double ox = o.x - c.cx, oy = o.y - c.cy;
      const double a = d.x * d.x + d.y * d.y;
      if (a == 0) return false;
      const double b = ox * d.x + oy * d.y;
      const double cc = ox * ox + oy * oy - c.r * c.r;
      const double disc = b * b - a * cc;
      if (disc < 0) return false;
      // Roots of a t^2 + 2 b t + cc without cancellation.
      const double q = -(b + std::copysign(std::sqrt(disc), b));
      if (q == 0) return false;
      double t1 = q / a, t2 = cc / q;
      if (t1 > t2) std::swap(t1, t2);
      for (const double tt : {t1, t2}) {
        if (!(tt > kMinT && tt < best.t)) continue;
        const double z = o.z + tt * d.z;
        if (z < 0 || z > c.height) continue;
        Vec3 n{(ox + tt * d.x) / c.r, (oy + tt * d.y) / c.r, 0};
        if (dot(n, d) > 0) n = -n;
        best = {tt, n, c.surface};
        return true;
      }
      return false;
    }
    case Kind::kBox: {
      const Box& b = boxes[P.index];
      double l[3], ld[3];
      b.toLocal(o.x, o.y, l[0], l[1]);
      l[2] = o.z;
      ld[0] = b.c * d.x + b.s * d.y;
      ld[1] = -b.s * d.x + b.c * d.y;
      ld[2] = d.z;
      const double lo[3] = {-b.hx, -b.hy, 0}, hi[3] = {b.hx, b.hy, b.h};
      double t_near = -kInf, t_far = kInf;
      int near_axis = -1, far_axis = -1;
      for (int a = 0; a < 3; ++a) {
        if (ld[a] == 0) {
          if (l[a] < lo[a] || l[a] > hi[a]) return false;
          continue;
        }
        double ta = (lo[a] - l[a]) / ld[a], tb = (hi[a] - l[a]) / ld[a];
        if (ta > tb) std::swap(ta, tb);
        if (ta > t_near) {
          t_near = ta;
          near_axis = a;
        }
        if (tb < t_far) {
          t_far = tb;
          far_axis = a;
        }
      }
      if (t_near > t_far) return false;
      int axis;
      if (t_near > kMinT && t_near < best.t) {
        t = t_near;
        axis = near_axis;
      } else if (t_far > kMinT && t_far < best.t) {
        t = t_far;
        axis = far_axis;
      } else {
        return false;
      }
      // Entering or leaving, the normal facing the origin is -sign(dir) along the axis.
      double n[3] = {0, 0, 0};
      n[axis] = ld[axis] > 0 ? -1 : 1;
      best = {t, Vec3{b.c * n[0] - b.s * n[1], b.s * n[0] + b.c * n[1], n[2]}, b.surface};
      return true;
    }
    case Kind::kRelief: {
      const Relief& r = reliefs[P.index];
      Vec3 n_local;
      if (!r.field.intersect(r.frame.toLocal(o), r.frame.dirToLocal(d), kMinT, best.t, t, n_local))
        return false;
      Vec3 n = r.frame.dirToWorld(n_local);
      if (dot(n, d) > 0) n = -n;
      best = {t, n, r.surface};
      return true;
    }
  }
  return false;
}

bool Scene::Impl::intersectAll(const Vec3& o, const Vec3& d, SceneHit& hit) const {
  SceneHit best;
  best.t = kInf;
  bool found = false;
  for (uint32_t p = 0; p < primitives.size(); ++p) found |= hitPrimitive(p, o, d, best);
  if (found) hit = best;
  return found;
}

bool Scene::Impl::castExit(const Vec3& o, const Vec3& d, SceneHit& best, uint32_t& tried) const {
  const double L = desc.room.length, W = desc.room.width, H = desc.room.height;
  // 1. The room box's exit face, with the same arithmetic as hitRect.
  double t_exit = kInf;
  int face = -1;
  const auto exit_along = [&](double da, double oa, double hi, int face_lo, int face_hi) {
    if (da == 0) return;
    const double t = ((da > 0 ? hi : 0.0) - oa) / da;
    if (t < t_exit) {
      t_exit = t;
      face = da > 0 ? face_hi : face_lo;
    }
  };
  exit_along(d.x, o.x, L, 4, 5);
  exit_along(d.y, o.y, W, 2, 3);
  exit_along(d.z, o.z, H, 0, 1);
  if (face < 0 || !(t_exit > kMinT)) return false;
  best.t = kInf;
  tried = kNoPrimitive;
  const RoomFace& f = faces[face];
  const double x1 = o[f.rect.a1] + t_exit * d[f.rect.a1];
  const double x2 = o[f.rect.a2] + t_exit * d[f.rect.a2];
  for (const Opening& op : f.openings)
    if (op.strictlyInside(x1, x2)) {
      hitPrimitive(op.primitive, o, d, best);
      tried = op.primitive;
      return true;
    }
  best = {t_exit, axisNormal(f.rect.axis, d[f.rect.axis]), f.surface};
  return true;
}

bool Scene::Impl::intersectFast(const Vec3& o, const Vec3& d, SceneHit& hit) const {
  const double L = desc.room.length, W = desc.room.width, H = desc.room.height;
  if (!(o.x > 0 && o.x < L && o.y > 0 && o.y < W && o.z > 0 && o.z < H))
    return intersectAll(o, d, hit);
  SceneHit best;
  uint32_t opening = kNoPrimitive;
  if (!castExit(o, d, best, opening)) return intersectAll(o, d, hit);

  // 2. Walk the floor-plan grid along the ray's projection. Primitives already tried on this
  // ray are skipped (a mailbox): trying one again cannot change the answer - its hits do not
  // depend on best, and one already taken is not closer than itself - but costs: a relief is
  // a whole search (and the exit face's relief is also in the grid), and columns, boxes and
  // relief slabs often span two or more cells.
  constexpr int kMailbox = 16;
  uint32_t tried[kMailbox];
  int n_tried = 0;
  if (opening != kNoPrimitive) tried[n_tried++] = opening;
  int ix = std::clamp(static_cast<int>(o.x * inv_cell_x), 0, nx - 1);
  int iy = std::clamp(static_cast<int>(o.y * inv_cell_y), 0, ny - 1);
  const int sx = d.x > 0 ? 1 : -1, sy = d.y > 0 ? 1 : -1;
  double tmx = d.x > 0 ? ((ix + 1) * cell_x - o.x) / d.x
                       : (d.x < 0 ? (ix * cell_x - o.x) / d.x : kInf);
  double tmy = d.y > 0 ? ((iy + 1) * cell_y - o.y) / d.y
                       : (d.y < 0 ? (iy * cell_y - o.y) / d.y : kInf);
  const double tdx = d.x != 0 ? cell_x / std::fabs(d.x) : kInf;
  const double tdy = d.y != 0 ? cell_y / std::fabs(d.y) : kInf;
  for (;;) {
    const size_t cell = static_cast<size_t>(iy) * nx + ix;
    for (uint32_t k = grid_start[cell]; k < grid_start[cell + 1]; ++k) {
      const uint32_t prim = grid_items[k];
      if (std::find(tried, tried + n_tried, prim) != tried + n_tried) continue;
      if (n_tried < kMailbox) tried[n_tried++] = prim;
      hitPrimitive(prim, o, d, best);
    }
    const double t_next = std::min(tmx, tmy);
    if (best.t <= t_next || t_next == kInf) break;
    if (tmx < tmy) {
      ix += sx;
      if (ix < 0 || ix >= nx) break;
      tmx += tdx;
    } else {
      iy += sy;
      if (iy < 0 || iy >= ny) break;
      tmy += tdy;
    }
  }
  if (best.t == kInf) return false;
  hit = best;
  return true;
}

// 2'. For a fan, the grid walk is replaced by its list: every solid whose footprint box the
// common floor-plan line enters, by where it enters. The walk tries the solids of the cells
// it passes before the best hit so far; the list tries those whose footprint the line enters
// before it (with a margin), a superset that holds every solid the ray can hit first, so the
// nearest hit is the same one. (Which of two solids is tried first matters only if both are
// hit at exactly the same t, and valid scenes keep solids apart.)
bool Scene::Impl::intersectFan(const RayFan& fan, const Vec3& d, SceneHit& hit) const {
  const Vec3& o = fan.origin;
  if (!fan.inside) return intersectAll(o, d, hit);
  assert(std::fabs(d.x * fan.sin_az - d.y * fan.cos_az) <= 1e-9 &&
         d.x * fan.cos_az + d.y * fan.sin_az >= -1e-9 && "dir is not in the fan's half-plane");
  SceneHit best;
  uint32_t opening = kNoPrimitive;
  if (!castExit(o, d, best, opening)) return intersectAll(o, d, hit);
  // The line's parameter is the floor-plan distance, t times the direction's horizontal part.
  const double horizontal = std::max(0.0, d.x * fan.cos_az + d.y * fan.sin_az);
  const double margin = 1e-9 * std::max(desc.room.length, desc.room.width);
  for (const auto& [enter, prim] : fan.along) {
    if (enter > best.t * horizontal * (1 + 1e-9) + margin) break;
    if (prim != opening) hitPrimitive(prim, o, d, best);
  }
  if (best.t == kInf) return false;
  hit = best;
  return true;
}

double Scene::Impl::faceSquared(int face, const Vec3& p) const {
  const RoomFace& f = faces[face];
  const AxisRect& r = f.rect;
  const double s = p[r.axis] - r.coord;
  const double x1 = p[r.a1], x2 = p[r.a2];
  if (x1 < r.lo1 || x1 > r.hi1 || x2 < r.lo2 || x2 > r.hi2) {
    // The nearest point is on the face's outer border, which no hole touches.
    const double e1 = outside(x1, r.lo1, r.hi1), e2 = outside(x2, r.lo2, r.hi2);
    return s * s + e1 * e1 + e2 * e2;
  }
  // Inside a hole, the nearest point of the face is on that hole's border (holes are apart).
  double e = 0;
  for (const Opening& op : f.openings)
    if (op.strictlyInside(x1, x2)) {
      e = std::min(std::min(x1 - op.lo1, op.hi1 - x1), std::min(x2 - op.lo2, op.hi2 - x2));
      break;
    }
  if (face <= 1 && e == 0) {  // the floor under solids, the ceiling above columns
    for (const Column& c : columns) {
      const double rho = std::hypot(x1 - c.cx, x2 - c.cy);
      if (rho < c.r) {
        e = c.r - rho;
        break;
      }
    }
    if (face == 0 && e == 0)
      for (const Box& b : boxes) {
        double lx, ly;
        b.toLocal(x1, x2, lx, ly);
        if (std::fabs(lx) < b.hx && std::fabs(ly) < b.hy) {
          e = std::min(b.hx - std::fabs(lx), b.hy - std::fabs(ly));
          break;
        }
      }
  }
  return s * s + e * e;
}

double Scene::Impl::squaredDistance(uint32_t prim, const Vec3& p, double upper,
                                    uint32_t& surface) const {
  const Primitive& P = primitives[prim];
  switch (P.kind) {
    case Kind::kFace:
      surface = faces[P.index].surface;
      return faceSquared(static_cast<int>(P.index), p);
    case Kind::kRecess: {
      const Recess& r = recesses[P.index];
      double best = rectSquared(r.faces[0], p);
      surface = r.back_surface;
      for (int k = 1; k < 5; ++k) {
        const double d2 = rectSquared(r.faces[k], p);
        if (d2 < best) {
          best = d2;
          surface = r.side_surface;
        }
      }
      return best;
    }
    case Kind::kColumn: {
      const Column& c = columns[P.index];
      const double dr = std::hypot(p.x - c.cx, p.y - c.cy) - c.r;
      const double dz = outside(p.z, 0, c.height);
      surface = c.surface;
      return dr * dr + dz * dz;
    }
    case Kind::kBox: {
      const Box& b = boxes[P.index];
      double lx, ly;
      b.toLocal(p.x, p.y, lx, ly);
      const double ox = outside(lx, -b.hx, b.hx), oy = outside(ly, -b.hy, b.hy),
                   oz = outside(p.z, 0, b.h);
      // Top, then the four sides (no bottom: it stands on the floor).
      const double top = (p.z - b.h) * (p.z - b.h) + ox * ox + oy * oy;
      const double sx = std::fabs(lx) - b.hx, sy = std::fabs(ly) - b.hy;
      const double side_x = sx * sx + oy * oy + oz * oz;  // the nearer of x = +-hx
      const double side_y = sy * sy + ox * ox + oz * oz;
      surface = b.surface;
      return std::min(top, std::min(side_x, side_y));
    }
    case Kind::kRelief: {
      const Relief& r = reliefs[P.index];
      surface = r.surface;
      return r.field.closestSquared(r.frame.toLocal(p), upper);
    }
  }
  return kInf;
}

Result<Scene> Scene::build(const SceneDescription& description) {
  MESHFUSE_RETURN_IF_ERROR(validateSceneDescription(description));
  return Scene(std::make_shared<const Impl>(description));
}

const SceneDescription& Scene::description() const { return impl_->desc; }

bool Scene::intersect(const Vec3& origin, const Vec3& dir, SceneHit& hit) const {
  return impl_->intersectFast(origin, dir, hit);
}

RayFan Scene::fan(const Vec3& origin, double cos_az, double sin_az) const {
  const Impl& m = *impl_;
  const RoomDescription& room = m.desc.room;
  RayFan f;
  f.origin = origin;
  f.cos_az = cos_az;
  f.sin_az = sin_az;
  f.inside = origin.x > 0 && origin.x < room.length && origin.y > 0 && origin.y < room.width &&
             origin.z > 0 && origin.z < room.height;
  if (!f.inside) return f;
  // Footprint boxes padded like the grid's cells, entered by origin + s (cos_az, sin_az).
  const double pad = 1e-9 * std::max(room.length, room.width);
  for (uint32_t p = 0; p < m.primitives.size(); ++p) {
    const Primitive& P = m.primitives[p];
    if (P.kind != Kind::kColumn && P.kind != Kind::kBox && P.kind != Kind::kRelief) continue;
    double s0 = 0, s1 = kInf;
    bool misses = false;
    for (const auto& [o, u, lo, hi] : {std::tuple{origin.x, cos_az, P.box.lo.x, P.box.hi.x},
                                       std::tuple{origin.y, sin_az, P.box.lo.y, P.box.hi.y}}) {
      if (u == 0) {
        misses |= o < lo - pad || o > hi + pad;
        continue;
      }
      double a = (lo - pad - o) / u, b = (hi + pad - o) / u;
      if (a > b) std::swap(a, b);
      s0 = std::max(s0, a);
      s1 = std::min(s1, b);
    }
    if (!misses && s0 <= s1) f.along.push_back({s0, p});
  }
  std::sort(f.along.begin(), f.along.end());
  return f;
}

bool Scene::intersect(const RayFan& fan, const Vec3& dir, SceneHit& hit) const {
  return impl_->intersectFan(fan, dir, hit);
}

bool Scene::intersectBruteForce(const Vec3& origin, const Vec3& dir, SceneHit& hit) const {
  return impl_->intersectAll(origin, dir, hit);
}

double Scene::distance(const Vec3& p, uint32_t* surface) const {
  const Impl& m = *impl_;
  const size_t n = m.primitives.size();
  std::array<std::pair<double, uint32_t>, 128> small;
  std::vector<std::pair<double, uint32_t>> large;
  std::pair<double, uint32_t>* order = small.data();
  if (n > small.size()) {
    large.resize(n);
    order = large.data();
  }
  for (uint32_t i = 0; i < n; ++i) order[i] = {boxSquared(m.primitives[i].box, p), i};
  std::sort(order, order + n);
  double best = kInf;
  uint32_t best_surface = 0;
  for (size_t k = 0; k < n && order[k].first < best; ++k) {
    uint32_t s = 0;
    const double d2 = m.squaredDistance(order[k].second, p, best, s);
    if (d2 < best) {
      best = d2;
      best_surface = s;
    }
  }
  if (surface) *surface = best_surface;
  return std::sqrt(best);
}

Status Scene::checkFreeSpace(const Vec3& p) const {
  const Impl& m = *impl_;
  const RoomDescription& room = m.desc.room;
  if (!(p.x > 0 && p.x < room.length && p.y > 0 && p.y < room.width && p.z > 0 &&
        p.z < room.height))
    return Status::invalid("outside the hall");
  for (const Column& c : m.columns)
    if (std::hypot(p.x - c.cx, p.y - c.cy) <= c.r)
      return Status::invalid("inside " + m.names[c.surface]);
  for (const Box& b : m.boxes) {
    double lx, ly;
    b.toLocal(p.x, p.y, lx, ly);
    if (std::fabs(lx) <= b.hx && std::fabs(ly) <= b.hy && p.z <= b.h)
      return Status::invalid("inside " + m.names[b.surface]);
  }
  for (const Relief& r : m.reliefs) {
    const Vec3 l = r.frame.toLocal(p);
    const ReliefDescription& d = r.field.description();
    if (l.x >= d.u0 && l.x <= d.u1 && l.y >= d.v0 && l.y <= d.v1 &&
        l.z <= r.field.height(l.x, l.y).h)
      return Status::invalid("behind " + m.names[r.surface] + " (inside the wall)");
  }
  return Status::ok();
}

uint32_t Scene::surfaceCount() const { return static_cast<uint32_t>(impl_->names.size()); }
const std::string& Scene::surfaceName(uint32_t surface) const {
  assert(surface < impl_->names.size());
  return impl_->names[surface];
}
float Scene::reflectance(uint32_t surface) const {
  assert(surface < impl_->reflectances.size());
  return impl_->reflectances[surface];
}
Aabb Scene::bounds() const { return impl_->bounds; }

}  // namespace meshfuse
