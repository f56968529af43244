// Bringing a scan into the common frame and giving it a sensor model.
#pragma once

#include "meshfuse/io/conf_reader.h"
#include "meshfuse/mesh/scan_mesh.h"

namespace meshfuse {

// positions <- transform(p), each coordinate rounded to the scan's position type, so the value
// computed on is the value written (DESIGN invariant 1). Integer position types become double.
void applyRegistration(ScanMesh& scan, const RigidTransform& transform);

// The sensor of a Stanford-style scan (range grid or mesh registered by a .conf): the object
// sits around the scan's local origin and is seen along the local z axis, so the sensor is the
// direction transform.rotate(0, 0, 1) from the surface, anchored at the registered origin.
Sensor stanfordSensor(const RigidTransform& transform);

}  // namespace meshfuse
