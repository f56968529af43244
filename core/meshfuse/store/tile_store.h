// The tile store, schema v1 (DESIGN "Data flow", "Tiling rules"): a RocksDB database holding a
// job's input triangles bucketed by tile, the tiles' fused results and their completion marks,
// so a tiled run can work out of core and resume after a stop.
//
// Column families (plus "default", which RocksDB requires and the store leaves empty):
//   meta     "schema_version" -> u32; "fingerprint" -> the caller's job fingerprint (opaque);
//            "scan_table" -> the caller's scan table (opaque); any other key the caller puts
//            (putMeta: the engine's ingest marks and tiling)
//   inputs   [morton u64][scan u32][chunk u32] -> an encoded TileInput (one scan's chunk of a tile)
//   results  [morton u64] -> an encoded TileResult
//   state    [morton u64] -> the tile's state (v1: done), written with its result in one batch
//   vertices [gid u64] -> an encoded StoredVertex (a vertex some result uses), written with
//            that result; a vertex several tiles use is written by each, with the same value
// Keys are big-endian and fixed width, so RocksDB's byte order is Morton order (then scan, then
// chunk). Values are fixed-width little-endian records, compressed by RocksDB with the
// StoreCompression the store is opened with (lz4 by default).
//
// Errors come back as Status naming the store folder and the operation; a value that does not
// decode names its key ("results/0x...").
//
// Thread safety: a TileStore may be used from several threads at once for reads (inputs,
// inputTiles, isDone, result, forEachResult, scanTable, vertices) and putResult: RocksDB's DB is
// thread-safe and every such call is one RocksDB read or one atomic write (and settleVertices'
// flush, done once: call it first when several threads will read vertices). An IngestBatch belongs
// to one thread at a time (several threads may each have their own). Only one TileStore (one
// process) may have a folder open at a time: RocksDB locks it.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "meshfuse/common/status.h"
#include "meshfuse/fusion/fuse_scans.h"

namespace rocksdb {
class DB;
class ColumnFamilyHandle;
class WriteBatch;
}  // namespace rocksdb

