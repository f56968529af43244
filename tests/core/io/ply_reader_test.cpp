// PLY reader: every scalar type in every encoding, exact bits through read -> write -> read,
// faces and their attributes, fan triangulation, the Stanford range grid, skipped elements,
// CRLF, every malformed fixture in tests/data/bad/, and the Stanford scans themselves.
#include "meshfuse/io/ply_reader.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <bit>
#include <cfloat>
#include <climits>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <set>

#include "meshfuse/io/fused_ply_writer.h"
#include "ply_test_bytes.h"
#include "support/test_paths.h"

namespace meshfuse {
namespace {

using testing::BodyWriter;
using testing::Encoding;
using testing::formatName;

constexpr Encoding kAllEncodings[] = {Encoding::kAscii, Encoding::kLittle, Encoding::kBig};

ScanMesh mustParse(std::string_view bytes, const std::string& name = "mem.ply") {
  auto r = parsePly(bytes, name);
  EXPECT_TRUE(r.isOk()) << r.status().message();
  return r.isOk() ? std::move(r).value() : ScanMesh{};
}

std::string parseError(std::string_view bytes, const std::string& name = "mem.ply") {
  auto r = parsePly(bytes, name);
  EXPECT_FALSE(r.isOk()) << "parsed although malformed:\n" << bytes;
  if (r.isOk()) return "";
  EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument);
  return r.status().message();
}

std::string header(Encoding e, const std::string& body_of_header) {
  return std::string("ply\nformat ") + formatName(e) + " 1.0\n" + body_of_header + "end_header\n";
}

bool sameBits(const Vec3& a, const Vec3& b) { return std::memcmp(&a, &b, sizeof(Vec3)) == 0; }

// Everything the writer writes back: positions bit for bit, their types, attribute columns by
// name with type and bytes, triangles.
void expectSameMesh(const ScanMesh& want, const ScanMesh& got) {
  ASSERT_EQ(got.vertexCount(), want.vertexCount());
  for (int a = 0; a < 3; ++a) EXPECT_EQ(got.position_type[a], want.position_type[a]) << a;
  for (uint32_t v = 0; v < want.vertexCount(); ++v)
    EXPECT_TRUE(sameBits(got.positions[v], want.positions[v])) << "vertex " << v;
  ASSERT_EQ(got.attributes.size(), want.attributes.size());
  for (size_t k = 0; k < want.attributes.size(); ++k) {
    EXPECT_EQ(got.attributes[k].name, want.attributes[k].name);
    EXPECT_EQ(got.attributes[k].type, want.attributes[k].type) << want.attributes[k].name;
    EXPECT_EQ(got.attributes[k].bytes, want.attributes[k].bytes) << want.attributes[k].name;
  }
  EXPECT_EQ(got.triangles, want.triangles);
}

// writeScanPly, then readPly.
ScanMesh writeAndRead(const ScanMesh& m, const std::string& dir, bool ascii) {
  const std::string path = dir + (ascii ? "/round_trip_ascii.ply" : "/round_trip_binary.ply");
  PlyWriteOptions o;
  o.ascii = ascii;
  const Status st = writeScanPly(path, m, o);
  EXPECT_TRUE(st.isOk()) << st.message();
  auto r = readPly(path);
  EXPECT_TRUE(r.isOk()) << r.status().message();
  return r.isOk() ? std::move(r).value() : ScanMesh{};
}

// ---- every scalar type ---------------------------------------------------------------------

struct TypeCase {
  std::string name, alias;  // the two PLY spellings
  ScalarType type;
  size_t size;
  std::vector<uint64_t> bits;
  std::vector<std::string> ascii;
  std::vector<double> values;
};

template <typename T>
TypeCase makeCase(std::string name, std::string alias, ScalarType t, std::vector<T> vals) {
  TypeCase c{std::move(name), std::move(alias), t, sizeof(T), {}, {}, {}};
  for (T v : vals) {
    c.bits.push_back(testing::bitsOf(v));
    c.ascii.push_back(testing::asciiOf(v));
    c.values.push_back(static_cast<double>(v));
  }
  return c;
}

std::vector<TypeCase> allTypeCases() {
  return {
      makeCase<int8_t>("char", "int8", ScalarType::kInt8, {-128, 127, 0, -1, 5}),
      makeCase<uint8_t>("uchar", "uint8", ScalarType::kUInt8, {0, 255, 1, 128, 7}),
      makeCase<int16_t>("short", "int16", ScalarType::kInt16, {-32768, 32767, 0, -1, 300}),
      makeCase<uint16_t>("ushort", "uint16", ScalarType::kUInt16, {0, 65535, 1, 32768, 1000}),
      makeCase<int32_t>("int", "int32", ScalarType::kInt32,
                        {INT32_MIN, INT32_MAX, 0, -1, 123456789}),
      makeCase<uint32_t>("uint", "uint32", ScalarType::kUInt32,
                         {0u, UINT32_MAX, 1u, 2147483648u, 4000000000u}),
      makeCase<float>("float", "float32", ScalarType::kFloat32,
                      {0.1f, std::numeric_limits<float>::denorm_min(), -0.0f, FLT_MAX, -FLT_MIN,
                       1.0f / 3, -5e-39f}),
      makeCase<double>("double", "float64", ScalarType::kFloat64,
                       {0.1, std::numeric_limits<double>::denorm_min(), -0.0, DBL_MAX, -DBL_MIN,
                        1.0 / 3, -3e-310}),
  };
}

// Native bytes of value `bits` of `size` bytes (what an AttributeColumn holds).
std::vector<unsigned char> nativeBytes(uint64_t bits, size_t size) {
  std::vector<unsigned char> out(size);
  for (size_t i = 0; i < size; ++i) {
    const size_t shift = 8 * (std::endian::native == std::endian::little ? i : size - 1 - i);
    out[i] = static_cast<unsigned char>((bits >> shift) & 0xff);
  }
  return out;
}

TEST(PlyReader, EveryScalarTypeInEveryEncodingRoundTrips) {
  const std::string dir = testing::scratchDir();
  for (const TypeCase& c : allTypeCases()) {
    for (Encoding enc : kAllEncodings) {
      SCOPED_TRACE(c.name + " in " + formatName(enc));
      const size_t n = c.values.size();
      // x has the type under test (PLY name), the attribute `a` too (other spelling).
      const std::string text =
          header(enc, "element vertex " + std::to_string(n) + "\nproperty " + c.name +
                          " x\nproperty float y\nproperty double z\nproperty " + c.alias + " a\n");
      BodyWriter body(enc);
      for (size_t i = 0; i < n; ++i) {
        body.putScalar(c.bits[i], c.size, c.ascii[i]);
        body.put(static_cast<float>(i) + 0.25f).put(-static_cast<double>(i) / 7);
        body.putScalar(c.bits[n - 1 - i], c.size, c.ascii[n - 1 - i]).endLine();
      }
      const ScanMesh m = mustParse(text + body.str());
      ASSERT_EQ(m.vertexCount(), n);
      EXPECT_EQ(m.position_type[0], c.type);
      EXPECT_EQ(m.position_type[1], ScalarType::kFloat32);
      EXPECT_EQ(m.position_type[2], ScalarType::kFloat64);
      ASSERT_EQ(m.attributes.size(), 1u);
      EXPECT_EQ(m.attributes[0].name, "a");
      EXPECT_EQ(m.attributes[0].type, c.type);
      std::vector<unsigned char> want_a;
      for (size_t i = 0; i < n; ++i) {
        const auto b = nativeBytes(c.bits[n - 1 - i], c.size);
        want_a.insert(want_a.end(), b.begin(), b.end());
      }
      EXPECT_EQ(m.attributes[0].bytes, want_a);
      for (size_t i = 0; i < n; ++i) {
        // Same value, and for floating types the same bits (the sign of -0 included).
        EXPECT_EQ(m.positions[i].x, c.values[i]) << i;
        EXPECT_EQ(std::signbit(m.positions[i].x), std::signbit(c.values[i])) << i;
        EXPECT_EQ(m.positions[i].y, static_cast<float>(i) + 0.25f);
        EXPECT_EQ(m.positions[i].z, -static_cast<double>(i) / 7);
        EXPECT_EQ(m.attributes[0].value(i), c.values[n - 1 - i]);
      }
      expectSameMesh(m, writeAndRead(m, dir, /*ascii=*/false));
      expectSameMesh(m, writeAndRead(m, dir, /*ascii=*/true));
    }
  }
}

TEST(PlyReader, FloatBitsSurviveReadWriteRead) {
  // Shortest and long spellings; expected bits written out by hand.
  const std::string text =
      "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\n"
      "property float z\nproperty double d\nproperty float f\nend_header\n"
      "0.1 1e-45 -0 0.1 -1e-45\n"
      "1.17549435e-38 -0.0 3.40282347e+38 5e-324 1.4e-45\n";
  const ScanMesh m = mustParse(text);
  ASSERT_EQ(m.vertexCount(), 2u);
  auto fbits = [](double v) { return std::bit_cast<uint32_t>(static_cast<float>(v)); };
  EXPECT_EQ(fbits(m.positions[0].x), 0x3DCCCCCDu);
  EXPECT_EQ(fbits(m.positions[0].y), 0x00000001u);
  EXPECT_EQ(fbits(m.positions[0].z), 0x80000000u);
  EXPECT_EQ(fbits(m.positions[1].x), 0x00800000u);
  EXPECT_EQ(fbits(m.positions[1].y), 0x80000000u);
  EXPECT_EQ(fbits(m.positions[1].z), 0x7F7FFFFFu);
  const AttributeColumn* d = m.attribute("d");
  const AttributeColumn* f = m.attribute("f");
  ASSERT_TRUE(d && f);
  uint64_t d0, d1;
  uint32_t f0, f1;
  std::memcpy(&d0, d->at(0), 8);
  std::memcpy(&d1, d->at(1), 8);
  std::memcpy(&f0, f->at(0), 4);
  std::memcpy(&f1, f->at(1), 4);
  EXPECT_EQ(d0, 0x3FB999999999999Aull);
  EXPECT_EQ(d1, 0x0000000000000001ull);
  EXPECT_EQ(f0, 0x80000001u);
  EXPECT_EQ(f1, 0x00000001u);

  const std::string dir = testing::scratchDir();
  const ScanMesh binary = writeAndRead(m, dir, false);
  expectSameMesh(m, binary);
  const ScanMesh ascii = writeAndRead(m, dir, true);
  expectSameMesh(m, ascii);
  // And once more from the re-read copies: nothing drifts.
  expectSameMesh(m, writeAndRead(ascii, dir, false));
  expectSameMesh(m, writeAndRead(binary, dir, true));
}

TEST(PlyReader, AttributesKeepNameTypeAndOrder) {
  const ScanMesh m = mustParse(
      "ply\nformat ascii 1.0\nelement vertex 2\nproperty uchar red\nproperty float x\n"
      "property float confidence\nproperty float y\nproperty float z\nproperty ushort quality\n"
      "property double weight\nend_header\n"
      "200 1 0.5 2 3 65535 0.25\n"
      "7 -1 1 -2 -3 0 -1e300\n");
  ASSERT_EQ(m.vertexCount(), 2u);
  EXPECT_EQ(m.positions[0], (Vec3{1, 2, 3}));
  EXPECT_EQ(m.positions[1], (Vec3{-1, -2, -3}));
  ASSERT_EQ(m.attributes.size(), 4u);
  const std::pair<const char*, ScalarType> want[] = {{"red", ScalarType::kUInt8},
                                                     {"confidence", ScalarType::kFloat32},
                                                     {"quality", ScalarType::kUInt16},
                                                     {"weight", ScalarType::kFloat64}};
  for (size_t k = 0; k < 4; ++k) {
    EXPECT_EQ(m.attributes[k].name, want[k].first);
    EXPECT_EQ(m.attributes[k].type, want[k].second);
    EXPECT_EQ(m.attributes[k].size(), 2u);
  }
  EXPECT_EQ(m.attribute("red")->value(0), 200);
  EXPECT_EQ(m.attribute("red")->value(1), 7);
  EXPECT_EQ(m.attribute("confidence")->value(0), 0.5);
  EXPECT_EQ(m.attribute("quality")->value(0), 65535);
  EXPECT_EQ(m.attribute("weight")->value(1), -1e300);
  EXPECT_EQ(m.attribute("x"), nullptr);  // positions are not attributes
  EXPECT_EQ(m.file, "mem.ply");
}

// ---- faces ---------------------------------------------------------------------------------

TEST(PlyReader, FaceListsOfEveryIntegerCountAndIndexType) {
  const std::pair<const char*, ScalarType> int_types[] = {
      {"char", ScalarType::kInt8},     {"uchar", ScalarType::kUInt8}, {"short", ScalarType::kInt16},
      {"ushort", ScalarType::kUInt16}, {"int", ScalarType::kInt32},   {"uint", ScalarType::kUInt32},
      {"uint8", ScalarType::kUInt8},   {"int32", ScalarType::kInt32}};
  const std::vector<std::vector<int>> polys = {{0, 1, 2}, {2, 1, 3}, {0, 2, 3, 4}};
  const std::vector<Triangle> want = {{0, 1, 2}, {2, 1, 3}, {0, 2, 3}, {0, 3, 4}};
  for (const char* list_name : {"vertex_indices", "vertex_index"})
    for (const auto& [count_name, count_type] : int_types)
      for (const auto& [index_name, index_type] : int_types)
        for (Encoding enc : kAllEncodings) {
          SCOPED_TRACE(std::string(list_name) + " " + count_name + " " + index_name + " " +
                       formatName(enc));
          const std::string text =
              header(enc,
                     "element vertex 5\nproperty float x\nproperty float y\n"
                     "property float z\nelement face 3\nproperty list " +
                         std::string(count_name) + " " + index_name + " " + list_name + "\n");
          BodyWriter body(enc);
          for (int v = 0; v < 5; ++v)
            body.put(static_cast<float>(v)).put(static_cast<float>(v * v)).put(0.5f).endLine();
          for (const auto& p : polys) {
            body.putInt(count_type, static_cast<int64_t>(p.size()));
            for (int v : p) body.putInt(index_type, v);
            body.endLine();
          }
          const ScanMesh m = mustParse(text + body.str());
          EXPECT_EQ(m.triangles, want);
          EXPECT_EQ(m.dropped_degenerate_faces, 0u);
          EXPECT_TRUE(m.face_attributes.empty());
          EXPECT_FALSE(m.grid.has_value());
        }
}

TEST(PlyReader, PolygonsAreFanTriangulatedWithTheirAttributesRepeated) {
  for (Encoding enc : kAllEncodings) {
    SCOPED_TRACE(formatName(enc));
    // Scalar face properties before and after the list, to check where each value comes from.
    const std::string text =
        header(enc,
               "element vertex 6\nproperty float x\nproperty float y\nproperty float z\n"
               "element face 3\nproperty int tag\nproperty list uchar int vertex_indices\n"
               "property uchar flags\n");
    BodyWriter body(enc);
    for (int v = 0; v < 6; ++v)
      body.put(static_cast<float>(v)).put(static_cast<float>(v % 2)).put(0.0f).endLine();
    body.put(int32_t{-5}).put(uint8_t{3}).put(0).put(1).put(2).put(uint8_t{1}).endLine();
    body.put(int32_t{7}).put(uint8_t{4}).put(0).put(2).put(3).put(5).put(uint8_t{2}).endLine();
    body.put(int32_t{900000}).put(uint8_t{5}).put(5).put(4).put(3).put(2).put(1);
    body.put(uint8_t{255}).endLine();
    const ScanMesh m = mustParse(text + body.str());
    const std::vector<Triangle> want = {{0, 1, 2}, {0, 2, 3}, {0, 3, 5},
                                        {5, 4, 3}, {5, 3, 2}, {5, 2, 1}};
    EXPECT_EQ(m.triangles, want);
    ASSERT_EQ(m.face_attributes.size(), 2u);
    const AttributeColumn* tag = m.faceAttribute("tag");
    const AttributeColumn* flags = m.faceAttribute("flags");
    ASSERT_TRUE(tag && flags);
    EXPECT_EQ(tag->type, ScalarType::kInt32);
    EXPECT_EQ(flags->type, ScalarType::kUInt8);
    ASSERT_EQ(tag->size(), want.size());
    ASSERT_EQ(flags->size(), want.size());
    const double want_tag[] = {-5, 7, 7, 900000, 900000, 900000};
    const double want_flags[] = {1, 2, 2, 255, 255, 255};
    for (size_t t = 0; t < want.size(); ++t) {
      EXPECT_EQ(tag->value(t), want_tag[t]) << t;
      EXPECT_EQ(flags->value(t), want_flags[t]) << t;
    }
  }
}

TEST(PlyReader, DegeneratePolygonsAreDroppedAndCounted) {
  const ScanMesh m = mustParse(
      "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\n"
      "property float z\nelement face 8\nproperty list uchar int vertex_indices\n"
      "property short tag\nend_header\n"
      "0 0 0\n1 0 0\n0 1 0\n1 1 0\n"
      "3 1 2 3 10\n"      // kept
      "2 0 1 11\n"        // two vertices: dropped (1)
      "3 0 0 1 12\n"      // repeated index: dropped (1)
      "4 0 1 1 2 13\n"    // fan (0,1,1) dropped (1), (0,1,2) kept
      "0 14\n"            // empty: dropped (1)
      "1 3 15\n"          // one vertex: dropped (1)
      "5 0 1 2 0 3 16\n"  // (0,1,2) kept, (0,2,0) and (0,0,3) dropped (2)
      "3 2 1 0 17\n");    // kept
  const std::vector<Triangle> want = {{1, 2, 3}, {0, 1, 2}, {0, 1, 2}, {2, 1, 0}};
  EXPECT_EQ(m.triangles, want);
  EXPECT_EQ(m.dropped_degenerate_faces, 7u);
  const AttributeColumn* tag = m.faceAttribute("tag");
  ASSERT_TRUE(tag);
  ASSERT_EQ(tag->size(), want.size());  // one value per triangle actually added
  const double want_tag[] = {10, 13, 16, 17};
  for (size_t t = 0; t < want.size(); ++t) EXPECT_EQ(tag->value(t), want_tag[t]);
}

// ---- range grid ----------------------------------------------------------------------------

TEST(PlyReader, RangeGridCellsAreRowMajor) {
  for (Encoding enc : kAllEncodings) {
    SCOPED_TRACE(formatName(enc));
    const std::string text =
        header(enc,
               "comment a 3 x 2 range image\nobj_info is_mesh 0\nobj_info num_cols 3\n"
               "obj_info num_rows 2\nelement vertex 4\nproperty float x\nproperty float y\n"
               "property float z\nproperty float confidence\nelement range_grid 6\n"
               "property list uchar int vertex_indices\n");
    BodyWriter body(enc);
    for (int v = 0; v < 4; ++v)
      body.put(static_cast<float>(v)).put(0.0f).put(-1.0f).put(0.5f).endLine();
    const std::vector<std::vector<int>> cells = {{2}, {}, {0}, {}, {3}, {1}};
    for (const auto& c : cells) {
      body.put(static_cast<uint8_t>(c.size()));
      for (int v : c) body.put(static_cast<int32_t>(v));
      body.endLine();
    }
    const ScanMesh m = mustParse(text + body.str());
    ASSERT_TRUE(m.grid.has_value());
    EXPECT_EQ(m.grid->cols, 3u);
    EXPECT_EQ(m.grid->rows, 2u);
    const std::vector<uint32_t> want = {2, kNoIndex, 0, kNoIndex, 3, 1};
    EXPECT_EQ(m.grid->cell_vertex, want);
    EXPECT_EQ(m.grid->at(0, 0), 2u);
    EXPECT_EQ(m.grid->at(0, 1), kNoIndex);
    EXPECT_EQ(m.grid->at(0, 2), 0u);
    EXPECT_EQ(m.grid->at(1, 0), kNoIndex);
    EXPECT_EQ(m.grid->at(1, 1), 3u);
    EXPECT_EQ(m.grid->at(1, 2), 1u);
    EXPECT_TRUE(m.triangles.empty());  // the reader does not triangulate
    EXPECT_EQ(m.vertexCount(), 4u);
    ASSERT_NE(m.attribute("confidence"), nullptr);
  }
}

// Ascii cells take a short path when they are "0" or "1 index" (most of a Stanford scan's
// lines); every other spelling the general path accepts must read the same, and every error
// must still be found, with its line.
TEST(PlyReader, AsciiRangeGridCellsReadTheSameInEverySpelling) {
  auto grid = [](const std::string& index_type, const std::string& cells, int n) {
    return "ply\nformat ascii 1.0\nobj_info num_cols " + std::to_string(n) +
           "\nobj_info num_rows 1\nelement vertex 4\nproperty float x\nproperty float y\n"
           "property float z\nelement range_grid " +
           std::to_string(n) + "\nproperty list uchar " + index_type +
           " vertex_indices\nend_header\n"
           "0 0 0\n1 0 0\n0 1 0\n1 1 0\n" +
           cells;
  };
  // Short-path forms, general-path forms (a sign, a blank line, a count of 01), line ends.
  const std::string cells = "0\n \t0 \r\n1 2\n1\t003\r\n+1 0\n\n1 +1\n01 1\n";
  for (const std::string type : {"int", "uint", "uchar", "short"}) {
    SCOPED_TRACE(type);
    // Cell 6 and 7 would both hold vertex 1: the last two lines are tried one at a time.
    const ScanMesh m = mustParse(grid(type, cells.substr(0, cells.rfind("01 1")), 6));
    ASSERT_TRUE(m.grid.has_value());
    EXPECT_EQ(m.grid->cell_vertex, (std::vector<uint32_t>{kNoIndex, kNoIndex, 2, 3, 0, 1}));
    const ScanMesh m2 = mustParse(grid(type, "0\n0\n0\n0\n0\n01 1\n", 6));
    ASSERT_TRUE(m2.grid.has_value());
    EXPECT_EQ(m2.grid->cell_vertex[5], 1u);
  }
  struct Bad {
    std::string cells;
    std::vector<std::string> want;
  };
  const Bad bad[] = {
      {"0\n1 4\n", {"vertex index 4 out of range (4 vertices)", "line 17"}},
      {"1 3\n1 3\n", {"vertex 3 is in two range_grid cells", "line 17"}},
      {"0\n1\n", {"too few values on the line", "line 17"}},
      {"0 0\n0\n", {"more values than the header's properties", "line 16"}},
      {"1 99999999999\n0\n", {"bad int value '99999999999'", "line 16"}},
      {"0\n", {"truncated", "range_grid"}},
  };
  for (const Bad& b : bad) {
    SCOPED_TRACE(b.cells);
    const std::string msg = parseError(grid("int", b.cells, 2));
    for (const std::string& w : b.want) EXPECT_NE(msg.find(w), std::string::npos) << msg;
  }
  // An index the index type cannot hold goes the general way, which refuses it.
  const std::string msg = parseError(grid("uchar", "0\n1 300\n", 2));
  EXPECT_NE(msg.find("line 17: bad uchar value '300'"), std::string::npos) << msg;
}

// ---- elements the reader does not know, line ends, signs -----------------------------------

TEST(PlyReader, UnknownElementsAreSkippedWhereverTheyAre) {
  for (Encoding enc : kAllEncodings) {
    SCOPED_TRACE(formatName(enc));
    const std::string text =
        header(enc,
               "element camera 1\nproperty float fx\nproperty list uchar double distortion\n"
               "element vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
               "element material 2\nproperty uchar r\nproperty list uchar float coeffs\n"
               "property float s\n"
               "element face 1\nproperty list uchar int vertex_indices\n"
               "property list ushort uint texture_path\n"
               "element edge 2\nproperty int vertex1\nproperty list int uchar path\n"
               "element marker 0\nproperty float weight\n");
    BodyWriter body(enc);
    body.put(500.0f).put(uint8_t{2}).put(0.125).put(-0.5).endLine();
    for (int v = 0; v < 3; ++v)
      body.put(static_cast<float>(v)).put(static_cast<float>(-v)).put(2.0f).endLine();
    body.put(uint8_t{9}).put(uint8_t{0}).put(1.5f).endLine();
    body.put(uint8_t{8}).put(uint8_t{3}).put(1.0f).put(2.0f).put(3.0f).put(-1.0f).endLine();
    body.put(uint8_t{3}).put(2).put(0).put(1);
    body.put(uint16_t{2}).put(uint32_t{7}).put(uint32_t{8}).endLine();
    body.put(int32_t{0}).put(int32_t{1}).put(uint8_t{1}).endLine();
    body.put(int32_t{2}).put(int32_t{0}).endLine();
    const ScanMesh m = mustParse(text + body.str());
    ASSERT_EQ(m.vertexCount(), 3u);
    EXPECT_EQ(m.positions[2], (Vec3{2, -2, 2}));
    EXPECT_TRUE(m.attributes.empty());
    EXPECT_EQ(m.triangles, (std::vector<Triangle>{{2, 0, 1}}));
    EXPECT_TRUE(m.face_attributes.empty());
  }
}

TEST(PlyReader, BinaryElementsWithoutPropertiesAreSkippedAtOnce) {
  // A count of 2^64-1 instances of zero bytes is no data at all; it must not take forever.
  const std::string text =
      header(Encoding::kLittle,
             "element vertex 1\nproperty float x\nproperty float y\nproperty float z\n"
             "element nothing 18446744073709551615\n");
  BodyWriter body(Encoding::kLittle);
  body.put(1.0f).put(2.0f).put(3.0f);
  const ScanMesh m = mustParse(text + body.str());
  ASSERT_EQ(m.vertexCount(), 1u);
  EXPECT_EQ(m.positions[0], (Vec3{1, 2, 3}));
}

std::string withCrlf(const std::string& s) {
  std::string out;
  for (char c : s) {
    if (c == '\n') out += '\r';
    out += c;
  }
  return out;
}

TEST(PlyReader, CrlfLineEndsInHeaderAndAsciiBody) {
  const std::string lf =
      "ply\nformat ascii 1.0\ncomment made on windows\nobj_info num_cols 2\n"
      "obj_info num_rows 1\nelement vertex 3\nproperty float x\nproperty float y\n"
      "property float z\nproperty uchar intensity\nelement face 1\n"
      "property list uchar int vertex_indices\nproperty int tag\nelement range_grid 2\n"
      "property list uchar int vertex_indices\nend_header\n"
      "0.5 1 2 10\n-1 0 0 20  \n0 1 0 30\n"
      "3 0 1 2 -4\n"
      "1 2\n0\n\n";
  const std::string crlf = withCrlf(lf);
  ASSERT_NE(crlf.find("\r\n"), std::string::npos);
  const ScanMesh a = mustParse(lf);
  const ScanMesh b = mustParse(crlf);
  ASSERT_EQ(b.vertexCount(), 3u);
  expectSameMesh(a, b);
  EXPECT_EQ(b.positions[0], (Vec3{0.5, 1, 2}));
  EXPECT_EQ(b.attribute("intensity")->value(2), 30);
  EXPECT_EQ(b.triangles, (std::vector<Triangle>{{0, 1, 2}}));
  EXPECT_EQ(b.faceAttribute("tag")->value(0), -4);
  ASSERT_TRUE(b.grid.has_value());
  EXPECT_EQ(b.grid->cell_vertex, (std::vector<uint32_t>{2, kNoIndex}));

  // A binary body after a CRLF header starts right after end_header's '\n'.
  BodyWriter body(Encoding::kLittle);
  body.put(1.0f).put(2.0f).put(3.0f);
  const ScanMesh c = mustParse(
      withCrlf(header(Encoding::kLittle,
                      "element vertex 1\nproperty float x\nproperty float y\nproperty float z\n")) +
      body.str());
  ASSERT_EQ(c.vertexCount(), 1u);
  EXPECT_EQ(c.positions[0], (Vec3{1, 2, 3}));
}

TEST(PlyReader, ExplicitPlusSignsAreNumbers) {
  const ScanMesh m = mustParse(
      "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty double y\n"
      "property float z\nproperty int a\nproperty uchar b\nend_header\n"
      "+1.5 -2.5 +0 +7 +255\n"
      "+.25 +1e3 -0.5 -7 0\n");
  ASSERT_EQ(m.vertexCount(), 2u);
  EXPECT_EQ(m.positions[0], (Vec3{1.5, -2.5, 0}));
  EXPECT_FALSE(std::signbit(m.positions[0].z));
  EXPECT_EQ(m.positions[1], (Vec3{0.25, 1000, -0.5}));
  EXPECT_EQ(m.attribute("a")->value(0), 7);
  EXPECT_EQ(m.attribute("a")->value(1), -7);
  EXPECT_EQ(m.attribute("b")->value(0), 255);
}

// ---- malformed input built in memory -------------------------------------------------------

struct MemoryCase {
  const char* what;
  std::string bytes;
  std::vector<std::string> expect;  // substrings of the message
};

std::string asciiVertices(const std::string& props, const std::string& rest_of_header,
                          const std::string& body) {
  return "ply\nformat ascii 1.0\nelement vertex 2\n" + props + rest_of_header + "end_header\n" +
         body;
}

TEST(PlyReader, MalformedInMemoryInputsSayWhatIsWrong) {
  const std::string xyz = "property float x\nproperty float y\nproperty float z\n";
  BodyWriter nan_body(Encoding::kBig);
  nan_body.put(0.0f).put(0.0f).put(0.0f).put(1.0f).put(std::numeric_limits<float>::quiet_NaN());
  nan_body.put(0.0f);
  const std::vector<MemoryCase> cases = {
      {"float index list",
       asciiVertices(xyz, "element face 1\nproperty list uchar float vertex_indices\n",
                     "0 0 0\n1 0 0\n3 0 1 1\n"),
       {"line 12", "'vertex_indices' must hold integers"}},
      {"coordinate as a list",
       asciiVertices("property list uchar float x\nproperty float y\nproperty float z\n", "",
                     "1 0 0 0\n1 0 0 0\n"),
       {"header line 3", "vertex property 'x' is a list"}},
      {"x twice",
       asciiVertices(xyz + "property float x\n", "", "0 0 0 0\n0 0 0 0\n"),
       {"header line 3", "duplicate vertex property x"}},
      {"face before vertex",
       "ply\nformat ascii 1.0\nelement face 1\nproperty list uchar int vertex_indices\n"
       "element vertex 3\n" +
           xyz + "end_header\n3 0 1 2\n0 0 0\n1 0 0\n0 1 0\n",
       {"header line 3", "face element comes before the vertex element"}},
      {"second face element",
       asciiVertices(xyz,
                     "element face 0\nproperty list uchar int vertex_indices\nelement face 0\n"
                     "property list uchar int vertex_indices\n",
                     "0 0 0\n1 0 0\n"),
       {"header line 9", "second 'face' element"}},
      {"float list count",
       asciiVertices(xyz, "element face 0\nproperty list float int vertex_indices\n", ""),
       {"header line 8", "list count type must be an integer type"}},
      {"plus then minus",
       asciiVertices(xyz, "", "0 0 0\n+-1 0 0\n"),
       {"line 9", "bad float value '+-1'"}},
      {"two plus signs",
       asciiVertices(xyz, "", "0 ++1 0\n1 0 0\n"),
       {"line 8", "bad float value '++1'"}},
      {"plus alone", asciiVertices(xyz, "", "0 + 0\n1 0 0\n"), {"line 8", "bad float value '+'"}},
      {"uchar out of range",
       asciiVertices(xyz + "property uchar r\n", "", "0 0 0 255\n0 0 0 256\n"),
       {"line 10", "bad uchar value '256'"}},
      {"char out of range",
       asciiVertices(xyz + "property char r\n", "", "0 0 0 -129\n0 0 0 0\n"),
       {"line 9", "bad char value '-129'"}},
      {"fraction for an int",
       asciiVertices(xyz + "property int r\n", "", "0 0 0 1.5\n0 0 0 0\n"),
       {"line 9", "bad int value '1.5'"}},
      {"too few values",
       asciiVertices(xyz, "", "0 0\n1 0 0\n"),
       {"line 8", "too few values on the line"}},
      {"no vertex element",
       "ply\nformat ascii 1.0\nelement face 0\n"
       "property list uchar int vertex_indices\nend_header\n",
       {"no vertex element"}},
      {"no format line", "ply\nelement vertex 0\n" + xyz + "end_header\n", {"no format line"}},
      {"unknown keyword",
       "ply\nformat ascii 1.0\nelemnt vertex 0\nend_header\n",
       {"header line 3", "unknown header keyword 'elemnt'"}},
      {"malformed element line",
       "ply\nformat ascii 1.0\nelement vertex many\nend_header\n",
       {"header line 3", "malformed element line"}},
      {"binary NaN",
       header(Encoding::kBig, "element vertex 2\n" + xyz) + nan_body.str(),
       {"element 'vertex' #1", "vertex 1 has a NaN coordinate y"}},
      {"binary face count beyond the data",
       header(Encoding::kLittle, "element vertex 0\n" + xyz +
                                     "element face 4294967295\n"
                                     "property list uchar int vertex_indices\n") +
           "\3",
       {"header line 7", "element 'face' claims 4294967295 entries", "only 1 bytes"}},
      {"grid dimensions whose product overflows",
       "ply\nformat ascii 1.0\nobj_info num_cols 4294967296\nobj_info num_rows 4294967296\n"
       "element vertex 1\n" +
           xyz +
           "element range_grid 0\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n",
       {"header line 9", "range_grid dimensions too large"}},
      {"grid with two lists",
       "ply\nformat ascii 1.0\nobj_info num_cols 1\nobj_info num_rows 1\nelement vertex 1\n" + xyz +
           "element range_grid 1\nproperty list uchar int vertex_indices\n"
           "property list uchar int more\nend_header\n0 0 0\n1 0 0\n",
       {"header line 9", "range_grid must have exactly one list property"}},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.what);
    const std::string msg = parseError(c.bytes, "memory/scan.ply");
    EXPECT_EQ(msg.rfind("memory/scan.ply: ", 0), 0u) << msg;
    for (const auto& want : c.expect) EXPECT_NE(msg.find(want), std::string::npos) << msg;
  }
}

