// PLY writers: the exact bytes of a tiny scan (ascii and binary), the fused output's columns,
// provenance and face remapping, the atomic write that never leaves a partial file, and the
// streaming writer: the same bytes as writeFusedPly, and refused rows or counts leave nothing.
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

// Two inputs whose attribute sets differ: float intensity; uchar red/green/blue and a double
// intensity (so intensity widens to double, and the first scan's colours are zeros). The second
// is a PTX-like scan whose source vertices are not its indices.
std::vector<ScanMesh> colourAndIntensityScans() {
  std::vector<ScanMesh> s(2);
  s[0].file = "grey.ply";
  s[0].positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  s[0].attributes.push_back(column<float>("intensity", ScalarType::kFloat32, {0.5f, 0.25f, 2}));
  s[0].triangles = {{0, 1, 2}};
  s[1].file = "colour.ptx";
  s[1].position_type = {ScalarType::kFloat64, ScalarType::kFloat64, ScalarType::kFloat32};
  s[1].positions = {{0.1, 0.2, 1}, {1.5, 0.25, 1}, {0.1, 1.125, 1}, {3, 3, 3}};
  s[1].attributes.push_back(column<uint8_t>("red", ScalarType::kUInt8, {255, 1, 2, 3}));
  s[1].attributes.push_back(column<uint8_t>("green", ScalarType::kUInt8, {4, 5, 6, 7}));
  s[1].attributes.push_back(column<uint8_t>("blue", ScalarType::kUInt8, {8, 9, 10, 11}));
  s[1].attributes.push_back(column<double>("intensity", ScalarType::kFloat64, {0.1, 0.2, 0.3, 9}));
  s[1].triangles = {{0, 1, 2}};
  s[1].source_index = {10, 11, 13, 20};
  return s;
}

// Vertex 3 of the second scan is not referenced: the stream below leaves it out as well.
std::vector<FusedFace> colourAndIntensityFaces() {
  return {{{globalVertexId(0, 0), globalVertexId(0, 1), globalVertexId(0, 2)}, 0},
          {{globalVertexId(1, 0), globalVertexId(1, 1), globalVertexId(1, 2)}, 1},
          {{globalVertexId(0, 1), globalVertexId(1, 1), globalVertexId(1, 0)}, -1}};
}

template <typename T>
void pack(std::vector<unsigned char>& row, T v) {
  const size_t at = row.size();
  row.resize(at + sizeof(T));
  std::memcpy(row.data() + at, &v, sizeof(T));
}

Result<std::unique_ptr<FusedPlyStream>> openStream(const std::string& path, uint64_t vertices,
                                                   uint64_t faces, bool ascii = false) {
  PlyWriteOptions o;
  o.ascii = ascii;
  std::vector<ScanColumns> cols;
  for (const ScanMesh& s : twoScans()) cols.push_back(scanColumns(s));
  return FusedPlyStream::create(path, cols, vertices, faces, o);
}

// Adds `n` rows of the first of twoScans() (its packed row is one uchar intensity).
Status addVertices(FusedPlyStream& out, uint32_t n) {
  const unsigned char intensity = 7;
  for (uint32_t v = 0; v < n; ++v)
    MESHFUSE_RETURN_IF_ERROR(out.addVertex(0, {double(v), 0, 0}, &intensity, v));
  return Status::ok();
}

// A binary stream over twoScans() declared with `vertices` and `faces` rows and holding `added`
// vertices; null (and a failure recorded) if that goes wrong.
std::unique_ptr<FusedPlyStream> streamWith(const std::string& path, uint64_t vertices,
                                           uint64_t faces, uint32_t added) {
  auto s = openStream(path, vertices, faces);
  if (!s.isOk()) {
    ADD_FAILURE() << s.status().message();
    return nullptr;
  }
  if (const Status st = addVertices(*s.value(), added); !st.isOk()) {
    ADD_FAILURE() << st.message();
    return nullptr;
  }
  return std::move(s).value();
}

