// One input scan as meshfuse holds it in memory: struct-of-arrays vertex columns that keep the
// file's own scalar types, triangles, the optional Stanford range grid, and the sensor model.
#pragma once

#include <array>
#include <cstdint>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "meshfuse/geometry/vec3.h"
#include "meshfuse/mesh/scalar_type.h"

namespace meshfuse {

inline constexpr uint32_t kNoIndex = std::numeric_limits<uint32_t>::max();

using Triangle = std::array<uint32_t, 3>;

// A per-vertex property carried through by name with its original bits.
struct AttributeColumn {
  std::string name;
  ScalarType type = ScalarType::kFloat32;
  std::vector<unsigned char> bytes;  // size() * scalarSize(type), native byte order

  size_t size() const { return bytes.size() / scalarSize(type); }
  const unsigned char* at(size_t i) const { return bytes.data() + i * scalarSize(type); }
  double value(size_t i) const { return scalarToDouble(type, at(i)); }
};

// The Stanford `range_grid` element: row-major cells holding 0 or 1 vertex index.
struct RangeGrid {
  uint32_t cols = 0, rows = 0;
  std::vector<uint32_t> cell_vertex;  // rows * cols entries, kNoIndex for an empty cell
  // The file holds the grid column by column (PTX): it is triangulated in that order, in bands
  // of columns (scan/range_grid_triangulation.h). Cells stay row-major here.
  bool column_major = false;

  uint32_t at(uint32_t row, uint32_t col) const { return cell_vertex[size_t(row) * cols + col]; }
};

// How a scan's measurements relate to its sensor.
//  - kViewpoint: a terrestrial scanner, a point; beams leave it in all directions (PTX).
//  - kDirection: a scanner seen as a direction, like the Stanford Cyberware scans, whose object
//    sits around the scan's local origin and is seen along the local z axis.
//  - kNone: nothing known (a bare mesh); sensor quality terms are neutral for it.
enum class SensorKind : uint8_t { kNone, kViewpoint, kDirection };

struct Sensor {
  SensorKind kind = SensorKind::kNone;
  Vec3 position;       // kViewpoint: scanner origin; kDirection: the scan's registered origin
  Vec3 toward_sensor;  // kDirection: unit vector from the surface toward the sensor

  // Unit direction of the beam that measured p (from the sensor toward p); zero for kNone.
  Vec3 beam(const Vec3& p) const {
    switch (kind) {
      case SensorKind::kViewpoint:
        return normalized(p - position);
      case SensorKind::kDirection:
        return -toward_sensor;
      case SensorKind::kNone:
        break;
    }
    return {0, 0, 0};
  }
  bool known() const { return kind != SensorKind::kNone; }
};

struct ScanMesh {
  std::string file;  // as the user named it; used in messages and stats

  // Type of x, y, z in the file (or the registered result, see applyRegistration).
  std::array<ScalarType, 3> position_type{ScalarType::kFloat32, ScalarType::kFloat32,
                                          ScalarType::kFloat32};
  std::vector<Vec3> positions;              // exactly the values the output writes back
  std::vector<AttributeColumn> attributes;  // every vertex property other than x, y, z
  std::vector<Triangle> triangles;
  // Scalar face properties of the file (e.g. a fused mesh's scan_id), one value per triangle
  // (a polygon's value repeated for each triangle of its fan).
  std::vector<AttributeColumn> face_attributes;
  std::optional<RangeGrid> grid;  // as read (loadScan drops it once it has triangulated it)
  // Set by triangulateRangeGrid when every grid cell held a vertex of its own: then the
  // triangles, and any subset of them, are edge-manifold and consistently wound, and a half-edge
  // mesh accepts them in any order (engine::repairForFusion relies on it, tests check it).
  bool grid_manifold = false;
  Sensor sensor;
  // The point each vertex is in the source file, when that is not its index: a PTX scan keeps
  // only points with a return, and source_index[v] is v's position among the scan's
  // cols x rows point lines (no-return points counted). Empty: vertex v is point v.
  std::vector<uint32_t> source_index;

  // Counters of what the reader had to drop (reported in the stats).
  uint64_t dropped_degenerate_faces = 0;  // repeated index or fewer than three vertices

  uint32_t vertexCount() const { return static_cast<uint32_t>(positions.size()); }
  uint32_t sourceIndex(uint32_t v) const { return source_index.empty() ? v : source_index[v]; }
  const AttributeColumn* attribute(const std::string& name) const {
    for (const auto& a : attributes)
      if (a.name == name) return &a;
    return nullptr;
  }
  const AttributeColumn* faceAttribute(const std::string& name) const {
    for (const auto& a : face_attributes)
      if (a.name == name) return &a;
    return nullptr;
  }
};

}  // namespace meshfuse
