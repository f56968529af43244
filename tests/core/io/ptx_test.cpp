// Leica PTX: hand-written single- and two-scan files with known world points (identity, and a
// georeferenced scan rotated 90 degrees about z and moved by (1e5, 2e5, 30)); column-major
// file order to row-major grid, cell by cell; source indices; no-return points; rgb and not;
// CRLF; chunk boundaries anywhere (inside numbers, lines and CR LF pairs); writer exact text,
// atomic commit and refusals; writer -> reader round trips of random georeferenced scans;
// fixed-decimal writing (PtxWriteOptions::fixed_decimals): the characters of printf "%.*f", the
// round trip's quantisation bound, refusal of points that would round to the scanner;
// bounded memory of reader and writer on a file far larger than their buffers (measured by
// counting live heap bytes); and every malformed fixture in tests/data/bad/*.ptx.
#include "meshfuse/io/ptx.h"

#include <gtest/gtest.h>
#include <malloc.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <new>
#include <random>
#include <set>
#include <sstream>

#include "support/test_paths.h"

// Live heap bytes of this test binary, to show that reader and writer memory does not grow
// with the file (see BoundedMemory below).
namespace {
std::atomic<size_t> g_live_bytes{0};
std::atomic<size_t> g_peak_bytes{0};

void noteAllocated(void* p) {
  const size_t live = g_live_bytes += malloc_usable_size(p);
  size_t peak = g_peak_bytes.load();
  while (live > peak && !g_peak_bytes.compare_exchange_weak(peak, live)) {
  }
}
}  // namespace

void* operator new(std::size_t n) {
  void* p = std::malloc(n ? n : 1);
  if (!p) throw std::bad_alloc();
  noteAllocated(p);
  return p;
}
void operator delete(void* p) noexcept {
  if (!p) return;
  g_live_bytes -= malloc_usable_size(p);
  std::free(p);
}
void operator delete(void* p, std::size_t) noexcept { operator delete(p); }
// Also the array forms: sanitizer runtimes define them without going through the above.
void* operator new[](std::size_t n) { return operator new(n); }
void operator delete[](void* p) noexcept { operator delete(p); }
void operator delete[](void* p, std::size_t) noexcept { operator delete(p); }

