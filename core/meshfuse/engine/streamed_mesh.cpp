#include "meshfuse/engine/streamed_mesh.h"

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <memory>
#include <vector>

#include "meshfuse/common/radix_sort.h"
#include "meshfuse/fusion/fuse_scans.h"
#include "meshfuse/geometry/triangle_geometry.h"
#include "meshfuse/io/fused_ply_writer.h"
#include "meshfuse/io/mapped_file.h"
#include "meshfuse/mesh/star_check.h"

namespace meshfuse::engine {

namespace {

// A file written once, front to back, then mapped read-only (its pages given back on
// release); removed when it goes.
class SpillFile {
 public:
  explicit SpillFile(std::string path) : path_(std::move(path)) {}
  ~SpillFile() {
    if (file_) std::fclose(file_);
    if (created_) {
      std::error_code ec;
      std::filesystem::remove(path_, ec);
    }
  }
  SpillFile(const SpillFile&) = delete;
  SpillFile& operator=(const SpillFile&) = delete;

  Status create() {
    file_ = std::fopen(path_.c_str(), "wb");
    if (!file_) return Status::ioError(path_ + ": cannot create: " + std::strerror(errno));
    created_ = true;
    std::setvbuf(file_, nullptr, _IOFBF, size_t{4} << 20);
    return Status::ok();
  }
  Status write(const void* p, size_t n) {
    if (n > 0 && std::fwrite(p, 1, n, file_) != n)
      return Status::ioError(path_ + ": cannot write: " + std::strerror(errno));
    return Status::ok();
  }
  bool open() const { return file_ != nullptr; }
  Status map() {
    const bool failed = std::fclose(file_) != 0;
    file_ = nullptr;
    if (failed) return Status::ioError(path_ + ": cannot write: " + std::strerror(errno));
    return mapping_.map(path_);
  }
  const char* data() const { return mapping_.data(); }
  void release() { mapping_.release(); }
  void release(size_t begin, size_t end) { mapping_.release(begin, end); }