namespace meshfuse {

inline constexpr uint32_t kTileStoreSchemaVersion = 1;

// An input face: (scan, index in the scan) and its corners' global vertex ids.
struct TileFaceRecord {
  uint32_t scan = 0, face = 0;
  uint64_t v[3] = {0, 0, 0};
  bool operator==(const TileFaceRecord&) const = default;
};

// An input vertex: global id, position, its point in the source file (ScanMesh::sourceIndex),
// how many faces of its scan use it (after input repair), and the tile owning the first of
// them (its attribute bytes are in TileInput).
struct TileVertexRecord {
  uint64_t gid = 0;
  double x = 0, y = 0, z = 0;
  uint32_t source = 0, degree = 0;
  uint64_t first_tile = 0;
  bool operator==(const TileVertexRecord&) const = default;
};

// One scan's chunk of a tile's inputs. scan and chunk name it in the key (they are not part of
// the value); a tile may get several chunks per scan (e.g. one per ingest pass).
struct TileInput {
  uint32_t scan = 0, chunk = 0;
  // How far the faces' boxes reach beyond the tile's cube (metres, >= 0).
  double reach = 0;
  std::vector<TileFaceRecord> faces;
  std::vector<TileVertexRecord> vertices;
  // attribute_stride bytes per vertex, in vertex order (size = vertices.size() * stride).
  std::vector<uint8_t> vertex_attributes;
  uint32_t attribute_stride = 0;
  bool operator==(const TileInput&) const = default;
};

// A vertex of the output as the vertices family holds it: position, source point and the
// scan's attribute bytes (a view into the caller's or the store's buffer).
struct StoredVertex {
  uint64_t gid = 0;
  double x = 0, y = 0, z = 0;
  uint32_t source = 0;
  std::string_view attributes;
};

// A tile's fused result: the owned faces it keeps, how many fusion runs it took and the halo
// of the last run.
struct TileResult {
  std::vector<FusedFace> faces;
  uint32_t runs = 0;
  double halo = 0;
};

// The schema's keys and records, for the store and for tests that look at the raw database.
namespace tile_store {

inline constexpr const char* kMeta = "meta";
inline constexpr const char* kInputs = "inputs";
inline constexpr const char* kResults = "results";
inline constexpr const char* kState = "state";
inline constexpr const char* kVertices = "vertices";
inline constexpr const char* kSchemaVersionKey = "schema_version";
inline constexpr const char* kFingerprintKey = "fingerprint";
inline constexpr const char* kScanTableKey = "scan_table";
inline constexpr uint32_t kStateDone = 1;

inline constexpr size_t kFaceRecordBytes = 32;    // scan u32, face u32, v u64 x 3
inline constexpr size_t kVertexRecordBytes = 48;  // gid u64, x y z f64, source u32, degree u32,
                                                  // first_tile u64
inline constexpr size_t kFusedFaceBytes = 28;     // v u64 x 3, scan i32
inline constexpr size_t kInputHeaderBytes = 20;   // faces u32, vertices u32, stride u32, reach f64
inline constexpr size_t kResultHeaderBytes = 16;  // faces u32, runs u32, halo f64
inline constexpr size_t kStoredVertexHeaderBytes = 28;  // x y z f64, source u32; then attributes

std::string inputKey(uint64_t morton, uint32_t scan, uint32_t chunk);
std::string tileKey(uint64_t morton);  // results and state
std::string vertexKey(uint64_t gid);
// The parts of a key (of at least 8, resp. exactly 16 bytes; the caller checks the length).
uint64_t keyMorton(std::string_view key);
uint32_t inputKeyScan(std::string_view key);
uint32_t inputKeyChunk(std::string_view key);
// "inputs/0x<morton>/<scan>/<chunk>", "results/0x<morton>"; raw hex if the length is wrong.
std::string keyName(std::string_view family, std::string_view key);

void encodeFace(const TileFaceRecord& f, std::string& out);  // appends
void encodeVertex(const TileVertexRecord& v, std::string& out);
void encodeFusedFace(const FusedFace& f, std::string& out);
TileFaceRecord decodeFace(const char* p);  // reads kFaceRecordBytes
TileVertexRecord decodeVertex(const char* p);
FusedFace decodeFusedFace(const char* p);

// Whole values. encode* fail only when a count does not fit its u32 field.
Result<std::string> encodeInput(const TileInput& input);
Result<TileInput> decodeInput(std::string_view value);  // scan and chunk left 0
Result<std::string> encodeResult(const TileResult& result);
Result<TileResult> decodeResult(std::string_view value);
void encodeStoredVertex(const StoredVertex& v, std::string& out);  // without the gid (the key)
Result<StoredVertex> decodeStoredVertex(std::string_view value);   // gid left 0; views value
std::string encodeU32(uint32_t value);
Result<uint32_t> decodeU32(std::string_view value);

}  // namespace tile_store

// How RocksDB compresses what the store writes from now on (what it wrote before stays
// readable whatever the setting). lz4, the default: on the 10 M hall (scripts/scale-bench.sh
// 10m, 2 threads) ingest takes 4.5-6.0 s against 8.1-9.1 s with zstd, whose store ends a
// third smaller (412 against 617 MiB once closed); none is faster still, its store larger.
enum class StoreCompression : uint8_t { kLz4, kZstd, kNone };
const char* storeCompressionName(StoreCompression c);  // "lz4", "zstd", "none"
std::optional<StoreCompression> parseStoreCompression(std::string_view name);

class TileStore {
 public:
  // Opens the store in dir: creates it (and the folder) if empty, reuses it if it was made with
  // this fingerprint; refuses another schema version or another fingerprint, and a compression
  // this RocksDB was built without.
  static Result<std::unique_ptr<TileStore>> open(
      const std::string& dir, const std::string& fingerprint,
      StoreCompression compression = StoreCompression::kLz4);
  ~TileStore();
  TileStore(const TileStore&) = delete;
  TileStore& operator=(const TileStore&) = delete;

  const std::string& dir() const { return dir_; }
  // The compression RocksDB applies to what the store writes: "lz4", "zstd" or "none".
  const char* compression() const { return compression_; }

