// meshfuse-ptx-bench: PTX throughput (core/meshfuse/io/ptx.h) on one core.
//
//   meshfuse-ptx-bench [--dir DIR] [--mb N] [--repeat N]
//
// Generates two synthetic georeferenced PTX files of about N MB each in DIR (default: the
// system's temporary folder) and deletes them at the end:
//  - "writer": written by PtxWriter (rgb, full shortest round-trip digits, ~75 bytes a line);
//    reports the writer's points/s and MB/s; then the same points again through PtxWriter with
//    6 fixed decimals (PtxWriteOptions::fixed_decimals, as meshfuse-scansim writes by default;
//    that file is deleted right after);
//  - "leica": written here with 6 decimals like scanner software (~45 bytes a line).
// Then reads each with PtxReader (median of N runs; the file is in the page cache right after
// being written, so this is parsing throughput) and reports MB/s and points/s, plus
// readPtxScans (ScanMesh building) once on the Leica-style file.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <charconv>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <numbers>
#include <string>
#include <tuple>
#include <vector>

#include <unistd.h>

#include "meshfuse/common/seconds.h"
#include "meshfuse/io/ptx.h"

using namespace meshfuse;

namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

// Removes the benchmark's files however it ends.
struct FileGuard {
  std::vector<std::string> paths;
  ~FileGuard() {
    for (const auto& p : paths) {
      std::error_code ec;
      fs::remove(p, ec);
    }
  }
};

constexpr uint32_t kRows = 1000;  // a scan line from -60 to +85 degrees elevation
constexpr uint32_t kColsPerScan = 2000;

// A scanner in a 40 x 24 x 8 m hall, georeferenced: rotated 30 degrees about z and moved to
// (512345.6, 876543.2, 312.5), as a national grid would put it.
PtxScanHeader benchHeader(uint32_t cols, uint32_t scan) {
  const double a = std::numbers::pi / 6 + 0.1 * scan;
  const double c = std::cos(a), s = std::sin(a);
  const double r[3][3] = {{c, s, 0}, {-s, c, 0}, {0, 0, 1}};
  return rigidPtxHeader(cols, kRows, r, {512345.6 + 3 * scan, 876543.2 - 2 * scan, 312.5});
}

// Local point of pixel (col, row): the ray to the hall's walls, floor or ceiling; no return for
// every 10th pixel (sky through a window, say).
bool localPoint(uint32_t col, uint32_t row, uint32_t cols, Vec3& p, float& intensity) {
  if ((col * 7 + row * 13) % 10 == 0) return false;
  const double az = 2 * std::numbers::pi * col / cols;
  const double el = (-60.0 + 145.0 * row / (kRows - 1)) * std::numbers::pi / 180;
  const Vec3 d(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el));
  double t = 1e9;
  const double half[3] = {20, 12, 0};
  for (int i = 0; i < 2; ++i)
    if (d[i] != 0) t = std::min(t, (d[i] > 0 ? half[i] - 0.3 : -half[i] - 0.7) / d[i]);
  if (d.z > 0) t = std::min(t, 6.4 / d.z);
  if (d.z < 0) t = std::min(t, -1.6 / d.z);
  p = d * t;
  intensity = static_cast<float>(0.2 + 0.6 / (1 + 0.05 * t));
  return true;
}

struct WriteResult {
  uint64_t points = 0, bytes = 0;
  double seconds = 0;
};

