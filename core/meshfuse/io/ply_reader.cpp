#include "meshfuse/io/ply_reader.h"
#include "meshfuse/common/huge_pages.h"
#include "meshfuse/io/mapped_file.h"

#include <algorithm>
#include <bit>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <memory>

namespace meshfuse {
namespace {

enum class PlyFormat { kAscii, kBinaryLittle, kBinaryBig };

struct PropertyDef {
  std::string name;
  ScalarType type = ScalarType::kFloat32;  // item type for lists
  bool is_list = false;
  ScalarType count_type = ScalarType::kUInt8;
};

struct ElementDef {
  std::string name;
  uint64_t count = 0;
  std::vector<PropertyDef> properties;
  size_t header_line = 0;
};

struct Header {
  PlyFormat format = PlyFormat::kAscii;
  std::vector<ElementDef> elements;
  std::optional<uint64_t> num_cols, num_rows;
  size_t data_offset = 0;  // first byte after end_header's newline
  size_t lines = 0;        // header lines, for ascii line numbers
};

std::vector<std::string_view> splitWords(std::string_view line) {
  std::vector<std::string_view> out;
  size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && (line[i] == ' ' || line[i] == '\t' || line[i] == '\r')) ++i;
    size_t j = i;
    while (j < line.size() && line[j] != ' ' && line[j] != '\t' && line[j] != '\r') ++j;
    if (j > i) out.push_back(line.substr(i, j - i));
    i = j;
  }
  return out;
}