namespace meshfuse {
namespace {

namespace fs = std::filesystem;
using testing::fixture;
using testing::scratchDir;

std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

void spit(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
}

std::string toCrlf(const std::string& text) {
  std::string out;
  for (char c : text) {
    if (c == '\n') out += '\r';
    out += c;
  }
  return out;
}

struct ReadScan {
  PtxScanHeader header;
  std::vector<PtxPoint> points;  // file order: column by column
};

// Every scan and point through PtxReader, or the first error.
Result<std::vector<ReadScan>> readAll(const std::string& path,
                                      size_t chunk = PtxReadOptions{}.chunk_bytes) {
  PtxReadOptions options;
  options.chunk_bytes = chunk;
  auto opened = PtxReader::open(path, options);
  if (!opened.isOk()) return opened.status();
  PtxReader& reader = *opened.value();
  std::vector<ReadScan> scans;
  std::vector<PtxPoint> column;
  while (true) {
    ReadScan scan;
    Result<bool> more = reader.nextScan(scan.header);
    if (!more.isOk()) return more.status();
    if (!*more) break;
    while (true) {
      Result<bool> col = reader.nextColumn(column);
      if (!col.isOk()) return col.status();
      if (!*col) break;
      EXPECT_EQ(column.size(), scan.header.rows);
      scan.points.insert(scan.points.end(), column.begin(), column.end());
    }
    scans.push_back(std::move(scan));
  }
  EXPECT_EQ(reader.bytesRead(), fs::file_size(path));
  return scans;
}

void expectSamePoints(const std::vector<ReadScan>& a, const std::vector<ReadScan>& b) {
  ASSERT_EQ(a.size(), b.size());
  for (size_t s = 0; s < a.size(); ++s) {
    EXPECT_EQ(a[s].header.cols, b[s].header.cols);
    EXPECT_EQ(a[s].header.rows, b[s].header.rows);
    EXPECT_EQ(a[s].header.has_rgb, b[s].header.has_rgb);
    EXPECT_EQ(a[s].header.header_line, b[s].header.header_line);
    for (int i = 0; i < 4; ++i)
      for (int j = 0; j < 4; ++j)
        EXPECT_EQ(a[s].header.transform[i][j], b[s].header.transform[i][j]);
    ASSERT_EQ(a[s].points.size(), b[s].points.size());
    for (size_t k = 0; k < a[s].points.size(); ++k) {
      const PtxPoint &p = a[s].points[k], &q = b[s].points[k];
      ASSERT_EQ(p.valid, q.valid) << "scan " << s << " point " << k;
      ASSERT_EQ(p.position, q.position) << "scan " << s << " point " << k;
      ASSERT_EQ(p.intensity, q.intensity) << "scan " << s << " point " << k;
      ASSERT_EQ(0, std::memcmp(p.rgb, q.rgb, 3)) << "scan " << s << " point " << k;
    }
  }
}

float floatAt(const AttributeColumn& a, size_t i) {
  float f;
  std::memcpy(&f, a.at(i), sizeof f);
  return f;
}

// ---- hand-written files ----

TEST(PtxReader, IdentityScanPointsInFileOrder) {
  const std::string path = fixture("good/single_scan_identity.ptx");
  auto scans = readAll(path);
  ASSERT_TRUE(scans.isOk()) << scans.status().message();
  ASSERT_EQ(scans->size(), 1u);
  const ReadScan& s = (*scans)[0];
  EXPECT_EQ(s.header.cols, 3u);
  EXPECT_EQ(s.header.rows, 2u);
  EXPECT_EQ(s.header.index_in_file, 0u);
  EXPECT_EQ(s.header.header_line, 1u);
  EXPECT_FALSE(s.header.has_rgb);
  EXPECT_EQ(s.header.scanner, Vec3(0, 0, 0));
  EXPECT_EQ(s.header.axes[0], Vec3(1, 0, 0));
  EXPECT_EQ(s.header.axes[1], Vec3(0, 1, 0));
  EXPECT_EQ(s.header.axes[2], Vec3(0, 0, 1));
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j) EXPECT_EQ(s.header.transform[i][j], i == j ? 1.0 : 0.0);
  // -1.5e-3, +2 and 7 are spelled as in the file.
  const struct {
    bool valid;
    Vec3 p;
    float intensity;
  } want[] = {{true, {1.5, -2.25, 0.125}, 0.5f}, {true, {-1.5e-3, 2, 7}, 0.25f},
              {false, {0, 0, 0}, 0.75f},         {true, {10, 20, 30}, 1.0f},
              {true, {0.5, 0, 0}, 2047.0f},      {false, {0, 0, 0}, 0.0f}};
  ASSERT_EQ(s.points.size(), 6u);
  for (size_t k = 0; k < 6; ++k) {
    SCOPED_TRACE(k);
    EXPECT_EQ(s.points[k].valid, want[k].valid);
    EXPECT_EQ(s.points[k].position, want[k].p);
    EXPECT_EQ(s.points[k].intensity, want[k].intensity);
  }
}

TEST(ReadPtxScans, IdentityScanGridCellByCell) {
  const std::string path = fixture("good/single_scan_identity.ptx");
  auto r = readPtxScans(path);
  ASSERT_TRUE(r.isOk()) << r.status().message();
  ASSERT_EQ(r->size(), 1u);
  const ScanMesh& m = (*r)[0];
  EXPECT_EQ(m.file, path);
  for (ScalarType t : m.position_type) EXPECT_EQ(t, ScalarType::kFloat64);
  EXPECT_TRUE(m.triangles.empty());
  // File lines 0..5 are (col 0: rows 0, 1), (col 1: rows 0, 1), (col 2: rows 0, 1); lines 2
  // and 5 have no return.
  ASSERT_EQ(m.vertexCount(), 4u);
  EXPECT_EQ(m.source_index, (std::vector<uint32_t>{0, 1, 3, 4}));
  EXPECT_EQ(m.positions[0], Vec3(1.5, -2.25, 0.125));
  EXPECT_EQ(m.positions[1], Vec3(-1.5e-3, 2, 7));
  EXPECT_EQ(m.positions[2], Vec3(10, 20, 30));
  EXPECT_EQ(m.positions[3], Vec3(0.5, 0, 0));
  ASSERT_TRUE(m.grid.has_value());
  EXPECT_EQ(m.grid->cols, 3u);
  EXPECT_EQ(m.grid->rows, 2u);
  ASSERT_EQ(m.grid->cell_vertex.size(), 6u);
  // Row-major: row 0 = (col 0, col 1, col 2), then row 1.
  EXPECT_EQ(m.grid->cell_vertex, (std::vector<uint32_t>{0, kNoIndex, 3, 1, 2, kNoIndex}));
  EXPECT_EQ(m.grid->at(0, 0), 0u);
  EXPECT_EQ(m.grid->at(1, 0), 1u);
  EXPECT_EQ(m.grid->at(0, 1), kNoIndex);
  EXPECT_EQ(m.grid->at(1, 1), 2u);
  EXPECT_EQ(m.grid->at(0, 2), 3u);
  EXPECT_EQ(m.grid->at(1, 2), kNoIndex);
  ASSERT_EQ(m.attributes.size(), 1u);
  const AttributeColumn* in = m.attribute("intensity");
  ASSERT_NE(in, nullptr);
  EXPECT_EQ(in->type, ScalarType::kFloat32);
  ASSERT_EQ(in->size(), 4u);
  EXPECT_EQ(floatAt(*in, 0), 0.5f);
  EXPECT_EQ(floatAt(*in, 1), 0.25f);
  EXPECT_EQ(floatAt(*in, 2), 1.0f);
  EXPECT_EQ(floatAt(*in, 3), 2047.0f);
  EXPECT_EQ(m.attribute("red"), nullptr);
  EXPECT_EQ(m.sensor.kind, SensorKind::kViewpoint);
  EXPECT_EQ(m.sensor.position, Vec3(0, 0, 0));
}

// Scan 0: rotation 90 degrees about z (x -> y) and translation (1e5, 2e5, 30), so a local
// (x, y, z) is at world (1e5 - y, 2e5 + x, 30 + z); with rgb. A blank line, then scan 1:
// identity, scanner at (1, 2, 3), no rgb.
TEST(ReadPtxScans, TwoScansGeoreferencedAndIdentity) {
  const std::string path = fixture("good/two_scans_georeferenced.ptx");
  auto r = readPtxScans(path);
  ASSERT_TRUE(r.isOk()) << r.status().message();
  ASSERT_EQ(r->size(), 2u);
  const ScanMesh& a = (*r)[0];
  EXPECT_EQ(a.file, path);
  EXPECT_EQ(a.sensor.kind, SensorKind::kViewpoint);
  EXPECT_EQ(a.sensor.position, Vec3(1e5, 2e5, 30));
  ASSERT_EQ(a.vertexCount(), 5u);
  EXPECT_EQ(a.source_index, (std::vector<uint32_t>{0, 1, 3, 4, 5}));
  const Vec3 want[] = {{1e5, 200001, 30},
                       {99999, 2e5, 30},
                       {100006.5, 200012.345, 31.25},
                       {1e5, 2e5, 32},
                       {99996, 199997, 25}};
  for (uint32_t v = 0; v < 5; ++v) {
    SCOPED_TRACE(v);
    EXPECT_NEAR(a.positions[v].x, want[v].x, 1e-9);
    EXPECT_NEAR(a.positions[v].y, want[v].y, 1e-9);
    EXPECT_NEAR(a.positions[v].z, want[v].z, 1e-9);
  }
  // Exactly what double arithmetic gives for the one non-dyadic value.
  EXPECT_EQ(a.positions[2].y, 2e5 + 12.345);
  ASSERT_TRUE(a.grid.has_value());
  EXPECT_EQ(a.grid->cols, 2u);
  EXPECT_EQ(a.grid->rows, 3u);
  // Column 0 = lines 0, 1, 2 (2 has no return), column 1 = lines 3, 4, 5.
  EXPECT_EQ(a.grid->cell_vertex, (std::vector<uint32_t>{0, 2, 1, 3, kNoIndex, 4}));
  for (uint32_t row = 0; row < 3; ++row)
    for (uint32_t col = 0; col < 2; ++col) {
      const uint32_t v = a.grid->at(row, col);
      if (v == kNoIndex) {
        EXPECT_EQ(col * 3 + row, 2u);
        continue;
      }
      EXPECT_EQ(a.sourceIndex(v), col * 3 + row) << "row " << row << " col " << col;
    }
  ASSERT_EQ(a.attributes.size(), 4u);
  const AttributeColumn* red = a.attribute("red");
  const AttributeColumn* green = a.attribute("green");
  const AttributeColumn* blue = a.attribute("blue");
  ASSERT_TRUE(red && green && blue);
  EXPECT_EQ(red->type, ScalarType::kUInt8);
  const uint8_t rgb[5][3] = {{255, 0, 0}, {0, 255, 0}, {10, 20, 30}, {7, 8, 9}, {0, 0, 0}};
  const float intensity[5] = {0.5f, 0.25f, 0.75f, 1.0f, 0.125f};
  for (uint32_t v = 0; v < 5; ++v) {
    EXPECT_EQ(red->value(v), rgb[v][0]);
    EXPECT_EQ(green->value(v), rgb[v][1]);
    EXPECT_EQ(blue->value(v), rgb[v][2]);
    EXPECT_EQ(floatAt(*a.attribute("intensity"), v), intensity[v]);
  }

  const ScanMesh& b = (*r)[1];
  EXPECT_EQ(b.file, path + "#1");
  EXPECT_EQ(b.sensor.position, Vec3(1, 2, 3));
  ASSERT_EQ(b.vertexCount(), 1u);
  EXPECT_EQ(b.positions[0], Vec3(4, 5, 6));
  EXPECT_EQ(b.source_index, (std::vector<uint32_t>{0}));
  EXPECT_EQ(b.grid->cell_vertex, (std::vector<uint32_t>{0, kNoIndex}));
  ASSERT_EQ(b.attributes.size(), 1u);
  EXPECT_EQ(b.attributes[0].name, "intensity");

  auto points = readAll(path);
  ASSERT_TRUE(points.isOk());
  EXPECT_TRUE((*points)[0].header.has_rgb);
  EXPECT_FALSE((*points)[1].header.has_rgb);
  EXPECT_EQ((*points)[1].header.index_in_file, 1u);
  EXPECT_EQ((*points)[1].header.header_line, 18u);  // after scan 0's 16 lines and a blank one
}

TEST(PtxReader, CrlfReadsLikeLf) {
  const std::string dir = scratchDir();
  for (const char* name : {"single_scan_identity.ptx", "two_scans_georeferenced.ptx"}) {
    SCOPED_TRACE(name);
    const std::string lf = fixture(std::string("good/") + name);
    const std::string crlf = dir + "/" + name;
    spit(crlf, toCrlf(slurp(lf)));
    ASSERT_GT(fs::file_size(crlf), fs::file_size(lf));
    auto a = readAll(lf);
    auto b = readAll(crlf);
    ASSERT_TRUE(a.isOk() && b.isOk()) << b.status().message();
    expectSamePoints(*a, *b);
  }
}

// With chunks of 1..41 bytes, a boundary falls at every offset of the file: inside numbers,
// between CR and LF, inside header lines, right after a '\n'.
TEST(PtxReader, ChunkBoundariesAnywhere) {
  const std::string dir = scratchDir();
  const std::string lf = fixture("good/two_scans_georeferenced.ptx");
  const std::string crlf = dir + "/crlf.ptx";
  spit(crlf, toCrlf(slurp(lf)));
  // And a last line without '\n'.
  const std::string no_final_newline = dir + "/no_final_newline.ptx";
  std::string text = slurp(lf);
  text.pop_back();
  spit(no_final_newline, text);
  for (const std::string& path : {lf, crlf, no_final_newline}) {
    auto whole = readAll(path);
    ASSERT_TRUE(whole.isOk()) << whole.status().message();
    ASSERT_EQ(whole->size(), 2u);
    for (size_t chunk = 1; chunk <= 41; ++chunk) {
      SCOPED_TRACE(path + " chunk " + std::to_string(chunk));
      auto pieces = readAll(path, chunk);
      ASSERT_TRUE(pieces.isOk()) << pieces.status().message();
      expectSamePoints(*whole, *pieces);
    }
  }
  // Errors keep their line numbers too.
  const std::string bad = fixture("bad/truncated_scan.ptx");
  for (size_t chunk : {size_t(1), size_t(7), size_t(64)}) {
    auto r = readAll(bad, chunk);
    ASSERT_FALSE(r.isOk());
    EXPECT_NE(r.status().message().find("line 27: "), std::string::npos) << r.status().message();
  }
}

TEST(PtxReader, BlankLinesAllowedOnlyBetweenScans) {
  const std::string dir = scratchDir();
  const std::string scan = slurp(fixture("good/single_scan_identity.ptx"));
  const std::string path = dir + "/blanks.ptx";
  spit(path, "\n \t\r\n" + scan + "\n\r\n" + scan + "\n  \n");
  auto r = readAll(path);
  ASSERT_TRUE(r.isOk()) << r.status().message();
  ASSERT_EQ(r->size(), 2u);
  EXPECT_EQ((*r)[0].header.header_line, 3u);
  EXPECT_EQ((*r)[1].header.header_line, 3u + 16 + 2);
  EXPECT_EQ((*r)[1].points.size(), 6u);
  // Inside a scan they are errors (see the blank_line_in_*.ptx fixtures); a file of blank
  // lines only holds no scan.
  spit(path, "\n\n");
  auto none = readAll(path);
  ASSERT_FALSE(none.isOk());
  EXPECT_NE(none.status().message().find("line 3: no scan in the file"), std::string::npos)
      << none.status().message();
}

TEST(PtxReader, NextScanSkipsAnUnreadScanAndStillChecksIt) {
  const std::string path = fixture("good/two_scans_georeferenced.ptx");
  auto opened = PtxReader::open(path);
  ASSERT_TRUE(opened.isOk());
  PtxScanHeader h;
  Result<bool> first = (*opened)->nextScan(h);
  ASSERT_TRUE(first.isOk() && *first);
  Result<bool> second = (*opened)->nextScan(h);
  ASSERT_TRUE(second.isOk() && *second) << second.status().message();
  EXPECT_EQ(h.index_in_file, 1u);
  EXPECT_EQ(h.scanner, Vec3(1, 2, 3));
  Result<bool> end = (*opened)->nextScan(h);
  ASSERT_TRUE(end.isOk());
  EXPECT_FALSE(*end);

  // A bad point in a skipped scan is still found, and the error sticks.
  const std::string bad = fixture("bad/point_nan.ptx");
  auto r = PtxReader::open(bad);
  ASSERT_TRUE(r.isOk());
  ASSERT_TRUE((*r)->nextScan(h).isOk());
  Result<bool> skip = (*r)->nextScan(h);
  ASSERT_FALSE(skip.isOk());
  EXPECT_NE(skip.status().message().find("line 13: "), std::string::npos);
  std::vector<PtxPoint> col;
  Result<bool> again = (*r)->nextColumn(col);
  ASSERT_FALSE(again.isOk());
  EXPECT_EQ(again.status().message(), skip.status().message());
}

TEST(PtxReader, BadNumberSpellings) {
  const std::string dir = scratchDir();
  const std::string head = "1\n2\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n1 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 1\n";
  for (const char* token :
       {"1,5", "0x1", "+-1", "--1", "++1", "1e", "1.2.3", "abc", "+", "-", "1e5e", ".", "1_0"}) {
    SCOPED_TRACE(token);
    const std::string path = dir + "/bad.ptx";
    spit(path, head + "1 2 3 0.5\n4 " + token + " 6 0.5\n");
    auto r = readAll(path);
    ASSERT_FALSE(r.isOk());
    EXPECT_EQ(r.status().message(), path + ": line 12: bad number '" + token + "'");
  }
  // Accepted spellings.
  const std::string path = dir + "/good.ptx";
  spit(path, head + "+.5 5. -0 +1e+2\n1E-2 0.5e1 +7 00012\n");
  auto r = readAll(path);
  ASSERT_TRUE(r.isOk()) << r.status().message();
  EXPECT_EQ((*r)[0].points[0].position, Vec3(0.5, 5, 0));
  EXPECT_EQ((*r)[0].points[0].intensity, 100.0f);
  EXPECT_EQ((*r)[0].points[1].position, Vec3(0.01, 5, 7));
  EXPECT_EQ((*r)[0].points[1].intensity, 12.0f);
}

TEST(PtxReader, OverlongLineIsRefusedNotBuffered) {
  const std::string dir = scratchDir();
  const std::string path = dir + "/long.ptx";
  std::string text = "1\n1\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n1 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 1\n1 ";
  text += std::string(200000, ' ') + "2 3 0.5\n";
  spit(path, text);
  auto r = readAll(path, 4096);
  ASSERT_FALSE(r.isOk());
  EXPECT_NE(r.status().message().find("line 11: line longer than"), std::string::npos)
      << r.status().message();
}

TEST(PtxReader, MissingFileIsNotFound) {
  const std::string path = scratchDir() + "/absent.ptx";
  auto r = PtxReader::open(path);
  ASSERT_FALSE(r.isOk());
  EXPECT_EQ(r.status().code(), StatusCode::kNotFound);
  EXPECT_EQ(r.status().message().rfind(path + ": ", 0), 0u);
  auto s = readPtxScans(path);
  ASSERT_FALSE(s.isOk());
  EXPECT_EQ(s.status().code(), StatusCode::kNotFound);
}

// ---- malformed fixtures ----

struct BadFile {
  const char* file;
  const char* expect;  // after "<path>: "
};

const std::vector<BadFile>& badFiles() {
  static const std::vector<BadFile> files = {
      {"empty_file.ptx", "line 1: no scan in the file"},
      {"blank_line_in_header.ptx",
       "line 3: scan #0 header: scanner position: 3 values expected, found 0"},
      {"blank_line_in_points.ptx", "line 12: point line has 0 values"},
      {"header_bad_number.ptx", "line 3: scan #0 header: bad number 'zero' in scanner position"},
      {"header_nan_axis.ptx", "line 5: scan #0 header: bad number 'nan' in scanner y axis"},
      {"header_cols_not_integer.ptx", "line 1: scan #0 header: bad column count '2.5'"},
      {"header_cols_zero.ptx", "line 1: scan #0 header: column count is 0"},
      {"header_rows_zero.ptx", "line 2: scan #0 header: row count is 0"},
      {"header_too_many_points.ptx",
       "line 2: scan #0 header: cols x rows = 65536 x 65536 points is more than 2^32-1"},
      {"header_transform_row_short.ptx",
       "line 8: scan #0 header: transform row 2: 4 values expected, found 3"},
      {"transform_last_column_not_0001.ptx",
       "line 9: scan #0 header: transform row 3 ends in '0.5', not 0 (the last column must be "
       "0 0 0 1)"},
      {"transform_last_value_not_1.ptx",
       "line 10: scan #0 header: transform row 4 ends in '0', "
       "not 1"},
      {"point_five_values.ptx", "line 12: point line has 5 values (x y z intensity [r g b]"},
      {"point_rgb_mixed.ptx",
       "line 13: point line has 7 values but scan #0 has 4 per point (from line 11)"},
      {"point_bad_number.ptx", "line 12: bad number '2,5'"},
      {"point_nan.ptx", "line 13: NaN or infinite coordinate x 'nan'"},
      {"point_coordinate_overflow.ptx", "line 11: NaN or infinite coordinate z '1e999'"},
      {"point_inf_intensity.ptx", "line 14: NaN or infinite intensity 'inf'"},
      {"intensity_outside_float.ptx", "line 12: intensity '1e39' outside the float range"},
      {"rgb_out_of_range.ptx", "line 12: colour value '256' outside 0..255"},
      {"rgb_not_integer.ptx", "line 14: bad colour value '12.5' (an integer 0..255 expected)"},
      {"truncated_scan.ptx",
       "line 27: truncated: the file ends inside scan #1 (header at line 15) after 3 of 4 "
       "points"},
      {"truncated_header.ptx",
       "line 18: data after scan #0 is not a full scan header: truncated: the file ends after 4 "
       "of 10 header lines"},
      {"trailing_garbage.ptx",
       "line 15: data after scan #0 is not a scan header: column count: 1 value expected, found "
       "3"},
      {"trailing_extra_point.ptx",
       "line 15: data after scan #0 is not a scan header: column count: 1 value expected, found "
       "4"},
  };
  return files;
}

TEST(PtxReader, EveryBadFixtureGivesItsError) {
  for (const BadFile& b : badFiles()) {
    SCOPED_TRACE(b.file);
    const std::string path = fixture(std::string("bad/") + b.file);
    ASSERT_TRUE(fs::exists(path));
    for (size_t chunk : {size_t(3), PtxReadOptions{}.chunk_bytes}) {
      auto r = readAll(path, chunk);
      ASSERT_FALSE(r.isOk());
      EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument);
      const std::string& msg = r.status().message();
      EXPECT_EQ(msg.rfind(path + ": " + b.expect, 0), 0u) << msg;
      EXPECT_EQ(msg.find('\n'), std::string::npos) << msg;
    }
    auto scans = readPtxScans(path);
    ASSERT_FALSE(scans.isOk());
    EXPECT_EQ(scans.status().message().rfind(path + ": " + b.expect, 0), 0u)
        << scans.status().message();
  }
}

