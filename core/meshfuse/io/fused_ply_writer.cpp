#include "meshfuse/io/fused_ply_writer.h"

#include <algorithm>
#include <bit>
#include <cassert>
#include <charconv>
#include <cstdio>
#include <cstring>
#include <limits>
#include <memory>
#include <utility>

namespace meshfuse {

namespace {

struct OutColumn {
  std::string name;        // as written
  std::string input_name;  // as in the inputs
  ScalarType type;
};

// Room one value may take: to_chars spells a double in at most 24 characters and an int64 in
// 20, plus the separator.
constexpr size_t kMaxValueChars = 32;

// Copies one scalar's bytes; fixed-size copies, so that the hot loops inline them.
void copyScalar(unsigned char* dst, const unsigned char* src, size_t n) {
  switch (n) {
    case 1:
      *dst = *src;
      return;
    case 2:
      std::memcpy(dst, src, 2);
      return;
    case 4:
      std::memcpy(dst, src, 4);
      return;
    default:
      std::memcpy(dst, src, 8);
      return;
  }
}

// Writes one value at p, which has kMaxValueChars of room: its little-endian bytes, or its
// ascii text and a space (a newline after the last value of a row). Returns the end.
template <bool kAscii>
char* putValue(char* p, ScalarType t, const unsigned char* b, bool last) {
  if constexpr (kAscii) {
    char* const end = p + kMaxValueChars - 1;
    std::to_chars_result r;
    switch (t) {
      case ScalarType::kFloat32: {
        float v;
        std::memcpy(&v, b, 4);
        r = std::to_chars(p, end, v);
        break;
      }
      case ScalarType::kFloat64: {
        double v;
        std::memcpy(&v, b, 8);
        r = std::to_chars(p, end, v);
        break;
      }
      default:
        r = std::to_chars(p, end, static_cast<int64_t>(scalarToDouble(t, b)));
        break;
    }
    assert(r.ec == std::errc());
    *r.ptr = last ? '\n' : ' ';
    return r.ptr + 1;
  } else {
    const size_t n = scalarSize(t);
    if constexpr (std::endian::native == std::endian::little) {
      copyScalar(reinterpret_cast<unsigned char*>(p), b, n);
    } else {
      for (size_t i = 0; i < n; ++i) p[i] = static_cast<char>(b[n - 1 - i]);
    }
    return p + n;
  }
}

// One face row (`list uchar int`, then the face's scan_id unless scan is null); p has
// 5 * kMaxValueChars of room.
template <bool kAscii>
char* putFaceRow(char* p, const int32_t idx[3], const int32_t* scan) {
  const unsigned char three = 3;
  p = putValue<kAscii>(p, ScalarType::kUInt8, &three, false);
  for (int k = 0; k < 3; ++k)
    p = putValue<kAscii>(p, ScalarType::kInt32, reinterpret_cast<const unsigned char*>(&idx[k]),
                         !scan && k == 2);
  if (scan)
    p = putValue<kAscii>(p, ScalarType::kInt32, reinterpret_cast<const unsigned char*>(scan), true);
  return p;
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

// Appends values to a string, for writeScanPly, which builds its whole file in memory.
class ValueWriter {
 public:
  ValueWriter(std::string& out, bool ascii) : out_(out), ascii_(ascii) {}
  void put(ScalarType t, const unsigned char* b, bool last) {
    char* p = room(kMaxValueChars);
    close(ascii_ ? putValue<true>(p, t, b, last) : putValue<false>(p, t, b, last));
  }
  void putFace(const int32_t idx[3]) {
    char* p = room(5 * kMaxValueChars);
    close(ascii_ ? putFaceRow<true>(p, idx, nullptr) : putFaceRow<false>(p, idx, nullptr));
  }

 private:
  char* room(size_t n) {
    const size_t used = out_.size();
    out_.resize(used + n);
    return out_.data() + used;
  }
  void close(char* end) { out_.resize(static_cast<size_t>(end - out_.data())); }

  std::string& out_;
  bool ascii_;
};

// Rows go to the file whenever this much is buffered.
constexpr size_t kFlushBytes = size_t{4} << 20;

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
    w.putFace(idx);
  }
  return writeFileAtomically(path, out);
}

ScanColumns scanColumns(const ScanMesh& scan) {
  ScanColumns c;
  c.file = scan.file;
  c.position_type = scan.position_type;
  for (const AttributeColumn& a : scan.attributes) c.attributes.emplace_back(a.name, a.type);
  return c;
}

size_t attributeStride(const ScanColumns& scan) {
  size_t n = 0;
  for (const auto& a : scan.attributes) n += scalarSize(a.second);
  return n;
}

Result<std::unique_ptr<FusedPlyStream>> FusedPlyStream::create(
    const std::string& path, const std::vector<ScanColumns>& scans, uint64_t vertex_count,
    uint64_t face_count, const PlyWriteOptions& options) {
  if (scans.empty()) return Status::invalid(path + ": a fused PLY needs at least one input scan");
  // Face indices are PLY `int`.
  constexpr uint64_t kMaxVertices = uint64_t{std::numeric_limits<int32_t>::max()} + 1;
  if (face_count > 0 && vertex_count > kMaxVertices)
    return Status::invalid(path + ": " + std::to_string(vertex_count) +
                           " vertices are more than int face indices can address");
  std::unique_ptr<FusedPlyStream> s(new FusedPlyStream(path, options.ascii));
  s->vertex_count_ = vertex_count;
  s->face_count_ = face_count;

  // Columns: positions in the widest type, attributes by name in order of first appearance.
  s->position_type_ = scans[0].position_type;
  for (const auto& scan : scans)
    for (int a = 0; a < 3; ++a)
      s->position_type_[a] = widerType(s->position_type_[a], scan.position_type[a]);
  std::vector<OutColumn> cols;
  for (const auto& scan : scans)
    for (const auto& [name, type] : scan.attributes) {
      auto it = std::find_if(cols.begin(), cols.end(),
                             [&](const OutColumn& c) { return c.input_name == name; });
      if (it == cols.end()) {
        const bool clash = name == "scan_id" || name == "source_vertex";
        cols.push_back({clash ? "prior_" + name : name, name, type});
      } else {
        it->type = widerType(it->type, type);
      }
    }
  for (const auto& c : cols) s->column_types_.push_back(c.type);
  // Per scan, where each output column is in its packed row (the first attribute of that name).
  s->feeds_.resize(scans.size());
  for (size_t i = 0; i < scans.size(); ++i)
    for (const auto& c : cols) {
      ColumnFeed feed;
      size_t offset = 0;
      for (const auto& [name, type] : scans[i].attributes) {
        if (name == c.input_name) {
          feed = {offset, type, true};
          break;
        }
        offset += scalarSize(type);
      }
      s->feeds_[i].push_back(feed);
    }

  // A row never needs more than this; the buffer holds kFlushBytes and one more row.
  s->buffer_.resize(kFlushBytes + (cols.size() + 5) * kMaxValueChars);

  std::string out;
  appendHeaderStart(out, options);
  for (size_t i = 0; i < scans.size(); ++i)
    out += "comment input " + std::to_string(i) + " " + scans[i].file + "\n";
  out += "element vertex " + std::to_string(vertex_count) + "\n";
  const char* axis_name[3] = {"x", "y", "z"};
  for (int a = 0; a < 3; ++a)
    out += "property " + std::string(plyTypeName(s->position_type_[a])) + " " + axis_name[a] + "\n";
  for (const auto& c : cols)
    out += "property " + std::string(plyTypeName(c.type)) + " " + c.name + "\n";
  out += "property uint scan_id\nproperty uint source_vertex\n";
  out += "element face " + std::to_string(face_count) + "\n";
  out += "property list uchar int vertex_indices\nproperty int scan_id\nend_header\n";
  MESHFUSE_RETURN_IF_ERROR(openTemporary(path, s->tmp_path_, s->file_));
  MESHFUSE_RETURN_IF_ERROR(s->write(out.data(), out.size()));
  return s;
}

FusedPlyStream::~FusedPlyStream() {
  if (file_) discardTemporary(tmp_path_, file_);
}

Status FusedPlyStream::fail(Status status) {
  if (error_.isOk()) error_ = std::move(status);
  if (file_) discardTemporary(tmp_path_, file_);
  file_ = nullptr;
  used_ = 0;
  return error_;
}

Status FusedPlyStream::refusal(const std::string& what) {
  return fail(Status::invalid(path_ + ": " + what));
}

Status FusedPlyStream::write(const char* data, size_t n) {
  if (Status st = writeAll(path_, file_, data, n); !st.isOk()) return fail(st);
  return Status::ok();
}

Status FusedPlyStream::flushIfFull() {
  if (used_ < kFlushBytes) return Status::ok();
  const size_t n = std::exchange(used_, 0);
  return write(buffer_.data(), n);
}

template <bool kAscii>
char* FusedPlyStream::putVertexRow(char* p, uint32_t scan, const Vec3& position,
                                   const unsigned char* attributes, uint32_t source_vertex) const {
  unsigned char buf[8];
  for (int a = 0; a < 3; ++a) {
    doubleToScalar(position_type_[a], position[a], buf);
    p = putValue<kAscii>(p, position_type_[a], buf, false);
  }
  const unsigned char zero[8] = {0, 0, 0, 0, 0, 0, 0, 0};
  const std::vector<ColumnFeed>& feed = feeds_[scan];
  for (size_t k = 0; k < column_types_.size(); ++k) {
    if (feed[k].present) {
      convertScalar(feed[k].type, attributes + feed[k].offset, column_types_[k], buf);
      p = putValue<kAscii>(p, column_types_[k], buf, false);
    } else {
      p = putValue<kAscii>(p, column_types_[k], zero, false);
    }
  }
  p = putValue<kAscii>(p, ScalarType::kUInt32, reinterpret_cast<const unsigned char*>(&scan),
                       false);
  return putValue<kAscii>(p, ScalarType::kUInt32,
                          reinterpret_cast<const unsigned char*>(&source_vertex), true);
}

Status FusedPlyStream::addVertex(uint32_t scan, const Vec3& position,
                                 const unsigned char* attributes, uint32_t source_vertex) {
  if (!error_.isOk()) return error_;
  if (finished_) return refusal("vertex after finish()");
  auto row = [&] { return "vertex " + std::to_string(vertices_added_); };
  if (faces_added_ > 0) return refusal(row() + " after a face: all vertices come first");
  if (vertices_added_ == vertex_count_)
    return refusal(row() + ": more than the " + std::to_string(vertex_count_) + " declared");
  if (scan >= feeds_.size())
    return refusal(row() + ": scan " + std::to_string(scan) + " out of range (" +
                   std::to_string(feeds_.size()) + " scans)");
  char* p = buffer_.data() + used_;
  p = ascii_ ? putVertexRow<true>(p, scan, position, attributes, source_vertex)
             : putVertexRow<false>(p, scan, position, attributes, source_vertex);
  used_ = static_cast<size_t>(p - buffer_.data());
  ++vertices_added_;
  return flushIfFull();
}

Status FusedPlyStream::addFace(const std::array<uint32_t, 3>& vertex_indices, int32_t scan) {
  if (!error_.isOk()) return error_;
  if (finished_) return refusal("face after finish()");
  auto row = [&] { return "face " + std::to_string(faces_added_); };
  if (vertices_added_ < vertex_count_)
    return refusal(row() + " after only " + std::to_string(vertices_added_) + " of " +
                   std::to_string(vertex_count_) + " vertices: all vertices come first");
  if (faces_added_ == face_count_)
    return refusal(row() + ": more than the " + std::to_string(face_count_) + " declared");
  for (uint32_t v : vertex_indices)
    if (v >= vertex_count_)
      return refusal(row() + ": vertex index " + std::to_string(v) + " out of range (" +
                     std::to_string(vertex_count_) + " vertices)");
  if (scan < -1 || scan >= static_cast<int64_t>(feeds_.size()))
    return refusal(row() + ": scan " + std::to_string(scan) + " out of range (" +
                   std::to_string(feeds_.size()) + " scans, -1 for created)");
  const int32_t idx[3] = {static_cast<int32_t>(vertex_indices[0]),
                          static_cast<int32_t>(vertex_indices[1]),
                          static_cast<int32_t>(vertex_indices[2])};
  char* p = buffer_.data() + used_;
  p = ascii_ ? putFaceRow<true>(p, idx, &scan) : putFaceRow<false>(p, idx, &scan);
  used_ = static_cast<size_t>(p - buffer_.data());
  ++faces_added_;
  return flushIfFull();
}

Status FusedPlyStream::finish() {
  if (!error_.isOk()) return error_;
  if (finished_) return refusal("finish() called twice");
  if (vertices_added_ != vertex_count_ || faces_added_ != face_count_)
    return refusal(std::to_string(vertices_added_) + " of " + std::to_string(vertex_count_) +
                   " vertices and " + std::to_string(faces_added_) + " of " +
                   std::to_string(face_count_) + " faces were added");
  MESHFUSE_RETURN_IF_ERROR(write(buffer_.data(), std::exchange(used_, 0)));
  std::FILE* f = std::exchange(file_, nullptr);
  if (Status st = commitTemporary(path_, tmp_path_, f); !st.isOk()) return fail(st);
  finished_ = true;
  return Status::ok();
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
  if (vertices_written) *vertices_written = count;

  std::vector<ScanColumns> columns;
  for (const ScanMesh& scan : scans) columns.push_back(scanColumns(scan));
  auto stream = FusedPlyStream::create(path, columns, count, faces.size(), options);
  if (!stream.isOk()) return stream.status();
  FusedPlyStream& out = *stream.value();
  std::vector<unsigned char> row;
  for (size_t s = 0; s < scans.size(); ++s) {
    const ScanMesh& scan = scans[s];
    row.resize(attributeStride(columns[s]));
    for (uint32_t v = 0; v < scan.vertexCount(); ++v) {
      if (remap[s][v] == kNoIndex) continue;
      unsigned char* p = row.data();
      for (const AttributeColumn& a : scan.attributes) {
        const size_t n = scalarSize(a.type);
        copyScalar(p, a.at(v), n);
        p += n;
      }
      MESHFUSE_RETURN_IF_ERROR(out.addVertex(static_cast<uint32_t>(s), scan.positions[v],
                                             row.data(), scan.sourceIndex(v)));
    }
  }
  for (const FusedFace& f : faces) {
    std::array<uint32_t, 3> idx;
    for (int k = 0; k < 3; ++k) idx[k] = remap[scanOf(f.v[k])][vertexOf(f.v[k])];
    MESHFUSE_RETURN_IF_ERROR(out.addFace(idx, f.scan));
  }
  return out.finish();
}

}  // namespace meshfuse
