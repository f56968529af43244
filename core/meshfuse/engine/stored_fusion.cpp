#include "meshfuse/engine/stored_fusion.h"

#include <algorithm>
#include <bit>
#include <chrono>
#include <cinttypes>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <future>
#include <list>
#include <map>
#include <mutex>
#include <unordered_map>

#include "meshfuse/common/allocator.h"
#include "meshfuse/common/radix_sort.h"
#include "meshfuse/common/seconds.h"
#include "meshfuse/engine/tile_fuser.h"
#include "meshfuse/fusion/fuse_scans.h"
#include "meshfuse/io/ptx_spill.h"
#include "meshfuse/store/tile_store.h"

namespace meshfuse {

namespace {

using engine::ScanInfo;
using engine::TileChunks;

// Doubles as hex floats: exact, and readable in a dump of the meta family.
std::string hexDouble(double d) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%a", d);
  return buf;
}

Result<std::vector<double>> parseDoubles(const std::string& text, size_t n, const std::string& what) {
  std::vector<double> out;
  const char* p = text.c_str();
  for (size_t i = 0; i < n; ++i) {
    char* end = nullptr;
    const double d = std::strtod(p, &end);
    if (end == p) return Status::invalid(what + ": not " + std::to_string(n) + " numbers");
    out.push_back(d);
    p = end;
  }
  return out;
}

std::string ingestedKey(size_t file) { return "ingested/" + std::to_string(file); }
std::string tileReachKey(size_t file) { return "tile_reach/" + std::to_string(file); }

// Keeps in `into` the larger reach of each tile of `reach`.
void keepLargest(const std::map<uint64_t, double>& reach, std::map<uint64_t, double>& into) {
  for (const auto& [m, r] : reach) {
    double& to = into[m];
    to = std::max(to, r);
  }
}

constexpr const char* kTilingKey = "tiling";
constexpr const char* kTilesKey = "tiles";

// Decoded tile inputs, shared by the workers, least recently used dropped past a byte budget.
class TileCache {
 public:
  TileCache(TileStore& store, size_t budget) : store_(store), budget_(budget) {}

  Result<TileChunks> get(uint64_t morton) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      auto it = map_.find(morton);
      if (it != map_.end()) {
        lru_.splice(lru_.begin(), lru_, it->second.pos);
        return it->second.chunks;
      }
    }
    auto loaded = store_.inputs(morton);
    if (!loaded.isOk()) return loaded.status();
    size_t bytes = 0;
    std::vector<engine::LoadedChunk> prepared;
    for (TileInput& in : *loaded) {
      auto c = engine::prepareChunk(std::move(in));
      if (!c.isOk()) return c.status().withContext(store_.dir() + ": tile " + std::to_string(morton));
      bytes += c->bytes();
      prepared.push_back(std::move(*c));
    }
    auto chunks = std::make_shared<const std::vector<engine::LoadedChunk>>(std::move(prepared));
    std::lock_guard<std::mutex> lock(mutex_);
    bytes_read_ += bytes;
    if (map_.count(morton)) return chunks;
    lru_.push_front(morton);
    map_[morton] = {chunks, lru_.begin(), bytes};
    used_ += bytes;
    while (used_ > budget_ && lru_.size() > 1) {
      auto last = map_.find(lru_.back());
      used_ -= last->second.bytes;
      map_.erase(last);
      lru_.pop_back();
    }
    return chunks;
  }
  uint64_t bytesRead() {
    std::lock_guard<std::mutex> lock(mutex_);
    return bytes_read_;
  }

 private:
  struct Entry {
    TileChunks chunks;
    std::list<uint64_t>::iterator pos;
    size_t bytes = 0;
  };
  TileStore& store_;
  size_t budget_, used_ = 0;
  uint64_t bytes_read_ = 0;
  std::mutex mutex_;
  std::list<uint64_t> lru_;
  std::unordered_map<uint64_t, Entry> map_;
};

constexpr size_t kCacheBytes = size_t{384} << 20;

uint64_t folderBytes(const std::string& dir) {
  namespace fs = std::filesystem;
  uint64_t total = 0;
  std::error_code ec;
  for (fs::recursive_directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec))
    if (it->is_regular_file(ec)) total += it->file_size(ec);
  return total;
}