// Through PtxWriter; only beginScan, writeColumn and commit are timed. The number of points
// comes from target_bytes at ~75 bytes a line, whatever the options.
WriteResult writeWithPtxWriter(const std::string& path, uint64_t target_bytes,
                               const PtxWriteOptions& options) {
  WriteResult res;
  auto w = PtxWriter::create(path, options);
  if (!w.isOk()) {
    std::fprintf(stderr, "%s\n", w.status().message().c_str());
    std::exit(1);
  }
  const uint64_t points_wanted = target_bytes / 75;
  const uint32_t scans = static_cast<uint32_t>(
      std::max<uint64_t>(1, points_wanted / (uint64_t(kRows) * kColsPerScan)));
  const uint32_t cols = static_cast<uint32_t>(std::max<uint64_t>(1, points_wanted / scans / kRows));
  std::vector<PtxPoint> column(kRows);
  const auto check = [](const Status& st) {
    if (!st.isOk()) {
      std::fprintf(stderr, "%s\n", st.message().c_str());
      std::exit(1);
    }
  };
  for (uint32_t s = 0; s < scans; ++s) {
    const PtxScanHeader h = benchHeader(cols, s);
    auto t0 = Clock::now();
    check((*w)->beginScan(h));
    res.seconds += meshfuse::secondsSince(t0);
    for (uint32_t c = 0; c < cols; ++c) {
      for (uint32_t r = 0; r < kRows; ++r) {
        PtxPoint& p = column[r];
        Vec3 local;
        p.valid = localPoint(c, r, cols, local, p.intensity);
        if (p.valid) {
          const auto& m = h.transform;
          p.position = {local.x * m[0][0] + local.y * m[1][0] + m[3][0],
                        local.x * m[0][1] + local.y * m[1][1] + m[3][1], local.z + m[3][2]};
          p.rgb[0] = static_cast<uint8_t>(c * 255 / cols);
          p.rgb[1] = static_cast<uint8_t>(r * 255 / kRows);
          p.rgb[2] = 128;
        }
      }
      t0 = Clock::now();
      check((*w)->writeColumn(column));
      res.seconds += meshfuse::secondsSince(t0);
    }
    res.points += uint64_t(cols) * kRows;
  }
  const auto t0 = Clock::now();
  check((*w)->commit());
  res.seconds += meshfuse::secondsSince(t0);
  res.bytes = fs::file_size(path);
  return res;
}

// Like scanner software: local coordinates and intensity with 6 decimals, no-returns `0 0 0 0.5`.
WriteResult writeLeicaStyle(const std::string& path, uint64_t target_bytes) {
  WriteResult res;
  FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) {
    std::fprintf(stderr, "%s: cannot create\n", path.c_str());
    std::exit(1);
  }
  const uint64_t points_wanted = target_bytes / 45;
  const uint32_t scans = static_cast<uint32_t>(
      std::max<uint64_t>(1, points_wanted / (uint64_t(kRows) * kColsPerScan)));
  const uint32_t cols = static_cast<uint32_t>(std::max<uint64_t>(1, points_wanted / scans / kRows));
  std::string out;
  char num[64];
  const auto put = [&](double v) {
    out.append(num, std::to_chars(num, num + sizeof num, v, std::chars_format::fixed, 6).ptr);
  };
  for (uint32_t s = 0; s < scans; ++s) {
    const PtxScanHeader h = benchHeader(cols, s);
    out += std::to_string(cols) + "\r\n" + std::to_string(kRows) + "\r\n";
    const auto line = [&](const double* v, int n) {
      for (int i = 0; i < n; ++i) {
        if (i) out += ' ';
        put(v[i]);
      }
      out += "\r\n";
    };
    const double scanner[3] = {h.scanner.x, h.scanner.y, h.scanner.z};
    line(scanner, 3);
    for (const Vec3& a : h.axes) {
      const double v[3] = {a.x, a.y, a.z};
      line(v, 3);
    }
    for (const auto& row : h.transform) line(row, 4);
    for (uint32_t c = 0; c < cols; ++c) {
      for (uint32_t r = 0; r < kRows; ++r) {
        Vec3 p;
        float intensity = 0.5f;
        if (!localPoint(c, r, cols, p, intensity)) {
          out += "0 0 0 0.500000 0 0 0\r\n";
          continue;
        }
        const double v[4] = {p.x, p.y, p.z, intensity};
        for (int i = 0; i < 4; ++i) {
          put(v[i]);
          out += ' ';
        }
        out += std::to_string(c * 255 / cols) + ' ' + std::to_string(r * 255 / kRows) + " 128\r\n";
      }
      if (out.size() > (1u << 20)) {
        std::fwrite(out.data(), 1, out.size(), f);
        out.clear();
      }
    }
    res.points += uint64_t(cols) * kRows;
  }
  std::fwrite(out.data(), 1, out.size(), f);
  std::fclose(f);
  res.bytes = fs::file_size(path);
  return res;
}

struct ReadResult {
  uint64_t points = 0, valid = 0;
  double seconds = 0, cpu_seconds = 0, checksum = 0;
};