TEST(PtxReader, EveryPtxInTheBadFolderIsListed) {
  std::set<std::string> listed;
  for (const BadFile& b : badFiles()) listed.insert(b.file);
  size_t seen = 0;
  for (const auto& entry : fs::directory_iterator(fixture("bad"))) {
    if (entry.path().extension() != ".ptx") continue;
    ++seen;
    EXPECT_TRUE(listed.count(entry.path().filename().string()))
        << entry.path().filename() << " has no expected message";
    EXPECT_LT(entry.file_size(), 1024u) << entry.path().filename();
  }
  EXPECT_EQ(seen, listed.size());
}

// ---- writer ----

PtxScanHeader identityHeader(uint32_t cols, uint32_t rows) {
  PtxScanHeader h;
  h.cols = cols;
  h.rows = rows;
  h.axes = {Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(0, 0, 1)};
  for (int i = 0; i < 4; ++i) h.transform[i][i] = 1;
  return h;
}

// The georeferenced transform of two_scans_georeferenced.ptx.
PtxScanHeader rotatedHeader(uint32_t cols, uint32_t rows) {
  PtxScanHeader h = identityHeader(cols, rows);
  h.scanner = {1e5, 2e5, 30};
  h.axes = {Vec3(0, 1, 0), Vec3(-1, 0, 0), Vec3(0, 0, 1)};
  const double m[4][4] = {{0, 1, 0, 0}, {-1, 0, 0, 0}, {0, 0, 1, 0}, {1e5, 2e5, 30, 1}};
  std::memcpy(h.transform, m, sizeof m);
  return h;
}