// ---- malformed fixture files ---------------------------------------------------------------

struct BadFile {
  const char* file;
  std::vector<std::string> expect;  // substrings of the message (problem, then place)
};

const std::vector<BadFile>& badFiles() {
  static const std::vector<BadFile> files = {
      {"bad_magic.ply", {"not a PLY file"}},
      {"empty_file.ply", {"empty file, not a PLY file"}},
      {"unknown_format.ply", {"unknown format 'binary_middle_endian'", "header line 2"}},
      {"bad_version.ply", {"unsupported PLY version '2.0'", "header line 2"}},
      {"truncated_header.ply", {"truncated header (no end_header)"}},
      {"unknown_property_type.ply", {"unknown property type 'float128'", "header line 7"}},
      {"property_before_element.ply", {"property before any element", "header line 3"}},
      {"vertex_missing_z.ply", {"vertex element has no property z", "header line 3"}},
      {"truncated_ascii.ply",
       {"truncated", "in element 'vertex' after 2 of 3 entries", "after line 11"}},
      {"truncated_binary.ply", {"truncated binary data", "element 'face' #0"}},
      {"extra_data.ply", {"data after the last element", "line 14"}},
      {"binary_extra_data.ply", {"binary data longer than the header's counts", "49 of 62 bytes"}},
      {"too_many_values.ply", {"more values than the header's properties", "line 11"}},
      {"bad_number.ply", {"bad float value '0x1'", "line 11"}},
      {"nan_coordinate.ply", {"vertex 1 has a NaN coordinate y", "line 11"}},
      {"inf_coordinate.ply", {"vertex 2 has an infinite coordinate z", "line 12"}},
      {"index_out_of_range.ply", {"vertex index 3 out of range (3 vertices)", "line 13"}},
      {"negative_index.ply", {"vertex index -1 out of range", "line 13"}},
      {"negative_list_count.ply", {"negative list length for 'vertex_indices'", "line 13"}},
      {"face_without_vertex_indices.ply",
       {"face element has no vertex_indices list", "header line 7"}},
      {"grid_cell_two_indices.ply", {"range_grid cell holds more than one vertex", "line 16"}},
      {"grid_count_mismatch.ply",
       {"range_grid has 5 cells but num_cols x num_rows = 4", "header line 9"}},
      {"grid_without_obj_info.ply",
       {"range_grid without obj_info num_cols and num_rows", "header line 7"}},
      {"grid_vertex_twice.ply", {"vertex 0 is in two range_grid cells", "line 17"}},
      {"huge_vertex_count.ply",
       {"element 'vertex' claims 4000000000 entries", "truncated", "header line 3"}},
      {"two_vertex_elements.ply", {"second 'vertex' element", "header line 9"}},
  };
  return files;
}

