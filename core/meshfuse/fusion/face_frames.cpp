#include "meshfuse/fusion/face_frames.h"

#include <algorithm>

namespace meshfuse {

Triangle canonicalRotation(const Triangle& t, const std::vector<Vec3>& positions) {
  int k = 0;
  if (lexLess(positions[t[1]], positions[t[k]])) k = 1;
  if (lexLess(positions[t[2]], positions[t[k]])) k = 2;
  return {t[k], t[(k + 1) % 3], t[(k + 2) % 3]};
}

void FaceFrames::build(const FusionProblem& p) {
  const uint32_t n = p.faceCount();
  canonical.resize(n);
  centroid.resize(n);
  normal.resize(n);
  box.resize(n);
  radius.resize(n);
  double longest2 = 0;
  std::vector<double> sample;
  sample.reserve(std::min<uint32_t>(n, 4096));
  const uint32_t stride = std::max<uint32_t>(1, n / 4096);
  for (uint32_t f = 0; f < n; ++f) {
    const Triangle t = canonicalRotation(p.faces[f], p.positions);
    canonical[f] = t;
    const Vec3& a = p.positions[t[0]];
    const Vec3& b = p.positions[t[1]];
    const Vec3& c = p.positions[t[2]];
    centroid[f] = (a + b + c) / 3.0;
    radius[f] =
        std::sqrt(std::max({squaredDistance(centroid[f], a), squaredDistance(centroid[f], b),
                            squaredDistance(centroid[f], c)}));
    normal[f] = triangleNormal(a, b, c);
    box[f] = triangleBox(a, b, c);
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

bool FacePriority::operator()(uint32_t f, uint32_t g) const {
  const double qf = (*quality)[f], qg = (*quality)[g];
  if (qf != qg) return qf > qg;
  // Sorted vertex positions.
  auto sorted = [&](uint32_t h) {
    std::array<Vec3, 3> s;
    for (int i = 0; i < 3; ++i) s[i] = problem->positions[frames->canonical[h][i]];
    std::sort(s.begin(), s.end(), lexLess);
    return s;
  };
  const auto sf = sorted(f), sg = sorted(g);
  for (int i = 0; i < 3; ++i) {
    if (lexLess(sf[i], sg[i])) return true;
    if (lexLess(sg[i], sf[i])) return false;
  }
  const uint32_t cf = problem->face_scan[f], cg = problem->face_scan[g];
  if (cf != cg) return cf < cg;
  return f < g;
}

}  // namespace meshfuse