bool parseU64(std::string_view s, uint64_t& v) {
  auto [p, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  return ec == std::errc() && p == s.data() + s.size();
}

Result<Header> parseHeader(std::string_view bytes) {
  Header h;
  size_t pos = 0;
  bool saw_format = false;
  auto fail = [&](const std::string& msg) -> Status {
    return Status::invalid("header line " + std::to_string(h.lines) + ": " + msg);
  };
  while (true) {
    if (pos >= bytes.size()) {
      return Status::invalid(h.lines == 0 ? "empty file, not a PLY file"
                                          : "truncated header (no end_header)");
    }
    size_t eol = bytes.find('\n', pos);
    if (eol == std::string_view::npos) {
      return Status::invalid("truncated header (no end_header)");
    }
    std::string_view line = bytes.substr(pos, eol - pos);
    pos = eol + 1;
    ++h.lines;
    auto words = splitWords(line);
    if (h.lines == 1) {
      if (words.size() != 1 || words[0] != "ply")
        return Status::invalid("not a PLY file (no 'ply' magic)");
      continue;
    }
    if (words.empty()) continue;
    const std::string_view key = words[0];
    if (key == "format") {
      if (words.size() != 3) return fail("malformed format line");
      if (words[1] == "ascii")
        h.format = PlyFormat::kAscii;
      else if (words[1] == "binary_little_endian")
        h.format = PlyFormat::kBinaryLittle;
      else if (words[1] == "binary_big_endian")
        h.format = PlyFormat::kBinaryBig;
      else
        return fail("unknown format '" + std::string(words[1]) + "'");
      if (words[2] != "1.0") return fail("unsupported PLY version '" + std::string(words[2]) + "'");
      saw_format = true;
    } else if (key == "comment") {
    } else if (key == "obj_info") {
      if (words.size() >= 3 && (words[1] == "num_cols" || words[1] == "num_rows")) {
        uint64_t v;
        if (!parseU64(words[2], v)) return fail("bad obj_info " + std::string(words[1]));
        (words[1] == "num_cols" ? h.num_cols : h.num_rows) = v;
      }
    } else if (key == "element") {
      uint64_t count;
      if (words.size() != 3 || !parseU64(words[2], count)) return fail("malformed element line");
      ElementDef e;
      e.name = std::string(words[1]);
      e.count = count;
      e.header_line = h.lines;
      h.elements.push_back(std::move(e));
    } else if (key == "property") {
      if (h.elements.empty()) return fail("property before any element");
      PropertyDef p;
      if (words.size() == 5 && words[1] == "list") {
        auto ct = parsePlyType(words[2]);
        auto it = parsePlyType(words[3]);
        if (!ct || !it) return fail("unknown list type");
        if (isFloating(*ct)) return fail("list count type must be an integer type");
        p.is_list = true;
        p.count_type = *ct;
        p.type = *it;
        p.name = std::string(words[4]);
      } else if (words.size() == 3) {
        auto t = parsePlyType(words[1]);
        if (!t) return fail("unknown property type '" + std::string(words[1]) + "'");
        p.type = *t;
        p.name = std::string(words[2]);
      } else {
        return fail("malformed property line");
      }
      h.elements.back().properties.push_back(std::move(p));
    } else if (key == "end_header") {
      break;
    } else {
      return fail("unknown header keyword '" + std::string(key) + "'");
    }
  }
  if (!saw_format) return Status::invalid("header has no format line");
  h.data_offset = pos;
  return h;
}

// Reads values of one element instance either from an ascii line or from binary bytes.
class ValueSource {
 public:
  ValueSource(std::string_view data, PlyFormat format, size_t first_line,
              const std::function<void(size_t)>& consumed)
      : data_(data), format_(format), line_(first_line), consumed_(consumed) {}

  // Called once per element instance: tells `consumed` (if any), every kConsumedStep bytes,
  // that the bytes before the cursor are no longer needed.
  void progress() {
    if (consumed_ && pos_ - reported_ >= kConsumedStep) {
      reported_ = pos_;
      consumed_(pos_);
    }
  }

  // Ascii: moves to the next non-empty line; false at end of data.
  bool nextLine() {
    while (pos_ < data_.size()) {
      size_t eol = data_.find('\n', pos_);
      if (eol == std::string_view::npos) eol = data_.size();
      cur_ = data_.substr(pos_, eol - pos_);
      pos_ = eol + 1;
      ++line_;
      tok_ = 0;
      skipSpace();
      if (tok_ < cur_.size()) return true;
    }
    return false;
  }
  bool lineExhausted() {
    skipSpace();
    return tok_ >= cur_.size();
  }
  // Ascii: if the next line is a range-grid cell in its usual form - "0", or "1" and a vertex
  // index below `limit` that fits `index_type`, white space around the values allowed - moves
  // past it and returns its count (the index in `index`); otherwise changes nothing and
  // returns -1 (the general path reads the line, and reports what is wrong with it). These
  // lines are most of a Stanford scan's; this reads them without the per-value work.
  int simpleCellLine(ScalarType index_type, uint64_t limit, uint32_t& index) {
    const char* p = data_.data() + pos_;
    const char* const end = data_.data() + data_.size();
    auto blank = [](char c) { return c == ' ' || c == '\t' || c == '\r'; };
    while (p < end && blank(*p)) ++p;
    if (p == end || (*p != '0' && *p != '1')) return -1;
    const int count = *p++ - '0';
    if (p < end && !blank(*p) && *p != '\n') return -1;
    if (count == 1) {
      while (p < end && blank(*p)) ++p;
      const char* digits = p;
      uint64_t v = 0;
      while (p < end && *p >= '0' && *p <= '9' && p - digits < 10) v = v * 10 + (*p++ - '0');
      if (p == digits || (p < end && !blank(*p) && *p != '\n')) return -1;
      if (v >= limit || !fitsInteger(index_type, static_cast<int64_t>(v))) return -1;
      index = static_cast<uint32_t>(v);
    }
    while (p < end && blank(*p)) ++p;
    if (p < end && *p != '\n') return -1;
    pos_ = static_cast<size_t>(p - data_.data()) + 1;
    ++line_;
    return count;
  }
  size_t line() const { return line_; }
  bool atEnd() const { return pos_ >= data_.size(); }
  size_t size() const { return data_.size(); }
  bool binary() const { return format_ != PlyFormat::kAscii; }
  size_t offset() const { return pos_; }
  // After the last element: only white space may follow in ascii.
  bool onlyWhitespaceLeft() const {
    for (size_t i = pos_; i < data_.size(); ++i) {
      char c = data_[i];
      if (c != ' ' && c != '\t' && c != '\r' && c != '\n') return false;
    }
    return true;
  }

  // Reads one scalar of type t. Stores its native-order bytes in out (scalarSize(t) bytes)
  // and returns false on a malformed or missing value; `error` says why.
  bool read(ScalarType t, unsigned char* out, std::string& error) {
    const size_t n = scalarSize(t);
    if (binary()) {
      if (pos_ + n > data_.size()) {
        error = "truncated binary data";
        return false;
      }
      std::memcpy(out, data_.data() + pos_, n);
      pos_ += n;
      if ((format_ == PlyFormat::kBinaryBig) != (std::endian::native == std::endian::big)) {
        for (size_t i = 0; i < n / 2; ++i) std::swap(out[i], out[n - 1 - i]);
      }
      return true;
    }
    const char *b, *e;
    if (!token(b, e, error)) return false;
    bool ok = false;
    switch (t) {
      case ScalarType::kFloat32: {
        float v;
        ok = parseFloating(b, e, v);
        std::memcpy(out, &v, 4);
        break;
      }
      case ScalarType::kFloat64: {
        double v;
        ok = parseFloating(b, e, v);
        std::memcpy(out, &v, 8);
        break;
      }
      default: {
        int64_t v;
        ok = parseInteger(t, b, e, v);
        if (ok) doubleToScalar(t, static_cast<double>(v), out);
        break;
      }
    }
    if (!ok) error = badValue(t, b, e);
    return ok;
  }
  // An integer of type t (a list's count or an index) as int64: read() then the bytes'
  // value, but in ascii straight from the digits (the range grid's cells are most of the
  // bunny scans' lines).
  bool readInteger(ScalarType t, int64_t& v, std::string& error) {
    if (binary() || isFloating(t)) {
      unsigned char buf[8];
      if (!read(t, buf, error)) return false;
      v = static_cast<int64_t>(scalarToDouble(t, buf));
      return true;
    }
    const char *b, *e;
    if (!token(b, e, error)) return false;
    if (parseInteger(t, b, e, v)) return true;
    error = badValue(t, b, e);
    return false;
  }

 private:
  // The next token of the line, [b, e); false (and `error`) if the line has no more.
  bool token(const char*& b, const char*& e, std::string& error) {
    skipSpace();
    if (tok_ >= cur_.size()) {
      error = "too few values on the line";
      return false;
    }
    size_t end = tok_;
    while (end < cur_.size() && cur_[end] != ' ' && cur_[end] != '\t' && cur_[end] != '\r') ++end;
    b = cur_.data() + tok_;
    e = cur_.data() + end;
    tok_ = end;
    return true;
  }
  static std::string badValue(ScalarType t, const char* b, const char* e) {
    return "bad " + std::string(plyTypeName(t)) + " value '" + std::string(b, e) + "'";
  }
  void skipSpace() {
    while (tok_ < cur_.size() && (cur_[tok_] == ' ' || cur_[tok_] == '\t' || cur_[tok_] == '\r'))
      ++tok_;
  }
  // from_chars rejects a leading '+', C's strtod and strtol accept it; a sign after it is
  // malformed ("+-1"), so it is skipped only before a digit or '.'.
  static const char* skipPlus(const char* b, const char* e) {
    if (e - b >= 2 && *b == '+' && (std::isdigit(static_cast<unsigned char>(b[1])) || b[1] == '.'))
      return b + 1;
    return b;
  }
  // The whole token [b, e) as an integer that fits type t.
  static bool parseInteger(ScalarType t, const char* b, const char* e, int64_t& v) {
    auto [p, ec] = std::from_chars(skipPlus(b, e), e, v);
    return ec == std::errc() && p == e && fitsInteger(t, v);
  }
  template <typename F>
  static bool parseFloating(const char* b, const char* e, F& v) {
    b = skipPlus(b, e);
    auto [p, ec] = std::from_chars(b, e, v);
    // Out-of-range decimals come back as result_out_of_range; they are malformed input here.
    return ec == std::errc() && p == e;
  }
  static bool fitsInteger(ScalarType t, int64_t v) {
    switch (t) {
      case ScalarType::kInt8:
        return v >= INT8_MIN && v <= INT8_MAX;
      case ScalarType::kUInt8:
        return v >= 0 && v <= UINT8_MAX;
      case ScalarType::kInt16:
        return v >= INT16_MIN && v <= INT16_MAX;
      case ScalarType::kUInt16:
        return v >= 0 && v <= UINT16_MAX;
      case ScalarType::kInt32:
        return v >= INT32_MIN && v <= INT32_MAX;
      case ScalarType::kUInt32:
        return v >= 0 && v <= UINT32_MAX;
      default:
        return true;
    }
  }

  static constexpr size_t kConsumedStep = size_t{16} << 20;
  std::string_view data_;
  PlyFormat format_;
  size_t pos_ = 0;
  size_t line_;
  std::string_view cur_;
  size_t tok_ = 0;
  const std::function<void(size_t)>& consumed_;
  size_t reported_ = 0;
};

bool isIndexListName(const std::string& n) { return n == "vertex_indices" || n == "vertex_index"; }

class PlyParser {
 public:
  // With a sink, vertices and triangles go to it block by block instead of into `mesh`
  // (which then holds one block at a time), and face properties other than the index list
  // are skipped.
  PlyParser(const Header& h, std::string_view data, ScanMesh& mesh,
            const std::function<void(size_t)>& consumed, const PlyMeshSink* sink = nullptr,
            uint32_t block = 0)
      : h_(h), src_(data, h.format, h.lines, consumed), mesh_(mesh), sink_(sink), block_(block) {}

  Status parse() {
    const ElementDef* vertex = nullptr;
    bool seen_face = false, seen_grid = false;
    for (const auto& e : h_.elements) {
      bool* seen = e.name == "vertex"       ? nullptr
                   : e.name == "face"       ? &seen_face
                   : e.name == "range_grid" ? &seen_grid
                                            : nullptr;
      if ((e.name == "vertex" && vertex) || (seen && *seen))
        return headerError(e, "second '" + e.name + "' element");
      if (e.name == "vertex") vertex = &e;
      if (seen) *seen = true;
      MESHFUSE_RETURN_IF_ERROR(checkCountFits(e));
    }
    if (!vertex) return Status::invalid("no vertex element");
    if (vertex->count >= kNoIndex) return Status::invalid("too many vertices");
    if (sink_ && seen_grid) return Status::invalid("a range_grid is not read block by block");
    vertex_count_ = static_cast<uint32_t>(vertex->count);
    MESHFUSE_RETURN_IF_ERROR(setUpVertexColumns(*vertex));
    bool seen_vertex = false;
    for (const auto& e : h_.elements) {
      if (e.name == "vertex") {
        MESHFUSE_RETURN_IF_ERROR(readVertices(e));
        seen_vertex = true;
      } else if (e.name == "face") {
        MESHFUSE_RETURN_IF_ERROR(readFaces(e, seen_vertex));
      } else if (e.name == "range_grid") {
        MESHFUSE_RETURN_IF_ERROR(readRangeGrid(e));
      } else {
        MESHFUSE_RETURN_IF_ERROR(skipElement(e));
      }
    }
    if (!src_.binary() && !src_.onlyWhitespaceLeft())
      return Status::invalid("line " + std::to_string(src_.line() + 1) +
                             ": data after the last element (counts in the header do not match)");
    if (src_.binary() && !src_.atEnd())
      return Status::invalid("binary data longer than the header's counts (" +
                             std::to_string(src_.offset()) + " of " + std::to_string(src_.size()) +
                             " bytes used)");
    return Status::ok();
  }

 private:
  // For problems of an element as a whole: the header line that declares it.
  static Status headerError(const ElementDef& e, const std::string& msg) {
    return Status::invalid("header line " + std::to_string(e.header_line) + ": " + msg);
  }

  // Every instance takes at least one non-empty line (ascii) or the bytes of its scalars and
  // list counts (binary); a count beyond what the data can hold is refused before any memory
  // is reserved for it.
  Status checkCountFits(const ElementDef& e) const {
    const uint64_t available = src_.size();
    uint64_t per_instance = 1;
    if (src_.binary()) {
      per_instance = 0;
      for (const auto& p : e.properties)
        per_instance += scalarSize(p.is_list ? p.count_type : p.type);
    }
    if (per_instance > 0 && e.count > available / per_instance)
      return headerError(e, "element '" + e.name + "' claims " + std::to_string(e.count) +
                                " entries but the data has only " + std::to_string(available) +
                                " bytes (truncated file?)");
    return Status::ok();
  }

  Status where(const ElementDef& e, uint64_t i, const std::string& msg) {
    if (src_.binary())
      return Status::invalid("element '" + e.name + "' #" + std::to_string(i) + ": " + msg);
    return Status::invalid("line " + std::to_string(src_.line()) + ": " + msg);
  }

  Status startInstance(const ElementDef& e, uint64_t i) {
    if (src_.binary()) return Status::ok();
    if (!src_.nextLine())
      return Status::invalid("truncated: file ends after line " + std::to_string(src_.line()) +
                             ", in element '" + e.name + "' after " + std::to_string(i) + " of " +
                             std::to_string(e.count) + " entries");
    return Status::ok();
  }
  Status endInstance(const ElementDef& e, uint64_t i) {
    if (!src_.binary() && !src_.lineExhausted())
      return where(e, i, "more values than the header's properties");
    return Status::ok();
  }

  Status setUpVertexColumns(const ElementDef& e) {
    for (size_t k = 0; k < e.properties.size(); ++k) {
      const auto& p = e.properties[k];
      int axis = p.name == "x" ? 0 : p.name == "y" ? 1 : p.name == "z" ? 2 : -1;
      if (p.is_list) {
        column_of_.push_back(-1);
        if (axis >= 0) return headerError(e, "vertex property '" + p.name + "' is a list");
        continue;
      }
      if (axis >= 0) {
        if (axis_column_[axis] >= 0) return headerError(e, "duplicate vertex property " + p.name);
        axis_column_[axis] = static_cast<int>(k);
        mesh_.position_type[axis] = p.type;
        column_of_.push_back(-1);
        continue;
      }
      AttributeColumn col;
      col.name = p.name;
      col.type = p.type;
      col.bytes.resize(rows(e) * scalarSize(p.type));
      column_of_.push_back(static_cast<int>(mesh_.attributes.size()));
      mesh_.attributes.push_back(std::move(col));
    }
    for (int a = 0; a < 3; ++a)
      if (axis_column_[a] < 0)
        return headerError(e, std::string("vertex element has no property ") + "xyz"[a]);
    reserveHuge(mesh_.positions, rows(e));
    mesh_.positions.resize(rows(e));
    if (sink_ && sink_->begin) {
      ScanMesh columns;
      columns.file = mesh_.file;
      columns.position_type = mesh_.position_type;
      for (const AttributeColumn& a : mesh_.attributes)
        columns.attributes.push_back({a.name, a.type, {}});
      MESHFUSE_RETURN_IF_ERROR(sink_->begin(columns, vertex_count_));
    }
    return Status::ok();
  }

  // Rows of the vertex columns: every vertex, or a block of them with a sink.
  size_t rows(const ElementDef& e) const {
    return sink_ ? static_cast<size_t>(std::min<uint64_t>(e.count, block_)) : e.count;
  }

  // With a sink: hands it vertices [first, first + n) held in rows 0..n-1 (n < the rows only
  // for the last block, which is then cut to n).
  Status flushVertices(uint64_t first, size_t n) {
    if (n < mesh_.positions.size()) {
      mesh_.positions.resize(n);
      for (AttributeColumn& a : mesh_.attributes) a.bytes.resize(n * scalarSize(a.type));
    }
    return sink_->vertices ? sink_->vertices(static_cast<uint32_t>(first), mesh_) : Status::ok();
  }
  Status flushTriangles() {
    Status st = sink_->triangles ? sink_->triangles(mesh_.triangles) : Status::ok();
    mesh_.triangles.clear();
    return st;
  }

  Status readVertices(const ElementDef& e) {
    unsigned char buf[8];
    std::string err;
    const uint64_t per_block = rows(e);
    for (uint64_t i = 0; i < e.count; ++i) {
      src_.progress();
      MESHFUSE_RETURN_IF_ERROR(startInstance(e, i));
      const uint64_t row = sink_ ? i % per_block : i;
      Vec3& pos = mesh_.positions[row];
      for (size_t k = 0; k < e.properties.size(); ++k) {
        const auto& p = e.properties[k];
        if (p.is_list) {
          MESHFUSE_RETURN_IF_ERROR(skipList(e, i, p));
          continue;
        }
        if (!src_.read(p.type, buf, err)) return where(e, i, err);
        if (column_of_[k] >= 0) {
          auto& col = mesh_.attributes[column_of_[k]];
          std::memcpy(col.bytes.data() + row * scalarSize(p.type), buf, scalarSize(p.type));
        } else {
          const int axis = static_cast<int>(k) == axis_column_[0]   ? 0
                           : static_cast<int>(k) == axis_column_[1] ? 1
                                                                    : 2;
          const double v = scalarToDouble(p.type, buf);
          if (!std::isfinite(v))
            return where(e, i,
                         std::string("vertex ") + std::to_string(i) + " has a" +
                             (std::isnan(v) ? " NaN" : "n infinite") + " coordinate " +
                             "xyz"[axis]);
          pos[axis] = v;
        }
      }
      MESHFUSE_RETURN_IF_ERROR(endInstance(e, i));
      if (sink_ && (row + 1 == per_block || i + 1 == e.count))
        MESHFUSE_RETURN_IF_ERROR(flushVertices(i - row, static_cast<size_t>(row + 1)));
    }
    return Status::ok();
  }

  Status readListCount(const ElementDef& e, uint64_t i, const PropertyDef& p, int64_t& n) {
    std::string err;
    if (!src_.readInteger(p.count_type, n, err)) return where(e, i, err);
    if (n < 0) return where(e, i, "negative list length for '" + p.name + "'");
    return Status::ok();
  }

  Status skipList(const ElementDef& e, uint64_t i, const PropertyDef& p) {
    int64_t n = 0;
    MESHFUSE_RETURN_IF_ERROR(readListCount(e, i, p, n));
    unsigned char buf[8];
    std::string err;
    for (int64_t k = 0; k < n; ++k)
      if (!src_.read(p.type, buf, err)) return where(e, i, err);
    return Status::ok();
  }

  Status skipElement(const ElementDef& e) {
    if (src_.binary() && e.properties.empty()) return Status::ok();  // instances of 0 bytes
    unsigned char buf[8];
    std::string err;
    for (uint64_t i = 0; i < e.count; ++i) {
      src_.progress();
      MESHFUSE_RETURN_IF_ERROR(startInstance(e, i));
      for (const auto& p : e.properties) {
        if (p.is_list) {
          MESHFUSE_RETURN_IF_ERROR(skipList(e, i, p));
        } else if (!src_.read(p.type, buf, err)) {
          return where(e, i, err);
        }
      }
      MESHFUSE_RETURN_IF_ERROR(endInstance(e, i));
    }
    return Status::ok();
  }

  // Reads a list of integer indices into poly_.
  Status readIndexList(const ElementDef& e, uint64_t i, const PropertyDef& p) {
    if (isFloating(p.type)) return where(e, i, "'" + p.name + "' must hold integers");
    int64_t n = 0;
    MESHFUSE_RETURN_IF_ERROR(readListCount(e, i, p, n));
    poly_.clear();
    std::string err;
    for (int64_t k = 0; k < n; ++k) {
      int64_t v;
      if (!src_.readInteger(p.type, v, err)) return where(e, i, err);
      if (v < 0 || v >= static_cast<int64_t>(vertex_count_))
        return where(e, i,
                     "vertex index " + std::to_string(v) + " out of range (" +
                         std::to_string(vertex_count_) + " vertices)");
      poly_.push_back(static_cast<uint32_t>(v));
    }
    return Status::ok();
  }

  Status readFaces(const ElementDef& e, bool seen_vertex) {
    int list = -1;
    for (size_t k = 0; k < e.properties.size(); ++k)
      if (e.properties[k].is_list && isIndexListName(e.properties[k].name))
        list = static_cast<int>(k);
    if (list < 0) return headerError(e, "face element has no vertex_indices list");
    if (!seen_vertex) return headerError(e, "face element comes before the vertex element");
    if (sink_)
      mesh_.triangles.reserve(size_t{block_} + 256);
    else
      reserveHuge(mesh_.triangles, mesh_.triangles.size() + e.count);
    // Scalar face properties become face attribute columns (not with a sink).
    std::vector<int> column(e.properties.size(), -1);
    for (size_t k = 0; k < e.properties.size(); ++k) {
      if (e.properties[k].is_list || sink_) continue;
      column[k] = static_cast<int>(mesh_.face_attributes.size());
      mesh_.face_attributes.push_back({e.properties[k].name, e.properties[k].type, {}});
      // (A triangle a face; polygons fan into more and grow the column.)
      mesh_.face_attributes.back().bytes.reserve(e.count * scalarSize(e.properties[k].type));
    }
    unsigned char buf[8];
    std::vector<unsigned char> values;
    std::string err;
    for (uint64_t i = 0; i < e.count; ++i) {
      src_.progress();
      MESHFUSE_RETURN_IF_ERROR(startInstance(e, i));
      values.clear();
      for (size_t k = 0; k < e.properties.size(); ++k) {
        const auto& p = e.properties[k];
        if (static_cast<int>(k) == list) {
          MESHFUSE_RETURN_IF_ERROR(readIndexList(e, i, p));
        } else if (p.is_list) {
          MESHFUSE_RETURN_IF_ERROR(skipList(e, i, p));
        } else {
          if (!src_.read(p.type, buf, err)) return where(e, i, err);
          values.insert(values.end(), buf, buf + scalarSize(p.type));
        }
      }
      MESHFUSE_RETURN_IF_ERROR(endInstance(e, i));
      const size_t added = addPolygon();
      if (sink_) {
        if (mesh_.triangles.size() >= block_) MESHFUSE_RETURN_IF_ERROR(flushTriangles());
        continue;
      }
      for (size_t k = 0, off = 0; k < e.properties.size(); ++k) {
        if (column[k] < 0) continue;
        auto& col = mesh_.face_attributes[column[k]];
        const size_t n = scalarSize(col.type);
        for (size_t t = 0; t < added; ++t)
          col.bytes.insert(col.bytes.end(), values.begin() + off, values.begin() + off + n);
        off += n;
      }
    }
    if (sink_ && !mesh_.triangles.empty()) MESHFUSE_RETURN_IF_ERROR(flushTriangles());
    return Status::ok();
  }

  // Fan triangulation (v0, vk, vk+1); triangles that repeat a vertex are dropped and counted.
  // Returns the number of triangles added.
  size_t addPolygon() {
    if (poly_.size() < 3) {
      ++mesh_.dropped_degenerate_faces;
      return 0;
    }
    size_t added = 0;
    for (size_t k = 1; k + 1 < poly_.size(); ++k) {
      Triangle t{poly_[0], poly_[k], poly_[k + 1]};
      if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2]) {
        ++mesh_.dropped_degenerate_faces;
        continue;
      }
      mesh_.triangles.push_back(t);
      ++added;
    }
    return added;
  }

  Status readRangeGrid(const ElementDef& e) {
    if (!h_.num_cols || !h_.num_rows)
      return headerError(e, "range_grid without obj_info num_cols and num_rows");
    // Checked before the product, which could overflow.
    if (*h_.num_cols > 1u << 20 || *h_.num_rows > 1u << 20)
      return headerError(e, "range_grid dimensions too large");
    if (*h_.num_cols * *h_.num_rows != e.count)
      return headerError(
          e, "range_grid has " + std::to_string(e.count) +
                 " cells but num_cols x num_rows = " + std::to_string(*h_.num_cols * *h_.num_rows));
    if (e.properties.size() != 1 || !e.properties[0].is_list)
      return headerError(e, "range_grid must have exactly one list property");
    RangeGrid g;
    g.cols = static_cast<uint32_t>(*h_.num_cols);
    g.rows = static_cast<uint32_t>(*h_.num_rows);
    g.cell_vertex.assign(e.count, kNoIndex);
    std::vector<uint8_t> used(mesh_.positions.size(), 0);
    // Cell i holds vertex v (by either path below).
    auto place = [&](uint64_t i, uint32_t v) {
      if (used[v])
        return where(e, i, "vertex " + std::to_string(v) + " is in two range_grid cells");
      used[v] = 1;
      g.cell_vertex[i] = v;
      return Status::ok();
    };
    const bool ascii = !src_.binary() && !isFloating(e.properties[0].type);
    for (uint64_t i = 0; i < e.count; ++i) {
      src_.progress();
      uint32_t v = 0;
      const int simple =
          ascii ? src_.simpleCellLine(e.properties[0].type, mesh_.positions.size(), v) : -1;
      if (simple == 0) continue;
      if (simple == 1) {
        MESHFUSE_RETURN_IF_ERROR(place(i, v));
        continue;
      }
      MESHFUSE_RETURN_IF_ERROR(startInstance(e, i));
      MESHFUSE_RETURN_IF_ERROR(readIndexList(e, i, e.properties[0]));
      if (poly_.size() > 1) return where(e, i, "range_grid cell holds more than one vertex");
      if (poly_.size() == 1) MESHFUSE_RETURN_IF_ERROR(place(i, poly_[0]));
      MESHFUSE_RETURN_IF_ERROR(endInstance(e, i));
    }
    mesh_.grid = std::move(g);
    return Status::ok();
  }

  const Header& h_;
  ValueSource src_;
  ScanMesh& mesh_;
  const PlyMeshSink* sink_ = nullptr;
  uint32_t block_ = 0;
  uint32_t vertex_count_ = 0;
  int axis_column_[3] = {-1, -1, -1};
  std::vector<int> column_of_;  // per vertex property: attribute index, or -1
  std::vector<uint32_t> poly_;
};

}  // namespace

