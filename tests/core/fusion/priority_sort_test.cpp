// sortByPriority (a radix sort on the quality's bits, then the full key within runs of equal
// quality) against std::sort with priorityBefore, the total order it implements. Qualities
// with many exact ties, signed zeros, negatives, subnormals and wide exponents; faces with
// identical geometry in one scan and across scans, so the full key's every level decides.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "meshfuse/fusion/face_frames.h"
#include "meshfuse/fusion/fusion_problem.h"

namespace meshfuse {
namespace {

struct Scene {
  FusionProblem problem;
  FaceFrames frames;
};

// `count` faces over a small pool of vertex positions (so many faces coincide), three scans.
Scene randomScene(std::mt19937_64& rng, uint32_t count) {
  Scene s;
  FusionProblem& p = s.problem;
  std::uniform_int_distribution<int> coord(0, 3);
  for (uint32_t v = 0; v < 40; ++v) {
    p.positions.push_back({double(coord(rng)), double(coord(rng)), double(coord(rng))});
    p.vertex_scan.push_back(v % 3);
  }
  p.sensors.resize(3);
  std::uniform_int_distribution<uint32_t> vertex(0, 39);
  while (p.faces.size() < count) {
    const Triangle t{vertex(rng), vertex(rng), vertex(rng)};
    if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2]) continue;
    p.faces.push_back(t);
    p.face_scan.push_back(static_cast<uint32_t>(rng() % 3));
  }
  s.frames.build(p);
  return s;
}

std::vector<double> randomQualities(std::mt19937_64& rng, uint32_t count) {
  const double tiny = std::numeric_limits<double>::denorm_min();
  const std::vector<double> pool = {0.0,  -0.0,   0.5,   0.25,  1.0,   0.75, 1e-300, -1e-300,
                                    tiny, -tiny,  1e300, -0.5,  2.0,   0.1,  0.3,    1.0 / 3};
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::vector<double> q(count);
  for (double& x : q) x = rng() % 3 == 0 ? unit(rng) : pool[rng() % pool.size()];
  return q;
}

TEST(PrioritySort, MatchesTheTotalOrderOfPriorityBefore) {
  std::mt19937_64 rng(31);
  for (uint32_t count : {0u, 1u, 2u, 17u, 300u, 5000u}) {
    SCOPED_TRACE("faces " + std::to_string(count));
    const Scene s = randomScene(rng, std::max(count, 1u));
    const std::vector<double> quality = randomQualities(rng, s.problem.faceCount());
    // A random subset of the faces in random order, as reduce passes its candidates.
    std::vector<uint32_t> faces;
    for (uint32_t f = 0; f < count; ++f)
      if (rng() % 4 != 0 || count < 3) faces.push_back(f);
    std::shuffle(faces.begin(), faces.end(), rng);
    std::vector<uint32_t> expected = faces;
    std::sort(expected.begin(), expected.end(), [&](uint32_t a, uint32_t b) {
      return priorityBefore(s.problem, s.frames, quality[a], a, quality[b], b);
    });
    sortByPriority(faces, s.problem, s.frames, [&](uint32_t f) { return quality[f]; });
    EXPECT_EQ(faces, expected);
  }
}

// Qualities that differ only in their lowest bits, and ones that differ only in the exponent:
// the radix sort may skip no digit that some keys differ in.
TEST(PrioritySort, EveryDigitOfTheQualityCounts) {
  std::mt19937_64 rng(32);
  const Scene s = randomScene(rng, 4000);
  const uint32_t n = s.problem.faceCount();
  for (int variant = 0; variant < 2; ++variant) {
    std::vector<double> quality(n);
    for (uint32_t f = 0; f < n; ++f)
      quality[f] = variant == 0 ? std::nextafter(0.5, 1.0 + f % 7) + f % 5 * 1e-16
                                : std::ldexp(1.0, -static_cast<int>(rng() % 1000));
    std::vector<uint32_t> faces(n);
    for (uint32_t f = 0; f < n; ++f) faces[f] = f;
    std::shuffle(faces.begin(), faces.end(), rng);
    std::vector<uint32_t> expected = faces;
    std::sort(expected.begin(), expected.end(), [&](uint32_t a, uint32_t b) {
      return priorityBefore(s.problem, s.frames, quality[a], a, quality[b], b);
    });
    sortByPriority(faces, s.problem, s.frames, [&](uint32_t f) { return quality[f]; });
    EXPECT_EQ(faces, expected) << "variant " << variant;
  }
}

}  // namespace
}  // namespace meshfuse