ReadResult readWithPtxReader(const std::string& path) {
  ReadResult res;
  const std::clock_t c0 = std::clock();
  const auto t0 = Clock::now();
  auto r = PtxReader::open(path);
  if (!r.isOk()) {
    std::fprintf(stderr, "%s\n", r.status().message().c_str());
    std::exit(1);
  }
  PtxScanHeader h;
  std::vector<PtxPoint> column;
  while (true) {
    Result<bool> more = (*r)->nextScan(h);
    if (!more.isOk()) {
      std::fprintf(stderr, "%s\n", more.status().message().c_str());
      std::exit(1);
    }
    if (!*more) break;
    while (true) {
      Result<bool> col = (*r)->nextColumn(column);
      if (!col.isOk()) {
        std::fprintf(stderr, "%s\n", col.status().message().c_str());
        std::exit(1);
      }
      if (!*col) break;
      res.points += column.size();
      for (const PtxPoint& p : column)
        if (p.valid) {
          ++res.valid;
          res.checksum += p.position.z + p.intensity;
        }
    }
  }
  res.seconds = meshfuse::secondsSince(t0);
  res.cpu_seconds = double(std::clock() - c0) / CLOCKS_PER_SEC;
  return res;
}

void report(const char* what, double bytes, double points, double seconds) {
  std::printf("  %-34s %8.1f MB/s  %7.2f M points/s  (%.1f MB, %.2f M points, %.3f s)\n", what,
              bytes / 1e6 / seconds, points / 1e6 / seconds, bytes / 1e6, points / 1e6, seconds);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"PTX read and write throughput (one core)"};
  std::string dir = fs::temp_directory_path().string();
  double mb = 250;
  int repeat = 3;
  app.add_option("--dir", dir, "folder for the temporary PTX files")->check(CLI::ExistingDirectory);
  app.add_option("--mb", mb, "size of each generated file in MB")->check(CLI::PositiveNumber);
  app.add_option("--repeat", repeat, "reads per file (median reported)")
      ->check(CLI::PositiveNumber);
  CLI11_PARSE(app, argc, argv);

  FileGuard guard;
  const std::string tag = std::to_string(::getpid());
  const std::string writer_file =
      (fs::path(dir) / ("meshfuse-ptx-bench-" + tag + "-writer.ptx")).string();
  const std::string leica_file =
      (fs::path(dir) / ("meshfuse-ptx-bench-" + tag + "-leica.ptx")).string();
  guard.paths = {writer_file, leica_file};
  const uint64_t target = static_cast<uint64_t>(mb * 1e6);

  std::printf("PTX throughput, one core (MB = 1e6 bytes)\n");
  PtxWriteOptions shortest;
  shortest.rgb = true;
  const WriteResult w = writeWithPtxWriter(writer_file, target, shortest);
  report("PtxWriter (rgb, shortest digits)", double(w.bytes), double(w.points), w.seconds);
  {
    const std::string fixed_file =
        (fs::path(dir) / ("meshfuse-ptx-bench-" + tag + "-fixed.ptx")).string();
    guard.paths.push_back(fixed_file);
    PtxWriteOptions fixed = shortest;
    fixed.fixed_decimals = 6;
    const WriteResult f = writeWithPtxWriter(fixed_file, target, fixed);
    report("PtxWriter (rgb, 6 decimals)", double(f.bytes), double(f.points), f.seconds);
    fs::remove(fixed_file);
  }

  const WriteResult l = writeLeicaStyle(leica_file, target);
  for (const auto& [name, path, bytes] :
       {std::tuple{"PtxReader, PtxWriter's file", writer_file, w.bytes},
        std::tuple{"PtxReader, Leica-style file", leica_file, l.bytes}}) {
    std::vector<double> wall, cpu;
    ReadResult r;
    for (int i = 0; i < repeat; ++i) {
      r = readWithPtxReader(path);
      wall.push_back(r.seconds);
      cpu.push_back(r.cpu_seconds);
    }
    report(name, double(bytes), double(r.points), median(wall));
    std::printf("  %-34s %8.1f MB/s of CPU time; %.1f%% valid; checksum %.6g\n", "",
                double(bytes) / 1e6 / median(cpu), 100.0 * double(r.valid) / double(r.points),
                r.checksum);
  }

  const auto t0 = Clock::now();
  auto scans = readPtxScans(leica_file);
  const double s = meshfuse::secondsSince(t0);
  if (!scans.isOk()) {
    std::fprintf(stderr, "%s\n", scans.status().message().c_str());
    return 1;
  }
  report("readPtxScans, Leica-style file", double(l.bytes), double(l.points), s);
  return 0;
}
