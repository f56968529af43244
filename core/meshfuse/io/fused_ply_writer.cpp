#include "meshfuse/io/fused_ply_writer.h"
#include "meshfuse/common/huge_pages.h"

#include <algorithm>
#include <bit>
#include <charconv>
#include <cstdio>
#include <cstring>
#include <memory>

namespace meshfuse {

namespace {

struct OutColumn {
  std::string name;        // as written
  std::string input_name;  // as in the inputs
  ScalarType type;
};

void appendLittle(std::string& out, const unsigned char* b, size_t n) {
  if constexpr (std::endian::native == std::endian::little) {
    out.append(reinterpret_cast<const char*>(b), n);
  } else {
    for (size_t i = 0; i < n; ++i) out.push_back(static_cast<char>(b[n - 1 - i]));
  }
}

void appendAscii(std::string& out, ScalarType t, const unsigned char* b) {
  char buf[64];
  std::to_chars_result r;
  switch (t) {
    case ScalarType::kFloat32: {
      float v;
      std::memcpy(&v, b, 4);
      r = std::to_chars(buf, buf + sizeof buf, v);
      break;
    }
    case ScalarType::kFloat64: {
      double v;
      std::memcpy(&v, b, 8);
      r = std::to_chars(buf, buf + sizeof buf, v);
      break;
    }
    default:
      r = std::to_chars(buf, buf + sizeof buf, static_cast<int64_t>(scalarToDouble(t, b)));
      break;
  }
  out.append(buf, r.ptr);
}

// Converts a value from one scalar type to another through double (exact for every widening
// that widerType picks); same types copy the bits.
void convertScalar(ScalarType from, const unsigned char* src, ScalarType to, unsigned char* dst) {
  if (from == to) {
    std::memcpy(dst, src, scalarSize(to));
    return;
  }
  doubleToScalar(to, scalarToDouble(from, src), dst);
}

void appendHeaderStart(std::string& out, const PlyWriteOptions& options) {
  out += "ply\nformat ";
  out += options.ascii ? "ascii" : "binary_little_endian";
  out += " 1.0\ncomment written by meshfuse\n";
  for (const auto& c : options.comments) out += "comment " + c + "\n";
}

class ValueWriter {
 public:
  ValueWriter(std::string& out, bool ascii) : out_(out), ascii_(ascii) {}
  void put(ScalarType t, const unsigned char* b, bool last) {
    if (ascii_) {
      appendAscii(out_, t, b);
      out_ += last ? '\n' : ' ';
    } else {
      appendLittle(out_, b, scalarSize(t));
    }
  }
  void putFace(const int32_t idx[3], const int32_t* scan) {
    const unsigned char three = 3;
    put(ScalarType::kUInt8, &three, false);
    for (int k = 0; k < 3; ++k)
      put(ScalarType::kInt32, reinterpret_cast<const unsigned char*>(&idx[k]), !scan && k == 2);
    if (scan) put(ScalarType::kInt32, reinterpret_cast<const unsigned char*>(scan), true);
  }