 private:
  std::string path_;
  std::FILE* file_ = nullptr;
  bool created_ = false;
  MappedFile mapping_;
};

// Triangles between two releases of the vertex spill's pages while they are read at random.
constexpr uint64_t kReleaseEvery = uint64_t{1} << 20;

}  // namespace

Result<StreamedMesh> ingestStreamedMesh(const MeshReader& read, const std::string& spill_dir,
                                        uint32_t scan_id, const TileLattice& lattice,
                                        const MeshStreamSink& sink, uint32_t window_faces,
                                        uint32_t max_chunk_faces, const ParallelFor& parallel,
                                        double max_input_edge) {
  namespace fs = std::filesystem;
  SpillFile vertex_spill((fs::path(spill_dir) / "mesh-vertices.bin").string());
  SpillFile face_spill((fs::path(spill_dir) / "mesh-faces.bin").string());
  ScanMesh head;  // the columns, no values
  uint32_t vertex_count = 0;
  size_t stride = 0, record = 0;  // attribute bytes, and all bytes, of a vertex record
  std::vector<uint32_t> degree, first_face;
  uint64_t read_triangles = 0, dropped_at_read = 0;  // zero area, or an edge over the cap
  uint32_t faces = 0;
  std::vector<char> buffer;
  auto tick = [&] { return sink.tick ? sink.tick() : Status::ok(); };
  auto positionOf = [&](uint32_t v) {
    Vec3 p;
    std::memcpy(&p.x, vertex_spill.data() + size_t{v} * record, 24);
    return p;
  };

  PlyMeshSink spill;
  spill.begin = [&](const ScanMesh& columns, uint32_t count) {
    head = columns;
    vertex_count = count;
    stride = attributeStride(scanColumns(head));
    record = 24 + stride;
    degree.assign(count, 0);
    first_face.assign(count, kNoIndex);
    MESHFUSE_RETURN_IF_ERROR(vertex_spill.create());
    return face_spill.create();
  };
  spill.vertices = [&](uint32_t, const ScanMesh& block) {
    const size_t n = block.positions.size();
    buffer.resize(n * record);
    char* out = buffer.data();
    for (size_t v = 0; v < n; ++v) {
      std::memcpy(out, &block.positions[v].x, 24);
      out += 24;
      for (const AttributeColumn& a : block.attributes) {
        const size_t bytes = scalarSize(a.type);
        std::memcpy(out, a.at(v), bytes);
        out += bytes;
      }
    }
    return vertex_spill.write(buffer.data(), buffer.size());
  };
  std::vector<Triangle> kept;
  spill.triangles = [&](const std::vector<Triangle>& block) -> Status {
    if (vertex_spill.open()) MESHFUSE_RETURN_IF_ERROR(vertex_spill.map());
    kept.clear();
    for (const Triangle& t : block) {
      if (read_triangles++ % kReleaseEvery == 0) {
        vertex_spill.release();
        MESHFUSE_RETURN_IF_ERROR(tick());
      }
      if (zeroArea(positionOf(t[0]), positionOf(t[1]), positionOf(t[2])) ||
          edgeLongerThan(positionOf(t[0]), positionOf(t[1]), positionOf(t[2]), max_input_edge)) {
        ++dropped_at_read;  // before the repair, as repairForFusion drops them
        continue;
      }
      if (faces == kNoIndex) return Status::invalid(head.file + ": too many triangles");
      for (uint32_t v : t) {
        ++degree[v];
        if (first_face[v] == kNoIndex) first_face[v] = faces;
      }
      kept.push_back(t);
      ++faces;
    }
    return face_spill.write(kept.data(), kept.size() * sizeof(Triangle));
  };
  auto degenerate = read(spill);
  if (!degenerate.isOk()) return degenerate.status();
  std::vector<char>().swap(buffer);
  if (read_triangles == 0)
    return Status::invalid(head.file + ": no triangles (no faces and no range_grid)");
  if (faces == 0) return noTrianglesLeft(head.file, read_triangles);
  if (vertex_spill.open()) MESHFUSE_RETURN_IF_ERROR(vertex_spill.map());
  MESHFUSE_RETURN_IF_ERROR(face_spill.map());
  vertex_spill.release();
  const auto* spilled = reinterpret_cast<const Triangle*>(face_spill.data());

  // The star check, one pass over the spill per range of vertices with kStarCorners corners,
  // in slices whose pages go once visited (on a 40 M-triangle file, ranges of 8 M corners took
  // 16 passes and 4.9 s).
  StreamedMesh out;
  constexpr size_t kSlice = size_t{1} << 20;
  constexpr size_t kStarCorners = size_t{1} << 25;  // 256 MB of wedges
  Status ticked;  // a failed tick skips the passes left, and ends the ingest after the check
  auto slices = [&](const std::function<void(const Triangle*, size_t)>& visit) {
    for (size_t f = 0; f < faces; f += kSlice) {
      const size_t n = std::min<size_t>(kSlice, faces - f);
      visit(spilled + f, n);
      face_spill.release(f * sizeof(Triangle), (f + n) * sizeof(Triangle));
    }
  };
  const StarVerdicts stars = checkStars(
      vertex_count,
      [&](const std::function<void(const Triangle*, size_t)>& visit) {
        if (!ticked.isOk()) return;
        slices(visit);
        ticked = tick();
      },
      kStarCorners, degree.data());
  MESHFUSE_RETURN_IF_ERROR(ticked);

  // The repair (repairInputMesh, of the faces at failed stars only): if it drops faces, the
  // faces of passing stars in file order, then the others in the order taken, go to a second
  // spill, and the degrees and first faces are counted again.
  SpillFile repaired_spill((fs::path(spill_dir) / "mesh-faces-repaired.bin").string());
  uint64_t refused = 0;
  if (stars.failed_count > 0) {
    std::vector<Triangle> contested;
    slices([&](const Triangle* block, size_t n) {
      for (size_t f = 0; f < n; ++f)
        if (stars.atFailed(block[f])) contested.push_back(block[f]);
    });
    // (Positions are asked in ascending vertex order: the pages behind go as it passes.)
    uint64_t asked = 0;
    const ContestedFaces taken = acceptContested(contested, [&](uint32_t v) {
      if (++asked % 16384 == 0) vertex_spill.release(0, size_t{v} * record);
      return positionOf(v);
    });
    vertex_spill.release();
    if (taken.reordered) {
      MESHFUSE_RETURN_IF_ERROR(repaired_spill.create());
      refused = contested.size() - taken.taken.size();
      std::vector<Triangle>().swap(contested);
      degree.assign(vertex_count, 0);
      first_face.assign(vertex_count, kNoIndex);
      uint32_t placed = 0;
      auto place = [&](const Triangle& t) {
        for (uint32_t v : t) {
          ++degree[v];
          if (first_face[v] == kNoIndex) first_face[v] = placed;
        }
        kept.push_back(t);
        ++placed;
      };
      Status wrote;
      slices([&](const Triangle* block, size_t n) {
        kept.clear();
        for (size_t f = 0; f < n; ++f)
          if (!stars.atFailed(block[f])) place(block[f]);
        if (wrote.isOk()) wrote = repaired_spill.write(kept.data(), kept.size() * sizeof(Triangle));
      });
      MESHFUSE_RETURN_IF_ERROR(wrote);
      kept.clear();
      for (const Triangle& t : taken.taken) place(t);
      MESHFUSE_RETURN_IF_ERROR(repaired_spill.write(kept.data(), kept.size() * sizeof(Triangle)));
      std::vector<Triangle>().swap(kept);
      MESHFUSE_RETURN_IF_ERROR(repaired_spill.map());
      face_spill.release();
      faces = placed;
      spilled = reinterpret_cast<const Triangle*>(repaired_spill.data());
    }
    MESHFUSE_RETURN_IF_ERROR(tick());
  }
  std::vector<Triangle>().swap(kept);
  SpillFile& final_faces = repaired_spill.data() ? repaired_spill : face_spill;

  // The sample chooseTiling takes of the scan whole: every stride-th face (its stride for the
  // whole is faces / 65536; for a sample of at most 2 x 65536 faces it is 1).
  {
    const uint32_t step = std::max<uint32_t>(1, faces / 65536);
    ScanMesh sample;
    sample.file = head.file;
    for (uint32_t f = 0; f < faces; f += step) {
      const auto base = static_cast<uint32_t>(sample.positions.size());
      for (uint32_t v : spilled[f]) sample.positions.push_back(positionOf(v));
      sample.triangles.push_back({base, base + 1, base + 2});
      if (sample.triangles.size() % 4096 == 0) {  // (the sample touches every page)
        vertex_spill.release();
        final_faces.release();
      }
    }
    vertex_spill.release();
    final_faces.release();
    if (sink.sampled) MESHFUSE_RETURN_IF_ERROR(sink.sampled(sample, step));
  }

  // Window by window: the window's faces, their vertices and the first faces of those. Faces
  // that reach all over the scan (those a repair put last, in the canonical order) touch
  // pages all over both spills: every kReleaseLookups reads at random, the pages go.
  window_faces = std::max<uint32_t>(window_faces, 1);
  constexpr uint32_t kReleaseLookups = 1u << 16;
  uint32_t lookups = 0;
  auto lookedUp = [&](SpillFile& file, size_t behind) {
    if (++lookups % kReleaseLookups == 0) file.release(0, behind);
  };
  std::vector<uint32_t> ids, scratch;
  std::vector<uint32_t> slot(vertex_count, kNoIndex);  // per vertex: its window number
  ScanPiece piece;  // reused: its columns keep their memory from window to window
  uint32_t piece_index = 0;
  for (uint32_t b = 0; b < faces; b += window_faces, ++piece_index) {
    const uint32_t e = static_cast<uint32_t>(std::min<uint64_t>(faces, uint64_t{b} + window_faces));
    ids.clear();
    for (uint32_t f = b; f < e; ++f)
      for (uint32_t v : spilled[f]) {
        ids.push_back(v);
        if (first_face[v] < b) {
          ids.insert(ids.end(), spilled[first_face[v]].begin(), spilled[first_face[v]].end());
          lookedUp(final_faces, size_t{b} * sizeof(Triangle));
        }
      }
    radixSort(ids, scratch, [](uint32_t v) { return uint64_t{v}; });
    ids.erase(std::unique(ids.begin(), ids.end()), ids.end());
    for (size_t k = 0; k < ids.size(); ++k) slot[ids[k]] = static_cast<uint32_t>(k);
    auto local = [&](uint32_t v) { return slot[v]; };
    piece.index = piece_index;
    piece.first_face = b;
    ScanMesh& m = piece.mesh;
    m.file = head.file;
    m.position_type = head.position_type;
    m.sensor = head.sensor;
    if (m.attributes.size() != head.attributes.size()) m.attributes = head.attributes;
    for (AttributeColumn& a : m.attributes) a.bytes.resize(ids.size() * scalarSize(a.type));
    m.positions.resize(ids.size());
    for (size_t k = 0; k < ids.size(); ++k) {
      const char* r = vertex_spill.data() + size_t{ids[k]} * record;
      lookedUp(vertex_spill, size_t{ids[k]} * record);  // (ids ascend: the pages behind)
      std::memcpy(&m.positions[k].x, r, 24);
      r += 24;
      for (AttributeColumn& a : m.attributes) {
        const size_t bytes = scalarSize(a.type);
        std::memcpy(a.bytes.data() + k * bytes, r, bytes);
        r += bytes;
      }
    }
    m.source_index = ids;
    m.triangles.clear();
    for (uint32_t f = b; f < e; ++f)
      m.triangles.push_back({local(spilled[f][0]), local(spilled[f][1]), local(spilled[f][2])});
    piece.vertex = ids;
    piece.degree.resize(ids.size());
    piece.first_face_of.resize(ids.size());
    for (size_t k = 0; k < ids.size(); ++k) {
      piece.degree[k] = degree[ids[k]];
      Triangle t{kNoIndex, kNoIndex, kNoIndex};
      if (first_face[ids[k]] != kNoIndex) {
        if (first_face[ids[k]] < b) lookedUp(final_faces, size_t{b} * sizeof(Triangle));
        const Triangle& g = spilled[first_face[ids[k]]];
        const Triangle l{local(g[0]), local(g[1]), local(g[2])};  // kNoIndex: not in the window
        if (l[0] != kNoIndex && l[1] != kNoIndex && l[2] != kNoIndex) t = l;
      }
      piece.first_face_of[k] = t;
    }
    MESHFUSE_RETURN_IF_ERROR(
        bucketPiece(piece, scan_id, lattice, sink.emit, max_chunk_faces, parallel));
    for (uint32_t v : ids) slot[v] = kNoIndex;
    vertex_spill.release();
    final_faces.release();
    MESHFUSE_RETURN_IF_ERROR(tick());
  }
  static_cast<ScanColumns&>(out.info) = scanColumns(head);
  out.info.vertices = vertex_count;
  out.info.triangles = faces;
  out.info.repaired_dropped = dropped_at_read + *degenerate + refused;
  out.info.sensor = head.sensor;
  return out;
}

}  // namespace meshfuse::engine