PtxPoint point(Vec3 p, float intensity, uint8_t r = 0, uint8_t g = 0, uint8_t b = 0) {
  PtxPoint q;
  q.position = p;
  q.intensity = intensity;
  q.rgb[0] = r;
  q.rgb[1] = g;
  q.rgb[2] = b;
  q.valid = true;
  return q;
}

// Two scans, three points and a no-return, written with `options` to `path`: the file the
// exact-format tests compare.
void writeFormatSample(const std::string& path, const PtxWriteOptions& options) {
  auto w = PtxWriter::create(path, options);
  ASSERT_TRUE(w.isOk());
  ASSERT_TRUE((*w)->beginScan(identityHeader(2, 1)).isOk());
  ASSERT_TRUE((*w)->writeColumn({point({1.5, -2, 0.1}, 0.5f)}).isOk());
  ASSERT_TRUE((*w)->writeColumn({PtxPoint{}}).isOk());
  ASSERT_TRUE((*w)->beginScan(rotatedHeader(1, 2)).isOk());
  // World (1e5, 200001, 30) is local (1, 0, 0); (99996, 199997, 25) is (-3, 4, -5).
  ASSERT_TRUE((*w)->writeColumn({point({1e5, 200001, 30}, 0.25f), point({99996, 199997, 25}, 2047)})
                  .isOk());
  ASSERT_TRUE((*w)->commit().isOk());
}

TEST(PtxWriter, WritesExactlyTheFormat) {
  const std::string dir = scratchDir();
  const std::string path = dir + "/exact.ptx";
  writeFormatSample(path, PtxWriteOptions{});
  EXPECT_EQ(slurp(path),
            "2\n1\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n1 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 1\n"
            "1.5 -2 0.1 0.5\n0 0 0 0\n"
            "1\n2\n100000 200000 30\n0 1 0\n-1 0 0\n0 0 1\n0 1 0 0\n-1 0 0 0\n0 0 1 0\n"
            "100000 200000 30 1\n"
            "1 0 0 0.25\n-3 4 -5 2047\n");

  const std::string rgb_path = dir + "/exact_rgb.ptx";
  {
    auto w = PtxWriter::create(rgb_path, true);
    ASSERT_TRUE(w.isOk());
    ASSERT_TRUE((*w)->beginScan(identityHeader(1, 2)).isOk());
    ASSERT_TRUE((*w)->writeColumn({PtxPoint{}, point({-1e-3, 7, 2}, 1, 0, 128, 255)}).isOk());
    ASSERT_TRUE((*w)->commit().isOk());
  }
  EXPECT_EQ(slurp(rgb_path),
            "1\n2\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n1 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 1\n"
            "0 0 0 0 0 0 0\n-0.001 7 2 1 0 128 255\n");
}

std::vector<std::string> folderEntries(const std::string& dir) {
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(dir)) names.push_back(e.path().filename().string());
  std::sort(names.begin(), names.end());
  return names;
}

TEST(PtxWriter, WritesThroughATemporaryFileAndRenamesOnCommit) {
  const std::string dir = scratchDir();
  const std::string path = dir + "/scan.ptx";
  spit(path, "old contents");
  {
    auto w = PtxWriter::create(path, false);
    ASSERT_TRUE(w.isOk());
    ASSERT_TRUE((*w)->beginScan(identityHeader(1, 1)).isOk());
    ASSERT_TRUE((*w)->writeColumn({point({1, 2, 3}, 0.5f)}).isOk());
    // Before commit: the old file untouched, one temporary beside it.
    EXPECT_EQ(slurp(path), "old contents");
    const auto names = folderEntries(dir);
    ASSERT_EQ(names.size(), 2u);
    EXPECT_EQ(names[0].rfind(".scan.ptx.tmp.", 0), 0u) << names[0];
    ASSERT_TRUE((*w)->commit().isOk());
    EXPECT_EQ(folderEntries(dir), std::vector<std::string>{"scan.ptx"});
    EXPECT_FALSE((*w)->commit().isOk());  // only once
  }
  auto r = readAll(path);
  ASSERT_TRUE(r.isOk()) << r.status().message();
  EXPECT_EQ((*r)[0].points[0].position, Vec3(1, 2, 3));

  // Destroyed without commit: nothing left behind, the existing file unchanged.
  const std::string before = slurp(path);
  {
    auto w = PtxWriter::create(path, true);
    ASSERT_TRUE(w.isOk());
    ASSERT_TRUE((*w)->beginScan(identityHeader(1, 1)).isOk());
    ASSERT_TRUE((*w)->writeColumn({point({4, 5, 6}, 0.5f)}).isOk());
  }
  EXPECT_EQ(folderEntries(dir), std::vector<std::string>{"scan.ptx"});
  EXPECT_EQ(slurp(path), before);

  auto nowhere = PtxWriter::create(dir + "/no/such/folder/x.ptx", false);
  ASSERT_FALSE(nowhere.isOk());
  EXPECT_EQ(nowhere.status().code(), StatusCode::kIoError);
}

