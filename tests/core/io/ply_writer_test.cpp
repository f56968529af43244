// PLY writers: the exact bytes of a tiny scan (ascii and binary), the fused output's columns,
// provenance and face remapping, and the atomic write that never leaves a partial file.
#include "meshfuse/io/fused_ply_writer.h"

#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "meshfuse/io/ply_reader.h"
#include "ply_test_bytes.h"
#include "support/test_paths.h"

namespace meshfuse {
namespace {

namespace fs = std::filesystem;
using testing::BodyWriter;
using testing::Encoding;

std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::vector<std::string> folderListing(const std::string& dir) {
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(dir)) names.push_back(e.path().filename().string());
  std::sort(names.begin(), names.end());
  return names;
}

template <typename T>
AttributeColumn column(const std::string& name, ScalarType type, std::vector<T> values) {
  AttributeColumn c;
  c.name = name;
  c.type = type;
  c.bytes.resize(values.size() * sizeof(T));
  std::memcpy(c.bytes.data(), values.data(), c.bytes.size());
  return c;
}

// Three vertices with mixed position types and one attribute, one triangle.
ScanMesh tinyScan() {
  ScanMesh m;
  m.file = "tiny.ply";
  m.position_type = {ScalarType::kFloat64, ScalarType::kFloat32, ScalarType::kInt32};
  m.positions = {{0.1, 0.5, -3}, {-2.5, 1e-45f, 7}, {1e300, -0.0f, 0}};
  m.attributes.push_back(column<uint8_t>("red", ScalarType::kUInt8, {255, 0, 17}));
  m.triangles = {{0, 1, 2}};
  return m;
}

constexpr const char* kTinyHeaderTail =
    "element vertex 3\nproperty double x\nproperty float y\nproperty int z\nproperty uchar red\n"
    "element face 1\nproperty list uchar int vertex_indices\nend_header\n";

TEST(PlyWriter, ScanAsAsciiIsExactlyTheExpectedText) {
  const std::string path = testing::scratchDir() + "/tiny.ply";
  PlyWriteOptions o;
  o.ascii = true;
  o.comments = {"made by a test"};
  ASSERT_TRUE(writeScanPly(path, tinyScan(), o).isOk());
  EXPECT_EQ(slurp(path), std::string("ply\nformat ascii 1.0\ncomment written by meshfuse\n"
                                     "comment made by a test\n") +
                             kTinyHeaderTail +
                             "0.1 0.5 -3 255\n"
                             "-2.5 1e-45 7 0\n"
                             "1e+300 -0 0 17\n"
                             "3 0 1 2\n");
}

TEST(PlyWriter, ScanAsBinaryIsLittleEndianBytes) {
  const std::string path = testing::scratchDir() + "/tiny.ply";
  ASSERT_TRUE(writeScanPly(path, tinyScan(), PlyWriteOptions{}).isOk());
  BodyWriter body(Encoding::kLittle);
  body.put(0.1).put(0.5f).put(int32_t{-3}).put(uint8_t{255});
  body.put(-2.5).put(1e-45f).put(int32_t{7}).put(uint8_t{0});
  body.put(1e300).put(-0.0f).put(int32_t{0}).put(uint8_t{17});
  body.put(uint8_t{3}).put(int32_t{0}).put(int32_t{1}).put(int32_t{2});
  EXPECT_EQ(slurp(path), std::string("ply\nformat binary_little_endian 1.0\n"
                                     "comment written by meshfuse\n") +
                             kTinyHeaderTail + body.str());
}

// Two inputs with different column types, one attribute only in the second, and a prior
// scan_id (a fused mesh fused again).
std::vector<ScanMesh> twoScans() {
  std::vector<ScanMesh> s(2);
  s[0].file = "first.ply";
  s[0].positions = {{0, 0, 0}, {1, 0, 0}, {5, 5, 5}, {0, 1, 0}};
  s[0].attributes.push_back(column<uint8_t>("intensity", ScalarType::kUInt8, {200, 100, 9, 50}));
  s[0].triangles = {{0, 1, 3}};
  s[1].file = "second.ply";
  s[1].position_type = {ScalarType::kFloat64, ScalarType::kFloat32, ScalarType::kFloat32};
  s[1].positions = {{0.1, 0, 0.5}, {1.1, 0, 0.5}, {0.1, 1, 0.5}};
  s[1].attributes.push_back(column<float>("intensity", ScalarType::kFloat32, {0.5f, 0.25f, 1}));
  s[1].attributes.push_back(column<double>("confidence", ScalarType::kFloat64, {0.1, 0.2, 0.3}));
  s[1].attributes.push_back(column<uint32_t>("scan_id", ScalarType::kUInt32, {4, 4, 6}));
  s[1].triangles = {{0, 1, 2}};
  return s;
}

std::vector<FusedFace> fusedFaces() {
  return {{{globalVertexId(0, 0), globalVertexId(0, 1), globalVertexId(0, 3)}, 0},
          {{globalVertexId(1, 2), globalVertexId(1, 0), globalVertexId(0, 1)}, -1},
          {{globalVertexId(1, 0), globalVertexId(1, 1), globalVertexId(1, 2)}, 1}};
}

void expectFusedOutput(const ScanMesh& out, const std::vector<ScanMesh>& in) {
  // Referenced vertices only, in (scan, source vertex) order: (0,0) (0,1) (0,3) (1,0) (1,1) (1,2).
  const std::pair<uint32_t, uint32_t> src[] = {{0, 0}, {0, 1}, {0, 3}, {1, 0}, {1, 1}, {1, 2}};
  ASSERT_EQ(out.vertexCount(), 6u);
  EXPECT_EQ(out.position_type[0], ScalarType::kFloat64);  // float and double: double
  EXPECT_EQ(out.position_type[1], ScalarType::kFloat32);
  EXPECT_EQ(out.position_type[2], ScalarType::kFloat32);
  std::vector<std::string> names;
  for (const auto& a : out.attributes) names.push_back(a.name);
  EXPECT_EQ(names, (std::vector<std::string>{"intensity", "confidence", "prior_scan_id", "scan_id",
                                             "source_vertex"}));
  const AttributeColumn* intensity = out.attribute("intensity");
  const AttributeColumn* confidence = out.attribute("confidence");
  const AttributeColumn* prior = out.attribute("prior_scan_id");
  const AttributeColumn* scan_id = out.attribute("scan_id");
  const AttributeColumn* source = out.attribute("source_vertex");
  ASSERT_TRUE(intensity && confidence && prior && scan_id && source);
  EXPECT_EQ(intensity->type, ScalarType::kFloat32);  // uchar, then float: float holds both
  EXPECT_EQ(confidence->type, ScalarType::kFloat64);
  EXPECT_EQ(prior->type, ScalarType::kUInt32);
  EXPECT_EQ(scan_id->type, ScalarType::kUInt32);
  EXPECT_EQ(source->type, ScalarType::kUInt32);
  const double want_intensity[] = {200, 100, 50, 0.5, 0.25, 1};
  const double want_confidence[] = {0, 0, 0, 0.1, 0.2, 0.3};  // absent in the first: 0
  const double want_prior[] = {0, 0, 0, 4, 4, 6};
  for (uint32_t v = 0; v < 6; ++v) {
    SCOPED_TRACE(v);
    EXPECT_EQ(scan_id->value(v), src[v].first);
    EXPECT_EQ(source->value(v), src[v].second);
    EXPECT_EQ(out.positions[v], in[src[v].first].positions[src[v].second]);
    EXPECT_EQ(intensity->value(v), want_intensity[v]);
    EXPECT_EQ(confidence->value(v), want_confidence[v]);
    EXPECT_EQ(prior->value(v), want_prior[v]);
  }
  EXPECT_EQ(out.triangles, (std::vector<Triangle>{{0, 1, 2}, {5, 3, 1}, {3, 4, 5}}));
  ASSERT_EQ(out.face_attributes.size(), 1u);
  const AttributeColumn* face_scan = out.faceAttribute("scan_id");
  ASSERT_TRUE(face_scan);
  EXPECT_EQ(face_scan->type, ScalarType::kInt32);
  ASSERT_EQ(face_scan->size(), 3u);
  EXPECT_EQ(face_scan->value(0), 0);
  EXPECT_EQ(face_scan->value(1), -1);
  EXPECT_EQ(face_scan->value(2), 1);
}

TEST(PlyWriter, FusedOutputCarriesProvenanceAndWidenedColumns) {
  const std::string dir = testing::scratchDir();
  const auto scans = twoScans();
  for (bool ascii : {false, true}) {
    SCOPED_TRACE(ascii ? "ascii" : "binary");
    const std::string path = dir + (ascii ? "/fused_ascii.ply" : "/fused.ply");
    PlyWriteOptions o;
    o.ascii = ascii;
    uint64_t written = 0;
    ASSERT_TRUE(writeFusedPly(path, scans, fusedFaces(), o, &written).isOk());
    EXPECT_EQ(written, 6u);
    const std::string text = slurp(path);
    EXPECT_NE(text.find("comment input 0 first.ply\ncomment input 1 second.ply\n"),
              std::string::npos);
    EXPECT_NE(text.find(ascii ? "format ascii 1.0\n" : "format binary_little_endian 1.0\n"),
              std::string::npos);
    auto back = readPly(path);
    ASSERT_TRUE(back.isOk()) << back.status().message();
    expectFusedOutput(*back, scans);
  }
}

TEST(PlyWriter, AtomicWriteReplacesTheFileAndLeavesNothingElse) {
  const std::string dir = testing::scratchDir();
  const std::string path = dir + "/out.ply";
  ASSERT_TRUE(writeFileAtomically(path, "first").isOk());
  EXPECT_EQ(slurp(path), "first");
  const std::string binary("a\0b\xff", 4);
  ASSERT_TRUE(writeFileAtomically(path, binary).isOk());
  EXPECT_EQ(slurp(path), binary);
  EXPECT_EQ(folderListing(dir), std::vector<std::string>{"out.ply"});
}

TEST(PlyWriter, WriteIntoAMissingFolderFailsWithoutAFile) {
  const std::string dir = testing::scratchDir();
  const std::string path = dir + "/no_such_folder/out.ply";
  const Status st = writeScanPly(path, tinyScan(), PlyWriteOptions{});
  ASSERT_FALSE(st.isOk());
  EXPECT_EQ(st.code(), StatusCode::kIoError);
  EXPECT_NE(st.message().find("no_such_folder/out.ply: cannot create"), std::string::npos)
      << st.message();
  EXPECT_TRUE(folderListing(dir).empty());

  const Status fused = writeFusedPly(path, twoScans(), fusedFaces(), PlyWriteOptions{});
  EXPECT_EQ(fused.code(), StatusCode::kIoError);
  EXPECT_TRUE(folderListing(dir).empty());
}

TEST(PlyWriter, WriteOverAFolderFailsAndCleansUp) {
  // The rename cannot replace a non-empty folder: the temporary file must go again.
  const std::string dir = testing::scratchDir();
  fs::create_directories(dir + "/taken/inside");
  const Status st = writeFileAtomically(dir + "/taken", "bytes");
  ASSERT_FALSE(st.isOk());
  EXPECT_EQ(st.code(), StatusCode::kIoError);
  EXPECT_NE(st.message().find("taken: cannot rename into place"), std::string::npos)
      << st.message();
  EXPECT_EQ(folderListing(dir), std::vector<std::string>{"taken"});
}

}  // namespace
}  // namespace meshfuse