TEST(PlyReader, EveryBadFixtureGivesItsError) {
  for (const BadFile& b : badFiles()) {
    SCOPED_TRACE(b.file);
    const std::string path = testing::fixture(std::string("bad/") + b.file);
    ASSERT_TRUE(std::filesystem::exists(path));
    auto r = readPly(path);
    ASSERT_FALSE(r.isOk());
    EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument);
    const std::string& msg = r.status().message();
    EXPECT_EQ(msg.rfind(path + ": ", 0), 0u) << "message does not start with the file: " << msg;
    for (const auto& want : b.expect) EXPECT_NE(msg.find(want), std::string::npos) << msg;
    EXPECT_EQ(msg.find('\n'), std::string::npos) << "one line: " << msg;
  }
}

TEST(PlyReader, EveryPlyInTheBadFolderIsListedAbove) {
  std::set<std::string> listed;
  for (const BadFile& b : badFiles()) listed.insert(b.file);
  size_t seen = 0;
  for (const auto& entry : std::filesystem::directory_iterator(testing::fixture("bad"))) {
    if (entry.path().extension() != ".ply") continue;
    ++seen;
    EXPECT_TRUE(listed.count(entry.path().filename().string()))
        << entry.path().filename() << " has no expected message";
    EXPECT_LT(entry.file_size(), 2048u) << entry.path().filename();
  }
  EXPECT_EQ(seen, listed.size());
}