TEST(PtxWriter, RefusesBadInputAndStaysUsable) {
  const std::string dir = scratchDir();
  const std::string path = dir + "/refused.ptx";
  auto w = PtxWriter::create(path, false);
  ASSERT_TRUE(w.isOk());
  PtxWriter& writer = **w;
  const auto refused = [&](const Status& st, const char* what) {
    EXPECT_FALSE(st.isOk()) << what;
    EXPECT_EQ(st.message().rfind(path + ": ", 0), 0u) << st.message();
    EXPECT_NE(st.message().find(what), std::string::npos) << st.message();
  };
  refused(writer.commit(), "no scan written");
  refused(writer.writeColumn({}), "without a scan");
  refused(writer.beginScan(identityHeader(0, 3)), "cols x rows");
  refused(writer.beginScan(identityHeader(65536, 65536)), "cols x rows");
  PtxScanHeader sheared = identityHeader(1, 1);
  sheared.transform[0][1] = 0.5;
  refused(writer.beginScan(sheared), "not rigid");
  PtxScanHeader projective = identityHeader(1, 1);
  projective.transform[3][3] = 2;
  refused(writer.beginScan(projective), "0 0 0 1");
  PtxScanHeader nan_header = identityHeader(1, 1);
  nan_header.axes[1].y = std::nan("");
  refused(writer.beginScan(nan_header), "NaN");

  ASSERT_TRUE(writer.beginScan(rotatedHeader(2, 2)).isOk());
  refused(writer.writeColumn({point({1, 2, 3}, 0.5f)}), "column of 1 points");
  refused(writer.writeColumn({point({1e5 + 1, 2e5, 30}, 0.5f), point({1e5, 2e5, 30}, 0.5f)}),
          "at the scanner");
  refused(writer.writeColumn({point({1, 2, std::nan("")}, 0.5f), PtxPoint{}}), "NaN");
  refused(writer.writeColumn({point({1, 2, 3}, INFINITY), PtxPoint{}}), "NaN or infinite");
  // A point at the scanner without a return is fine.
  ASSERT_TRUE(writer.writeColumn({PtxPoint{}, point({1e5 + 1, 2e5, 30}, 0.5f)}).isOk());
  refused(writer.beginScan(identityHeader(1, 1)), "1 of 2 columns");
  refused(writer.commit(), "1 of 2 columns");
  ASSERT_TRUE(writer.writeColumn({point({1e5, 2e5, 31}, 0.5f), PtxPoint{}}).isOk());
  refused(writer.writeColumn({PtxPoint{}, PtxPoint{}}), "without a scan");
  ASSERT_TRUE(writer.commit().isOk());

  auto r = readAll(path);
  ASSERT_TRUE(r.isOk()) << r.status().message();
  ASSERT_EQ(r->size(), 1u);
  const auto& pts = (*r)[0].points;
  ASSERT_EQ(pts.size(), 4u);
  EXPECT_FALSE(pts[0].valid);
  EXPECT_EQ(pts[1].position, Vec3(1e5 + 1, 2e5, 30));
  EXPECT_EQ(pts[2].position, Vec3(1e5, 2e5, 31));
  EXPECT_FALSE(pts[3].valid);
}

// Random rigid transform from a random unit quaternion, translation up to 1e6 m.
PtxScanHeader randomHeader(std::mt19937_64& rng, uint32_t cols, uint32_t rows) {
  std::normal_distribution<double> normal;
  std::uniform_real_distribution<double> big(-1e6, 1e6);
  double q[4];
  double n = 0;
  for (double& c : q) {
    c = normal(rng);
    n += c * c;
  }
  n = std::sqrt(n);
  for (double& c : q) c /= n;
  const double x = q[0], y = q[1], z = q[2], w = q[3];
  const double r[3][3] = {{1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)},
                          {2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)},
                          {2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)}};
  return rigidPtxHeader(cols, rows, r, {big(rng), big(rng), big(rng) / 1e3});
}

struct WrittenScan {
  PtxScanHeader header;
  std::vector<PtxPoint> points;  // column-major, world coordinates
};

// `near`: points within 500 m of the scanner (a real scan); otherwise anywhere in
// [-1e6, 1e6]^3, so local coordinates reach 3e6 m.
std::vector<WrittenScan> randomScans(uint64_t seed, bool rgb, bool near) {
  std::mt19937_64 rng(seed);
  std::uniform_int_distribution<uint32_t> size(1, 40);
  std::uniform_real_distribution<double> unit(0, 1), coord(-1e6, 1e6);
  std::normal_distribution<double> normal;
  std::uniform_int_distribution<int> byte(0, 255);
  std::vector<WrittenScan> scans(5);
  for (auto& s : scans) {
    s.header = randomHeader(rng, size(rng), size(rng));
    for (uint64_t k = 0; k < uint64_t(s.header.cols) * s.header.rows; ++k) {
      PtxPoint p;
      if (unit(rng) >= 0.1) {
        if (near) {
          const Vec3 dir = normalized({normal(rng), normal(rng), normal(rng)});
          p.position = s.header.scanner + dir * (0.5 + 500 * unit(rng));
        } else {
          p.position = {coord(rng), coord(rng), coord(rng)};
        }
        p.valid = true;
        p.intensity =
            unit(rng) < 0.9 ? static_cast<float>(unit(rng)) : static_cast<float>(normal(rng) * 1e4);
        if (rgb)
          for (auto& c : p.rgb) c = static_cast<uint8_t>(byte(rng));
      }
      s.points.push_back(p);
    }
  }
  return scans;
}

void writeScans(const std::string& path, const std::vector<WrittenScan>& scans,
                const PtxWriteOptions& options) {
  auto w = PtxWriter::create(path, options);
  ASSERT_TRUE(w.isOk());
  for (const auto& s : scans) {
    ASSERT_TRUE((*w)->beginScan(s.header).isOk());
    for (uint32_t c = 0; c < s.header.cols; ++c) {
      const std::vector<PtxPoint> column(s.points.begin() + c * s.header.rows,
                                         s.points.begin() + (c + 1) * s.header.rows);
      ASSERT_TRUE((*w)->writeColumn(column).isOk());
    }
  }
  ASSERT_TRUE((*w)->commit().isOk());
}

