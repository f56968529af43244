// Leica PTX: hand-written single- and two-scan files with known world points (identity, and a
// georeferenced scan rotated 90 degrees about z and moved by (1e5, 2e5, 30)); column-major
// file order to row-major grid, cell by cell; source indices; no-return points; rgb and not;
// CRLF; chunk boundaries anywhere (inside numbers, lines and CR LF pairs); writer exact text,
// atomic commit and refusals; writer -> reader round trips of random georeferenced scans;
// bounded memory of reader and writer on a file far larger than their buffers (measured by
// counting live heap bytes); and every malformed fixture in tests/data/bad/*.ptx.
#include "meshfuse/io/ptx.h"

#include <gtest/gtest.h>
#include <malloc.h>

#include <algorithm>
#include <atomic>
#include <cmath>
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

TEST(PtxWriter, WritesExactlyTheFormat) {
  const std::string dir = scratchDir();
  const std::string path = dir + "/exact.ptx";
  {
    auto w = PtxWriter::create(path, false);
    ASSERT_TRUE(w.isOk());
    ASSERT_TRUE((*w)->beginScan(identityHeader(2, 1)).isOk());
    ASSERT_TRUE((*w)->writeColumn({point({1.5, -2, 0.1}, 0.5f)}).isOk());
    ASSERT_TRUE((*w)->writeColumn({PtxPoint{}}).isOk());
    ASSERT_TRUE((*w)->beginScan(rotatedHeader(1, 2)).isOk());
    // World (1e5, 200001, 30) is local (1, 0, 0); (99996, 199997, 25) is (-3, 4, -5).
    ASSERT_TRUE(
        (*w)->writeColumn({point({1e5, 200001, 30}, 0.25f), point({99996, 199997, 25}, 2047)})
            .isOk());
    ASSERT_TRUE((*w)->commit().isOk());
  }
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

void writeScans(const std::string& path, const std::vector<WrittenScan>& scans, bool rgb) {
  auto w = PtxWriter::create(path, rgb);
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
      writeScans(path, written, rgb);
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