TEST(PlyReader, MissingFileIsNotFoundAndNamed) {
  const std::string path = testing::scratchDir() + "/no_such_scan.ply";
  auto r = readPly(path);
  ASSERT_FALSE(r.isOk());
  EXPECT_EQ(r.status().code(), StatusCode::kNotFound);
  EXPECT_NE(r.status().message().find("no_such_scan.ply: cannot open"), std::string::npos)
      << r.status().message();
}

// A file of 64 MiB or more is mapped and its parsed pages given back as the parse goes; it
// reads exactly as the same bytes read whole, and a truncated one fails the same way.
TEST(PlyReader, LargeFilesReadAsWhenReadWhole) {
  constexpr uint32_t kVertices = 3'000'000, kFaces = 20'000;  // 72 MB of doubles
  std::string bytes =
      "ply\nformat binary_little_endian 1.0\nelement vertex " + std::to_string(kVertices) +
      "\nproperty double x\nproperty double y\nproperty double z\n"
      "element face " +
      std::to_string(kFaces) + "\nproperty list uchar uint vertex_indices\nend_header\n";
  // The vertices' bytes laid out directly (little endian by shifting; BodyWriter is slower).
  const size_t header = bytes.size();
  bytes.resize(header + size_t{kVertices} * 24);
  char* out = bytes.data() + header;
  for (uint32_t v = 0; v < kVertices; ++v)
    for (const double x : {v * 0.001, std::sin(v * 1e-3), static_cast<double>(v % 977) / 7}) {
      const uint64_t bits = std::bit_cast<uint64_t>(x);
      for (int i = 0; i < 8; ++i) *out++ = static_cast<char>((bits >> (8 * i)) & 0xff);
    }
  BodyWriter body(Encoding::kLittle);
  for (uint32_t f = 0; f < kFaces; ++f)
    body.put(uint8_t{3}).put(f * 150).put(f * 150 + 1).put(f * 150 + 2);
  bytes += body.str();
  ASSERT_GE(bytes.size(), size_t{64} << 20);
  const std::string dir = testing::scratchDir();
  auto write = [&](const std::string& name, std::string_view b) {
    const std::string path = dir + "/" + name;
    FILE* f = std::fopen(path.c_str(), "wb");
    EXPECT_NE(f, nullptr);
    EXPECT_EQ(std::fwrite(b.data(), 1, b.size(), f), b.size());
    std::fclose(f);
    return path;
  };
  const std::string path = write("large.ply", bytes);
  auto mapped = readPly(path);
  ASSERT_TRUE(mapped.isOk()) << mapped.status().message();
  const ScanMesh whole = mustParse(bytes, path);
  EXPECT_EQ(mapped->file, path);
  ASSERT_EQ(mapped->positions.size(), kVertices);
  EXPECT_EQ(
      0, std::memcmp(mapped->positions.data(), whole.positions.data(), kVertices * sizeof(Vec3)));
  EXPECT_EQ(mapped->triangles, whole.triangles);
  EXPECT_EQ(mapped->triangles.size(), kFaces);
  // What the parse reports as consumed: increasing, within the bytes, every 16 MiB or so.
  std::vector<size_t> consumed;
  auto again = parsePly(bytes, "mem.ply", [&](size_t at) { consumed.push_back(at); });
  ASSERT_TRUE(again.isOk());
  EXPECT_EQ(again->triangles, whole.triangles);
  ASSERT_GE(consumed.size(), 4u);
  EXPECT_TRUE(std::is_sorted(consumed.begin(), consumed.end()));
  EXPECT_LE(consumed.back(), bytes.size());
  // Truncated: the same message as for the bytes in memory, naming the file.
  const std::string cut = write("cut.ply", std::string_view(bytes).substr(0, bytes.size() - 7));
  auto bad = readPly(cut);
  ASSERT_FALSE(bad.isOk());
  auto bad_whole = parsePly(std::string_view(bytes).substr(0, bytes.size() - 7), cut);
  ASSERT_FALSE(bad_whole.isOk());
  EXPECT_EQ(bad.status().message(), bad_whole.status().message());
  EXPECT_NE(bad.status().message().find("cut.ply"), std::string::npos);
  std::filesystem::remove_all(dir);
}

