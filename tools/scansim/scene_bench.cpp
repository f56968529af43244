// meshfuse-scene-bench: how fast the analytic hall answers, on one core. Prints the ray-cast
// rate of the accelerated and the brute-force path over a scanner's panorama (and how often
// they disagree, which should be never), the rate of distance() for points near the surfaces
// (as eval queries them: measured points, millimetres off), and the simulator's rate without
// any file writing. A program that prints numbers, not a test.
#include <CLI/CLI.hpp>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <numbers>

#include "meshfuse/common/seconds.h"
#include "meshfuse/scene/scene.h"
#include "scan_simulator.h"

int main(int argc, char** argv) {
  CLI::App app{"meshfuse-scene-bench: ray casts and distances per second in the analytic hall"};
  double step = 0.1;
  uint64_t seed = 1;
  app.add_option("--step-deg", step, "panorama step for the ray casts")->capture_default_str();
  app.add_option("--scene-seed", seed, "hall seed")->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  meshfuse::HallOptions ho;
  ho.seed = seed;
  const meshfuse::Scene scene = meshfuse::Scene::hall(ho);
  const meshfuse::Vec3 station{8, 4, 1.5};
  const double deg = std::numbers::pi / 180;
  const int cols = static_cast<int>(360 / step), rows = static_cast<int>(150 / step) + 1;

  std::vector<meshfuse::Vec3> dirs;
  dirs.reserve(static_cast<size_t>(cols) * rows);
  for (int c = 0; c < cols; ++c)
    for (int r = 0; r < rows; ++r) {
      const double az = c * step * deg, el = (-60 + r * step) * deg;
      dirs.push_back({std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el)});
    }
  std::vector<meshfuse::SceneHit> fast(dirs.size());
  auto t0 = std::chrono::steady_clock::now();
  size_t hits = 0;
  for (size_t i = 0; i < dirs.size(); ++i) hits += scene.intersect(station, dirs[i], fast[i]);
  const double t_fast = meshfuse::secondsSince(t0);
  std::printf("accelerated intersect: %zu rays, %zu hits, %.2f M rays/s\n", dirs.size(), hits,
              static_cast<double>(dirs.size()) / t_fast * 1e-6);

  const size_t brute_n = std::min<size_t>(dirs.size(), 200000);
  size_t mismatches = 0;
  t0 = std::chrono::steady_clock::now();
  for (size_t i = 0; i < brute_n; ++i) {
    const size_t k = i * (dirs.size() / brute_n);
    meshfuse::SceneHit h;
    scene.intersectBruteForce(station, dirs[k], h);
    mismatches += h.t != fast[k].t || h.surface != fast[k].surface;
  }
  const double t_brute = meshfuse::secondsSince(t0);
  std::printf("brute-force intersect: %zu rays, %.2f M rays/s, %zu disagree with the accelerated\n",
              brute_n, static_cast<double>(brute_n) / t_brute * 1e-6, mismatches);

  // Distances of points 0-5 mm off the hit points, every kind of surface in proportion.
  const size_t dist_n = std::min<size_t>(dirs.size(), 200000);
  double checksum = 0;
  size_t relief_points = 0;
  double relief_time = 0;
  t0 = std::chrono::steady_clock::now();
  for (size_t i = 0; i < dist_n; ++i) {
    const size_t k = i * (dirs.size() / dist_n);
    const double off = 0.005 * static_cast<double>(i % 11) / 10 - 0.0025;
    const meshfuse::Vec3 p = station + dirs[k] * (fast[k].t + off);
    const auto ti = std::chrono::steady_clock::now();
    uint32_t s = 0;
    checksum += scene.distance(p, &s);
    if (scene.surfaceName(fast[k].surface).rfind("relief", 0) == 0) {
      ++relief_points;
      relief_time += meshfuse::secondsSince(ti);
    }
  }
  const double t_dist = meshfuse::secondsSince(t0);
  std::printf("distance near surfaces: %zu points, %.2f M points/s (relief: %zu points, %.1f us "
              "each; mean distance %.3g mm)\n",
              dist_n, static_cast<double>(dist_n) / t_dist * 1e-6, relief_points,
              relief_points ? relief_time / static_cast<double>(relief_points) * 1e6 : 0.0,
              checksum / static_cast<double>(dist_n) * 1e3);

  meshfuse::scansim::ScanSettings settings;
  settings.pattern.h_step_deg = settings.pattern.v_step_deg = step;
  const meshfuse::scansim::ScanSimulator sim(scene, settings);
  std::vector<meshfuse::PtxPoint> column;
  t0 = std::chrono::steady_clock::now();
  uint64_t returns = 0;
  for (uint32_t c = 0; c < sim.grid().cols; ++c)
    returns += sim.column({station, 30.0}, 0, c, column);
  const double t_sim = meshfuse::secondsSince(t0);
  const double pts = double(sim.grid().cols) * sim.grid().rows;
  std::printf("simulated scan (no output): %.0f points, %llu returns, %.2f M points/s\n", pts,
              static_cast<unsigned long long>(returns), pts / t_sim * 1e-6);
  return 0;
}