// Used vertices per scan as bits, with ranks: the output numbers vertices by (scan, vertex) as
// the in-core writer does, without a table of every vertex.
class UsedVertices {
 public:
  explicit UsedVertices(const std::vector<ScanInfo>& scans) {
    for (const ScanInfo& s : scans) bits_.emplace_back((size_t{s.vertices} + 63) / 64, 0);
  }
  bool mark(uint64_t gid) {
    const uint32_t s = scanOf(gid), v = vertexOf(gid);
    if (s >= bits_.size() || v / 64 >= bits_[s].size()) return false;
    bits_[s][v / 64] |= uint64_t{1} << (v % 64);
    return true;
  }
  bool used(uint64_t gid) const {
    const uint32_t s = scanOf(gid), v = vertexOf(gid);
    return s < bits_.size() && v / 64 < bits_[s].size() && (bits_[s][v / 64] >> (v % 64)) & 1;
  }
  // After every mark: prefix counts.
  uint64_t finish() {
    uint64_t count = 0;
    for (size_t s = 0; s < bits_.size(); ++s) {
      auto& r = rank_.emplace_back(bits_[s].size());
      for (size_t w = 0; w < bits_[s].size(); ++w) {
        r[w] = count;
        count += static_cast<uint64_t>(std::popcount(bits_[s][w]));
      }
    }
    return count;
  }
  uint64_t index(uint64_t gid) const {
    const uint32_t s = scanOf(gid), v = vertexOf(gid);
    const uint64_t below = bits_[s][v / 64] & ((uint64_t{1} << (v % 64)) - 1);
    return rank_[s][v / 64] + static_cast<uint64_t>(std::popcount(below));
  }

 private:
  std::vector<std::vector<uint64_t>> bits_, rank_;
};

std::vector<ScanColumns> columnsOf(const std::vector<ScanInfo>& scans) {
  return {scans.begin(), scans.end()};
}

// One tile's faces as a PLY of their own: the vertices they use, numbered by id.
Status writeTileFile(TileStore& store, const std::vector<ScanInfo>& scans, uint64_t morton,
                     const TileResult& result, const StoredOutput& output) {
  // The corners sorted by vertex id (one radix sort) number the vertices and the corners.
  struct Corner {
    uint64_t gid;
    uint64_t at;  // face * 3 + corner
  };
  std::vector<Corner> corners, scratch;
  corners.reserve(result.faces.size() * 3);
  for (size_t f = 0; f < result.faces.size(); ++f)
    for (size_t k = 0; k < 3; ++k) corners.push_back({result.faces[f].v[k], f * 3 + k});
  radixSort(corners, scratch, [](const Corner& c) { return c.gid; });
  scratch = {};
  std::vector<uint64_t> gids;
  std::vector<uint32_t> index(corners.size());
  for (const Corner& c : corners) {
    if (gids.empty() || gids.back() != c.gid) gids.push_back(c.gid);
    index[c.at] = static_cast<uint32_t>(gids.size() - 1);
  }
  corners = {};
  std::vector<std::string> buffer;
  auto vertices = store.vertices(gids, buffer);
  if (!vertices.isOk()) return vertices.status();
  const TileCoord t = tileOfMorton(morton);
  const std::string path = (std::filesystem::path(output.tiles_dir) /
                            ("tile_" + std::to_string(t.x) + "_" + std::to_string(t.y) + "_" +
                             std::to_string(t.z) + ".ply"))
                               .string();
  auto out = FusedPlyStream::create(path, columnsOf(scans), gids.size(), result.faces.size(),
                                    output.ply);
  if (!out.isOk()) return out.status();
  for (const StoredVertex& v : *vertices)
    MESHFUSE_RETURN_IF_ERROR((*out)->addVertex(
        scanOf(v.gid), {v.x, v.y, v.z}, reinterpret_cast<const unsigned char*>(v.attributes.data()),
        v.source));
  for (size_t f = 0; f < result.faces.size(); ++f) {
    const std::array<uint32_t, 3> idx{index[f * 3], index[f * 3 + 1], index[f * 3 + 2]};
    MESHFUSE_RETURN_IF_ERROR((*out)->addFace(idx, result.faces[f].scan));
  }
  return (*out)->finish();
}

}  // namespace