// streamPly hands over, block by block, exactly what readPly reads: every block size, every
// encoding, polygons fanned and degenerate faces dropped; and fails with readPly's message.
struct Streamed {
  ScanMesh columns;
  uint32_t vertex_count = 0;
  std::vector<Vec3> positions;
  std::vector<std::vector<unsigned char>> attributes;
  std::vector<Triangle> triangles;
  std::vector<uint32_t> firsts;
  uint64_t degenerate = 0;
};
Result<Streamed> streamAll(const std::string& path, uint32_t block) {
  Streamed out;
  PlyMeshSink sink;
  sink.begin = [&](const ScanMesh& columns, uint32_t count) {
    out.columns = columns;
    out.vertex_count = count;
    out.attributes.resize(columns.attributes.size());
    return Status::ok();
  };
  sink.vertices = [&](uint32_t first, const ScanMesh& b) {
    out.firsts.push_back(first);
    if (b.positions.size() > block) return Status::internal("block too large");
    out.positions.insert(out.positions.end(), b.positions.begin(), b.positions.end());
    for (size_t a = 0; a < b.attributes.size(); ++a)
      out.attributes[a].insert(out.attributes[a].end(), b.attributes[a].bytes.begin(),
                               b.attributes[a].bytes.end());
    return Status::ok();
  };
  sink.triangles = [&](const std::vector<Triangle>& t) {
    if (out.positions.size() != out.vertex_count) return Status::internal("faces before vertices");
    out.triangles.insert(out.triangles.end(), t.begin(), t.end());
    return Status::ok();
  };
  auto r = streamPly(path, sink, block);
  if (!r.isOk()) return r.status();
  out.degenerate = *r;
  return out;
}