TEST(PtxWriter, RoundTripRandomGeoreferencedScans) {
  const std::string dir = scratchDir();
  uint64_t seed = 1;
  for (bool rgb : {false, true})
    for (bool near : {true, false}) {
      SCOPED_TRACE(std::string(rgb ? "rgb" : "no rgb") + (near ? ", near" : ", far"));
      const auto written = randomScans(seed++, rgb, near);
      const std::string path = dir + "/random.ptx";
      ASSERT_NO_FATAL_FAILURE(
          writeScans(path, written, PtxWriteOptions{.rgb = rgb, .fixed_decimals = std::nullopt}));
      auto r = readAll(path);
      ASSERT_TRUE(r.isOk()) << r.status().message();
      ASSERT_EQ(r->size(), written.size());
      double worst = 0;
      size_t valid = 0, total = 0;
      for (size_t s = 0; s < written.size(); ++s) {
        const PtxScanHeader& a = written[s].header;
        const PtxScanHeader& b = (*r)[s].header;
        EXPECT_EQ(b.cols, a.cols);
        EXPECT_EQ(b.rows, a.rows);
        EXPECT_EQ(b.has_rgb, rgb);
        EXPECT_EQ(b.scanner, a.scanner);
        for (int i = 0; i < 3; ++i) EXPECT_EQ(b.axes[i], a.axes[i]);
        EXPECT_EQ(0, std::memcmp(a.transform, b.transform, sizeof a.transform));
        const auto& got = (*r)[s].points;
        ASSERT_EQ(got.size(), written[s].points.size());
        for (size_t k = 0; k < got.size(); ++k) {
          const PtxPoint& p = written[s].points[k];
          const PtxPoint& q = got[k];
          ASSERT_EQ(q.valid, p.valid) << "scan " << s << " point " << k;
          ++total;
          if (!p.valid) continue;
          ++valid;
          for (int i = 0; i < 3; ++i)
            worst = std::max(worst, std::abs(q.position[i] - p.position[i]));
          ASSERT_LE(std::abs(q.position.x - p.position.x), 1e-9) << "scan " << s << " point " << k;
          ASSERT_LE(std::abs(q.position.y - p.position.y), 1e-9) << "scan " << s << " point " << k;
          ASSERT_LE(std::abs(q.position.z - p.position.z), 1e-9) << "scan " << s << " point " << k;
          ASSERT_EQ(q.intensity, p.intensity);
          if (rgb) {
            ASSERT_EQ(0, std::memcmp(p.rgb, q.rgb, 3));
          }
        }
      }
      // About 10% no-returns, as generated.
      EXPECT_GT(valid, total * 8 / 10);
      EXPECT_LT(valid, total);
      RecordProperty(std::string("worst_error_m_") + (rgb ? "rgb_" : "") + (near ? "near" : "far"),
                     ::testing::PrintToString(worst));

      // The same file through readPtxScans: vertices are exactly the valid points.
      auto meshes = readPtxScans(path);
      ASSERT_TRUE(meshes.isOk());
      for (size_t s = 0; s < written.size(); ++s) {
        const ScanMesh& m = (*meshes)[s];
        for (uint32_t v = 0; v < m.vertexCount(); ++v) {
          const uint32_t k = m.sourceIndex(v);
          ASSERT_TRUE(written[s].points[k].valid);
          ASSERT_EQ(m.positions[v], (*r)[s].points[k].position);
          const uint32_t rows = m.grid->rows;
          ASSERT_EQ(m.grid->at(k % rows, k / rows), v);
        }
        EXPECT_EQ(m.attribute("red") != nullptr, rgb);
      }
    }
}

// ---- writer, fixed decimals ----

PtxWriteOptions fixedOptions(int decimals, bool rgb = false) {
  PtxWriteOptions o;
  o.rgb = rgb;
  o.fixed_decimals = decimals;
  return o;
}

std::string printfFixed(int decimals, double v) {
  char buf[512];
  const int n = std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
  EXPECT_GT(n, 0);
  EXPECT_LT(n, int(sizeof buf));
  return std::string(buf, size_t(n));
}

// The point lines of a PTX file with one scan (the 10 header lines skipped), split at blanks.
std::vector<std::vector<std::string>> pointTokens(const std::string& text) {
  std::vector<std::vector<std::string>> lines;
  std::istringstream in(text);
  std::string line;
  for (int k = 0; k < 10 && std::getline(in, line); ++k) {
  }
  while (std::getline(in, line)) {
    std::istringstream words(line);
    std::vector<std::string> tokens;
    for (std::string w; words >> w;) tokens.push_back(w);
    lines.push_back(std::move(tokens));
  }
  return lines;
}

TEST(PtxWriterFixed, WritesExactlyTheFormat) {
  const std::string dir = scratchDir();
  const std::string path = dir + "/exact.ptx";
  writeFormatSample(path, fixedOptions(6));
  // Headers as with shortest digits; no-returns `0 0 0 0` as always.
  EXPECT_EQ(slurp(path),
            "2\n1\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n1 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 1\n"
            "1.500000 -2.000000 0.100000 0.500000\n0 0 0 0\n"
            "1\n2\n100000 200000 30\n0 1 0\n-1 0 0\n0 0 1\n0 1 0 0\n-1 0 0 0\n0 0 1 0\n"
            "100000 200000 30 1\n"
            "1.000000 0.000000 0.000000 0.250000\n-3.000000 4.000000 -5.000000 2047.000000\n");

  const std::string rgb_path = dir + "/exact_rgb.ptx";
  {
    auto w = PtxWriter::create(rgb_path, fixedOptions(3, true));
    ASSERT_TRUE(w.isOk());
    ASSERT_TRUE((*w)->beginScan(identityHeader(1, 3)).isOk());
    ASSERT_TRUE((*w)->writeColumn({PtxPoint{}, point({-1e-3, 7, 2}, 1, 0, 128, 255),
                                   point({0.0004, 0.0015, 1234.5665}, 0.0625f, 9, 10, 99)})
                    .isOk());
    ASSERT_TRUE((*w)->commit().isOk());
  }
  // 0.0015 and 1234.5665 are not exact in binary: their exact values round as printf rounds
  // them (0.00150000000000000003 up, 1234.56649999999991 down); 0.0625 is an exact tie at 3
  // decimals and goes to even.
  EXPECT_EQ(slurp(rgb_path),
            "1\n3\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n1 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 1\n"
            "0 0 0 0 0 0 0\n-0.001 7.000 2.000 1.000 0 128 255\n"
            "0.000 0.002 1234.566 0.062 9 10 99\n");
}