void expectRefused(const Status& st, const std::string& path, const std::string& what) {
  EXPECT_EQ(st.code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(st.message().rfind(path + ": ", 0), 0u) << st.message();
  EXPECT_NE(st.message().find(what), std::string::npos) << st.message();
}

// After a refused row the stream is spent: finish() fails too, and the folder holds nothing.
void expectSpent(FusedPlyStream& s, const std::string& dir) {
  EXPECT_FALSE(s.finish().isOk());
  EXPECT_TRUE(folderListing(dir).empty());
}

TEST(FusedPlyStream, ScanColumnsAndStrideFollowTheScan) {
  const auto scans = colourAndIntensityScans();
  const ScanColumns c = scanColumns(scans[1]);
  EXPECT_EQ(c.file, "colour.ptx");
  EXPECT_EQ(c.position_type, scans[1].position_type);
  using Col = std::pair<std::string, ScalarType>;
  EXPECT_EQ(c.attributes, (std::vector<Col>{{"red", ScalarType::kUInt8},
                                            {"green", ScalarType::kUInt8},
                                            {"blue", ScalarType::kUInt8},
                                            {"intensity", ScalarType::kFloat64}}));
  EXPECT_EQ(attributeStride(c), 11u);
  EXPECT_EQ(attributeStride(scanColumns(scans[0])), 4u);
}

TEST(FusedPlyStream, RowsGiveTheBytesOfWriteFusedPly) {
  const std::string dir = testing::scratchDir();
  const auto scans = colourAndIntensityScans();
  std::vector<ScanColumns> cols;
  for (const ScanMesh& s : scans) cols.push_back(scanColumns(s));
  for (bool ascii : {false, true}) {
    SCOPED_TRACE(ascii ? "ascii" : "binary");
    PlyWriteOptions o;
    o.ascii = ascii;
    o.comments = {"two attribute sets"};
    const std::string whole = dir + "/whole.ply", streamed = dir + "/streamed.ply";
    ASSERT_TRUE(writeFusedPly(whole, scans, colourAndIntensityFaces(), o).isOk());

    auto stream = FusedPlyStream::create(streamed, cols, 6, 3, o);
    ASSERT_TRUE(stream.isOk()) << stream.status().message();
    FusedPlyStream& out = *stream.value();
    const float grey[] = {0.5f, 0.25f, 2};
    for (uint32_t v = 0; v < 3; ++v) {
      std::vector<unsigned char> row;
      pack(row, grey[v]);
      ASSERT_TRUE(out.addVertex(0, scans[0].positions[v], row.data(), v).isOk());
    }
    const uint8_t rgb[3][3] = {{255, 4, 8}, {1, 5, 9}, {2, 6, 10}};
    const double intensity[] = {0.1, 0.2, 0.3};
    const uint32_t source[] = {10, 11, 13};
    for (uint32_t v = 0; v < 3; ++v) {
      std::vector<unsigned char> row;
      for (uint8_t c : rgb[v]) pack(row, c);
      pack(row, intensity[v]);
      ASSERT_EQ(row.size(), attributeStride(cols[1]));
      ASSERT_TRUE(out.addVertex(1, scans[1].positions[v], row.data(), source[v]).isOk());
    }
    ASSERT_TRUE(out.addFace({0, 1, 2}, 0).isOk());
    ASSERT_TRUE(out.addFace({3, 4, 5}, 1).isOk());
    ASSERT_TRUE(out.addFace({1, 4, 3}, -1).isOk());
    ASSERT_TRUE(out.finish().isOk());
    EXPECT_EQ(slurp(streamed), slurp(whole));

    // And what the columns hold: intensity widened to double, no colour in the grey scan.
    auto back = readPly(streamed);
    ASSERT_TRUE(back.isOk()) << back.status().message();
    const AttributeColumn* in = back->attribute("intensity");
    const AttributeColumn* red = back->attribute("red");
    const AttributeColumn* src = back->attribute("source_vertex");
    ASSERT_TRUE(in && red && src);
    EXPECT_EQ(in->type, ScalarType::kFloat64);
    EXPECT_EQ(in->value(1), 0.25);
    EXPECT_EQ(in->value(3), 0.1);
    EXPECT_EQ(red->value(0), 0);
    EXPECT_EQ(red->value(3), 255);
    EXPECT_EQ(src->value(5), 13);
  }
}

TEST(FusedPlyStream, ManyRowsCrossTheFlushesIntact) {
  // Several buffer flushes (each a few MB); the file must be exactly header + every row.
  const std::string dir = testing::scratchDir();
  const uint32_t n = 300000, faces = 100000;
  ScanColumns c;
  c.file = "big.ply";
  for (bool ascii : {false, true}) {
    SCOPED_TRACE(ascii ? "ascii" : "binary");
    const std::string path = dir + "/big.ply";
    PlyWriteOptions o;
    o.ascii = ascii;
    auto stream = FusedPlyStream::create(path, {c}, n, faces, o);
    ASSERT_TRUE(stream.isOk()) << stream.status().message();
    BodyWriter body(ascii ? Encoding::kAscii : Encoding::kLittle);
    for (uint32_t v = 0; v < n; ++v) {
      // Values below 1e5, which to_chars and %g spell alike.
      const Vec3 p{v % 1000 + 0.5, double(v / 1000), -double(v % 7)};
      ASSERT_TRUE(stream.value()->addVertex(0, p, nullptr, v * 2).isOk());
      body.put(float(p.x)).put(float(p.y)).put(float(p.z)).put(uint32_t{0}).put(v * 2).endLine();
    }
    for (uint32_t f = 0; f < faces; ++f) {
      const std::array<uint32_t, 3> idx{f, n - 1 - f, (f * 7) % n};
      const int32_t scan = f % 3 == 0 ? -1 : 0;
      ASSERT_TRUE(stream.value()->addFace(idx, scan).isOk());
      body.put(uint8_t{3});
      for (uint32_t i : idx) body.put(int32_t(i));
      body.put(scan).endLine();
    }
    ASSERT_TRUE(stream.value()->finish().isOk());
    const std::string header = std::string("ply\nformat ") +
                               (ascii ? "ascii" : "binary_little_endian") +
                               " 1.0\ncomment written by meshfuse\ncomment input 0 big.ply\n"
                               "element vertex 300000\nproperty float x\nproperty float y\n"
                               "property float z\nproperty uint scan_id\n"
                               "property uint source_vertex\nelement face 100000\n"
                               "property list uchar int vertex_indices\nproperty int scan_id\n"
                               "end_header\n";
    const std::string text = slurp(path);
    ASSERT_GT(text.size(), size_t{6} << 20);
    EXPECT_TRUE(text == header + body.str());  // not EXPECT_EQ: a diff of 6 MB helps nobody
    EXPECT_EQ(folderListing(dir), std::vector<std::string>{"big.ply"});
  }
}

TEST(FusedPlyStream, WrongCountsAreRefusedAndLeaveNoFile) {
  const std::string dir = testing::scratchDir();
  const std::string path = dir + "/out.ply";
  {
    auto s = streamWith(path, 3, 0, 2);
    ASSERT_TRUE(s);
    expectRefused(s->finish(), path, "2 of 3 vertices and 0 of 0 faces were added");
    EXPECT_TRUE(folderListing(dir).empty());  // at once, not only when the stream goes
  }
  {
    auto s = streamWith(path, 3, 1, 3);
    ASSERT_TRUE(s);
    expectRefused(s->finish(), path, "3 of 3 vertices and 0 of 1 faces were added");
  }
  {
    auto s = streamWith(path, 2, 0, 2);
    ASSERT_TRUE(s);
    expectRefused(addVertices(*s, 1), path, "vertex 2: more than the 2 declared");
    // The first error sticks: finish() reports it and writes nothing.
    expectRefused(s->finish(), path, "vertex 2: more than the 2 declared");
  }
  {
    auto s = streamWith(path, 3, 1, 3);
    ASSERT_TRUE(s);
    ASSERT_TRUE(s->addFace({0, 1, 2}, 0).isOk());
    expectRefused(s->addFace({0, 1, 2}, 0), path, "face 1: more than the 1 declared");
    expectSpent(*s, dir);
  }
}

TEST(FusedPlyStream, DestroyedWithoutFinishLeavesTheOutputAlone) {
  const std::string dir = testing::scratchDir();
  const std::string path = dir + "/out.ply";
  {
    auto s = streamWith(path, 3, 0, 3);
    ASSERT_TRUE(s);
    const auto names = folderListing(dir);
    ASSERT_EQ(names.size(), 1u);  // the temporary file, beside the output
    EXPECT_EQ(names[0].rfind(".out.ply.tmp.", 0), 0u) << names[0];
  }
  EXPECT_TRUE(folderListing(dir).empty());

  // An existing output is neither replaced nor removed.
  ASSERT_TRUE(writeFileAtomically(path, "earlier run").isOk());
  ASSERT_TRUE(streamWith(path, 3, 0, 3));
  EXPECT_EQ(folderListing(dir), std::vector<std::string>{"out.ply"});
  EXPECT_EQ(slurp(path), "earlier run");
}

TEST(FusedPlyStream, TwoStreamsOfOnePathKeepApart) {
  // Each has a temporary file of its own: the one abandoned takes nothing of the other's.
  const std::string dir = testing::scratchDir();
  const std::string path = dir + "/out.ply";
  auto first = streamWith(path, 2, 0, 2);
  auto second = streamWith(path, 1, 0, 1);
  ASSERT_TRUE(first && second);
  EXPECT_EQ(folderListing(dir).size(), 2u);
  first.reset();
  ASSERT_TRUE(second->finish().isOk());
  EXPECT_EQ(folderListing(dir), std::vector<std::string>{"out.ply"});
  auto back = readPly(path);
  ASSERT_TRUE(back.isOk()) << back.status().message();
  EXPECT_EQ(back->vertexCount(), 1u);
}

TEST(FusedPlyStream, FaceIndexOutOfRangeIsRefused) {
  const std::string dir = testing::scratchDir();
  const std::string path = dir + "/out.ply";
  auto s = streamWith(path, 3, 1, 3);
  ASSERT_TRUE(s);
  expectRefused(s->addFace({0, 3, 1}, 0), path, "face 0: vertex index 3 out of range (3 vertices)");
  expectSpent(*s, dir);
}

TEST(FusedPlyStream, VertexAfterFaceIsRefused) {
  const std::string dir = testing::scratchDir();
  const std::string path = dir + "/out.ply";
  auto s = streamWith(path, 3, 1, 3);
  ASSERT_TRUE(s);
  ASSERT_TRUE(s->addFace({0, 1, 2}, -1).isOk());
  expectRefused(addVertices(*s, 1), path, "vertex 3 after a face");
  expectSpent(*s, dir);
}

TEST(FusedPlyStream, FaceBeforeTheLastVertexIsRefused) {
  const std::string path = testing::scratchDir() + "/out.ply";
  auto s = streamWith(path, 3, 1, 2);
  ASSERT_TRUE(s);
  expectRefused(s->addFace({0, 1, 1}, 0), path, "face 0 after only 2 of 3 vertices");
}

TEST(FusedPlyStream, ScanOutOfRangeIsRefused) {
  const std::string path = testing::scratchDir() + "/out.ply";
  const unsigned char row[16] = {};
  auto s = streamWith(path, 1, 1, 0);
  ASSERT_TRUE(s);
  expectRefused(s->addVertex(2, {0, 0, 0}, row, 0), path,
                "vertex 0: scan 2 out of range (2 scans)");
  for (int32_t scan : {2, -2}) {
    auto t = streamWith(path, 1, 1, 1);
    ASSERT_TRUE(t);
    expectRefused(
        t->addFace({0, 0, 0}, scan), path,
        "face 0: scan " + std::to_string(scan) + " out of range (2 scans, -1 for created)");
  }
}

TEST(FusedPlyStream, CreateRefusesWhatItCannotWrite) {
  const std::string dir = testing::scratchDir();
  PlyWriteOptions o;
  expectRefused(FusedPlyStream::create(dir + "/out.ply", {}, 0, 0, o).status(), dir + "/out.ply",
                "at least one input scan");
  // Face indices are PLY int: 2^31 vertices are the most they address.
  expectRefused(openStream(dir + "/out.ply", uint64_t{1} << 32, 1).status(), dir + "/out.ply",
                "more than int face indices can address");
  const Status missing = openStream(dir + "/no_such_folder/out.ply", 1, 0).status();
  EXPECT_EQ(missing.code(), StatusCode::kIoError);
  EXPECT_NE(missing.message().find("no_such_folder/out.ply: cannot create"), std::string::npos)
      << missing.message();
  EXPECT_TRUE(folderListing(dir).empty());
}

}  // namespace
}  // namespace meshfuse
