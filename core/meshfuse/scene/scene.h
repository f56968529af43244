// An analytic indoor scene - a hall - with exact ray casting and exact point-to-surface
// distance: the ground truth behind simulated terrestrial laser scans (tools/scansim) and
// `meshfuse eval`.
//
// The scene is a set of surfaces, each with a name and a reflectance: the hall's floor,
// walls and ceiling (with window recesses cut into the walls), columns, furniture boxes, and
// relief patches on the walls (a smooth height field with fine detail, like the paper's stucco,
// Fig. 7). It is saved as JSON (the `.scene.json` file scansim writes beside its PTX) and
// rebuilt from it exactly, so eval measures against the very surfaces that were scanned.
//
// The surfaces are the boundary of the hall's free space: the floor has no surface under a
// box or a column, the ceiling none above a column, a box has no bottom, a wall none inside a
// window opening or under a relief patch. distance() measures to exactly these. intersect()
// may report a hidden piece (a box bottom, the floor under a box) only for a ray that starts
// inside a solid; from free space the first hit is always a visible surface.
//
// Accuracy: planes, boxes and cylinders are intersected in closed form (exact up to double
// rounding); a relief hit is found by a search that cannot step over the first crossing and
// ends with Newton's method, to about 1e-12 m along the ray; distance() is exact for the flat
// and round surfaces and finds the global closest point of a relief by branch and bound to
// well under 1e-7 m. scene.cpp explains the acceleration structure.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "meshfuse/common/status.h"
#include "meshfuse/geometry/vec3.h"
#include "meshfuse/scene/scene_description.h"

namespace meshfuse {

struct SceneHit {
  double t = 0;         // distance along the (unit) ray
  Vec3 normal;          // unit, facing the ray's origin
  uint32_t surface = 0; // index into the scene's surfaces
};

// The rays of one scanner column: one origin, directions (c cos_az, c sin_az, s) with c >= 0.
// Scene::fan() finds once which solids stand along their common floor-plan line, which a grid
// walk per ray would find again for every ray; Scene::intersect(fan, dir) then gives the same
// answer as Scene::intersect(fan.origin, dir).
struct RayFan {
  Vec3 origin;
  double cos_az = 1, sin_az = 0;
  bool inside = false;  // the origin is in the room box (otherwise: the brute-force path)
  // Where the line enters each solid's footprint box (floor-plan distance), and the solid's
  // primitive index; by increasing distance.
  std::vector<std::pair<double, uint32_t>> along;
};

class Scene {
 public:
  // The hall of hall_layout.cpp. hall() asserts that the options make a valid hall; tryHall()
  // says why they do not (for options that come from a user).
  static Scene hall(const HallOptions& options);
  static Result<Scene> tryHall(const HallOptions& options);
  static Result<SceneDescription> hallDescription(const HallOptions& options);
  // Any valid description (see validateSceneDescription).
  static Result<Scene> build(const SceneDescription& description);
  // Errors name the file and the field, e.g. "hall.scene.json: boxes[2].height: missing".
  static Result<Scene> fromJson(const std::string& text, const std::string& name_for_errors);
  std::string toJson() const;
  const SceneDescription& description() const;

  // The first surface hit by origin + t * dir (dir unit), t > 1e-9; false if none.
  bool intersect(const Vec3& origin, const Vec3& dir, SceneHit& hit) const;
  // The same as intersect(fan.origin, dir) for a dir of the fan (see RayFan).
  RayFan fan(const Vec3& origin, double cos_az, double sin_az) const;
  bool intersect(const RayFan& fan, const Vec3& dir, SceneHit& hit) const;
  // The same answer without the acceleration structure (every primitive is tried): the
  // reference the accelerated path is tested against.
  bool intersectBruteForce(const Vec3& origin, const Vec3& dir, SceneHit& hit) const;
  // Unsigned distance from p to the nearest surface, and which surface.
  double distance(const Vec3& p, uint32_t* surface = nullptr) const;
  // Ok if p is in the hall's free space (inside the room, outside every column, box and
  // relief); otherwise says where it is ("inside box 2"). A scanner must stand in free space.
  Status checkFreeSpace(const Vec3& p) const;

  uint32_t surfaceCount() const;
  const std::string& surfaceName(uint32_t surface) const;  // e.g. "floor", "relief 2"
  float reflectance(uint32_t surface) const;               // 0..1, for simulated intensity
  Aabb bounds() const;

  // Implementation detail: shared so copies are cheap.
  struct Impl;
  explicit Scene(std::shared_ptr<const Impl> impl) : impl_(std::move(impl)) {}

 private:
  std::shared_ptr<const Impl> impl_;
};

}  // namespace meshfuse