// Every number of a point line is std::printf("%.*f", d, v) of the local coordinate or of the
// intensity (as a double), character for character, for d = 1..8: random values of every
// magnitude and sign, decimal values and the binary neighbours of ties at d decimals, exact
// binary ties (k / 2^(d+1)), values rounding across a power of ten (0.9999995 at 6), tiny
// negatives that print as -0.000..., subnormals, and magnitudes on both sides of the writer's
// fast range (|v| < 1e16 / 10^d) up to 1e300. The identity transform makes the local
// coordinates the given ones exactly (z keeps each point away from the scanner).
TEST(PtxWriterFixed, NumbersAreExactlyPrintfFixed) {
  const std::string dir = scratchDir();
  std::mt19937_64 rng(2024);
  std::uniform_real_distribution<double> unit(0, 1);
  const double identity[3][3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  for (int d = PtxWriteOptions::kMinFixedDecimals; d <= PtxWriteOptions::kMaxFixedDecimals; ++d) {
    SCOPED_TRACE("decimals " + std::to_string(d));
    const double scale = std::pow(10.0, d), limit = 1e16 / scale;
    std::vector<double> special = {0.9999995, -0.9999995, 0.0000001, -0.0000001, 9.5,
                                   -9.5,      0.5,        1e-300,    -1e-300,    4.9e-324,
                                   -4.9e-324, limit,      -limit,    1e20,       -1e300,
                                   0.0078125, 1.0,        -1.0,      0.25,       123456789.125};
    for (const double v : {limit, 1e8, 1e10, 99.9999995, 1e-3, 5e-7, 5e-9})
      for (const double u : {v, -v}) {
        special.push_back(std::nextafter(u, 0.0));
        special.push_back(std::nextafter(u, 2 * u));
      }
    const auto random_value = [&](size_t k) -> double {
      if (k < special.size()) return special[k];
      double v = 0;
      switch (k % 6) {
        case 0:  // any magnitude from 1e-12 to 1e18
          v = std::pow(10.0, -12 + 30 * unit(rng)) * (1 + unit(rng));
          break;
        case 1:  // what scans hold
          v = 80 * unit(rng);
          break;
        case 2: {  // a decimal at d, d + 1 or d + 2 places, maybe a binary neighbour
          const double places = double(d + static_cast<int>(rng() % 3));
          v = double(rng() % 100000000) / std::pow(10.0, places);
          if (rng() % 2) v = std::nextafter(v, rng() % 2 ? 1e300 : 0.0);
          break;
        }
        case 3:  // exact binary ties at d decimals: odd / 2^(d+1), times powers of two
          v = std::ldexp(double(2 * (rng() % 50000) + 1), -(d + 1) - static_cast<int>(rng() % 4));
          break;
        case 4:  // near the half-unit: (n + 0.5) 10^-d and its neighbours
          v = (double(rng() % 1000000) + 0.5) / scale;
          v = std::nextafter(v, rng() % 3 == 0 ? v : (rng() % 2 ? 1e300 : 0.0));
          break;
        default:  // below a unit: rounds to 0 or 1 unit, incl. -0.000...
          v = unit(rng) / scale;
      }
      if (v == 0) return 0.0;  // the transform would turn -0 into +0
      return rng() % 2 ? -v : v;
    };
    const std::string path = dir + "/fixed" + std::to_string(d) + ".ptx";
    constexpr uint32_t kRows = 500, kCols = 12;
    std::vector<std::array<double, 4>> written;
    {
      auto w = PtxWriter::create(path, fixedOptions(d));
      ASSERT_TRUE(w.isOk()) << w.status().message();
      ASSERT_TRUE((*w)->beginScan(rigidPtxHeader(kCols, kRows, identity, {0, 0, 0})).isOk());
      std::vector<PtxPoint> column(kRows);
      size_t k = 0;
      for (uint32_t c = 0; c < kCols; ++c) {
        for (PtxPoint& p : column) {
          const double x = random_value(k++), y = random_value(k++);
          const double z = (1 + unit(rng)) * (rng() % 2 ? 1 : -1) * std::pow(10.0, rng() % 7);
          float intensity = rng() % 4 == 0 ? static_cast<float>(random_value(k++))
                                           : static_cast<float>(unit(rng));
          if (!std::isfinite(intensity)) intensity = 0.5f;  // 1e300 as a float
          p = point({x, y, z}, intensity);
        }
        ASSERT_TRUE((*w)->writeColumn(column).isOk());
        for (const PtxPoint& p : column)
          written.push_back({p.position.x, p.position.y, p.position.z, double(p.intensity)});
      }
      ASSERT_TRUE((*w)->commit().isOk());
    }
    const auto lines = pointTokens(slurp(path));
    ASSERT_EQ(lines.size(), written.size());
    size_t checked = 0, negative_zero = 0, fallback = 0;
    for (size_t i = 0; i < lines.size(); ++i) {
      ASSERT_EQ(lines[i].size(), 4u) << "point line " << i;
      for (int j = 0; j < 4; ++j) {
        const double v = written[i][j];
        const std::string want = printfFixed(d, v);
        ASSERT_EQ(lines[i][j], want) << "point line " << i << " value " << j << " = " << v;
        // std::to_chars(fixed, precision) writes the same.
        char buf[512];
        const auto res = std::to_chars(buf, buf + sizeof buf, v, std::chars_format::fixed, d);
        ASSERT_EQ(std::string(buf, res.ptr), want);
        negative_zero += want.rfind("-0.", 0) == 0 && want.find_first_not_of("-0.") == want.npos;
        fallback += !(std::fabs(v) < limit);
        ++checked;
      }
    }
    EXPECT_EQ(checked, 4u * kRows * kCols);
    EXPECT_GT(negative_zero, 100u);  // -0.0000001 and others: printf keeps the sign
    EXPECT_GT(fallback, 10u);        // std::to_chars past the fast range
  }
  // The documented examples.
  EXPECT_EQ(printfFixed(6, 0.9999995), "1.000000");  // 0.99999950000000003 rounds up
  EXPECT_EQ(printfFixed(6, -0.0000001), "-0.000000");
  EXPECT_EQ(printfFixed(6, 0.0078125), "0.007812");  // an exact tie, to even
}

// Fixed-decimal files read back to world coordinates within the bound of ptx.h: 0.5 10^-d
// sqrt(3) (Euclidean) plus a few spacings of doubles at the magnitude of the coordinates, for
// random rigid transforms with translations up to 1e6 m and points near the scanner or
// anywhere in [-1e6, 1e6]^3 (local coordinates up to 3e6 m); intensities within 0.5 10^-d plus
// half a float spacing; no-returns and colour exactly. The worst error seen is most of the
// quantisation bound (the bound is not loose).
TEST(PtxWriterFixed, RoundTripIsWithinTheQuantisationBound) {
  const std::string dir = scratchDir();
  uint64_t seed = 11;
  for (const int d : {6, 3, 8})
    for (bool rgb : {false, true})
      for (bool near : {true, false}) {
        SCOPED_TRACE("decimals " + std::to_string(d) + (rgb ? ", rgb" : "") +
                     (near ? ", near" : ", far"));
        const auto written = randomScans(seed++, rgb, near);
        const std::string path = dir + "/random_fixed.ptx";
        ASSERT_NO_FATAL_FAILURE(writeScans(path, written, fixedOptions(d, rgb)));
        auto r = readAll(path);
        ASSERT_TRUE(r.isOk()) << r.status().message();
        ASSERT_EQ(r->size(), written.size());
        const double quantum = 0.5 * std::pow(10.0, -d);
        double worst_ratio = 0;
        for (size_t s = 0; s < written.size(); ++s) {
          const PtxScanHeader& a = written[s].header;
          const PtxScanHeader& b = (*r)[s].header;
          EXPECT_EQ(0, std::memcmp(a.transform, b.transform, sizeof a.transform));
          const Vec3 t{a.transform[3][0], a.transform[3][1], a.transform[3][2]};
          const auto& got = (*r)[s].points;
          ASSERT_EQ(got.size(), written[s].points.size());
          for (size_t k = 0; k < got.size(); ++k) {
            const PtxPoint& p = written[s].points[k];
            const PtxPoint& q = got[k];
            ASSERT_EQ(q.valid, p.valid) << "scan " << s << " point " << k;
            if (!p.valid) continue;
            // The magnitude of everything involved: world, translation, local (|w - t|).
            const double mag =
                std::max({std::fabs(p.position.x), std::fabs(p.position.y), std::fabs(p.position.z),
                          std::fabs(t.x), std::fabs(t.y), std::fabs(t.z), norm(p.position - t)});
            const double spacing = std::nextafter(mag, INFINITY) - mag;
            const double bound = quantum * std::sqrt(3.0) + 16 * spacing;
            const double e = norm(q.position - p.position);
            ASSERT_LE(e, bound) << "scan " << s << " point " << k;
            worst_ratio = std::max(worst_ratio, e / (quantum * std::sqrt(3.0)));
            const float fi = std::fabs(p.intensity);
            ASSERT_LE(std::fabs(double(q.intensity) - double(p.intensity)),
                      quantum + 0.5 * double(std::nextafter(fi, INFINITY) - fi))
                << "scan " << s << " point " << k;
            if (rgb) {
              ASSERT_EQ(0, std::memcmp(p.rgb, q.rgb, 3));
            }
          }
        }
        RecordProperty("worst_error_over_bound_" + std::to_string(d) + (rgb ? "_rgb" : "") +
                           (near ? "_near" : "_far"),
                       ::testing::PrintToString(worst_ratio));
        // Errors fill the cube of +-quantum per local axis: 1.8% of it lies beyond 0.85 of the
        // corner distance, so the worst of ~1500 valid points gets there (chance of failing
        // about 1e-12).
        EXPECT_GT(worst_ratio, 0.85);
      }
}

// A valid point whose local coordinates all round to zero would be written 0 0 0 and read
// back as no return: the writer refuses it (it does not move points), writes nothing of that
// column and stays usable. A point just beyond half a unit on one axis is written, and so is a
// point with tiny negative coordinates: -0.000000 reads back as a coordinate 0, not as part of
// a no-return, as long as one coordinate is not zero. A no-return line written by another
// program as 0.000000 0.000000 0.000000 or -0.000000 -0.000000 -0.000000 is a no-return.
TEST(PtxWriterFixed, RefusesAPointThatRoundsToTheScanner) {
  const std::string dir = scratchDir();
  const std::string path = dir + "/near_scanner.ptx";
  auto w = PtxWriter::create(path, fixedOptions(6));
  ASSERT_TRUE(w.isOk());
  PtxWriter& writer = **w;
  ASSERT_TRUE(writer.beginScan(rotatedHeader(1, 2)).isOk());  // scanner at (1e5, 2e5, 30)
  const Vec3 scanner{1e5, 2e5, 30};
  // (Exactly half a unit cannot be placed through the translation: 30 + 5e-7 - 30 is 5e-7
  // to the spacing of doubles at 30, either side.)
  for (const Vec3& off : {Vec3(0, 0, 0), Vec3(4e-7, -4.9e-7, 3e-7), Vec3(0, 0, 4.999e-7),
                          Vec3(-4.999e-7, 4.999e-7, -4.999e-7)}) {
    SCOPED_TRACE(::testing::PrintToString(off));
    const Status st = writer.writeColumn({point({1, 2, 3}, 0.5f), point(scanner + off, 0.5f)});
    ASSERT_FALSE(st.isOk());
    EXPECT_NE(st.message().find("row 1: point within 0.5e-6 of the scanner"), std::string::npos)
        << st.message();
    EXPECT_NE(st.message().find("round to 0 0 0"), std::string::npos) << st.message();
  }
  // 0.6 um along world x is local -0.6 um along y (the header rotates by 90 degrees).
  ASSERT_TRUE(writer
                  .writeColumn({point(scanner + Vec3(6e-7, 0, 0), 0.5f),
                                point(scanner + Vec3(4e-7, 4e-7, 2e-6), 0.25f)})
                  .isOk());
  ASSERT_TRUE(writer.commit().isOk());
  const auto lines = pointTokens(slurp(path));
  ASSERT_EQ(lines.size(), 2u);  // the refused columns wrote nothing
  EXPECT_EQ(lines[0], (std::vector<std::string>{"0.000000", "-0.000001", "0.000000", "0.500000"}));
  EXPECT_EQ(lines[1], (std::vector<std::string>{"0.000000", "-0.000000", "0.000002", "0.250000"}));
  auto r = readAll(path);
  ASSERT_TRUE(r.isOk()) << r.status().message();
  const auto& pts = (*r)[0].points;
  ASSERT_EQ(pts.size(), 2u);
  EXPECT_TRUE(pts[0].valid);
  EXPECT_TRUE(pts[1].valid);
  EXPECT_LT(norm(pts[0].position - (scanner + Vec3(1e-6, 0, 0))), 1e-10);
  EXPECT_LT(norm(pts[1].position - (scanner + Vec3(0, 0, 2e-6))), 1e-10);

  // Negative zeros written elsewhere: a no-return all the same, a point when one is not zero.
  const std::string other = dir + "/negative_zero.ptx";
  spit(other,
       "1\n4\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n1 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 1\n"
       "-0.000000 -0.000000 -0.000000 0.500000\n0.000000 0.000000 0.000000 0.500000\n"
       "-0.000000 0.000000 -0.000001 0.500000\n0.000 -0.000 0.000 0.000\n");
  auto o = readAll(other);
  ASSERT_TRUE(o.isOk()) << o.status().message();
  const auto& q = (*o)[0].points;
  ASSERT_EQ(q.size(), 4u);
  EXPECT_FALSE(q[0].valid);
  EXPECT_FALSE(q[1].valid);
  EXPECT_TRUE(q[2].valid);
  EXPECT_EQ(q[2].position.z, -1e-6);
  EXPECT_FALSE(q[3].valid);
}

TEST(PtxWriterFixed, RefusesDecimalsOutOfRange) {
  const std::string dir = scratchDir();
  for (const int d : {0, -1, 9, 17}) {
    auto w = PtxWriter::create(dir + "/x.ptx", fixedOptions(d));
    ASSERT_FALSE(w.isOk()) << d;
    EXPECT_EQ(w.status().code(), StatusCode::kInvalidArgument);
    EXPECT_NE(w.status().message().find("fixed_decimals " + std::to_string(d) + " outside 1..8"),
              std::string::npos)
        << w.status().message();
  }
  EXPECT_TRUE(folderEntries(dir).empty());
}

// ---- bounded memory ----

// Writes a file of about `bytes` through PtxWriter: `scans` scans, 100 rows each.
void writeLargeFile(const std::string& path, size_t bytes, int scans, size_t* writer_peak) {
  auto w = PtxWriter::create(path, true);
  ASSERT_TRUE(w.isOk());
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> unit(0, 1);
  const uint32_t rows = 100;
  const uint32_t cols = static_cast<uint32_t>(bytes / scans / rows / 75);
  std::vector<PtxPoint> column(rows);
  const size_t start = g_live_bytes;
  g_peak_bytes = start;
  for (int s = 0; s < scans; ++s) {
    PtxScanHeader h = randomHeader(rng, cols, rows);
    ASSERT_TRUE((*w)->beginScan(h).isOk());
    for (uint32_t c = 0; c < cols; ++c) {
      for (uint32_t r = 0; r < rows; ++r) {
        PtxPoint& p = column[r];
        p.valid = unit(rng) > 0.1;
        p.position = h.scanner + Vec3(unit(rng), unit(rng), unit(rng)) * 100.0;
        p.intensity = static_cast<float>(unit(rng));
      }
      ASSERT_TRUE((*w)->writeColumn(column).isOk());
    }
  }
  *writer_peak = g_peak_bytes - start;
  ASSERT_TRUE((*w)->commit().isOk());
}

TEST(PtxStreaming, ReaderAndWriterMemoryDoNotGrowWithTheFile) {
  const std::string dir = scratchDir();
  const std::string path = dir + "/large.ptx";
  size_t writer_peak = 0;
  writeLargeFile(path, 24u << 20, 3, &writer_peak);
  const uint64_t size = fs::file_size(path);
  ASSERT_GT(size, 20u << 20);
  // The writer: its 1 MiB buffer.
  EXPECT_LT(writer_peak, (size_t(1) << 20) + (64u << 10)) << writer_peak;

  for (size_t chunk : {size_t(64) << 10, size_t(1) << 20}) {
    SCOPED_TRACE(chunk);
    uint64_t points = 0, valid = 0;
    size_t reader_peak = 0;
    {
      const size_t start = g_live_bytes;
      g_peak_bytes = start;
      PtxReadOptions options;
      options.chunk_bytes = chunk;
      auto opened = PtxReader::open(path, options);
      ASSERT_TRUE(opened.isOk());
      PtxScanHeader h;
      std::vector<PtxPoint> column;
      while (true) {
        Result<bool> more = (*opened)->nextScan(h);
        ASSERT_TRUE(more.isOk()) << more.status().message();
        if (!*more) break;
        while (true) {
          Result<bool> col = (*opened)->nextColumn(column);
          ASSERT_TRUE(col.isOk()) << col.status().message();
          if (!*col) break;
          points += column.size();
          for (const PtxPoint& p : column) valid += p.valid;
        }
      }
      EXPECT_EQ((*opened)->bytesRead(), size);
      reader_peak = g_peak_bytes - start;
    }
    EXPECT_GT(points, 250000u);
    EXPECT_GT(valid, points * 8 / 10);
    // One chunk, at most one 64 KiB line carried over, one column, small change.
    const size_t bound = chunk + (64u << 10) + 100 * sizeof(PtxPoint) + (16u << 10);
    EXPECT_LT(reader_peak, bound) << "peak " << reader_peak << " bytes for a file of " << size;
    EXPECT_GT(reader_peak, chunk);  // the measurement sees the buffer
  }
  fs::remove(path);
}

// 65535 x 65535 points claimed, two given: the reader and readPtxScans reserve by what the
// file holds (a full grid of 4-byte cells would be 17 GB), and report the truncation.
TEST(PtxStreaming, LyingHeaderReservesNothing) {
  const std::string path = scratchDir() + "/lying.ptx";
  spit(path,
       "65535\n65535\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n1 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 1\n"
       "1 2 3 0.5\n4 5 6 0.5\n");
  const size_t start = g_live_bytes;
  g_peak_bytes = start;
  auto r = readPtxScans(path);
  const size_t peak = g_peak_bytes - start;
  ASSERT_FALSE(r.isOk());
  EXPECT_EQ(r.status().message(), path +
                                      ": line 12: truncated: the file ends inside scan #0 (header "
                                      "at line 1) after 2 of 4294836225 points");
  EXPECT_LT(peak, PtxReadOptions{}.chunk_bytes + (512u << 10)) << peak;
}

}  // namespace
}  // namespace meshfuse
