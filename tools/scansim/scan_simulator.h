// A virtual terrestrial laser scanner over an analytic Scene: the panorama pattern, the
// sensor's noise, dropout and intensity model, and the PTX header of a station.
//
// Pattern: columns are azimuth steps, rows elevation steps (row 0 at v_min). A full circle
// (h_fov 360) has floor(360 / h_step) columns starting at azimuth 0 and does not repeat the
// first; a partial field of view is centred on the scanner's x axis and includes both ends.
//
// Sensor, for a beam that hits a surface at true range d with incidence angle i:
//   sigma     = (sigma0 + k d^2) * (1 + c (1 / max(cos i, 0.1) - 1))      c = incidence_noise
//   range     = d + sigma * N(0, 1), along the beam (the direction itself is exact)
//   dropout   = min(1, dropout / max(cos i, 0.1))  (more no-returns at grazing incidence)
//   intensity = clamp(reflectance * (0.25 + 0.75 cos i) / (1 + (d / 40 m)^2), 0, 1)
// No return beyond max_range, where nothing is hit, or for a dropout. k d^2 stands for the beam
// footprint growing with range; 1 / cos i for the footprint smearing across a tilted surface.
// These are a plausible model for testing fusion, not a calibration of any real instrument.
//
// Random numbers are a pure function of (seed, station, column, row): a counter-based
// splitmix64 hash, not a stream. So the output does not depend on the order the pixels are
// computed in or how the work is split, and any pixel can be recomputed alone (tests do).
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "meshfuse/common/status.h"
#include "meshfuse/io/ptx.h"
#include "meshfuse/scene/scene.h"

namespace meshfuse::scansim {

struct Station {
  Vec3 position;
  double yaw_deg = 0;  // the scanner's rotation about z: its local x axis is at this azimuth
};

struct ScanPattern {
  double h_step_deg = 0.036, v_step_deg = 0.036;
  double v_min_deg = -60, v_max_deg = 90;
  double h_fov_deg = 360;
};

struct SensorModel {
  double sigma0 = 0.0005;      // m, range noise at zero range and normal incidence
  double k = 2e-6;             // 1/m, range noise growth with range squared
  double incidence_noise = 1;  // c in the sigma formula; 0: no incidence effect
  double dropout = 0.01;       // no-return probability at normal incidence
  double max_range = 80;       // m
  uint64_t seed = 1;
  bool rgb = false;
};

struct ScanSettings {
  ScanPattern pattern;
  SensorModel sensor;
};

// Errors name the option as the command line spells it ("--v-step-deg must be ...").
Status checkSettings(const ScanSettings& settings);

struct ScanGrid {
  uint32_t cols = 0, rows = 0;
  double az0_deg = 0, el0_deg = 0;  // azimuth of column 0, elevation of row 0 (scanner frame)
};
ScanGrid scanGrid(const ScanPattern& pattern);

double rangeSigma(const SensorModel& sensor, double range, double cos_incidence);
double dropoutProbability(const SensorModel& sensor, double cos_incidence);
float simulatedIntensity(double reflectance, double range, double cos_incidence);

// Everything about one pixel, the truth included (tests check the model with it).
struct Pixel {
  Vec3 dir;                    // the beam, world frame, unit
  bool hit = false;            // a surface within max_range
  bool returned = false;       // hit and not dropped: a point is written
  double true_range = 0;       // to the surface
  double range = 0;            // measured
  double sigma = 0, cos_incidence = 0;
  uint32_t surface = 0;
  PtxPoint point;              // as written (position in the world frame)
};

class ScanSimulator {
 public:
  ScanSimulator(const Scene& scene, const ScanSettings& settings);

  const ScanGrid& grid() const { return grid_; }
  // The registered pose: position, axes of the yawed scanner frame, the row-vector transform.
  PtxScanHeader header(const Station& station) const;
  Pixel pixel(const Station& station, uint32_t station_index, uint32_t col, uint32_t row) const;
  // One column as PTX points (out.size() == rows); returns how many have a return.
  uint32_t column(const Station& station, uint32_t station_index, uint32_t col,
                  std::vector<PtxPoint>& out) const;

 private:
  void beam(const Station& station, uint32_t col, double& cos_az, double& sin_az) const;
  // fan: the column's RayFan, or nullptr to cast the ray alone.
  void measure(const Vec3& origin, const RayFan* fan, const Vec3& dir, uint64_t key,
               Pixel& px) const;

  Scene scene_;
  ScanSettings settings_;
  ScanGrid grid_;
  std::vector<double> cos_el_, sin_el_;
  std::vector<std::array<float, 3>> colour_;  // per surface, for --rgb
};

}  // namespace meshfuse::scansim