// Faces per tile input record at ingest, and per window of records bucketScan makes at a time:
// the window, its WriteBatch and the memtables it fills are what ingest holds beyond the file.
// With 1 M (the in-memory engine's) a file of 10 M triangles peaked at 1,124 MiB on 1 thread,
// with 256 k at 808 MiB, as fast (2026-12-21, README "Performance").
constexpr uint32_t kIngestChunkFaces = 1u << 18;
// Faces a streamed mesh buckets at a time (engine::ingestStreamedMesh): a window's faces fall
// into many tiles, a record each. Windows of 1 M faces were no faster on a 40 M-triangle PLY
// (17.5 / 18.4 s against 16.8 / 19.6 s, alternated, 2026-12-22) and held more (up to 791
// against 759 MiB).
constexpr uint32_t kStreamWindowFaces = 1u << 18;

std::string storedJobFingerprint(const std::string& inputs, const FusionOptions& o,
                                 const TiledOptions& t) {
  const QualityOptions& q = o.quality;
  // The number after "job" is the engine's: a store is resumed only by the engine whose tile
  // results it holds (2: merge's blind-gap check, MergeResult::blind_gap; 3: the lattice origin
  // chosen from the data, in meta/tiling; 4: halos widened per side; 5: PTX scans
  // triangulated column by column, in bands, and large ones streamed).
  std::string s = "meshfuse stored job 5\n";
  s += inputs;
  s += "\nmin_gap " + hexDouble(o.min_gap) + " max_gap " + hexDouble(o.max_gap) + " normal " +
       hexDouble(o.normal_angle_deg) + " opposite " + hexDouble(o.opposite_angle_deg) +
       " crease " + hexDouble(o.max_crease_deg) + " rule " +
       std::to_string(static_cast<int>(o.reduce_rule)) + " rings " +
       std::to_string(o.quality_rings);
  s += "\nweights " + hexDouble(q.weights.distance) + " " + hexDouble(q.weights.orientation) + " " +
       hexDouble(q.weights.intensity) + " " + hexDouble(q.weights.area) + " " +
       hexDouble(q.weights.pointedness) + " distance_max " + hexDouble(q.distance_max) +
       " intensity_max " + hexDouble(q.intensity_max) + " area_edge " + hexDouble(q.area_edge);
  if (o.max_input_edge > 0) s += "\nmax_input_edge " + hexDouble(o.max_input_edge);
  s += "\ntile " + hexDouble(t.tile_size) + " target " + std::to_string(t.target_triangles) +
       " halo " + hexDouble(t.halo) + " origin " +
       (t.origin
            ? hexDouble(t.origin->x) + " " + hexDouble(t.origin->y) + " " + hexDouble(t.origin->z)
            : std::string("auto")) +
       "\n";
  return s;
}