 private:
  std::string& out_;
  bool ascii_;
};

}  // namespace

Status writeScanPly(const std::string& path, const ScanMesh& scan, const PlyWriteOptions& options) {
  std::string out;
  appendHeaderStart(out, options);
  out += "element vertex " + std::to_string(scan.vertexCount()) + "\n";
  const char* axis_name[3] = {"x", "y", "z"};
  for (int a = 0; a < 3; ++a)
    out +=
        "property " + std::string(plyTypeName(scan.position_type[a])) + " " + axis_name[a] + "\n";
  for (const auto& c : scan.attributes)
    out += "property " + std::string(plyTypeName(c.type)) + " " + c.name + "\n";
  out += "element face " + std::to_string(scan.triangles.size()) + "\n";
  out += "property list uchar int vertex_indices\nend_header\n";
  ValueWriter w(out, options.ascii);
  unsigned char buf[8];
  for (uint32_t v = 0; v < scan.vertexCount(); ++v) {
    const bool last_axis = scan.attributes.empty();
    for (int a = 0; a < 3; ++a) {
      doubleToScalar(scan.position_type[a], scan.positions[v][a], buf);
      w.put(scan.position_type[a], buf, last_axis && a == 2);
    }
    for (size_t k = 0; k < scan.attributes.size(); ++k)
      w.put(scan.attributes[k].type, scan.attributes[k].at(v), k + 1 == scan.attributes.size());
  }
  for (const Triangle& t : scan.triangles) {
    const int32_t idx[3] = {static_cast<int32_t>(t[0]), static_cast<int32_t>(t[1]),
                            static_cast<int32_t>(t[2])};
    w.putFace(idx, nullptr);
  }
  return writeFileAtomically(path, out);
}

Status writeFusedPly(const std::string& path, const std::vector<ScanMesh>& scans,
                     const std::vector<FusedFace>& faces, const PlyWriteOptions& options,
                     uint64_t* vertices_written) {
  // Referenced vertices, in (scan, source vertex) order.
  std::vector<std::vector<uint32_t>> remap(scans.size());
  for (size_t s = 0; s < scans.size(); ++s) remap[s].assign(scans[s].vertexCount(), kNoIndex);
  for (const FusedFace& f : faces)
    for (uint64_t g : f.v) remap[scanOf(g)][vertexOf(g)] = 0;
  if (options.all_vertices)
    for (auto& m : remap) std::fill(m.begin(), m.end(), 0u);
  uint32_t count = 0;
  for (auto& m : remap)
    for (uint32_t& v : m)
      if (v == 0) v = count++;

  // Columns.
  std::array<ScalarType, 3> pos_type = scans[0].position_type;
  for (const auto& s : scans)
    for (int a = 0; a < 3; ++a) pos_type[a] = widerType(pos_type[a], s.position_type[a]);
  std::vector<OutColumn> cols;
  for (const auto& s : scans)
    for (const auto& a : s.attributes) {
      auto it = std::find_if(cols.begin(), cols.end(),
                             [&](const OutColumn& c) { return c.input_name == a.name; });
      if (it == cols.end()) {
        const bool clash = a.name == "scan_id" || a.name == "source_vertex";
        cols.push_back({clash ? "prior_" + a.name : a.name, a.name, a.type});
      } else {
        it->type = widerType(it->type, a.type);
      }
    }
  // Per scan, which attribute feeds each output column.
  std::vector<std::vector<const AttributeColumn*>> feed(scans.size());
  for (size_t s = 0; s < scans.size(); ++s)
    for (const auto& c : cols) feed[s].push_back(scans[s].attribute(c.input_name));

  std::string out;
  reserveHuge(out, static_cast<size_t>(count) * 32 + faces.size() * 20 + 4096);
  appendHeaderStart(out, options);
  for (size_t s = 0; s < scans.size(); ++s)
    out += "comment input " + std::to_string(s) + " " + scans[s].file + "\n";
  out += "element vertex " + std::to_string(count) + "\n";
  const char* axis_name[3] = {"x", "y", "z"};
  for (int a = 0; a < 3; ++a)
    out += "property " + std::string(plyTypeName(pos_type[a])) + " " + axis_name[a] + "\n";
  for (const auto& c : cols)
    out += "property " + std::string(plyTypeName(c.type)) + " " + c.name + "\n";
  out += "property uint scan_id\nproperty uint source_vertex\n";
  out += "element face " + std::to_string(faces.size()) + "\n";
  out += "property list uchar int vertex_indices\nproperty int scan_id\nend_header\n";

  unsigned char buf[8];
  ValueWriter writer(out, options.ascii);
  auto put = [&](ScalarType t, const unsigned char* b, bool last) { writer.put(t, b, last); };
  const unsigned char zero[8] = {0, 0, 0, 0, 0, 0, 0, 0};
  for (size_t s = 0; s < scans.size(); ++s) {
    const ScanMesh& scan = scans[s];
    for (uint32_t v = 0; v < scan.vertexCount(); ++v) {
      if (remap[s][v] == kNoIndex) continue;
      for (int a = 0; a < 3; ++a) {
        doubleToScalar(pos_type[a], scan.positions[v][a], buf);
        put(pos_type[a], buf, false);
      }
      for (size_t k = 0; k < cols.size(); ++k) {
        const AttributeColumn* src = feed[s][k];
        if (src) {
          convertScalar(src->type, src->at(v), cols[k].type, buf);
          put(cols[k].type, buf, false);
        } else {
          put(cols[k].type, zero, false);
        }
      }
      const uint32_t sid = static_cast<uint32_t>(s);
      put(ScalarType::kUInt32, reinterpret_cast<const unsigned char*>(&sid), false);
      const uint32_t source = scan.sourceIndex(v);
      put(ScalarType::kUInt32, reinterpret_cast<const unsigned char*>(&source), true);
    }
  }
  for (const FusedFace& f : faces) {
    int32_t idx[3];
    for (int k = 0; k < 3; ++k)
      idx[k] = static_cast<int32_t>(remap[scanOf(f.v[k])][vertexOf(f.v[k])]);
    writer.putFace(idx, &f.scan);
  }
  if (vertices_written) *vertices_written = count;
  return writeFileAtomically(path, out);
}

}  // namespace meshfuse
