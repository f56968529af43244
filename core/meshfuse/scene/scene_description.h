// The explicit geometry of an analytic scene: every number the surfaces are made of, nothing
// derived. Scene::hall() draws one from its options and seed; the `.scene.json` file stores
// this and not the options, so a file keeps describing the same surfaces even if the hall
// generator changes later, and fromJson(toJson()) is bitwise the same scene (JSON doubles are
// written with round-trip precision; everything derived is recomputed by one code path).
//
// Frame: the floor is z = 0, the ceiling z = height, x in [0, length], y in [0, width]. Walls are
// named by the side they close: south y = 0, north y = width, west x = 0, east x = length. On a
// wall, u runs along it (x on south and north, y on west and east), v = z, and w is the distance
// from the wall plane into the room (negative behind the wall, where window recesses are).
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "meshfuse/common/status.h"

namespace meshfuse {

enum class WallSide : uint8_t { kSouth = 0, kNorth = 1, kWest = 2, kEast = 3 };
const char* wallSideName(WallSide side);  // "south", ...

struct RoomDescription {
  double length = 30, width = 16, height = 8;
  double floor_reflectance = 0.35, ceiling_reflectance = 0.8;
  double wall_reflectance[4] = {0.7, 0.7, 0.65, 0.65};  // by WallSide
};

// A rectangular opening [u0, u1] x [v0, v1] in a wall, a box-shaped recess `depth` deep behind
// it: four sides and a back (the glass).
struct WindowDescription {
  WallSide wall = WallSide::kSouth;
  double u0 = 0, u1 = 0, v0 = 0, v1 = 0, depth = 0.5;
  double side_reflectance = 0.6, back_reflectance = 0.15;
};

// A round column from floor to ceiling.
struct ColumnDescription {
  double x = 0, y = 0, radius = 0.4;
  double reflectance = 0.55;
};

// A box standing on the floor: footprint centred at (x, y), half extents along its own axes,
// rotated by yaw_deg about z (counter-clockwise seen from above), from z = 0 to z = height.
struct BoxDescription {
  double x = 0, y = 0, half_x = 0.5, half_y = 0.5, height = 1, yaw_deg = 0;
  double reflectance = 0.5;
};

// One plane wave of a relief: amplitude * sin(ku * (u - uc) + kv * (v - vc) + phase), with
// (uc, vc) the centre of the patch; ku, kv in radians per metre.
struct ReliefWave {
  double amplitude = 0, ku = 0, kv = 0, phase = 0;
};

// A patch [u0, u1] x [v0, v1] of a wall whose surface is displaced along the wall normal by
//   h(u, v) = S((u - u0) / m) S((u1 - u) / m) S((v - v0) / m) S((v1 - v) / m) * sum of waves,
// m = margin, S(x) = smootherstep 6x^5 - 15x^4 + 10x^3 clamped to [0, 1], so the relief meets
// the flat wall with matching height, slope and curvature at the patch border (no step edge).
// Positive h is towards the room.
struct ReliefDescription {
  WallSide wall = WallSide::kWest;
  double u0 = 0, u1 = 0, v0 = 0, v1 = 0, margin = 0.25;
  std::vector<ReliefWave> waves;
  double reflectance = 0.75;
};

// The parameters of Scene::hall() (hall_layout.cpp says how they are used).
struct HallOptions {
  double length = 30, width = 16, height = 8;  // metres; the floor is z = 0, x in [0, length]
  int columns_per_side = 4;                   // round columns along both long walls
  double column_radius = 0.4;
  double column_wall_gap = 0.8;               // free space between a column and its wall
  int windows_per_long_wall = 5;              // window recesses, 0.5 m deep
  double window_width = 1.6, window_height = 2.5, window_sill = 1.0, window_depth = 0.5;
  int furniture_boxes = 6;
  int relief_patches = 3;                     // on the walls; detail down to a few mm
  double relief_width = 1.6, relief_height = 1.2;
  uint64_t seed = 1;                          // placement of furniture, relief phases
};

struct SceneDescription {
  RoomDescription room;
  std::vector<WindowDescription> windows;
  std::vector<ColumnDescription> columns;
  std::vector<BoxDescription> boxes;
  std::vector<ReliefDescription> reliefs;
  // Provenance only (written to and read from the JSON, never used for geometry): the options
  // Scene::hall() drew this description from.
  std::optional<HallOptions> generator;
};

// Bounds of a relief's height field and its derivatives, from its waves (exact sums of the
// terms' maxima, so true bounds): |h| <= amplitude, |grad h| <= slope, ||Hessian h|| <= curvature.
struct ReliefBounds {
  double amplitude = 0, slope = 0, curvature = 0;
};
ReliefBounds reliefBounds(const ReliefDescription& relief);

// The largest relief slope bound a description may have: the ray and closest-point searches
// need moderate slopes to converge fast (they stay correct above it, only slower).
inline constexpr double kMaxReliefSlope = 2.0;

// Checks that the description is a well-formed scene: finite positive sizes, reflectances in
// [0, 1], windows and reliefs inside their walls and apart from each other, columns and boxes
// inside the room, off the walls (and the reliefs) and apart from each other. The message names
// the element, e.g. "boxes[2]: overlaps columns[1]".
Status validateSceneDescription(const SceneDescription& scene);

// Wall geometry shared by the scene, its JSON and the hall generator.
double wallLength(const RoomDescription& room, WallSide side);

// Footprint geometry of boxes, shared by validation and the hall generator: the distance from
// (x, y) to the box's footprint (0 inside), and whether two footprints come within `gap` of
// each other (a separating-axis test, conservative: it may say yes a little beyond gap at
// corners, never no within it).
double boxFootprintDistance(const BoxDescription& box, double x, double y);
bool boxFootprintsWithin(const BoxDescription& a, const BoxDescription& b, double gap);
// Half extents of the footprint's axis-aligned bounding box.
void boxFootprintExtent(const BoxDescription& box, double& ex, double& ey);

}  // namespace meshfuse