Result<std::string> readWholeFile(const std::string& path) {
  std::unique_ptr<FILE, int (*)(FILE*)> f(std::fopen(path.c_str(), "rb"), &std::fclose);
  if (!f) return Status::notFound(path + ": cannot open: " + std::strerror(errno));
  // One read of the size the file has now, then whatever it grew by meanwhile.
  std::string data;
  if (std::fseek(f.get(), 0, SEEK_END) == 0) {
    const long size = std::ftell(f.get());
    std::rewind(f.get());
    if (size > 0) {
      data.resize(static_cast<size_t>(size));
      data.resize(std::fread(data.data(), 1, data.size(), f.get()));
    }
  }
  char buf[1 << 16];
  size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, f.get())) > 0) data.append(buf, n);
  if (std::ferror(f.get())) return Status::ioError(path + ": read error: " + std::strerror(errno));
  return data;
}

namespace {

// Parses `bytes` into `mesh` (named `file`), or with a sink into it block by block (see
// PlyParser); failures name the file.
Status parseInto(std::string_view bytes, const std::string& file,
                 const std::function<void(size_t)>& consumed, ScanMesh& mesh,
                 const PlyMeshSink* sink = nullptr, uint32_t block = 0) {
  auto header = parseHeader(bytes);
  if (!header.isOk()) return header.status().withContext(file);
  mesh.file = file;
  const size_t base = header->data_offset;
  const std::function<void(size_t)> data_consumed =
      consumed ? std::function<void(size_t)>([&](size_t at) { consumed(base + at); })
               : std::function<void(size_t)>();
  PlyParser parser(*header, bytes.substr(base), mesh, data_consumed, sink, block);
  Status st = parser.parse();
  if (!st.isOk()) return st.withContext(file);
  return Status::ok();
}

}  // namespace