TEST(PlyReader, StreamedBlocksAreWhatReadPlyReads) {
  const std::string dir = testing::scratchDir();
  for (Encoding enc : kAllEncodings) {
    SCOPED_TRACE(formatName(enc));
    const std::string text =
        header(enc,
               "element vertex 7\nproperty double x\nproperty float y\nproperty float z\n"
               "property uchar intensity\nproperty short tag\n"
               "element face 5\nproperty int kind\nproperty list uchar int vertex_indices\n"
               "element note 1\nproperty int n\n");
    BodyWriter body(enc);
    for (int v = 0; v < 7; ++v)
      body.put(v * 0.1)
          .put(static_cast<float>(v % 3))
          .put(1.5f)
          .put(static_cast<uint8_t>(v * 9))
          .put(static_cast<int16_t>(-v))
          .endLine();
    body.put(int32_t{1}).put(uint8_t{3}).put(0).put(1).put(2).endLine();
    body.put(int32_t{2}).put(uint8_t{5}).put(0).put(2).put(3).put(4).put(5).endLine();
    body.put(int32_t{3}).put(uint8_t{3}).put(6).put(6).put(1).endLine();  // degenerate
    body.put(int32_t{4}).put(uint8_t{2}).put(6).put(1).endLine();         // degenerate
    body.put(int32_t{5}).put(uint8_t{4}).put(6).put(5).put(4).put(3).endLine();
    body.put(int32_t{99}).endLine();
    const std::string path = dir + "/mesh_" + formatName(enc) + ".ply";
    {
      std::ofstream f(path, std::ios::binary);
      f << text << body.str();
    }
    EXPECT_TRUE(plyIsPlainMesh(path));
    auto whole = readPly(path);
    ASSERT_TRUE(whole.isOk()) << whole.status().message();
    for (uint32_t block : {1u, 2u, 3u, 65536u}) {
      SCOPED_TRACE(block);
      auto s = streamAll(path, block);
      ASSERT_TRUE(s.isOk()) << s.status().message();
      EXPECT_EQ(s->vertex_count, 7u);
      EXPECT_EQ(s->columns.file, path);
      EXPECT_EQ(s->columns.position_type, whole->position_type);
      ASSERT_EQ(s->columns.attributes.size(), whole->attributes.size());
      for (size_t a = 0; a < whole->attributes.size(); ++a) {
        EXPECT_EQ(s->columns.attributes[a].name, whole->attributes[a].name);
        EXPECT_EQ(s->columns.attributes[a].type, whole->attributes[a].type);
        EXPECT_TRUE(s->columns.attributes[a].bytes.empty());
        EXPECT_EQ(s->attributes[a], whole->attributes[a].bytes);
      }
      EXPECT_EQ(s->positions, whole->positions);
      EXPECT_EQ(s->triangles, whole->triangles);
      EXPECT_EQ(s->degenerate, whole->dropped_degenerate_faces);
      EXPECT_EQ(s->degenerate, 2u);
      for (size_t k = 0; k < s->firsts.size(); ++k) EXPECT_EQ(s->firsts[k], k * block);
    }
  }
  // A range grid is not a plain mesh, nor is a file that does not parse.
  EXPECT_FALSE(plyIsPlainMesh(testing::fixture("bad/grid_vertex_twice.ply")));
  EXPECT_FALSE(plyIsPlainMesh(testing::fixture("bad/truncated_header.ply")));
  EXPECT_FALSE(plyIsPlainMesh(dir + "/missing.ply"));
  // Every bad file that is not a range grid fails streamed with readPly's message.
  size_t compared = 0;
  for (const BadFile& b : badFiles()) {
    if (std::string(b.file).rfind("grid_", 0) == 0) continue;
    SCOPED_TRACE(b.file);
    const std::string path = testing::fixture(std::string("bad/") + b.file);
    auto whole = readPly(path);
    auto s = streamAll(path, 2);
    ASSERT_FALSE(whole.isOk());
    ASSERT_FALSE(s.isOk());
    EXPECT_EQ(s.status().message(), whole.status().message());
    ++compared;
  }
  EXPECT_GT(compared, 20u);
  // A sink's failure ends the read with it.
  PlyMeshSink refusing;
  refusing.triangles = [](const std::vector<Triangle>&) { return Status::ioError("disk full"); };
  auto r = streamPly(dir + "/mesh_ascii.ply", refusing);
  ASSERT_FALSE(r.isOk());
  EXPECT_NE(r.status().message().find("disk full"), std::string::npos);
  std::filesystem::remove_all(dir);
}

