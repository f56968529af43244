#include "meshfuse/fusion/face_frames.h"
#include "meshfuse/common/huge_pages.h"
#include "meshfuse/common/radix_sort.h"

#include <algorithm>
#include <cmath>

namespace meshfuse {

namespace {
// The corner canonicalRotation starts at.
int canonicalStart(const Triangle& t, const std::vector<Vec3>& positions) {
  int k = 0;
  if (lexLess(positions[t[1]], positions[t[k]])) k = 1;
  if (lexLess(positions[t[2]], positions[t[k]])) k = 2;
  return k;
}
Triangle rotated(const Triangle& t, int k) { return {t[k], t[(k + 1) % 3], t[(k + 2) % 3]}; }
}  // namespace

Triangle canonicalRotation(const Triangle& t, const std::vector<Vec3>& positions) {
  return rotated(t, canonicalStart(t, positions));
}

void FaceFrames::build(FusionProblem& p) {
  const uint32_t n = p.faceCount();
  rotation.assign(n, 0);
  double longest2 = 0;
  std::vector<double> sample;
  sample.reserve(std::min<uint32_t>(n, 4096));
  const uint32_t stride = std::max<uint32_t>(1, n / 4096);
  for (uint32_t f = 0; f < n; ++f) {
    Triangle& t = p.faces[f];
    const int k = canonicalStart(t, p.positions);
    t = rotated(t, k);
    rotation[f] = static_cast<uint8_t>((3 - k) % 3);
    const Vec3& a = p.positions[t[0]];
    const Vec3& b = p.positions[t[1]];
    const Vec3& c = p.positions[t[2]];
    const double e =
        std::max({squaredDistance(a, b), squaredDistance(b, c), squaredDistance(c, a)});
    longest2 = std::max(longest2, e);
    if (f % stride == 0) sample.push_back(std::sqrt(squaredDistance(a, b)));
  }
  longest_edge = std::sqrt(longest2);
  if (!sample.empty()) {
    std::nth_element(sample.begin(), sample.begin() + sample.size() / 2, sample.end());
    median_edge = sample[sample.size() / 2];
  }
}

namespace {
struct PriorityKey {
  double quality;
  std::array<Vec3, 3> sorted;
  uint32_t scan, face;
  bool operator<(const PriorityKey& o) const {
    if (quality != o.quality) return quality > o.quality;
    for (int i = 0; i < 3; ++i) {
      if (lexLess(sorted[i], o.sorted[i])) return true;
      if (lexLess(o.sorted[i], sorted[i])) return false;
    }
    if (scan != o.scan) return scan < o.scan;
    return face < o.face;
  }
};
}  // namespace

namespace {
// (The problem's faces are canonical once FaceFrames::build has run.)
PriorityKey priorityKey(const FusionProblem& p, double quality, uint32_t f) {
  PriorityKey k;
  k.quality = quality;
  for (int v = 0; v < 3; ++v) k.sorted[v] = p.positions[p.faces[f][v]];
  std::sort(k.sorted.begin(), k.sorted.end(), lexLess);
  k.scan = p.face_scan[f];
  k.face = f;
  return k;
}
}  // namespace

bool priorityBefore(const FusionProblem& p, const FaceFrames& /*frames: built*/, double quality_a,
                    uint32_t a, double quality_b, uint32_t b) {
  return priorityKey(p, quality_a, a) < priorityKey(p, quality_b, b);
}

void sortByPriority(std::vector<PriorityEntry>& entries, const FusionProblem& p,
                    const FaceFrames& /*frames: built*/) {
  // By quality first; runs of exactly equal quality, rare except for duplicated surfaces, are
  // then ordered by the full key, so the first sort needs no order among equal qualities: a
  // radix sort on the quality's bits in place (qualities in [0, 1] share the top ones, which
  // cost no pass).
  radixSortInPlace(entries, [](const PriorityEntry& x) { return x.key; });
  const size_t m = entries.size();
  std::vector<PriorityKey> keys;
  for (size_t i = 0; i < m;) {
    size_t j = i + 1;
    while (j < m && entries[j].key == entries[i].key) ++j;  // (not the qualities: read at random)
    if (j - i > 1) {
      const double q = priorityEntryQuality(entries[i].key);
      keys.resize(j - i);
      for (size_t k = i; k < j; ++k) keys[k - i] = priorityKey(p, q, entries[k].face);
      std::sort(keys.begin(), keys.end());
      for (size_t k = i; k < j; ++k) entries[k].face = keys[k - i].face;
    }
    i = j;
  }
}

}  // namespace meshfuse
