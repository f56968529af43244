// Small hand-drawn inputs for the fusion tests.
#pragma once

#include <string>
#include <vector>

#include "meshfuse/mesh/scan_mesh.h"

namespace meshfuse::testing {

// A strip of unit squares [x0, x0 + n] x [y0, y0 + 1] at height z, each square split on its
// (x, y)-(x+1, y+1) diagonal, wound counter-clockwise seen from +z. Vertices row by row.
inline ScanMesh strip(const std::string& name, double x0, double y0, double z, int n,
                      double unit = 1.0) {
  ScanMesh s;
  s.file = name;
  s.position_type = {ScalarType::kFloat64, ScalarType::kFloat64, ScalarType::kFloat64};
  for (int r = 0; r < 2; ++r)
    for (int c = 0; c <= n; ++c)
      s.positions.push_back({(x0 + c) * unit, (y0 + r) * unit, z * unit});
  const uint32_t w = static_cast<uint32_t>(n + 1);
  for (uint32_t c = 0; c < static_cast<uint32_t>(n); ++c) {
    s.triangles.push_back({c, c + 1, w + c + 1});
    s.triangles.push_back({c, w + c + 1, w + c});
  }
  return s;
}

}  // namespace meshfuse::testing
