// The paper's Stanford Bunny experiment (III-A), made exact: bun_zipper.ply is split by face
// centroid y (stable ascending sort, ties by face index); mesh 1 ("bottom") takes the first
// 33,097 faces, mesh 2 ("top") the last 47,739, so 11,385 faces are in both. Each part keeps
// only the vertices it references, renumbered in ascending original order. The noisy variant
// moves every vertex of mesh 1 in a uniformly random direction by a distance uniform in
// [0.2, 0.58] mm (mean 0.39 mm, sd 0.11 mm, as in the paper), from a fixed seed with a
// portable generator, so every machine makes the same file.
#pragma once

#include <cstdint>

#include "meshfuse/common/status.h"
#include "meshfuse/mesh/scan_mesh.h"

namespace meshfuse::experiments {

inline constexpr uint32_t kBottomFaces = 33097;
inline constexpr uint32_t kTopFaces = 47739;

struct BunnySplit {
  ScanMesh bottom, top, bottom_noisy;
  std::vector<uint32_t> bottom_source, top_source;  // original vertex index per part vertex
};

Result<BunnySplit> splitBunny(const ScanMesh& zipper, uint64_t noise_seed = 1);

// Finds the data folder: $MESHFUSE_DATA, else ../shared/data (from the working directory and
// its parents). Returns "" if neither holds stanford-bunny/.
std::string findDataDir();

}  // namespace meshfuse::experiments