Status fuseStored(const StoredInputs& inputs, const FusionOptions& options,
                  const TiledOptions& tiled, const std::string& store_dir,
                  const StoredOutput& output, StoredReport& report, const TileProgress& progress) {
  MESHFUSE_RETURN_IF_ERROR(checkTiledOptions(options, tiled));
  if (inputs.files == 0) return Status::invalid("no inputs");
  auto opened = TileStore::open(store_dir, storedJobFingerprint(inputs.fingerprint, options, tiled),
                                output.store_compression);
  if (!opened.isOk()) return opened.status();
  TileStore& store = **opened;
  report.compression = store.compression();
  bool cancelled = false;
  auto tell = [&](const TiledProgress& p) {
    if (progress && !progress(p)) cancelled = true;
    return !cancelled;
  };

  // Ingest, one input file at a time.
  const auto t_ingest = std::chrono::steady_clock::now();
  engine::TileContext c;
  c.options = options;
  c.tiled = tiled;
  bool have_tiling = false;
  if (auto t = store.meta(kTilingKey); t.isOk()) {
    // "<size> <halo> <origin x> <origin y> <origin z>"
    auto d = parseDoubles(*t, 5, store_dir + ": meta/tiling");
    if (!d.isOk()) return d.status();
    c.lattice = TileLattice((*d)[0], {(*d)[2], (*d)[3], (*d)[4]});
    c.halo = (*d)[1];
    have_tiling = true;
  } else if (t.status().code() != StatusCode::kNotFound) {
    return t.status();
  }
  // Called between files and between tiles (on one thread at a time).
  auto releaseIfAbove = [&] {
    if (tiled.release_memory_above == 0 || residentBytes() <= tiled.release_memory_above) return;
    if (releaseFreeMemory()) ++report.memory_releases;
  };
  TiledProgress state;
  state.phase = "ingest";
  state.total = inputs.files;
  // A file loaded and repaired, ready to bucket.
  struct LoadedFile {
    Status status;
    std::vector<ScanMesh> scans;
    std::vector<ScanInfo> infos;
  };
  // For triangulating (in inputs.load) and bucketing: one arena of tiled.threads threads.
  const ParallelFor parallel = tbbParallelFor(tiled.threads);
  auto loadFile = [&inputs, &parallel, &options](size_t i) {
    LoadedFile f;
    auto scans = inputs.load(i, parallel);
    if (!scans.isOk()) {
      f.status = scans.status();
      return f;
    }
    f.scans = std::move(*scans);
    for (ScanMesh& s : f.scans) {
      const uint64_t dropped = engine::repairForFusion(s, options.max_input_edge);
      if (s.triangles.empty()) {
        f.status = noTrianglesLeft(s.file, dropped);
        return f;
      }
      f.infos.push_back(engine::scanInfo(s, dropped));
    }
    return f;
  };
  auto atLeast = [](const std::string& path, uint64_t bytes) {
    std::error_code ec;
    const uint64_t size = std::filesystem::file_size(path, ec);
    return !ec && size >= bytes;
  };
  // A PTX file large enough to stream, or nullopt.
  auto streamed = [&](size_t i) -> std::optional<StreamedPtxInput> {
    auto p = inputs.ptx ? inputs.ptx(i) : std::nullopt;
    if (!p || !atLeast(p->path, tiled.stream_ptx_bytes)) return std::nullopt;
    return p;
  };
  // A mesh file large enough to stream, or nullopt.
  auto streamedMesh = [&](size_t i) -> std::optional<StreamedMeshInput> {
    auto m = inputs.mesh ? inputs.mesh(i) : std::nullopt;
    if (!m || !atLeast(m->path, tiled.stream_mesh_bytes)) return std::nullopt;
    return m;
  };
  // How file i is ingested (whole, "ptx" or "mesh" streamed) is chosen once and recorded
  // before any of its records: a run stopped within the file and resumed with other
  // --stream-* sizes then writes the same records again, not a second set under other chunk
  // numbers beside them.
  auto modeKey = [](size_t i) { return "ingest_mode/" + std::to_string(i); };
  // The mode, and the streamed input it needs (asked of `inputs` once: a mesh input reads the
  // file's header).
  struct Plan {
    std::string mode;
    std::optional<StreamedPtxInput> ptx;
    std::optional<StreamedMeshInput> mesh;
  };
  auto plannedMode = [&](size_t i) -> Result<Plan> {
    Plan plan;
    auto recorded = store.meta(modeKey(i));
    if (!recorded.isOk() && recorded.status().code() != StatusCode::kNotFound)
      return recorded.status();
    if (recorded.isOk()) {
      plan.mode = *recorded;
      if (plan.mode == "ptx" && inputs.ptx) plan.ptx = inputs.ptx(i);
      if (plan.mode == "mesh" && inputs.mesh) plan.mesh = inputs.mesh(i);
      if ((plan.mode == "ptx" && !plan.ptx) || (plan.mode == "mesh" && !plan.mesh) ||
          (plan.mode != "ptx" && plan.mode != "mesh" && plan.mode != "whole"))
        return Status::invalid(store_dir + ": meta/" + modeKey(i) + " is '" + plan.mode +
                               "', which this input cannot be");
    } else if ((plan.ptx = streamed(i))) {
      plan.mode = "ptx";
    } else if ((plan.mesh = streamedMesh(i))) {
      plan.mode = "mesh";
    } else {
      plan.mode = "whole";
    }
    return plan;
  };
  auto ingestMode = [&](size_t i) -> Result<Plan> {
    auto plan = plannedMode(i);
    if (plan.isOk()) MESHFUSE_RETURN_IF_ERROR(store.putMeta(modeKey(i), plan->mode));
    return plan;
  };
  auto chooseTilingFrom = [&](const std::vector<ScanMesh>& sample, double weight) -> Status {
    // From the first file: other files are taken to cover about the same ground.
    const engine::Tiling t = engine::chooseTiling(sample, options, tiled, weight);
    MESHFUSE_RETURN_IF_ERROR(store.putMeta(
        kTilingKey, hexDouble(t.size) + " " + hexDouble(t.halo) + " " + hexDouble(t.origin.x) +
                        " " + hexDouble(t.origin.y) + " " + hexDouble(t.origin.z)));
    c.lattice = TileLattice(t.size, t.origin);
    c.halo = t.halo;
    have_tiling = true;
    return Status::ok();
  };
  // The reach of every tile of the file being ingested (the tile's largest input reach), and
  // of the files before it; the largest reach of files ingested without a record of theirs.
  std::map<uint64_t, double> file_reach, tile_reach;
  double unlisted_reach = 0;
  // Buckets a scan (or a piece of one) into `batch`, keeping the largest reach, the file's
  // and its tiles'.
  auto addInput = [&](TileStore::IngestBatch& batch, double& reach) {
    return [&batch, &reach, &state, &file_reach](uint64_t m, TileInput&& in) {
      reach = std::max(reach, in.reach);
      double& tile = file_reach[m];
      tile = std::max(tile, in.reach);
      state.bytes += in.faces.size() * tile_store::kFaceRecordBytes +
                     in.vertices.size() * tile_store::kVertexRecordBytes +
                     in.vertex_attributes.size();
      return batch.add(m, in);
    };
  };
  // A PTX file streamed: scan by scan spilled into the store, then triangulated and bucketed
  // band by band.
  auto streamFile = [&](size_t i, const StreamedPtxInput& ptx, TileStore::IngestBatch& batch,
                        double& reach, std::vector<ScanInfo>& infos) -> Status {
    auto reading = PtxReader::open(ptx.path);
    if (!reading.isOk()) return reading.status();
    PtxReader& reader = **reading;
    PtxScanHeader h;
    const std::string spill_path = (std::filesystem::path(store_dir) / "spill.bin").string();
    // A scan without triangles fails the file once the rest has been read, so that a malformed
    // line further on is what is reported, as when the file is loaded whole.
    Status no_triangles;
    while (true) {
      Result<bool> more = reader.nextScan(h);
      if (!more.isOk()) return more.status();
      if (!*more) break;
      auto spill = PtxSpill::write(reader, h, ptx.path, spill_path);
      if (!spill.isOk()) return spill.status();
      if (!no_triangles.isOk()) continue;
      const ScanMesh& head = (*spill)->header();
      const auto scan_id = static_cast<uint32_t>(c.scans.size() + infos.size());
      GridStreamSink sink;
      if (!have_tiling)
        sink.sampled = [&](const ScanMesh& sample, double weight) {
          return chooseTilingFrom({sample}, weight * static_cast<double>(inputs.files - i));
        };
      const auto add = addInput(batch, reach);
      sink.piece = [&](ScanPiece&& piece) {
        piece.mesh.file = head.file;
        MESHFUSE_RETURN_IF_ERROR(
            engine::bucketPiece(piece, scan_id, c.lattice, add, kIngestChunkFaces, parallel));
        releaseIfAbove();  // a long file: the allocator's free pages add up within it
        // Progress (bytes stored) and cancellation within a long file.
        if (!tell(state)) return Status::cancelled("cancelled during ingest");
        return Status::ok();
      };
      RangeGridOptions grid = ptx.grid;
      grid.parallel = parallel;
      auto r = triangulateRangeGridStream(**spill, head.sensor, grid, sink);
      if (!r.isOk()) return r.status();
      if (r->triangles + r->zero_area_dropped == 0) {
        no_triangles = Status::invalid(head.file + ": range grid yields no triangles");
        continue;
      }
      if (r->triangles == 0) {
        no_triangles = Status::invalid(head.file + ": no triangles");
        continue;
      }
      ScanInfo info;
      static_cast<ScanColumns&>(info) = scanColumns(head);
      info.vertices = r->vertices;
      info.triangles = r->triangles;
      info.repaired_dropped = r->zero_area_dropped;
      info.sensor = head.sensor;
      infos.push_back(std::move(info));
    }
    return no_triangles;
  };
  // A mesh file streamed (and repaired, if its stars do not all form one fan).
  auto streamMeshFile = [&](size_t i, const StreamedMeshInput& mesh, TileStore::IngestBatch& batch,
                            double& reach, std::vector<ScanInfo>& infos) -> Status {
    engine::MeshStreamSink sink;
    if (!have_tiling)
      sink.sampled = [&](const ScanMesh& sample, double weight) {
        return chooseTilingFrom({sample}, weight * static_cast<double>(inputs.files - i));
      };
    sink.emit = addInput(batch, reach);
    sink.tick = [&] {
      releaseIfAbove();
      if (!tell(state)) return Status::cancelled("cancelled during ingest");
      return Status::ok();
    };
    auto r = engine::ingestStreamedMesh(mesh.read, store_dir, static_cast<uint32_t>(c.scans.size()),
                                        c.lattice, sink, kStreamWindowFaces, kIngestChunkFaces,
                                        parallel, options.max_input_edge);
    if (!r.isOk()) return r.status();
    infos.push_back(std::move(r->info));
    return Status::ok();
  };
  // With more than one thread, the next file to ingest is loaded on a second thread while
  // this one is bucketed, if this one is small (TiledOptions::load_ahead_triangles): two files
  // in memory at a time instead of one.
  std::future<LoadedFile> ahead;
  size_t ahead_file = inputs.files;
  for (size_t i = 0; i < inputs.files; ++i) {
    if (auto done = store.meta(ingestedKey(i)); done.isOk()) {
      // "<max reach>\n<scan table of this file>"
      const size_t nl = done->find('\n');
      auto reach = parseDoubles(done->substr(0, nl), 1, store_dir + ": meta/" + ingestedKey(i));
      auto table = nl == std::string::npos ? Result<std::vector<ScanInfo>>(Status::invalid(
                                                 store_dir + ": meta/" + ingestedKey(i)))
                                           : engine::decodeScanTable(done->substr(nl + 1));
      if (!reach.isOk()) return reach.status();
      if (!table.isOk()) return table.status().withContext(store_dir + ": meta/" + ingestedKey(i));
      if (auto tiles = store.tileReach(tileReachKey(i)); tiles.isOk()) {
        keepLargest(*tiles, tile_reach);
      } else {
        if (tiles.status().code() != StatusCode::kNotFound) return tiles.status();
        // Ingested by a version that kept no reach per tile: the file's reach counts for all.
        unlisted_reach = std::max(unlisted_reach, (*reach)[0]);
      }
      c.scans.insert(c.scans.end(), table->begin(), table->end());
      ++report.files_resumed;
    } else {
      if (done.status().code() != StatusCode::kNotFound) return done.status();
      double reach = 0;
      file_reach.clear();
      std::vector<ScanInfo> infos;
      auto batch = store.ingest();
      auto plan = ingestMode(i);
      if (!plan.isOk()) return plan.status();
      const std::optional<StreamedPtxInput>& ptx = plan->ptx;
      const std::optional<StreamedMeshInput>& mesh = plan->mesh;
      bool stored = false;
      if (ptx) {
        MESHFUSE_RETURN_IF_ERROR(streamFile(i, *ptx, batch, reach, infos));
        ++report.files_streamed;
        stored = true;
      } else if (mesh) {
        MESHFUSE_RETURN_IF_ERROR(streamMeshFile(i, *mesh, batch, reach, infos));
        ++report.meshes_streamed;
        stored = true;
      }
      if (!stored) {
        LoadedFile file = ahead_file == i ? ahead.get() : loadFile(i);
        if (!file.status.isOk()) return file.status;
        uint64_t triangles = 0;
        for (const ScanMesh& scan : file.scans) triangles += scan.triangles.size();
        if (tiled.threads > 1 && i + 1 < inputs.files && triangles <= tiled.load_ahead_triangles) {
          auto next = store.meta(ingestedKey(i + 1));
          if (!next.isOk() && next.status().code() != StatusCode::kNotFound) return next.status();
          if (!next.isOk()) {
            auto next_plan = plannedMode(i + 1);
            if (!next_plan.isOk()) return next_plan.status();
            if (next_plan->mode == "whole") {
              ahead = std::async(std::launch::async, loadFile, i + 1);
              ahead_file = i + 1;
            }
          }
        }
        const std::vector<ScanMesh>& scans = file.scans;
        if (!have_tiling)
          MESHFUSE_RETURN_IF_ERROR(chooseTilingFrom(scans, static_cast<double>(inputs.files - i)));
        const auto add = addInput(batch, reach);
        for (size_t k = 0; k < scans.size(); ++k) {
          const auto scan_id = static_cast<uint32_t>(c.scans.size() + k);
          MESHFUSE_RETURN_IF_ERROR(
              engine::bucketScan(scans[k], scan_id, c.lattice, add, kIngestChunkFaces, parallel));
        }
        infos = std::move(file.infos);
      }
      MESHFUSE_RETURN_IF_ERROR(batch.flush());
      // The tiles' reach before the mark: a file marked ingested has it.
      MESHFUSE_RETURN_IF_ERROR(store.putTileReach(tileReachKey(i), file_reach));
      MESHFUSE_RETURN_IF_ERROR(
          store.putMeta(ingestedKey(i), hexDouble(reach) + "\n" + engine::encodeScanTable(infos)));
      keepLargest(file_reach, tile_reach);
      c.scans.insert(c.scans.end(), infos.begin(), infos.end());
      ++report.files_ingested;
      releaseIfAbove();
    }
    state.done = i + 1;
    if (!tell(state)) return Status::cancelled("cancelled during ingest");
  }
  if (c.scans.size() < 2) return Status::invalid("need at least two scans");
  {
    std::vector<uint64_t> list;
    if (auto tiles = store.tileList(kTilesKey); tiles.isOk()) {
      list = std::move(*tiles);
    } else {
      if (tiles.status().code() != StatusCode::kNotFound) return tiles.status();
      auto listed = store.inputTiles();
      if (!listed.isOk()) return listed.status();
      list = std::move(*listed);
      MESHFUSE_RETURN_IF_ERROR(store.putScanTable(engine::encodeScanTable(c.scans)));
      MESHFUSE_RETURN_IF_ERROR(store.putTileList(kTilesKey, list));  // ingest complete
    }
    std::vector<double> reach(list.size(), unlisted_reach);
    for (size_t k = 0; k < list.size(); ++k)
      if (auto it = tile_reach.find(list[k]); it != tile_reach.end())
        reach[k] = std::max(reach[k], it->second);
    c.setTiles(std::move(list), std::move(reach));
    report.tiles.max_reach = c.maxReach();
  }
  report.seconds_ingest = secondsSince(t_ingest);
  report.tiles.tile_size = c.lattice.size();
  report.tiles.tile_origin = c.lattice.origin();
  report.tiles.halo = c.halo;
  report.tiles.tiles = c.tiles().size();
  for (const ScanInfo& s : c.scans) report.input_triangles += s.triangles;

  // Tiles not done yet, in Morton order.
  const auto t_tiles = std::chrono::steady_clock::now();
  std::vector<uint64_t> todo;
  for (uint64_t m : c.tiles()) {
    auto done = store.isDone(m);
    if (!done.isOk()) return done.status();
    if (!*done) todo.push_back(m);
  }
  report.tiles_resumed = c.tiles().size() - todo.size();
  TileCache cache(store, kCacheBytes);
  c.load = [&](uint64_t m) { return cache.get(m); };
  state = {};
  state.phase = "tiles";
  state.total = c.tiles().size();
  state.done = state.resumed = report.tiles_resumed;
  state.halo = c.halo;
  state.max_reach = report.tiles.max_reach;
  if (!tell(state)) return Status::cancelled("cancelled; finished tiles are kept in " + store_dir);
  Status write_failure;
  MESHFUSE_RETURN_IF_ERROR(engine::runTiles(
      c, todo, tiled.threads, true,
      [&](uint64_t m, engine::TileOutcome& o) {
        TileResult r{std::move(o.faces), o.runs, o.halo};
        const auto t_put = std::chrono::steady_clock::now();
        write_failure = store.putResult(m, r, o.vertices);
        report.tiles.seconds.store += secondsSince(t_put);
        if (!write_failure.isOk()) return false;
        engine::addTileRuns(report.tiles, m, o);
        ++report.tiles_fused;
        releaseIfAbove();
        ++state.done;
        state.triangles_in += o.owned_inputs;
        state.triangles_out += r.faces.size();
        state.bytes = cache.bytesRead();
        return tell(state);
      },
      &report.tiles));
  MESHFUSE_RETURN_IF_ERROR(write_failure);
  if (cancelled) return Status::cancelled("cancelled; finished tiles are kept in " + store_dir);
  report.seconds_tiles = secondsSince(t_tiles);

  // Output, streamed from the store.
  const auto t_write = std::chrono::steady_clock::now();
  UsedVertices used(c.scans);
  report.inputs.assign(c.scans.size(), {});
  for (size_t s = 0; s < c.scans.size(); ++s) {
    report.inputs[s].file = c.scans[s].file;
    report.inputs[s].vertices = c.scans[s].vertices;
    report.inputs[s].triangles = c.scans[s].triangles;
    report.inputs[s].repaired_dropped = c.scans[s].repaired_dropped;
  }
  MESHFUSE_RETURN_IF_ERROR(store.forEachResult([&](uint64_t, const TileResult& r) {
    report.tiles.tile_runs += r.runs;
    report.tiles.widened += r.runs > 1;
    for (const FusedFace& f : r.faces) {
      for (uint64_t g : f.v)
        if (!used.mark(g))
          return Status::invalid(store_dir + ": a result uses vertex " + std::to_string(g) +
                                 " of no input");
      if (f.scan < 0)
        ++report.tiles.created;
      else if (static_cast<size_t>(f.scan) < c.scans.size())
        ++report.inputs[f.scan].kept;
      else
        return Status::invalid(store_dir + ": a result names scan " + std::to_string(f.scan));
    }
    report.output_faces += r.faces.size();
    return Status::ok();
  }));
  for (InputReport& in : report.inputs) in.deleted = in.triangles - in.kept;
  report.output_vertices = used.finish();
  state = {};
  state.phase = "write";
  state.total = c.tiles().size();
  if (!output.path.empty()) {
    auto out = FusedPlyStream::create(output.path, columnsOf(c.scans), report.output_vertices,
                                      report.output_faces, output.ply);
    if (!out.isOk()) return out.status();
    uint64_t seen = 0;
    MESHFUSE_RETURN_IF_ERROR(store.forEachVertex([&](const StoredVertex& v) {
      if (!used.used(v.gid) || ++seen > report.output_vertices)
        return Status::invalid(store_dir + ": stored vertex " + std::to_string(v.gid) +
                               " is used by no result");
      if (v.attributes.size() != attributeStride(c.scans[scanOf(v.gid)]))
        return Status::invalid(store_dir + ": stored vertex " + std::to_string(v.gid) +
                               " has the wrong number of attribute bytes");
      return (*out)->addVertex(scanOf(v.gid), {v.x, v.y, v.z},
                               reinterpret_cast<const unsigned char*>(v.attributes.data()),
                               v.source);
    }));
    const Status faces = store.forEachResult([&](uint64_t, const TileResult& r) {
      for (const FusedFace& f : r.faces) {
        std::array<uint32_t, 3> idx;
        for (int k = 0; k < 3; ++k) idx[k] = static_cast<uint32_t>(used.index(f.v[k]));
        MESHFUSE_RETURN_IF_ERROR((*out)->addFace(idx, f.scan));
      }
      ++state.done;
      return tell(state) ? Status::ok() : Status::cancelled("cancelled while writing");
    });
    MESHFUSE_RETURN_IF_ERROR(faces);
    MESHFUSE_RETURN_IF_ERROR((*out)->finish());
  }
  if (!output.tiles_dir.empty()) {
    std::error_code ec;
    std::filesystem::create_directories(output.tiles_dir, ec);
    if (ec) return Status::ioError(output.tiles_dir + ": cannot create: " + ec.message());
    // A tile file per thread at a time; the first error in tile order is the one returned.
    MESHFUSE_RETURN_IF_ERROR(store.settleVertices());
    const std::vector<uint64_t>& tiles = c.tiles();
    std::vector<Status> failed(tiles.size());
    std::vector<uint8_t> written(tiles.size(), 0);
    forPieces(parallel, tiles.size(), [&](size_t k) {
      auto r = store.result(tiles[k]);
      if (!r.isOk()) {
        failed[k] = r.status();
      } else if (!r->faces.empty()) {
        failed[k] = writeTileFile(store, c.scans, tiles[k], *r, output);
        written[k] = 1;
      }
    });
    for (const Status& s : failed) MESHFUSE_RETURN_IF_ERROR(s);
    for (uint8_t w : written) report.tile_files += w;
  }
  report.seconds_write = secondsSince(t_write);
  report.store_bytes = folderBytes(store_dir);
  return Status::ok();
}

}  // namespace meshfuse
