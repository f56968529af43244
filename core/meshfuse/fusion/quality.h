// Triangle quality (paper II-A): a weighted sum of five terms, each normalised to [0, 1] with
// constants from the options only, so a triangle's quality never depends on global statistics
// (DESIGN invariant 5).
//
//   distance     1 - min(range / distance_max, 1), range = sensor-to-vertex distance (viewpoint
//                sensors; direction sensors carry no range, the term is 0.5 for them)
//   orientation  cos of the angle between the triangle normal and the reversed beam, >= 0
//   intensity    min(intensity / intensity_max, 1) of the vertex's `intensity` column
//   area         min(s / area_edge, 1), s = side of the equilateral triangle of the same area
//   pointedness  shortest side / longest side (the paper's longest/shortest, inverted)
//
// Sensor terms are averaged over the triangle's vertices, each vertex judged by the sensor of
// its own scan, so the same formula rates input triangles and merge candidates that join two
// scans. A term without information (no sensor, no intensity column) is 0.5.
#pragma once

#include <optional>
#include <string>

#include "meshfuse/common/status.h"
#include "meshfuse/geometry/vec3.h"
#include "meshfuse/mesh/scan_mesh.h"

namespace meshfuse {

struct QualityWeights {
  double distance = 0, orientation = 0, intensity = 0, area = 0, pointedness = 0;
};

// `bunny`: the paper's Table I (area 1/3, pointedness 2/3).
// `tls`: Table II (distance 10/17, orientation 5/17, area 1/17, pointedness 1/17).
std::optional<QualityWeights> qualityPreset(const std::string& name);
// Parses "distance=..,orientation=..,intensity=..,area=..,pointedness=.." (any subset; missing
// terms are 0). Weights must be finite, >= 0, and not all zero.
Result<QualityWeights> parseQualityWeights(const std::string& text);

struct QualityOptions {
  QualityWeights weights = *qualityPreset("tls");
  double distance_max = 30.0;  // metres at which the distance term reaches 0
  double intensity_max = 1.0;  // intensity at which the intensity term reaches 1
  double area_edge = 0.005;    // metres; the fusion sets it to max_gap
};

// What the quality of one vertex depends on besides the triangle's shape.
struct VertexSensing {
  const Sensor* sensor = nullptr;  // the vertex's scan sensor
  double intensity = -1;           // < 0: no intensity for this vertex
};

double triangleQuality(const Vec3& a, const Vec3& b, const Vec3& c, const VertexSensing& sa,
                       const VertexSensing& sb, const VertexSensing& sc,
                       const QualityOptions& options);

}  // namespace meshfuse
