#include "meshfuse/scan/registration.h"

namespace meshfuse {

void applyRegistration(ScanMesh& scan, const RigidTransform& transform) {
  for (auto& t : scan.position_type)
    if (!isFloating(t)) t = ScalarType::kFloat64;
  for (Vec3& p : scan.positions) {
    Vec3 q = transform.apply(p);
    for (int a = 0; a < 3; ++a)
      if (scan.position_type[a] == ScalarType::kFloat32) q[a] = static_cast<float>(q[a]);
    p = q;
  }
}

Sensor stanfordSensor(const RigidTransform& transform) {
  Sensor s;
  s.kind = SensorKind::kDirection;
  s.position = transform.translation;
  s.toward_sensor = normalized(transform.rotate({0, 0, 1}));
  return s;
}

}  // namespace meshfuse
