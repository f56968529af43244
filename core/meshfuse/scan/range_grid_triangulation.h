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
//
// The medians keep 12 bits of mantissa (a relative step of 2^-12): a streamed scan gets them
// from a histogram, exactly as a scan in memory does. Triangles come in the file's order of
// the grid: block row by block row, or for a grid stored column by column (PTX,
// RangeGrid::column_major) block column by block column. Such a grid is made vertex-manifold
// in bands of rangeGridBandColumns(rows) block columns, band after band: a band's faces are
// repaired next to the final faces of the block column before it (and for the band closing a
// full circle, of block column 0), which are never dropped; so a band is final as soon as it
// is repaired, and a scan far larger than memory is triangulated a band at a time
// (triangulateRangeGridStream) into the very triangles triangulateRangeGrid makes of it whole.
#pragma once

#include <cstdint>
#include <functional>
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
  // Cells per band of a column-major grid (rangeGridBandColumns). The triangles depend on it
  // where bow-ties meet a band's side; tests make it small to get many bands.
  uint32_t band_cells = 1u << 20;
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

// Block columns per band of a column-major grid with `rows` rows: about band_cells cells.
uint32_t rangeGridBandColumns(uint32_t rows, uint32_t band_cells = 1u << 20);

// Columns [c0, c1) of a column-major grid, as GridColumnSource::read gives them.
struct GridColumns {
  uint32_t c0 = 0, c1 = 0;
  uint32_t first_vertex = 0;     // the scan's vertex number of positions[0]
  std::vector<uint32_t> cell;    // (c - c0) * rows + r -> index into positions, or kNoIndex
  std::vector<Vec3> positions;   // the points with a return, column by column
  std::vector<uint32_t> source;  // per point: its place among the scan's point lines
  std::vector<AttributeColumn> attributes;  // per point, as the scan's ScanMesh has them
};

// A column-major range grid that can be read again and again, some columns at a time (a PTX
// scan spilled to disk, io/ptx_spill.h). Vertices are numbered as the points with a return
// come, column by column.
class GridColumnSource {
 public:
  virtual ~GridColumnSource() = default;
  virtual uint32_t cols() const = 0;
  virtual uint32_t rows() const = 0;
  // The vertex number of column c's first point (c == cols(): the number of points).
  virtual uint32_t firstVertex(uint32_t c) const = 0;
  virtual Status read(uint32_t c0, uint32_t c1, GridColumns& out) = 0;
};

// A piece of a streamed scan's triangulation, ready to bucket: faces [first_face, first_face +
// mesh.triangles.size()) of the scan (numbered as triangulateRangeGrid and then
// engine::repairForFusion would leave them), and the vertices around them.
struct ScanPiece {
  uint32_t index = 0;       // the band: pieces are numbered in face order
  uint64_t first_face = 0;  // the scan's face number of mesh.triangles[0]
  // Window vertices (positions, attributes, source_index) and, in their numbers, the faces.
  ScanMesh mesh;
  std::vector<uint32_t> vertex;  // window vertex -> the scan's vertex number
  // For each vertex of mesh.triangles (kNoIndex / {kNoIndex...} for the others): how many
  // faces of the whole scan it has, and the corners of its first (lowest-numbered) face.
  std::vector<uint32_t> degree;
  std::vector<Triangle> first_face_of;
};

struct StreamedGrid {
  uint32_t vertices = 0;   // points with a return
  uint64_t triangles = 0;  // after dropping the zero-area faces
  uint64_t zero_area_dropped = 0;
  RangeGridStats stats;
};

struct GridStreamSink {
  // Once, before the first piece: every k-th candidate triangle of the scan (positions of its
  // own), k = weight, for choosing a tiling. Optional.
  std::function<Status(const ScanMesh& sample, double weight)> sampled;
  // Every piece, once, in no particular order (a full circle's first piece comes last).
  std::function<Status(ScanPiece&& piece)> piece;
};

// Triangulates a column-major grid band by band (memory: a few bands), to the triangles
// triangulateRangeGrid makes of the same grid in memory, then drops their zero-area faces as
// engine::repairForFusion does for a grid scan. sensor as ScanMesh::sensor.
Result<StreamedGrid> triangulateRangeGridStream(GridColumnSource& source, const Sensor& sensor,
                                                const RangeGridOptions& options,
                                                const GridStreamSink& sink);

}  // namespace meshfuse