Result<ScanMesh> parsePly(std::string_view bytes, const std::string& file,
                          const std::function<void(size_t)>& consumed) {
  ScanMesh mesh;
  MESHFUSE_RETURN_IF_ERROR(parseInto(bytes, file, consumed, mesh));
  return mesh;
}

namespace {

// A file of at least this size is mapped rather than read into memory, and the pages parsed
// are given back as the parse goes: memory for the parsed scan only, not for its bytes too (a
// 10 M-triangle binary PLY is 360 MB).
constexpr size_t kMapAbove = size_t{64} << 20;

// Calls parse(bytes, consumed) on the file's bytes: mapped if it has at least map_above of
// them (consumed gives the parsed pages back), else read whole (consumed empty).
Status withFileBytes(
    const std::string& path, size_t map_above,
    const std::function<Status(std::string_view, const std::function<void(size_t)>&)>& parse) {
  {
    // (A file truncated by another process while it is mapped would end the run with SIGBUS;
    // the scans a fusion reads are not being written.)
    MappedFile mapped;
    if (mapped.map(path, std::max<size_t>(map_above, 1), MappedFile::Access::kSequential).isOk() &&
        mapped.mapped())
      return parse(mapped.bytes(), [&](size_t at) { mapped.releaseBefore(at); });
  }
  auto data = readWholeFile(path);
  if (!data.isOk()) return data.status();
  return parse(*data, {});
}

}  // namespace