  Status putScanTable(const std::string& table);  // synced
  Result<std::string> scanTable();                // kNotFound if none was put
  // Other meta keys (not the schema version or fingerprint). put is synced.
  Status putMeta(const std::string& key, const std::string& value);
  Result<std::string> meta(const std::string& key);  // kNotFound if none was put
  // A list of tiles under another meta key, u64 little-endian each (the engine's tile list).
  Status putTileList(const std::string& key, const std::vector<uint64_t>& tiles);  // synced
  Result<std::vector<uint64_t>> tileList(const std::string& key);  // kNotFound if none was put
  // How far each tile's faces reach beyond its cube, under another meta key: (morton u64,
  // reach f64) little-endian per tile, Morton ascending (the engine's reach per input file).
  Status putTileReach(const std::string& key, const std::map<uint64_t, double>& reach);  // synced
  // kNotFound if none was put; invalid, naming the key, unless the Mortons ascend and every
  // reach is finite and >= 0.
  Result<std::map<uint64_t, double>> tileReach(const std::string& key);

  // Collects input chunks into one RocksDB write batch, written when its size passes
  // flush_bytes and on flush(). Chunks not flushed when the batch is destroyed are dropped.
  // A batch must not outlive its store.
  class IngestBatch {
   public:
    ~IngestBatch();
    IngestBatch(IngestBatch&&) noexcept;
    IngestBatch& operator=(IngestBatch&&) noexcept;
    // Adds (or replaces) the chunk (morton, input.scan, input.chunk).
    Status add(uint64_t morton, const TileInput& input);
    // Writes what is pending and makes every chunk added so far durable. Chunks written
    // before a crash without a flush may be lost (they skip the write-ahead log).
    Status flush();
    uint64_t writes() const { return writes_; }  // batches written so far

   private:
    friend class TileStore;
    IngestBatch(TileStore* store, size_t flush_bytes);
    Status write();
    TileStore* store_;
    size_t flush_bytes_;
    std::unique_ptr<rocksdb::WriteBatch> batch_;
    uint64_t writes_ = 0;
  };
  static constexpr size_t kDefaultFlushBytes = size_t{8} << 20;
  IngestBatch ingest(size_t flush_bytes = kDefaultFlushBytes);

  // All chunks of a tile, in key order (scan, then chunk); empty if it has none.
  Result<std::vector<TileInput>> inputs(uint64_t morton);
  // The tiles holding inputs, ascending.
  Result<std::vector<uint64_t>> inputTiles();

  // Writes the tile's result, its done mark and the vertices its faces use in one synced
  // write batch.
  Status putResult(uint64_t morton, const TileResult& result,
                   const std::vector<StoredVertex>& vertices = {});
  Result<bool> isDone(uint64_t morton);
  Result<TileResult> result(uint64_t morton);  // kNotFound if the tile is not done
  // Every result, in Morton order; stops at the first error fn returns.
  Status forEachResult(const std::function<Status(uint64_t, const TileResult&)>& fn);
  // Every stored vertex, in gid order (the view is valid during the call only).
  Status forEachVertex(const std::function<Status(const StoredVertex&)>& fn);
  // The stored vertices with these gids, in the order given; kNotFound naming the first
  // missing one. The views point into `buffer`.
  Result<std::vector<StoredVertex>> vertices(const std::vector<uint64_t>& gids,
                                             std::vector<std::string>& buffer);
  // Flushes the vertices' memtable if a result was put since the last flush (or the store was
  // opened since): it is a vector, appended to by putResult and sorted only when flushed, so a
  // read of it unflushed would copy and sort it per key. The two reads above call it; call it
  // before reading from several threads, so that none reads while another flushes.
  Status settleVertices();

 private:
  TileStore();
  Status init(const std::string& fingerprint);
  Result<bool> familyEmpty(rocksdb::ColumnFamilyHandle* cf);

  std::string dir_;
  const char* compression_ = "none";
  std::unique_ptr<rocksdb::DB> db_;
  // default, meta, inputs, results, state, vertices
  std::vector<rocksdb::ColumnFamilyHandle*> handles_;
  rocksdb::ColumnFamilyHandle* meta_ = nullptr;
  rocksdb::ColumnFamilyHandle* inputs_ = nullptr;
  rocksdb::ColumnFamilyHandle* results_ = nullptr;
  rocksdb::ColumnFamilyHandle* state_ = nullptr;
  rocksdb::ColumnFamilyHandle* vertices_ = nullptr;
  std::atomic<bool> vertices_unsettled_{true};
};

}  // namespace meshfuse
