// Triangulation of a range grid (the Stanford `range_grid` element; later TLS scans too).
//
// Per 2x2 block of grid cells: two triangles on the shorter diagonal when all four cells hold a
// point, one when three do. A triangle is rejected if it is more oblique to the beam than
// max_beam_angle, or if an edge is too long for its neighbourhood, which depends on the sensor:
//  - a scanner seen as a point (TLS): spacing grows with range, so the limit is
//    max_edge_factor x (the grid's median angular step) x (the farthest vertex's range), as PCL's
//    OrganizedFastMesh does; an edge across a depth discontinuity fails it. A scan covering
//    the full circle in azimuth also gets the blocks between its last and first column.
//  - otherwise (Stanford scans): max_edge_factor x the median distance between grid
//    neighbours (ZipPack's rule).
// max_edge > 0 replaces both by a fixed length. All triangles are wound alike in grid space,
// and the whole grid is flipped if that makes most of them face away from the sensor, so
// normals face the scanner. The result is made vertex-manifold by dropping triangles
// (mesh/fan_repair.h), never by splitting a vertex.
#pragma once

#include <cstdint>
#include <vector>

#include "meshfuse/common/parallel_for.h"
#include "meshfuse/common/status.h"
#include "meshfuse/mesh/scan_mesh.h"

namespace meshfuse {

struct RangeGridOptions {
  double max_edge = 0;  // metres; 0: derived (see above)
  double max_edge_factor = 4;
  double max_beam_angle_deg = 85;  // angle between the normal and the direction to the sensor
  bool wrap = true;                // close a full 360 degree scan (point sensors only)
  // Runs the work in pieces, maybe in parallel (the result is the same either way); empty:
  // one piece on the calling thread.
  ParallelFor parallel;
};

struct RangeGridStats {
  double median_spacing = 0;  // metres, between grid neighbours
  double angular_step = 0;    // radians, median angle between neighbouring beams (point sensors)
  double max_edge = 0;        // the fixed limit used (0 for the range-dependent one)
  bool wrapped = false;
  uint64_t candidates = 0, rejected_long = 0, rejected_oblique = 0, dropped_bow_tie = 0;
  bool flipped = false;
};

// Replaces scan.triangles with the grid's triangulation. scan.sensor must be set (a range grid
// without a sensor is triangulated without the beam test and wound as the file is).
Status triangulateRangeGrid(ScanMesh& scan, const RangeGridOptions& options,
                            RangeGridStats* stats = nullptr);

}  // namespace meshfuse
