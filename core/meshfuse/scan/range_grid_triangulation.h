// Triangulation of a range grid (the Stanford `range_grid` element; later TLS scans too).
//
// Per 2x2 block of grid cells: two triangles on the shorter diagonal when all four cells hold a
// point, one when three do. A triangle is rejected if an edge is longer than max_edge (default
// max_edge_factor x the median distance between grid neighbours, ZipPack's rule) or if it is
// more oblique to the beam than max_beam_angle. All triangles are wound alike in grid space,
// and the whole grid is flipped if that makes most of them face away from the sensor, so
// normals face the scanner. The result is made vertex-manifold by dropping triangles
// (mesh/fan_repair.h), never by splitting a vertex.
#pragma once

#include <cstdint>
#include <vector>

#include "meshfuse/common/status.h"
#include "meshfuse/mesh/scan_mesh.h"

namespace meshfuse {

struct RangeGridOptions {
  double max_edge = 0;  // metres; 0: max_edge_factor x median neighbour spacing
  double max_edge_factor = 4;
  double max_beam_angle_deg = 85;  // angle between the normal and the direction to the sensor
};

struct RangeGridStats {
  double median_spacing = 0, max_edge = 0;
  uint64_t candidates = 0, rejected_long = 0, rejected_oblique = 0, dropped_bow_tie = 0;
  bool flipped = false;
};

// Replaces scan.triangles with the grid's triangulation. scan.sensor must be set (a range grid
// without a sensor is triangulated without the beam test and wound as the file is).
Status triangulateRangeGrid(ScanMesh& scan, const RangeGridOptions& options,
                            RangeGridStats* stats = nullptr);

}  // namespace meshfuse
