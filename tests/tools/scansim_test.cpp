// The scan simulator (tools/scansim): determinism by (seed, station, column, row); a pixel
// computed alone equals the same pixel of its column; the documented sensor model measured on
// a flat wall at known ranges and incidences (range noise mean and SD against rangeSigma,
// dropout frequency against dropoutProbability within binomial bounds, intensity against
// simulatedIntensity and its trends); the PTX header's rigid pose; the pattern's column and row
// counts; and the meshfuse-scansim command line: a PTX that readPtxScans reads back point for
// point (by default within the 6 fixed decimals' quantisation bound, every point-line number
// printf "%.6f" text; with --decimals shortest to the spacing of doubles, every number the
// shortest round-trip text of its value), its scene JSON, and refusals (exit 2, one line
// naming the option, no file left behind).
#include "scan_simulator.h"

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>
#include <numbers>
#include <random>
#include <sstream>
#include <string>
#include <string_view>
#include <vector>

#include "meshfuse/io/ptx.h"
#include "meshfuse/scene/scene.h"
#include "support/test_paths.h"

namespace meshfuse::scansim {
namespace {

namespace fs = std::filesystem;
constexpr double kDeg = std::numbers::pi / 180;

bool samePoint(const PtxPoint& a, const PtxPoint& b) {
  return a.valid == b.valid && std::memcmp(&a.position, &b.position, sizeof a.position) == 0 &&
         std::memcmp(&a.intensity, &b.intensity, sizeof a.intensity) == 0 &&
         std::memcmp(a.rgb, b.rgb, 3) == 0;
}

const Scene& hall() {
  static const Scene scene = Scene::hall(HallOptions{});
  return scene;
}

// A bare room, 60 x 60 x 20 m: flat walls to measure the sensor model on.
Scene flatRoom() {
  SceneDescription d;
  d.room.length = 60;
  d.room.width = 60;
  d.room.height = 20;
  auto s = Scene::build(d);
  EXPECT_TRUE(s.isOk()) << s.status().message();
  return std::move(s).value();
}

// ---- determinism ----

TEST(ScanSimulator, SameSeedGivesBitwiseIdenticalColumns) {
  ScanSettings settings;
  settings.pattern.h_step_deg = 0.5;
  settings.pattern.v_step_deg = 0.1;
  settings.sensor.rgb = true;
  settings.sensor.seed = 42;
  const ScanSimulator a(hall(), settings), b(hall(), settings);
  const Station stations[] = {{{4, 3, 1.5}, 0}, {{12, 6, 1.5}, 33}};
  std::vector<PtxPoint> ca, cb;
  for (uint32_t s = 0; s < 2; ++s)
    for (uint32_t col : {0u, 1u, 137u, 400u, a.grid().cols - 1}) {
      const uint32_t ra = a.column(stations[s], s, col, ca);
      const uint32_t rb = b.column(stations[s], s, col, cb);
      EXPECT_EQ(ra, rb);
      ASSERT_EQ(ca.size(), a.grid().rows);
      ASSERT_EQ(cb.size(), ca.size());
      for (size_t r = 0; r < ca.size(); ++r)
        ASSERT_TRUE(samePoint(ca[r], cb[r])) << "station " << s << " col " << col << " row " << r;
      EXPECT_GT(ra, 0.9 * a.grid().rows);  // a closed hall returns nearly every beam
    }
}

TEST(ScanSimulator, AnotherSeedOrStationIndexChangesOnlyTheNoise) {
  ScanSettings settings;
  settings.pattern.h_step_deg = 1;
  settings.pattern.v_step_deg = 0.2;
  const ScanSimulator a(hall(), settings);
  settings.sensor.seed = 2;
  const ScanSimulator b(hall(), settings);
  const Station st{{8, 5, 1.6}, 10};
  size_t both = 0, moved = 0, drop_differs = 0, station_differs = 0, n = 0;
  for (uint32_t col = 0; col < a.grid().cols; col += 7)
    for (uint32_t row = 0; row < a.grid().rows; row += 3) {
      const Pixel pa = a.pixel(st, 0, col, row), pb = b.pixel(st, 0, col, row);
      const Pixel pc = a.pixel(st, 1, col, row);  // same pose, the file's second scan
      ++n;
      // The truth is the same whatever the seed.
      ASSERT_EQ(pa.hit, pb.hit);
      ASSERT_EQ(pa.true_range, pb.true_range);
      ASSERT_EQ(pa.surface, pb.surface);
      ASSERT_EQ(pa.cos_incidence, pb.cos_incidence);
      drop_differs += pa.returned != pb.returned;
      if (pa.returned && pb.returned) {
        ++both;
        moved += pa.range != pb.range;
      }
      station_differs += pa.returned != pc.returned || pa.range != pc.range;
    }
  ASSERT_GT(both, 5000u);
  EXPECT_EQ(moved, both);  // continuous noise: never the same range twice
  EXPECT_GT(drop_differs, 0u);
  EXPECT_GT(double(station_differs), 0.99 * double(n));
}

TEST(ScanSimulator, PixelAloneEqualsThePixelInItsColumn) {
  // The default pattern, stations near columns, boxes and reliefs, with and without yaw; the
  // column path casts through a RayFan, pixel() ray by ray.
  ScanSettings settings;
  settings.sensor.rgb = true;
  const ScanSimulator sim(hall(), settings);
  const Station stations[] = {{{4, 3, 1.5}, 0}, {{12, 6, 1.5}, 0}, {{25.3, 13.1, 0.4}, -71.25}};
  std::mt19937_64 rng(3);
  std::uniform_int_distribution<uint32_t> pick(0, sim.grid().cols - 1);
  std::vector<PtxPoint> column;
  size_t checked = 0;
  for (uint32_t s = 0; s < 3; ++s)
    for (int k = 0; k < 12; ++k) {
      const uint32_t col = k < 2 ? (k == 0 ? 0 : sim.grid().cols - 1) : pick(rng);
      const uint32_t returns = sim.column(stations[s], s, col, column);
      uint32_t counted = 0;
      for (uint32_t r = 0; r < sim.grid().rows; ++r) {
        const Pixel px = sim.pixel(stations[s], s, col, r);
        ASSERT_TRUE(samePoint(px.point, column[r]))
            << "station " << s << " col " << col << " row " << r;
        ASSERT_EQ(px.returned, column[r].valid);
        counted += px.returned;
        ++checked;
      }
      EXPECT_EQ(returns, counted);
    }
  EXPECT_EQ(checked, 36u * sim.grid().rows);
}

// ---- the sensor model on a flat wall ----

struct WallSetup {
  const char* name;
  Station station;
  double range, cos_incidence;  // nominal, at the centre beam
};

// Normal incidence at 30 m, and 60 degrees at 40 m; beams within 2 degrees of the centre, all
// on the east wall (x = 60).
const WallSetup kWallSetups[] = {{"normal at 30 m", {{30, 30, 10}, 0}, 30, 1},
                                 {"60 degrees at 40 m", {{40, 10, 10}, 60}, 40, 0.5}};

ScanSettings wallSettings() {
  ScanSettings s;
  s.pattern.h_fov_deg = 4;
  s.pattern.h_step_deg = 0.01;
  s.pattern.v_min_deg = -2;
  s.pattern.v_max_deg = 2;
  s.pattern.v_step_deg = 0.01;
  s.sensor.dropout = 0.05;
  s.sensor.seed = 7;
  return s;
}

TEST(ScanSimulator, RangeNoiseMatchesRangeSigma) {
  const Scene room = flatRoom();
  const ScanSettings settings = wallSettings();
  const ScanSimulator sim(room, settings);
  ASSERT_EQ(sim.grid().cols, 401u);
  ASSERT_EQ(sim.grid().rows, 401u);
  for (const WallSetup& w : kWallSetups) {
    SCOPED_TRACE(w.name);
    double sum = 0, sum_sq = 0, raw_sq = 0;
    size_t n = 0;
    for (uint32_t col = 0; col < sim.grid().cols; ++col)
      for (uint32_t row = 0; row < sim.grid().rows; ++row) {
        const Pixel px = sim.pixel(w.station, 0, col, row);
        ASSERT_TRUE(px.hit);
        ASSERT_EQ(room.surfaceName(px.surface), "wall east");
        // The truth, independently: the plane x = 60 along the beam.
        const Vec3& o = w.station.position;
        ASSERT_NEAR(px.true_range, (60 - o.x) / px.dir.x, 1e-9);
        ASSERT_NEAR(px.cos_incidence, px.dir.x, 1e-12);
        ASSERT_NEAR(norm(px.dir), 1, 1e-15);
        if (!px.returned) continue;
        ASSERT_EQ(px.sigma, rangeSigma(settings.sensor, px.true_range, px.cos_incidence));
        // The point is the measured range along the exact beam.
        const Vec3 v = px.point.position - o;
        ASSERT_NEAR(dot(v, px.dir), px.range, 1e-9);
        ASSERT_LT(norm(cross(v, px.dir)), 1e-9);
        const double z = (px.range - px.true_range) / px.sigma;
        sum += z;
        sum_sq += z * z;
        raw_sq += (px.range - px.true_range) * (px.range - px.true_range);
        ++n;
      }
    ASSERT_GT(n, 140000u);
    const double count = double(n);
    const double mean = sum / count, sd = std::sqrt(sum_sq / count - mean * mean);
    // Mean 0 within 4 standard errors; SD 1 within 1.5% (its standard error is 0.2%).
    EXPECT_LT(std::fabs(mean), 4 / std::sqrt(double(n))) << "mean " << mean;
    EXPECT_NEAR(sd, 1, 0.015);
    // Unstandardised, the SD is the documented sigma at the nominal range and incidence
    // (which vary by under 0.5% across the 4 x 4 degrees).
    const double nominal = rangeSigma(settings.sensor, w.range, w.cos_incidence);
    EXPECT_NEAR(std::sqrt(raw_sq / count) / nominal, 1, 0.03);
  }
  // The documented numbers: (sigma0 + k d^2) (1 + c (1 / max(cos i, 0.1) - 1)).
  const SensorModel m;
  EXPECT_DOUBLE_EQ(rangeSigma(m, 30, 1), 0.0005 + 2e-6 * 900);
  EXPECT_DOUBLE_EQ(rangeSigma(m, 40, 0.5), (0.0005 + 2e-6 * 1600) * 2);
  EXPECT_DOUBLE_EQ(rangeSigma(m, 10, 0.01), (0.0005 + 2e-4) * 10);  // cos clamped at 0.1
}

TEST(ScanSimulator, DropoutFrequencyMatchesDropoutProbability) {
  const Scene room = flatRoom();
  ScanSettings settings = wallSettings();
  const ScanSimulator sim(room, settings);
  for (const WallSetup& w : kWallSetups) {
    SCOPED_TRACE(w.name);
    double expected = 0, variance = 0;
    size_t dropped = 0, hits = 0;
    for (uint32_t col = 0; col < sim.grid().cols; ++col)
      for (uint32_t row = 0; row < sim.grid().rows; ++row) {
        const Pixel px = sim.pixel(w.station, 0, col, row);
        ASSERT_TRUE(px.hit);
        const double p = dropoutProbability(settings.sensor, px.cos_incidence);
        expected += p;
        variance += p * (1 - p);
        dropped += !px.returned;
        ++hits;
      }
    // Binomial (Poisson-binomial) bound: 4 standard deviations.
    EXPECT_NEAR(double(dropped), expected, 4 * std::sqrt(variance));
    EXPECT_NEAR(expected / double(hits), 0.05 / w.cos_incidence, 0.002);
  }
  // No dropout: every hit returns.
  settings.sensor.dropout = 0;
  const ScanSimulator none(room, settings);
  for (uint32_t col = 0; col < none.grid().cols; col += 5)
    for (uint32_t row = 0; row < none.grid().rows; row += 5)
      ASSERT_TRUE(none.pixel(kWallSetups[1].station, 0, col, row).returned);
  EXPECT_DOUBLE_EQ(dropoutProbability(SensorModel{}, 1), 0.01);
  EXPECT_DOUBLE_EQ(dropoutProbability(SensorModel{}, 0.2), 0.05);
  EXPECT_DOUBLE_EQ(dropoutProbability(SensorModel{}, 0), 0.1);  // cos clamped at 0.1
  SensorModel always;
  always.dropout = 0.5;
  EXPECT_DOUBLE_EQ(dropoutProbability(always, 0.3), 1);  // min(1, ...)
}

TEST(ScanSimulator, IntensityFallsWithRangeAndIncidenceAsDocumented) {
  // reflectance (0.25 + 0.75 cos i) / (1 + (d / 40)^2), clamped to [0, 1].
  EXPECT_FLOAT_EQ(simulatedIntensity(0.8, 0, 1), 0.8f);
  EXPECT_FLOAT_EQ(simulatedIntensity(0.8, 40, 1), 0.4f);
  EXPECT_FLOAT_EQ(simulatedIntensity(0.8, 0, 0), 0.2f);
  EXPECT_FLOAT_EQ(simulatedIntensity(0.6, 20, 0.5), static_cast<float>(0.6 * 0.625 / 1.25));
  EXPECT_EQ(simulatedIntensity(3, 0, 1), 1.0f);
  for (double d = 0; d < 80; d += 1.7) {
    EXPECT_GT(simulatedIntensity(0.7, d, 0.9), simulatedIntensity(0.7, d + 1, 0.9));
    EXPECT_GT(simulatedIntensity(0.7, 5, 0.9), simulatedIntensity(0.7, 5, 0.8));
  }
  // In the scene: every returned point's intensity is the formula's at its true range and
  // incidence, with its surface's reflectance.
  const Scene room = flatRoom();
  const ScanSimulator sim(room, wallSettings());
  double mean[2] = {0, 0};
  for (int w = 0; w < 2; ++w) {
    size_t n = 0;
    for (uint32_t col = 0; col < sim.grid().cols; col += 3)
      for (uint32_t row = 0; row < sim.grid().rows; row += 3) {
        const Pixel px = sim.pixel(kWallSetups[w].station, 0, col, row);
        if (!px.returned) continue;
        ASSERT_EQ(px.point.intensity, simulatedIntensity(room.reflectance(px.surface),
                                                         px.true_range, px.cos_incidence));
        mean[w] += px.point.intensity;
        ++n;
      }
    mean[w] /= double(n);
  }
  // Farther and more oblique is darker: 0.65 * 1 / 1.5625 against 0.65 * 0.625 / 2.
  EXPECT_NEAR(mean[0], 0.65 / 1.5625, 0.005);
  EXPECT_NEAR(mean[1], 0.65 * 0.625 / 2, 0.005);
}

// ---- pose and pattern ----

TEST(ScanSimulator, HeaderIsRigidAndPutsTheScannerAtTheStation) {
  const ScanSimulator sim(hall(), ScanSettings{});
  for (const double yaw : {0.0, 30.0, -127.5, 359.0, 1e-7}) {
    SCOPED_TRACE(yaw);
    const Station st{{7.25, 4.5, 1.6}, yaw};
    const PtxScanHeader h = sim.header(st);
    EXPECT_EQ(h.cols, sim.grid().cols);
    EXPECT_EQ(h.rows, sim.grid().rows);
    EXPECT_EQ(h.scanner, st.position);
    const auto& m = h.transform;
    for (int i = 0; i < 3; ++i) {
      EXPECT_EQ(m[i][3], 0);
      for (int j = 0; j < 3; ++j) {
        double d = 0;
        for (int k = 0; k < 3; ++k) d += m[i][k] * m[j][k];
        EXPECT_NEAR(d, i == j ? 1 : 0, 1e-15);
      }
      EXPECT_EQ(h.axes[i], Vec3(m[i][0], m[i][1], m[i][2]));
    }
    const Vec3 r0{m[0][0], m[0][1], m[0][2]}, r1{m[1][0], m[1][1], m[1][2]},
        r2{m[2][0], m[2][1], m[2][2]};
    EXPECT_NEAR(dot(cross(r0, r1), r2), 1, 1e-15);  // a rotation, not a reflection
    EXPECT_NEAR(r0.x, std::cos(yaw * kDeg), 1e-15);
    EXPECT_NEAR(r0.y, std::sin(yaw * kDeg), 1e-15);
    EXPECT_EQ(r2, Vec3(0, 0, 1));
    // Scanner-local (0, 0, 0) in the row-vector convention: [0 0 0 1] M, the last row.
    EXPECT_EQ(Vec3(m[3][0], m[3][1], m[3][2]), st.position);
    EXPECT_EQ(m[3][3], 1);
    // The beams, brought into the scanner frame by the header, have the pattern's angles.
    for (const auto& [col, row] : {std::pair{0u, 0u}, std::pair{1234u, 77u},
                                   std::pair{sim.grid().cols - 1, sim.grid().rows - 1}}) {
      const Vec3 d = sim.pixel(st, 0, col, row).dir;
      const Vec3 local{dot(d, r0), dot(d, r1), dot(d, r2)};
      const double az = std::atan2(local.y, local.x) / kDeg;
      const double want_az = sim.grid().az0_deg + col * ScanPattern{}.h_step_deg;
      EXPECT_NEAR(std::remainder(az - want_az, 360.0), 0, 1e-9);
      const double el = std::asin(std::clamp(local.z, -1.0, 1.0)) / kDeg;
      // Near +-90 degrees asin loses digits; compare the sine there.
      EXPECT_NEAR(local.z, std::sin((sim.grid().el0_deg + row * ScanPattern{}.v_step_deg) * kDeg),
                  1e-12)
          << "elevation " << el;
    }
  }
}

TEST(ScanSimulator, PatternCountsColumnsAndRows) {
  // A full circle: floor(360 / h_step) columns from azimuth 0, the first not repeated.
  const struct {
    double step;
    uint32_t cols;
  } full[] = {{0.036, 10000},  {0.1, 3600}, {0.2, 1800}, {0.25, 1440}, {0.3, 1200}, {0.7, 514},
              {1.0 / 3, 1080}, {0.9, 400},  {1.1, 327},  {7, 51},      {360, 1},    {250, 1}};
  for (const auto& c : full) {
    ScanPattern p;
    p.h_step_deg = c.step;
    const ScanGrid g = scanGrid(p);
    EXPECT_EQ(g.cols, c.cols) << "h step " << c.step;
    EXPECT_EQ(g.az0_deg, 0);
    // The last column stops short of 360 by at least most of a step.
    EXPECT_LE((g.cols - 1) * c.step, 360 - 0.999 * c.step + 1e-9) << "h step " << c.step;
    EXPECT_TRUE(checkSettings({p, SensorModel{}}).isOk());
  }
  ScanPattern p;
  EXPECT_EQ(scanGrid(p).rows, 4167u);  // 150 / 0.036 = 4166.7 steps, both ends: -60 .. 89.976
  p.v_step_deg = 0.2;
  EXPECT_EQ(scanGrid(p).rows, 751u);
  EXPECT_EQ(scanGrid(p).el0_deg, -60);
  // A partial field of view is centred on the scanner's x axis and includes both ends.
  p.h_fov_deg = 90;
  p.h_step_deg = 0.5;
  EXPECT_EQ(scanGrid(p).cols, 181u);
  EXPECT_EQ(scanGrid(p).az0_deg, -45);
  p.h_fov_deg = 359.9;
  EXPECT_EQ(scanGrid(p).cols, 720u);  // 359.9 / 0.5 = 719.8 steps, + 1
  // The simulator uses the grid it reports.
  ScanSettings s;
  s.pattern.h_step_deg = 0.7;
  const ScanSimulator sim(hall(), s);
  EXPECT_EQ(sim.grid().cols, 514u);
  const Vec3 first = sim.pixel({{4, 3, 1.5}, 0}, 0, 0, 2000).dir;
  const Vec3 last = sim.pixel({{4, 3, 1.5}, 0}, 0, 513, 2000).dir;
  EXPECT_NEAR(std::atan2(first.y, first.x) / kDeg, 0, 1e-12);
  EXPECT_NEAR(std::atan2(last.y, last.x) / kDeg, 359.1 - 360, 1e-9);
}

TEST(ScanSimulator, CheckSettingsNamesTheOption) {
  const struct {
    std::function<void(ScanSettings&)> edit;
    const char* option;
  } cases[] = {
      {[](ScanSettings& s) { s.pattern.h_step_deg = 0; }, "--h-step-deg"},
      {[](ScanSettings& s) { s.pattern.h_step_deg = NAN; }, "--h-step-deg"},
      {[](ScanSettings& s) { s.pattern.v_step_deg = 181; }, "--v-step-deg"},
      {[](ScanSettings& s) { s.pattern.v_min_deg = -91; }, "--v-min-deg"},
      {[](ScanSettings& s) { s.pattern.v_max_deg = 90.5; }, "--v-max-deg"},
      {[](ScanSettings& s) { s.pattern.v_min_deg = 10, s.pattern.v_max_deg = 5; }, "--v-min-deg"},
      {[](ScanSettings& s) { s.pattern.h_fov_deg = 0; }, "--h-fov-deg"},
      {[](ScanSettings& s) { s.sensor.sigma0 = -1e-3; }, "--sigma0"},
      {[](ScanSettings& s) { s.sensor.k = INFINITY; }, "--k"},
      {[](ScanSettings& s) { s.sensor.incidence_noise = -1; }, "--incidence-noise"},
      {[](ScanSettings& s) { s.sensor.dropout = 1.5; }, "--dropout"},
      {[](ScanSettings& s) { s.sensor.max_range = 0; }, "--max-range"},
      {[](ScanSettings& s) { s.pattern.h_step_deg = 1e-4, s.pattern.v_step_deg = 1e-4; },
       "2^32-1 points"},
  };
  for (const auto& c : cases) {
    ScanSettings s;
    c.edit(s);
    const Status st = checkSettings(s);
    ASSERT_FALSE(st.isOk()) << c.option;
    EXPECT_NE(st.message().find(c.option), std::string::npos) << st.message();
  }
  EXPECT_TRUE(checkSettings(ScanSettings{}).isOk());
}

// ---- the command line ----

struct CliRun {
  int exit_code = -1;
  std::string err;
};

std::string shellQuote(const std::string& s) {
  std::string out = "'";
  for (char c : s) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// Runs meshfuse-scansim; its stderr goes to a file outside `dir` (which tests check for
// leftovers).
CliRun runScansim(const std::vector<std::string>& args) {
  static int counter = 0;
  // Built by appending: GCC 12 warns falsely (-Wrestrict, PR105329) on "x" + std::string&&.
  std::string name = "meshfuse-scansim-test-";
  name += std::to_string(::getpid());
  name += '-';
  name += std::to_string(counter++);
  const fs::path err = fs::temp_directory_path() / name;
  std::string cmd = shellQuote(MESHFUSE_SCANSIM_PATH);
  for (const auto& a : args) {
    cmd += ' ';
    cmd += shellQuote(a);
  }
  cmd += " >/dev/null 2>";
  cmd += shellQuote(err.string());
  cmd += " </dev/null";
  const int status = std::system(cmd.c_str());
  CliRun r;
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  r.err = slurp(err);
  fs::remove(err);
  return r;
}

std::vector<std::string> filesIn(const std::string& dir) {
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(dir)) names.push_back(e.path().filename().string());
  return names;
}

// Every number of a PTX file written by PtxWriter must be the shortest text that reads back
// as its value, as std::to_chars writes it (fixed notation for everyday magnitudes): the
// writer's own formatting is held to the standard library's here. The intensity (the 4th
// value of a point line) is a float, everything else a double. With point_decimals > 0 (the
// writer's fixed decimals) the numbers of point lines must instead be std::printf("%.*f")
// text of their own value: a sign only if negative, no leading zeros, exactly that many
// decimals; no-returns stay `0 0 0 0`.
void expectShortestRoundTripText(const std::string& text, int point_decimals = 0) {
  size_t line_start = 0, checked = 0, line_no = 0, header_left = 0, points_left = 0;
  uint64_t rows = 0;
  while (line_start < text.size()) {
    const size_t end = text.find('\n', line_start);
    ASSERT_NE(end, std::string::npos);
    const std::string_view line(text.data() + line_start, end - line_start);
    ++line_no;
    line_start = end + 1;
    // Header: cols, rows, then 8 lines of doubles.
    if (points_left == 0 && header_left == 0) {
      uint64_t cols = 0;
      ASSERT_EQ(std::from_chars(line.data(), line.data() + line.size(), cols).ec, std::errc());
      header_left = 9;
      points_left = cols;  // times rows, once known
      continue;
    }
    if (header_left == 9) {
      ASSERT_EQ(std::from_chars(line.data(), line.data() + line.size(), rows).ec, std::errc());
      points_left *= rows;
      --header_left;
      continue;
    }
    const bool point = header_left == 0;
    if (!point) --header_left;
    if (point) --points_left;
    int index = 0;
    size_t pos = 0;
    while (pos < line.size()) {
      size_t stop = line.find(' ', pos);
      if (stop == std::string_view::npos) stop = line.size();
      const std::string_view token = line.substr(pos, stop - pos);
      pos = stop + 1;
      char buf[64];
      std::string_view again;
      if (point && point_decimals > 0) {
        double v = 0;
        ASSERT_EQ(std::from_chars(token.data(), token.data() + token.size(), v).ec, std::errc());
        if (line.substr(0, 8) == "0 0 0 0") {
          ASSERT_EQ(line, "0 0 0 0") << "line " << line_no;
          again = "0";
        } else {
          const int n = std::snprintf(buf, sizeof buf, "%.*f", point_decimals, v);
          again = std::string_view(buf, size_t(n));
        }
      } else if (point && index == 3) {
        float v = 0;
        ASSERT_EQ(std::from_chars(token.data(), token.data() + token.size(), v).ec, std::errc());
        const double a = std::fabs(v);
        const auto fmt = v == 0 || (a >= 1e-5 && a < 1e7) ? std::chars_format::fixed
                                                          : std::chars_format::general;
        again = std::string_view(buf, std::to_chars(buf, buf + 64, v, fmt).ptr - buf);
      } else {
        double v = 0;
        ASSERT_EQ(std::from_chars(token.data(), token.data() + token.size(), v).ec, std::errc());
        const double a = std::fabs(v);
        const auto fmt = v == 0 || (a >= 1e-5 && a < 1e15) ? std::chars_format::fixed
                                                           : std::chars_format::general;
        again = std::string_view(buf, std::to_chars(buf, buf + 64, v, fmt).ptr - buf);
      }
      ASSERT_EQ(token, again) << "line " << line_no << " value " << index;
      ++index;
      ++checked;
    }
    ASSERT_EQ(index, point ? 4 : (header_left >= 4 ? 3 : 4)) << "line " << line_no;
  }
  EXPECT_GT(checked, 1000u);
}

// The PTX text scansim writes: PtxWriter's number formatting (its own fast path for everyday
// magnitudes, std::to_chars for the rest) against std::to_chars itself, on random doubles of
// every magnitude - around 1e14 a good share of them are exact ties between two shortest
// candidates - short decimals, integers and their neighbours, and random float intensities.
TEST(ScansimPtxText, WriterNumbersAreStdToCharsShortest) {
  const std::string dir = testing::scratchDir();
  const std::string path = dir + "/numbers.ptx";
  auto w = PtxWriter::create(path, false);
  ASSERT_TRUE(w.isOk()) << w.status().message();
  const double identity[3][3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  constexpr uint32_t kRows = 1000, kCols = 120;
  ASSERT_TRUE((*w)->beginScan(rigidPtxHeader(kCols, kRows, identity, {0, 0, 0})).isOk());
  std::mt19937_64 rng(99);
  std::uniform_real_distribution<double> unit(0, 1);
  const auto random_double = [&](uint32_t c) {
    double v = 0;
    switch (c % 4) {
      case 0:  // any magnitude from 1e-7 to 1e16
        v = std::pow(10.0, -7 + 23 * unit(rng)) * (1 + unit(rng));
        break;
      case 1:  // 1e14 .. 1e15, where ties are common
        v = std::ldexp(1.0 + unit(rng), 47 + static_cast<int>(rng() % 3));
        break;
      case 2: {  // short decimals and their neighbours
        const double d =
            static_cast<double>(rng() % 100000) * std::pow(10.0, -4.0 + double(rng() % 8));
        v = rng() % 3 == 0 ? d : std::nextafter(d, rng() % 2 ? 1e300 : 0.0);
        break;
      }
      default:  // what scans hold
        v = 40 * unit(rng);
    }
    return rng() % 2 ? -v : v;
  };
  std::vector<PtxPoint> column(kRows);
  for (uint32_t c = 0; c < kCols; ++c) {
    for (PtxPoint& p : column) {
      p.valid = true;
      p.position = {random_double(c), random_double(c), random_double(c)};
      p.intensity = c % 3 == 0 ? static_cast<float>(unit(rng))
                               : static_cast<float>(std::pow(10.0, -8 + 16 * unit(rng)));
    }
    ASSERT_TRUE((*w)->writeColumn(column).isOk());
  }
  ASSERT_TRUE((*w)->commit().isOk());
  expectShortestRoundTripText(slurp(path));
}

// The scans of `ptx` are the points the simulator makes in-process, in file order, the world
// positions within `position_tolerance` (Euclidean) and the intensities within
// `intensity_tolerance` (0: bit for bit).
void expectTheSimulatorsPoints(const std::string& ptx, double position_tolerance,
                               double intensity_tolerance) {
  auto scans = readPtxScans(ptx);
  ASSERT_TRUE(scans.isOk()) << scans.status().message();
  ASSERT_EQ(scans->size(), 2u);
  ScanSettings settings;
  settings.pattern.h_step_deg = 2;
  settings.pattern.v_step_deg = 2;
  const ScanSimulator sim(hall(), settings);
  ASSERT_EQ(sim.grid().cols, 180u);
  ASSERT_EQ(sim.grid().rows, 76u);
  const Station stations[] = {{{4, 3, 1.5}, 0}, {{12, 6, 1.5}, 30}};
  std::vector<PtxPoint> column;
  double worst = 0;
  for (uint32_t s = 0; s < 2; ++s) {
    const ScanMesh& m = (*scans)[s];
    ASSERT_TRUE(m.grid.has_value());
    EXPECT_EQ(m.grid->cols, 180u);
    EXPECT_EQ(m.grid->rows, 76u);
    EXPECT_EQ(m.sensor.position, stations[s].position);
    const AttributeColumn* intensity = m.attribute("intensity");
    ASSERT_NE(intensity, nullptr);
    uint32_t v = 0;
    for (uint32_t c = 0; c < sim.grid().cols; ++c) {
      sim.column(stations[s], s, c, column);
      for (uint32_t row = 0; row < sim.grid().rows; ++row) {
        if (!column[row].valid) {
          EXPECT_EQ(m.grid->at(row, c), kNoIndex);
          continue;
        }
        ASSERT_LT(v, m.vertexCount());
        ASSERT_EQ(m.grid->at(row, c), v);
        EXPECT_EQ(m.source_index[v], c * sim.grid().rows + row);
        const double e = norm(m.positions[v] - column[row].position);
        EXPECT_LT(e, position_tolerance);
        worst = std::max(worst, e);
        float f;
        std::memcpy(&f, intensity->at(v), sizeof f);
        if (intensity_tolerance == 0)
          EXPECT_EQ(f, column[row].intensity);
        else
          EXPECT_NEAR(f, column[row].intensity, intensity_tolerance);
        ++v;
      }
    }
    EXPECT_EQ(v, m.vertexCount());
    EXPECT_GT(v, 0.9 * 180 * 76);
  }
  ::testing::Test::RecordProperty("worst_position_error_m", ::testing::PrintToString(worst));
}

// The default: 6 fixed decimals on point lines. Reading back gives the world points within
// the writer's documented bound, 0.5e-6 sqrt(3) m plus a few spacings of doubles at the
// hall's magnitudes (1e-12 covers them), where the shortest-digit run below gets them to
// 1e-12: the only tolerance changed, because the quantisation is the point of the mode. The
// intensities within 0.5e-6 plus half a float spacing below 1 (3e-8).
TEST(ScansimCli, WritesAPtxThatReadsBackPointForPoint) {
  const std::string dir = testing::scratchDir();
  const std::string ptx = dir + "/hall.ptx", json = dir + "/hall.scene.json";
  const CliRun r = runScansim({"-o", ptx, "--scene-json", json, "--station", "4,3,1.5", "--station",
                               "12,6,1.5,30", "--h-step-deg", "2", "--v-step-deg", "2", "-q"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.err, "");
  EXPECT_EQ(filesIn(dir).size(), 2u);  // no temporary file left
  expectTheSimulatorsPoints(ptx, 0.5e-6 * std::sqrt(3.0) + 1e-12, 0.5e-6 + 3e-8);
  expectShortestRoundTripText(slurp(ptx), 6);

  // The scene JSON is the hall's, plus the stations; reading it scans the same points.
  const std::string text = slurp(json);
  const auto j = nlohmann::json::parse(text);
  EXPECT_EQ(j["stations"], nlohmann::json::parse("[[4, 3, 1.5, 0], [12, 6, 1.5, 30]]"));
  auto scene = Scene::fromJson(text, json);
  ASSERT_TRUE(scene.isOk()) << scene.status().message();
  EXPECT_EQ(scene->toJson(), hall().toJson());
  const std::string again = dir + "/again.ptx";
  const CliRun r2 = runScansim({"-o", again, "--scene", json, "--station", "4,3,1.5", "--station",
                                "12,6,1.5,30", "--h-step-deg", "2", "--v-step-deg", "2", "-q"});
  ASSERT_EQ(r2.exit_code, 0) << r2.err;
  EXPECT_TRUE(slurp(again) == slurp(ptx));
}

// --decimals shortest: shortest round-trip digits, the world points to the spacing of doubles
// and the intensities bit for bit, as before fixed decimals became the default; --decimals 8
// (the most) and 7 scale the bound.
TEST(ScansimCli, DecimalsShortestReadsBackExactlyAndMoreDecimalsCloser) {
  const std::string dir = testing::scratchDir();
  const std::vector<std::string> base = {
      "--station", "4,3,1.5",      "--station", "12,6,1.5,30", "--h-step-deg",
      "2",         "--v-step-deg", "2",         "-q"};
  const auto run = [&](const std::string& path, const std::string& decimals) {
    std::vector<std::string> args = {"-o", path, "--decimals", decimals};
    args.insert(args.end(), base.begin(), base.end());
    const CliRun r = runScansim(args);
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_EQ(r.err, "");
  };
  const std::string shortest = dir + "/shortest.ptx";
  run(shortest, "shortest");
  // Scanner-local text and the reader's transform give back the world point to the spacing
  // of doubles (ptx.h).
  expectTheSimulatorsPoints(shortest, 1e-12, 0);
  expectShortestRoundTripText(slurp(shortest));
  for (const int d : {7, 8}) {
    SCOPED_TRACE(d);
    const std::string path = dir + "/d" + std::to_string(d) + ".ptx";
    run(path, std::to_string(d));
    const double quantum = 0.5 * std::pow(10.0, -d);
    expectTheSimulatorsPoints(path, quantum * std::sqrt(3.0) + 1e-12, quantum + 3e-8);
    expectShortestRoundTripText(slurp(path), d);
  }
  // The default is --decimals 6, byte for byte, and smaller than the shortest-digit file.
  const std::string six = dir + "/d6.ptx", deflt = dir + "/default.ptx";
  run(six, "6");
  {
    std::vector<std::string> args = {"-o", deflt};
    args.insert(args.end(), base.begin(), base.end());
    ASSERT_EQ(runScansim(args).exit_code, 0);
  }
  EXPECT_TRUE(slurp(six) == slurp(deflt));
  EXPECT_LT(fs::file_size(six), fs::file_size(shortest));
}

TEST(ScansimCli, BadOptionsWriteNothingAndNameTheOption) {
  const struct {
    std::vector<std::string> args;
    const char* names;  // the one line must contain this
  } cases[] = {
      {{"--h-step-deg", "0"}, "--h-step-deg"},
      {{"--v-step-deg", "-1"}, "--v-step-deg"},
      {{"--v-min-deg", "-95"}, "--v-min-deg"},
      {{"--dropout", "2"}, "--dropout"},
      {{"--max-range", "0"}, "--max-range"},
      {{"--sigma0", "nan"}, "--sigma0"},
      {{"--h-step-deg", "abc"}, "--h-step-deg"},
      {{"--bogus", "1"}, "--bogus"},
      {{"--station", "1,2"}, "--station"},
      {{"--station", "4,3,x"}, "--station"},
      {{"--station", "4,3,1.5,"}, "--station"},
      {{"--hall-length", "-5"}, "hall length"},
      {{"--columns-per-side", "-1"}, "columns per side"},
      {{"--column-radius", "3"}, "column radius"},
      // Stations where no scanner can stand.
      {{"--station", "6,1.2,1.5"}, "--station 6,1.2,1.5: the scanner would stand inside column 0"},
      {{"--station", "-1,3,1.5"}, "--station -1,3,1.5: the scanner would stand outside the hall"},
      {{"--station", "4,3,8.5"}, "outside the hall"},
      {{"--decimals", "5"}, "--decimals '5': expected 6 to 8, or 'shortest'"},
      {{"--decimals", "9"}, "--decimals '9'"},
      {{"--decimals", "6.5"}, "--decimals '6.5'"},
      {{"--decimals", "short"}, "--decimals 'short'"},
      {{"--decimals", ""}, "--decimals ''"},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.names);
    const std::string dir = testing::scratchDir();
    std::vector<std::string> args = {"-o",           dir + "/out.ptx",
                                     "--scene-json", dir + "/out.scene.json",
                                     "--h-step-deg", "10",
                                     "--v-step-deg", "10"};
    bool has_station = false;
    for (const auto& a : c.args) has_station |= a == "--station";
    if (!has_station) args.insert(args.end(), {"--station", "4,3,1.5"});
    args.insert(args.end(), c.args.begin(), c.args.end());
    const CliRun r = runScansim(args);
    EXPECT_EQ(r.exit_code, 2) << r.err;
    ASSERT_FALSE(r.err.empty());
    EXPECT_EQ(r.err.find('\n'), r.err.size() - 1) << "not one line: " << r.err;
    EXPECT_EQ(r.err.rfind("meshfuse-scansim: ", 0), 0u) << r.err;
    EXPECT_NE(r.err.find(c.names), std::string::npos) << r.err;
    EXPECT_TRUE(filesIn(dir).empty()) << "left behind: " << filesIn(dir).front();
  }
}

TEST(ScansimCli, AnUnwritableOutputIsExitOneAndLeavesNoSceneFile) {
  const std::string dir = testing::scratchDir();
  const CliRun r =
      runScansim({"-o", dir + "/no/such/folder/out.ptx", "--scene-json", dir + "/out.scene.json",
                  "--station", "4,3,1.5", "--h-step-deg", "10", "--v-step-deg", "10"});
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_NE(r.err.find("out.ptx"), std::string::npos) << r.err;
  EXPECT_TRUE(filesIn(dir).empty());
}

}  // namespace
}  // namespace meshfuse::scansim
