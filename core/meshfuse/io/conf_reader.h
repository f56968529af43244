// Stanford `.conf` registration files: lines `bmesh FILE tx ty tz qx qy qz qw`.
//
// Convention (checked against the bunny, see README): a scan point p goes to the common frame as
// p_world = R(q)^T * p + t, with R(q) the rotation matrix of the unit quaternion q = (x, y, z, w).
// The plain R(q) * p + t puts 8 of the 10 bunny scans far off the zipper reconstruction.
// Lines other than `bmesh` (`camera`, comments, blank) are skipped.
#pragma once

#include <array>
#include <string>
#include <vector>

#include "meshfuse/common/status.h"
#include "meshfuse/geometry/vec3.h"

namespace meshfuse {

// A rigid transform p -> rotation * p + translation.
struct RigidTransform {
  std::array<std::array<double, 3>, 3> rotation{{{1, 0, 0}, {0, 1, 0}, {0, 0, 1}}};
  Vec3 translation;

  Vec3 apply(const Vec3& p) const {
    return {rotation[0][0] * p.x + rotation[0][1] * p.y + rotation[0][2] * p.z + translation.x,
            rotation[1][0] * p.x + rotation[1][1] * p.y + rotation[1][2] * p.z + translation.y,
            rotation[2][0] * p.x + rotation[2][1] * p.y + rotation[2][2] * p.z + translation.z};
  }
  Vec3 rotate(const Vec3& v) const { return apply(v) - translation; }
};

struct ConfEntry {
  std::string file;          // as written in the .conf
  RigidTransform transform;  // scan frame -> world, already R(q)^T
  size_t line = 0;
};

struct Registration {
  std::string conf_path;
  std::vector<ConfEntry> entries;

  // The entry whose file name matches `input` (same path relative to the .conf's folder, or the
  // same base name); nullptr if none.
  const ConfEntry* find(const std::string& input) const;
  // The path of an entry's file relative to where the .conf is.
  std::string resolve(const ConfEntry& e) const;
};

Result<Registration> readConf(const std::string& path);
Result<Registration> parseConf(const std::string& text, const std::string& path);

// R(q)^T for the unit quaternion (x, y, z, w); q is normalised first.
std::array<std::array<double, 3>, 3> quaternionRotationTransposed(double x, double y, double z,
                                                                  double w);

}  // namespace meshfuse
