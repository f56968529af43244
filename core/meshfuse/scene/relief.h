// A relief patch (see ReliefDescription): the height field, its exact first ray crossing and its
// global closest point. Both searches work in the wall's own frame (u along the wall, v = z,
// w into the room), where the relief is the graph w = h(u, v) over the patch.
#pragma once

#include <vector>

#include "meshfuse/geometry/vec3.h"
#include "meshfuse/scene/scene_description.h"

namespace meshfuse {

// World <-> wall frame. Every wall is axis-aligned, so the maps only pick and negate
// coordinates (exact), apart from the one subtraction of the wall's plane.
struct WallFrame {
  int normal_axis = 0;  // 0 (x) for west and east, 1 (y) for south and north
  int u_axis = 1;       // the other horizontal axis
  double plane = 0;     // the wall's coordinate on normal_axis
  double inward = 1;    // +1 if the room is on the positive side of the plane

  Vec3 toLocal(const Vec3& p) const {
    return {p[u_axis], p.z, inward * (p[normal_axis] - plane)};
  }
  Vec3 dirToLocal(const Vec3& d) const { return {d[u_axis], d.z, inward * d[normal_axis]}; }
  Vec3 dirToWorld(const Vec3& l) const {
    Vec3 r;
    r[u_axis] = l.x;
    r.z = l.y;
    r[normal_axis] = inward * l.z;
    return r;
  }
  Vec3 toWorld(const Vec3& l) const {
    Vec3 r;
    r[u_axis] = l.x;
    r.z = l.y;
    r[normal_axis] = plane + inward * l.z;
    return r;
  }
};
WallFrame wallFrame(const RoomDescription& room, WallSide side);

class ReliefField {
 public:
  explicit ReliefField(const ReliefDescription& relief);

  struct Height {
    double h, hu, hv;
  };
  struct Height2 {
    double h, hu, hv, huu, huv, hvv;
  };
  Height height(double u, double v) const;
  Height2 height2(double u, double v) const;
  const ReliefBounds& bounds() const { return bounds_; }
  const ReliefDescription& description() const { return desc_; }

  // First t in (tmin, tmax) where origin + t dir (wall frame) crosses the surface, with the
  // surface normal there (wall frame, unit, not yet turned towards the ray).
  bool intersect(const Vec3& origin, const Vec3& dir, double tmin, double tmax, double& t,
                 Vec3& normal) const;

  // Squared distance from p (wall frame) to the patch's surface. The search only looks for
  // points closer than sqrt(upper_sq); when there is none the result is >= upper_sq.
  // at_u, at_v (optional): the closest point's parameters.
  double closestSquared(const Vec3& p, double upper_sq, double* at_u = nullptr,
                        double* at_v = nullptr) const;

 private:
  double squaredDistanceAt(const Vec3& p, double u, double v) const;
  double descend(const Vec3& p, double& u, double& v, double d_start) const;

  ReliefDescription desc_;
  ReliefBounds bounds_;
  double uc_ = 0, vc_ = 0, inv_margin_ = 1;
  double leaf_half_size_ = 1e-4;  // branch and bound cells this small are finished by descent
  std::vector<double> amp_, ku_, kv_, phase_;
};

}  // namespace meshfuse
