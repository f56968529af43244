#include "meshfuse/fusion/quality.h"

#include <algorithm>
#include <charconv>
#include <cmath>

namespace meshfuse {

std::optional<QualityWeights> qualityPreset(const std::string& name) {
  if (name == "bunny") return QualityWeights{0, 0, 0, 1.0 / 3, 2.0 / 3};
  if (name == "tls") return QualityWeights{10.0 / 17, 5.0 / 17, 0, 1.0 / 17, 1.0 / 17};
  return std::nullopt;
}

Result<QualityWeights> parseQualityWeights(const std::string& text) {
  QualityWeights w;
  size_t pos = 0;
  bool any = false;
  while (pos <= text.size()) {
    size_t comma = text.find(',', pos);
    if (comma == std::string::npos) comma = text.size();
    const std::string item = text.substr(pos, comma - pos);
    pos = comma + 1;
    if (item.empty()) {
      if (comma == text.size()) break;
      return Status::invalid("--weights: empty item");
    }
    const size_t eq = item.find('=');
    if (eq == std::string::npos)
      return Status::invalid("--weights: '" + item + "' is not name=value");
    const std::string name = item.substr(0, eq), value = item.substr(eq + 1);
    double v;
    auto [p, ec] = std::from_chars(value.data(), value.data() + value.size(), v);
    if (ec != std::errc() || p != value.data() + value.size() || !std::isfinite(v) || v < 0)
      return Status::invalid("--weights: bad value for '" + name + "': '" + value + "'");
    double* slot = name == "distance"      ? &w.distance
                   : name == "orientation" ? &w.orientation
                   : name == "intensity"   ? &w.intensity
                   : name == "area"        ? &w.area
                   : name == "pointedness" ? &w.pointedness
                                           : nullptr;
    if (!slot)
      return Status::invalid("--weights: unknown term '" + name +
                             "' (distance, orientation, intensity, area, pointedness)");
    *slot = v;
    any = true;
    if (comma == text.size()) break;
  }
  if (!any || w.distance + w.orientation + w.intensity + w.area + w.pointedness <= 0)
    return Status::invalid("--weights: at least one weight must be positive");
  return w;
}

namespace {

double distanceTerm(const Vec3& p, const VertexSensing& s, const QualityOptions& o) {
  if (!s.sensor || s.sensor->kind != SensorKind::kViewpoint) return 0.5;
  return 1.0 - std::min(distance(p, s.sensor->position) / o.distance_max, 1.0);
}

double orientationTerm(const Vec3& p, const Vec3& n, const VertexSensing& s) {
  if (!s.sensor || !s.sensor->known()) return 0.5;
  return std::max(0.0, -dot(n, s.sensor->beam(p)));
}

double intensityTerm(const VertexSensing& s, const QualityOptions& o) {
  if (s.intensity < 0) return 0.5;
  return std::min(s.intensity / o.intensity_max, 1.0);
}

}  // namespace

double triangleQuality(const Vec3& a, const Vec3& b, const Vec3& c, const VertexSensing& sa,
                       const VertexSensing& sb, const VertexSensing& sc, const QualityOptions& o) {
  const QualityWeights& w = o.weights;
  const Vec3 cr = cross(b - a, c - a);
  const double twice_area = norm(cr);
  double q = 0;
  if (w.distance > 0)
    q +=
        w.distance * (distanceTerm(a, sa, o) + distanceTerm(b, sb, o) + distanceTerm(c, sc, o)) / 3;
  if (w.orientation > 0) {
    const Vec3 n = twice_area > 0 ? cr / twice_area : Vec3{};
    q += w.orientation *
         (orientationTerm(a, n, sa) + orientationTerm(b, n, sb) + orientationTerm(c, n, sc)) / 3;
  }
  if (w.intensity > 0)
    q += w.intensity * (intensityTerm(sa, o) + intensityTerm(sb, o) + intensityTerm(sc, o)) / 3;
  if (w.area > 0) {
    // Equilateral side s with area sqrt(3)/4 s^2 = twice_area / 2.
    const double s = std::sqrt(2.0 * twice_area / std::sqrt(3.0));
    q += w.area * std::min(s / o.area_edge, 1.0);
  }
  if (w.pointedness > 0) {
    const double l0 = squaredDistance(a, b), l1 = squaredDistance(b, c), l2 = squaredDistance(c, a);
    const double lo = std::min({l0, l1, l2}), hi = std::max({l0, l1, l2});
    q += w.pointedness * (hi > 0 ? std::sqrt(lo / hi) : 0.0);
  }
  const double total = w.distance + w.orientation + w.intensity + w.area + w.pointedness;
  return q / total;
}

}  // namespace meshfuse
