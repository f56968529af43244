// meshfuse-scansim: scans an analytic hall (or a saved .scene.json) from one or more stations
// and writes a multi-scan PTX, one scan per station, plus optionally the scene as JSON - the
// ground truth that every point can be measured against.
//
// Streaming: one column of points is generated and handed to the PTX writer at a time, so
// memory stays constant whatever the resolution. Point lines have 6 fixed decimals by default
// (--decimals), like scanner software's PTX: 1 um steps, far below the range noise, and the
// fixed-decimal writer is what keeps the tool above 5 M points/s on one core; --decimals
// shortest writes shortest round-trip digits instead, exact to the spacing of doubles (for
// noise-free scans, --sigma0 0 --k 0). Output is deterministic: the noise is a function of
// (seed, station, column, row), see scan_simulator.h. Exit status: 0 on success,
// 2 for bad options (one line naming the option), 1 if an output cannot be written; outputs
// go through temporary names, so a failed run leaves neither file behind.
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <charconv>
#include <chrono>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "meshfuse/common/seconds.h"
#include "meshfuse/io/ptx.h"
#include "meshfuse/scene/scene.h"
#include "scan_simulator.h"

namespace {

using meshfuse::Result;
using meshfuse::Scene;
using meshfuse::Status;
using meshfuse::StatusCode;
using meshfuse::scansim::Station;

int fail(int code, const std::string& message) {
  std::fprintf(stderr, "meshfuse-scansim: %s\n", message.c_str());
  return code;
}

int exitCodeFor(const Status& st) { return st.code() == StatusCode::kIoError ? 1 : 2; }

// "X,Y,Z" or "X,Y,Z,YAW_DEG".
Result<Station> parseStation(const std::string& text) {
  std::vector<double> v;
  size_t start = 0;
  while (start <= text.size()) {
    const size_t end = std::min(text.find(',', start), text.size());
    double x = 0;
    const char* b = text.data() + start;
    const char* e = text.data() + end;
    while (b < e && *b == ' ') ++b;
    const auto res = std::from_chars(b, e, x);
    if (b == e || res.ec != std::errc() || res.ptr != e || !std::isfinite(x))
      return Status::invalid("--station '" + text + "': expected X,Y,Z or X,Y,Z,YAW_DEG (numbers)");
    v.push_back(x);
    start = end + 1;
  }
  if (v.size() != 3 && v.size() != 4)
    return Status::invalid("--station '" + text + "': expected X,Y,Z or X,Y,Z,YAW_DEG");
  Station s;
  s.position = {v[0], v[1], v[2]};
  if (v.size() == 4) s.yaw_deg = v[3];
  return s;
}

std::string withThousands(uint64_t n) {
  const std::string digits = std::to_string(n);
  std::string s;
  for (size_t i = 0; i < digits.size(); ++i) {
    if (i > 0 && (digits.size() - i) % 3 == 0) s.push_back(',');
    s.push_back(digits[i]);
  }
  return s;
}

struct Args {
  std::string output, scene_json, scene_in;
  meshfuse::HallOptions hall;
  std::vector<std::string> stations;
  meshfuse::scansim::ScanSettings settings;
  std::string decimals = "6";
  bool quiet = false;
};

// --decimals: "shortest", or an integer in [kMinDecimals, 8]. At least 6 keeps the
// quantisation (0.5 um per axis, at most 0.87 um off in space) under the range noise of any
// plausible setting (the defaults: 0.5 mm at zero range), and the simulator's shortest range
// (points closer than 1e-6 m are not returned) always rounds to a nonzero local coordinate, so
// the writer never has to refuse a point as "rounds to 0 0 0".
constexpr int kMinDecimals = 6;

Result<meshfuse::PtxWriteOptions> writeOptions(const Args& a) {
  meshfuse::PtxWriteOptions o;
  o.rgb = a.settings.sensor.rgb;
  if (a.decimals == "shortest") return o;
  int d = 0;
  const char* b = a.decimals.data();
  const char* e = b + a.decimals.size();
  const auto res = std::from_chars(b, e, d);
  if (b == e || res.ec != std::errc() || res.ptr != e || d < kMinDecimals ||
      d > meshfuse::PtxWriteOptions::kMaxFixedDecimals)
    return Status::invalid(
        "--decimals '" + a.decimals + "': expected " + std::to_string(kMinDecimals) + " to " +
        std::to_string(meshfuse::PtxWriteOptions::kMaxFixedDecimals) + ", or 'shortest'");
  o.fixed_decimals = d;
  return o;
}

Status writeFileAtomically(const std::string& path, const std::string& text, std::string& tmp) {
  tmp = path + ".tmp-" + std::to_string(::getpid());
  std::ofstream f(tmp, std::ios::binary);
  f << text;
  f.close();
  if (!f) {
    std::remove(tmp.c_str());
    return Status::ioError(path + ": cannot write");
  }
  return Status::ok();
}

int run(const Args& a) {
  if (const Status st = meshfuse::scansim::checkSettings(a.settings); !st.isOk())
    return fail(2, st.message());
  const Result<meshfuse::PtxWriteOptions> write_options = writeOptions(a);
  if (!write_options.isOk()) return fail(2, write_options.status().message());
  std::vector<Station> stations;
  for (const auto& s : a.stations) {
    auto st = parseStation(s);
    if (!st.isOk()) return fail(2, st.status().message());
    stations.push_back(*st);
  }

  Result<Scene> scene = Status::invalid("no scene");
  if (!a.scene_in.empty()) {
    std::ifstream f(a.scene_in, std::ios::binary);
    if (!f) return fail(2, a.scene_in + ": cannot open");
    std::stringstream ss;
    ss << f.rdbuf();
    scene = Scene::fromJson(ss.str(), a.scene_in);
  } else {
    scene = Scene::tryHall(a.hall);
  }
  if (!scene.isOk()) return fail(2, scene.status().message());
  for (size_t i = 0; i < stations.size(); ++i) {
    const Status st = scene->checkFreeSpace(stations[i].position);
    if (!st.isOk())
      return fail(2, "--station " + a.stations[i] + ": the scanner would stand " + st.message());
  }

  const auto t0 = std::chrono::steady_clock::now();
  std::string json_tmp;
  if (!a.scene_json.empty()) {
    // The scene plus the stations that scan it: eval tells overlap from single coverage by them.
    nlohmann::ordered_json j = nlohmann::ordered_json::parse(scene->toJson());
    j["stations"] = nlohmann::ordered_json::array();
    for (const Station& s : stations)
      j["stations"].push_back({s.position.x, s.position.y, s.position.z, s.yaw_deg});
    if (const Status st = writeFileAtomically(a.scene_json, j.dump(2) + "\n", json_tmp); !st.isOk())
      return fail(1, st.message());
  }
  const auto remove_json_tmp = [&] {
    if (!json_tmp.empty()) std::remove(json_tmp.c_str());
  };

  auto writer = meshfuse::PtxWriter::create(a.output, write_options.value());
  if (!writer.isOk()) {
    remove_json_tmp();
    return fail(exitCodeFor(writer.status()), writer.status().message());
  }
  const meshfuse::scansim::ScanSimulator sim(*scene, a.settings);
  const auto& grid = sim.grid();
  std::vector<meshfuse::PtxPoint> column;
  uint64_t returns = 0;
  for (uint32_t s = 0; s < stations.size(); ++s) {
    Status st = (*writer)->beginScan(sim.header(stations[s]));
    for (uint32_t c = 0; st.isOk() && c < grid.cols; ++c) {
      returns += sim.column(stations[s], s, c, column);
      st = (*writer)->writeColumn(column);
    }
    if (!st.isOk()) {
      remove_json_tmp();
      return fail(exitCodeFor(st), st.message());
    }
  }
  if (const Status st = (*writer)->commit(); !st.isOk()) {
    remove_json_tmp();
    return fail(exitCodeFor(st), st.message());
  }
  if (!json_tmp.empty()) {
    std::error_code ec;
    std::filesystem::rename(json_tmp, a.scene_json, ec);
    if (ec) {
      remove_json_tmp();
      return fail(1, a.scene_json + ": cannot rename into place: " + ec.message());
    }
  }
  const double seconds = meshfuse::secondsSince(t0);
  const uint64_t points = uint64_t(grid.cols) * grid.rows * stations.size();
  if (!a.quiet)
    std::fprintf(stderr,
                 "meshfuse-scansim: %zu scan%s of %u x %u, %s points (%s returns) in %.2f s: "
                 "%.2f M points/s -> %s\n",
                 stations.size(), stations.size() == 1 ? "" : "s", grid.cols, grid.rows,
                 withThousands(points).c_str(), withThousands(returns).c_str(), seconds,
                 static_cast<double>(points) / std::max(seconds, 1e-9) * 1e-6, a.output.c_str());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "meshfuse-scansim - a virtual terrestrial laser scanner: scans an analytic hall (exact "
      "ground truth) from each --station and writes one multi-scan PTX"};
  app.failure_message([](const CLI::App*, const CLI::Error& e) {
    return std::string("meshfuse-scansim: ") + e.what() + " (see --help)\n";
  });
  Args a;
  auto& h = a.hall;
  auto& p = a.settings.pattern;
  auto& m = a.settings.sensor;
  app.add_option("-o,--output", a.output, "the PTX file to write")->required();
  app.add_option("--scene-json", a.scene_json, "also write the scene as JSON (for eval)");
  auto* scene_in =
      app.add_option("--scene", a.scene_in, "scan this .scene.json instead of a generated hall");
  const auto hall_option = [&](const char* name, auto& value, const char* what) {
    app.add_option(name, value, what)->capture_default_str()->group("Hall")->excludes(scene_in);
  };
  hall_option("--hall-length", h.length, "metres, along x");
  hall_option("--hall-width", h.width, "metres, along y");
  hall_option("--hall-height", h.height, "metres");
  hall_option("--columns-per-side", h.columns_per_side, "round columns along each long wall");
  hall_option("--column-radius", h.column_radius, "metres");
  hall_option("--windows-per-long-wall", h.windows_per_long_wall, "window recesses per long wall");
  hall_option("--furniture-boxes", h.furniture_boxes, "boxes on the floor");
  hall_option("--relief-patches", h.relief_patches, "stucco-like relief patches on the walls");
  hall_option("--scene-seed", h.seed, "placement of boxes and reliefs");
  app.add_option("--station", a.stations,
                 "X,Y,Z[,YAW_DEG]: a scanner position (metres) and its rotation about z; "
                 "repeat for more scans")
      ->required()
      ->allow_extra_args(false);
  app.add_option("--h-step-deg", p.h_step_deg, "azimuth step")->capture_default_str();
  app.add_option("--v-step-deg", p.v_step_deg, "elevation step")->capture_default_str();
  app.add_option("--v-min-deg", p.v_min_deg, "lowest elevation")->capture_default_str();
  app.add_option("--v-max-deg", p.v_max_deg, "highest elevation")->capture_default_str();
  app.add_option("--h-fov-deg", p.h_fov_deg, "horizontal field of view")->capture_default_str();
  app.add_option("--sigma0", m.sigma0, "range noise sd at zero range, metres")
      ->capture_default_str();
  app.add_option("--k", m.k, "range noise growth: sd += k d^2")->capture_default_str();
  app.add_option("--incidence-noise", m.incidence_noise,
                 "c: sd *= 1 + c (1 / max(cos incidence, 0.1) - 1)")
      ->capture_default_str();
  app.add_option("--dropout", m.dropout,
                 "no-return probability at normal incidence (divided by cos towards grazing)")
      ->capture_default_str();
  app.add_option("--max-range", m.max_range, "metres")->capture_default_str();
  app.add_option("--seed", m.seed, "noise seed")->capture_default_str();
  app.add_flag("--rgb", m.rgb, "write colour (r g b) per point");
  app.add_option("--decimals", a.decimals,
                 "N (6 to 8) or 'shortest': how point lines write the scanner-local coordinates "
                 "and the intensity. N: fixed notation with N decimals, as scanner software "
                 "writes PTX (6 for metres: 1 um); each local coordinate is rounded by at most "
                 "0.5e-N m, so the world points read back within 0.5e-N sqrt(3) m (0.87 um for "
                 "6) plus the spacing of doubles - far below the range noise (0.5 mm at zero "
                 "range by default), and much faster to write. 'shortest': shortest round-trip "
                 "digits; the world points read back to the spacing of doubles (for noise-free "
                 "scans, --sigma0 0 --k 0); about 1.8 times the bytes, written 2.5 times slower")
      ->capture_default_str();
  app.add_flag("-q,--quiet", a.quiet, "no summary line");
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    app.exit(e);
    return 2;
  }
  try {
    return run(a);
  } catch (const std::exception& e) {
    return fail(1, std::string("internal error: ") + e.what());
  }
}