Result<ScanMesh> readPly(const std::string& path) {
  ScanMesh mesh;
  MESHFUSE_RETURN_IF_ERROR(withFileBytes(
      path, kMapAbove, [&](std::string_view bytes, const std::function<void(size_t)>& consumed) {
        return parseInto(bytes, path, consumed, mesh);
      }));
  return mesh;
}

bool plyIsPlainMesh(const std::string& path) {
  std::unique_ptr<FILE, int (*)(FILE*)> f(std::fopen(path.c_str(), "rb"), &std::fclose);
  if (!f) return false;
  // The header, up to end_header (headers are short; one of over 1 MiB is not taken).
  std::string head;
  char buf[1 << 14];
  while (head.size() < (size_t{1} << 20) && head.find("end_header") == std::string::npos) {
    const size_t n = std::fread(buf, 1, sizeof buf, f.get());
    if (n == 0) break;
    head.append(buf, n);
  }
  const size_t end = head.find("end_header");
  if (end == std::string::npos) return false;
  const size_t eol = head.find('\n', end);
  auto h = parseHeader(
      std::string_view(head).substr(0, eol == std::string::npos ? head.size() : eol + 1));
  if (!h.isOk()) return false;
  bool faces = false;
  for (const ElementDef& e : h->elements) {
    if (e.name == "range_grid") return false;
    faces |= e.name == "face";
  }
  return faces;
}

Result<uint64_t> streamPly(const std::string& path, const PlyMeshSink& sink, uint32_t block) {
  ScanMesh mesh;  // one block at a time
  MESHFUSE_RETURN_IF_ERROR(withFileBytes(
      path, 0, [&](std::string_view bytes, const std::function<void(size_t)>& consumed) {
        return parseInto(bytes, path, consumed, mesh, &sink, std::max<uint32_t>(block, 1));
      }));
  return mesh.dropped_degenerate_faces;
}

}  // namespace meshfuse