// ---- the Stanford data ---------------------------------------------------------------------

TEST(PlyReaderStanford, EveryRangeScanHasItsDocumentedCounts) {
  const auto dir = testing::bunnyDir();
  if (dir.empty()) return;
  // Vertex counts from the data's SOURCE.md (every cell list was checked there).
  const std::pair<const char*, uint32_t> scans[] = {
      {"bun000.ply", 40256}, {"bun045.ply", 40097}, {"bun090.ply", 30379}, {"bun180.ply", 40251},
      {"bun270.ply", 31701}, {"bun315.ply", 35336}, {"chin.ply", 37738},   {"ear_back.ply", 32193},
      {"top2.ply", 38298},   {"top3.ply", 36023}};
  uint64_t total = 0;
  for (const auto& [file, vertices] : scans) {
    SCOPED_TRACE(file);
    auto r = readPly(dir + "/data/" + file);
    ASSERT_TRUE(r.isOk()) << r.status().message();
    const ScanMesh& m = *r;
    EXPECT_EQ(m.vertexCount(), vertices);
    for (int a = 0; a < 3; ++a) EXPECT_EQ(m.position_type[a], ScalarType::kFloat32);
    EXPECT_TRUE(m.attributes.empty());
    EXPECT_TRUE(m.triangles.empty());
    ASSERT_TRUE(m.grid.has_value());
    EXPECT_EQ(m.grid->cols, 512u);
    EXPECT_EQ(m.grid->rows, 400u);
    ASSERT_EQ(m.grid->cell_vertex.size(), 204800u);
    // Every vertex is in exactly one cell (the reader refuses a second one).
    const auto filled =
        static_cast<uint32_t>(std::count_if(m.grid->cell_vertex.begin(), m.grid->cell_vertex.end(),
                                            [](uint32_t v) { return v != kNoIndex; }));
    EXPECT_EQ(filled, vertices);
    // Row-major order: the first filled cell holds vertex 0, later cells later vertices.
    uint32_t prev = 0;
    bool first = true, increasing = true;
    for (uint32_t v : m.grid->cell_vertex) {
      if (v == kNoIndex) continue;
      if (first) {
        EXPECT_EQ(v, 0u);
      }
      increasing = increasing && (first || v == prev + 1);
      prev = v;
      first = false;
    }
    EXPECT_TRUE(increasing) << "cells do not list the vertices in file order";
    total += m.vertexCount();
  }
  EXPECT_EQ(total, 362272u);  // the Stanford page's total
}

