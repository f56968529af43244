// Test meshes shared by the mesh tests.
#pragma once

#include <vector>

#include "meshfuse/mesh/scan_mesh.h"

namespace meshfuse::testing {

// Faces of an n x n vertex grid (vertex y * n + x), each quad split along a diagonal that
// alternates from quad to quad, wound counter-clockwise seen from +z.
inline std::vector<Triangle> alternatingGridFaces(uint32_t n) {
  std::vector<Triangle> faces;
  auto id = [n](uint32_t x, uint32_t y) { return y * n + x; };
  for (uint32_t y = 0; y + 1 < n; ++y)
    for (uint32_t x = 0; x + 1 < n; ++x) {
      const uint32_t a = id(x, y), b = id(x + 1, y), c = id(x + 1, y + 1), d = id(x, y + 1);
      if ((x + y) % 2) {
        faces.push_back({a, b, c});
        faces.push_back({a, c, d});
      } else {
        faces.push_back({a, b, d});
        faces.push_back({b, c, d});
      }
    }
  return faces;
}

}  // namespace meshfuse::testing