TEST(PlyReaderStanford, ZipperReconstruction) {
  const auto dir = testing::bunnyDir();
  if (dir.empty()) return;
  auto r = readPly(dir + "/reconstruction/bun_zipper.ply");
  ASSERT_TRUE(r.isOk()) << r.status().message();
  const ScanMesh& m = *r;
  EXPECT_EQ(m.vertexCount(), 35947u);
  EXPECT_EQ(m.triangles.size(), 69451u);
  EXPECT_EQ(m.dropped_degenerate_faces, 0u);
  ASSERT_EQ(m.attributes.size(), 2u);
  EXPECT_EQ(m.attributes[0].name, "confidence");
  EXPECT_EQ(m.attributes[1].name, "intensity");
  EXPECT_EQ(m.attributes[0].type, ScalarType::kFloat32);
  EXPECT_EQ(m.attributes[1].type, ScalarType::kFloat32);
  EXPECT_EQ(m.attributes[0].size(), 35947u);
  EXPECT_FALSE(m.grid.has_value());
  for (const Triangle& t : m.triangles)
    for (uint32_t v : t) ASSERT_LT(v, m.vertexCount());
  // The bunny is about 15 cm across, in metres.
  Vec3 lo = m.positions[0], hi = m.positions[0];
  for (const Vec3& p : m.positions)
    for (int a = 0; a < 3; ++a) {
      lo[a] = std::min(lo[a], p[a]);
      hi[a] = std::max(hi[a], p[a]);
    }
  EXPECT_GT(hi.x - lo.x, 0.1);
  EXPECT_LT(hi.x - lo.x, 0.2);
}

}  // namespace
}  // namespace meshfuse
