#include "meshfuse/store/tile_store.h"

#include <rocksdb/convenience.h>
#include <rocksdb/db.h>
#include <rocksdb/memtablerep.h>
#include <rocksdb/options.h>
#include <rocksdb/write_batch.h>

#include <algorithm>
#include <bit>
#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <limits>

namespace meshfuse {
namespace tile_store {
namespace {

void putLe32(uint32_t v, std::string& out) {
  for (int i = 0; i < 4; ++i) out.push_back(static_cast<char>(static_cast<uint8_t>(v >> (8 * i))));
}
void putLe64(uint64_t v, std::string& out) {
  for (int i = 0; i < 8; ++i) out.push_back(static_cast<char>(static_cast<uint8_t>(v >> (8 * i))));
}
void putBe32(uint32_t v, std::string& out) {
  for (int i = 3; i >= 0; --i) out.push_back(static_cast<char>(static_cast<uint8_t>(v >> (8 * i))));
}
void putBe64(uint64_t v, std::string& out) {
  for (int i = 7; i >= 0; --i) out.push_back(static_cast<char>(static_cast<uint8_t>(v >> (8 * i))));
}
uint8_t byteAt(const char* p, int i) { return static_cast<uint8_t>(p[i]); }
uint32_t getLe32(const char* p) {
  uint32_t v = 0;
  for (int i = 3; i >= 0; --i) v = (v << 8) | byteAt(p, i);
  return v;
}
uint64_t getLe64(const char* p) {
  uint64_t v = 0;
  for (int i = 7; i >= 0; --i) v = (v << 8) | byteAt(p, i);
  return v;
}
uint32_t getBe32(const char* p) {
  uint32_t v = 0;
  for (int i = 0; i < 4; ++i) v = (v << 8) | byteAt(p, i);
  return v;
}
uint64_t getBe64(const char* p) {
  uint64_t v = 0;
  for (int i = 0; i < 8; ++i) v = (v << 8) | byteAt(p, i);
  return v;
}
void putF64(double d, std::string& out) { putLe64(std::bit_cast<uint64_t>(d), out); }
double getF64(const char* p) { return std::bit_cast<double>(getLe64(p)); }

std::string hex64(uint64_t v) {
  char buf[24];
  std::snprintf(buf, sizeof buf, "0x%016" PRIx64, v);
  return buf;
}

constexpr uint64_t kU32Max = std::numeric_limits<uint32_t>::max();

}  // namespace

std::string inputKey(uint64_t morton, uint32_t scan, uint32_t chunk) {
  std::string k;
  k.reserve(16);
  putBe64(morton, k);
  putBe32(scan, k);
  putBe32(chunk, k);
  return k;
}

std::string tileKey(uint64_t morton) {
  std::string k;
  k.reserve(8);
  putBe64(morton, k);
  return k;
}

std::string vertexKey(uint64_t gid) { return tileKey(gid); }

uint64_t keyMorton(std::string_view key) { return getBe64(key.data()); }
uint32_t inputKeyScan(std::string_view key) { return getBe32(key.data() + 8); }
uint32_t inputKeyChunk(std::string_view key) { return getBe32(key.data() + 12); }

std::string keyName(std::string_view family, std::string_view key) {
  std::string name(family);
  name += '/';
  if (family == kMeta) return name + std::string(key);
  if (family == kInputs && key.size() == 16) {
    return name + hex64(getBe64(key.data())) + "/" + std::to_string(getBe32(key.data() + 8)) + "/" +
           std::to_string(getBe32(key.data() + 12));
  }
  if (family != kInputs && key.size() == 8) return name + hex64(getBe64(key.data()));
  static const char* digits = "0123456789abcdef";
  name += "raw:";
  for (char c : key) {
    const auto b = static_cast<uint8_t>(c);
    name += digits[b >> 4];
    name += digits[b & 15];
  }
  return name;
}

void encodeFace(const TileFaceRecord& f, std::string& out) {
  putLe32(f.scan, out);
  putLe32(f.face, out);
  for (uint64_t v : f.v) putLe64(v, out);
}

void encodeVertex(const TileVertexRecord& v, std::string& out) {
  putLe64(v.gid, out);
  putF64(v.x, out);
  putF64(v.y, out);
  putF64(v.z, out);
  putLe32(v.source, out);
  putLe32(v.degree, out);
  putLe64(v.first_tile, out);
}

void encodeFusedFace(const FusedFace& f, std::string& out) {
  for (uint64_t v : f.v) putLe64(v, out);
  putLe32(static_cast<uint32_t>(f.scan), out);
}

TileFaceRecord decodeFace(const char* p) {
  TileFaceRecord f;
  f.scan = getLe32(p);
  f.face = getLe32(p + 4);
  for (int i = 0; i < 3; ++i) f.v[i] = getLe64(p + 8 + 8 * i);
  return f;
}

TileVertexRecord decodeVertex(const char* p) {
  TileVertexRecord v;
  v.gid = getLe64(p);
  v.x = getF64(p + 8);
  v.y = getF64(p + 16);
  v.z = getF64(p + 24);
  v.source = getLe32(p + 32);
  v.degree = getLe32(p + 36);
  v.first_tile = getLe64(p + 40);
  return v;
}

FusedFace decodeFusedFace(const char* p) {
  FusedFace f;
  for (int i = 0; i < 3; ++i) f.v[i] = getLe64(p + 8 * i);
  f.scan = static_cast<int32_t>(getLe32(p + 24));
  return f;
}

Result<std::string> encodeInput(const TileInput& input) {
  const uint64_t stride = input.attribute_stride;
  if (input.faces.size() > kU32Max || input.vertices.size() > kU32Max) {
    return Status::invalid("tile input chunk with more than 2^32-1 faces or vertices");
  }
  if (input.vertex_attributes.size() != input.vertices.size() * stride) {
    return Status::invalid("tile input chunk: " + std::to_string(input.vertex_attributes.size()) +
                           " attribute bytes for " + std::to_string(input.vertices.size()) +
                           " vertices of stride " + std::to_string(stride));
  }
  std::string out;
  out.reserve(kInputHeaderBytes + input.faces.size() * kFaceRecordBytes +
              input.vertices.size() * kVertexRecordBytes + input.vertex_attributes.size());
  putLe32(static_cast<uint32_t>(input.faces.size()), out);
  putLe32(static_cast<uint32_t>(input.vertices.size()), out);
  putLe32(input.attribute_stride, out);
  putF64(input.reach, out);
  for (const auto& f : input.faces) encodeFace(f, out);
  for (const auto& v : input.vertices) encodeVertex(v, out);
  out.append(reinterpret_cast<const char*>(input.vertex_attributes.data()),
             input.vertex_attributes.size());
  return out;
}

Result<TileInput> decodeInput(std::string_view value) {
  if (value.size() < kInputHeaderBytes) {
    return Status::invalid("value of " + std::to_string(value.size()) +
                           " bytes is shorter than a tile input header");
  }
  const char* p = value.data();
  const uint64_t faces = getLe32(p), vertices = getLe32(p + 4), stride = getLe32(p + 8);
  uint64_t rest = value.size() - kInputHeaderBytes;
  bool fits = faces <= rest / kFaceRecordBytes;
  if (fits) {
    rest -= faces * kFaceRecordBytes;
    const uint64_t per_vertex = kVertexRecordBytes + stride;
    fits = vertices <= rest / per_vertex && rest == vertices * per_vertex;
  }
  if (!fits) {
    return Status::invalid("value of " + std::to_string(value.size()) + " bytes does not hold " +
                           std::to_string(faces) + " faces and " + std::to_string(vertices) +
                           " vertices with " + std::to_string(stride) + " attribute bytes each");
  }
  TileInput in;
  in.attribute_stride = static_cast<uint32_t>(stride);
  in.reach = getF64(p + 12);
  p += kInputHeaderBytes;
  in.faces.reserve(faces);
  for (uint64_t i = 0; i < faces; ++i, p += kFaceRecordBytes) in.faces.push_back(decodeFace(p));
  in.vertices.reserve(vertices);
  for (uint64_t i = 0; i < vertices; ++i, p += kVertexRecordBytes) {
    in.vertices.push_back(decodeVertex(p));
  }
  in.vertex_attributes.assign(reinterpret_cast<const uint8_t*>(p),
                              reinterpret_cast<const uint8_t*>(value.data() + value.size()));
  return in;
}

Result<std::string> encodeResult(const TileResult& result) {
  if (result.faces.size() > kU32Max) {
    return Status::invalid("tile result with more than 2^32-1 faces");
  }
  std::string out;
  out.reserve(kResultHeaderBytes + result.faces.size() * kFusedFaceBytes);
  putLe32(static_cast<uint32_t>(result.faces.size()), out);
  putLe32(result.runs, out);
  putF64(result.halo, out);
  for (const auto& f : result.faces) encodeFusedFace(f, out);
  return out;
}

Result<TileResult> decodeResult(std::string_view value) {
  if (value.size() < kResultHeaderBytes) {
    return Status::invalid("value of " + std::to_string(value.size()) +
                           " bytes is shorter than a tile result header");
  }
  const char* p = value.data();
  const uint64_t faces = getLe32(p);
  const uint64_t rest = value.size() - kResultHeaderBytes;
  if (faces > rest / kFusedFaceBytes || rest != faces * kFusedFaceBytes) {
    return Status::invalid("value of " + std::to_string(value.size()) + " bytes does not hold " +
                           std::to_string(faces) + " fused faces");
  }
  TileResult r;
  r.runs = getLe32(p + 4);
  r.halo = getF64(p + 8);
  p += kResultHeaderBytes;
  r.faces.reserve(faces);
  for (uint64_t i = 0; i < faces; ++i, p += kFusedFaceBytes) r.faces.push_back(decodeFusedFace(p));
  return r;
}

void encodeStoredVertex(const StoredVertex& v, std::string& out) {
  putF64(v.x, out);
  putF64(v.y, out);
  putF64(v.z, out);
  putLe32(v.source, out);
  out.append(v.attributes);
}

Result<StoredVertex> decodeStoredVertex(std::string_view value) {
  if (value.size() < kStoredVertexHeaderBytes) {
    return Status::invalid("value of " + std::to_string(value.size()) +
                           " bytes is shorter than a stored vertex");
  }
  StoredVertex v;
  const char* p = value.data();
  v.x = getF64(p);
  v.y = getF64(p + 8);
  v.z = getF64(p + 16);
  v.source = getLe32(p + 24);
  v.attributes = value.substr(kStoredVertexHeaderBytes);
  return v;
}

std::string encodeU32(uint32_t value) {
  std::string out;
  putLe32(value, out);
  return out;
}

Result<uint32_t> decodeU32(std::string_view value) {
  if (value.size() != 4) {
    return Status::invalid("value of " + std::to_string(value.size()) + " bytes, not a 4-byte u32");
  }
  return getLe32(value.data());
}

}  // namespace tile_store

namespace {

namespace ts = tile_store;

Status rocksError(const std::string& dir, const std::string& operation, const rocksdb::Status& s) {
  return Status::ioError(dir + ": " + operation + ": " + s.ToString());
}

std::string_view view(const rocksdb::Slice& s) { return {s.data(), s.size()}; }

// Each StoreCompression with its name and RocksDB's type, in enum order.
struct Codec {
  StoreCompression codec;
  const char* name;
  rocksdb::CompressionType rocks;
};
constexpr Codec kCodecs[] = {{StoreCompression::kLz4, "lz4", rocksdb::kLZ4Compression},
                             {StoreCompression::kZstd, "zstd", rocksdb::kZSTD},
                             {StoreCompression::kNone, "none", rocksdb::kNoCompression}};
static_assert(kCodecs[0].codec == StoreCompression::kLz4 &&
              kCodecs[1].codec == StoreCompression::kZstd &&
              kCodecs[2].codec == StoreCompression::kNone);
const Codec& codec(StoreCompression c) { return kCodecs[static_cast<size_t>(c)]; }

rocksdb::CompressionType rocksCompression(StoreCompression c) { return codec(c).rocks; }

}  // namespace

const char* storeCompressionName(StoreCompression c) { return codec(c).name; }

std::optional<StoreCompression> parseStoreCompression(std::string_view name) {
  for (const Codec& c : kCodecs)
    if (name == c.name) return c.codec;
  return std::nullopt;
}

TileStore::TileStore() = default;

TileStore::~TileStore() {
  if (!db_) return;
  for (auto* h : handles_) db_->DestroyColumnFamilyHandle(h).PermitUncheckedError();
  db_->Close().PermitUncheckedError();
}

Result<std::unique_ptr<TileStore>> TileStore::open(const std::string& dir,
                                                   const std::string& fingerprint,
                                                   StoreCompression compression) {
  const auto supported = rocksdb::GetSupportedCompressions();
  if (std::find(supported.begin(), supported.end(), rocksCompression(compression)) ==
      supported.end()) {
    return Status::invalid(dir + ": this RocksDB was built without " +
                           storeCompressionName(compression) + " compression");
  }
  std::unique_ptr<TileStore> store(new TileStore());
  store->dir_ = dir;
  store->compression_ = storeCompressionName(compression);

  rocksdb::DBOptions db_options;
  db_options.create_if_missing = true;
  db_options.create_missing_column_families = true;
  db_options.keep_log_file_num = 2;
  db_options.allow_concurrent_memtable_write = false;  // the vertices' vector memtable (below)
  // Every family is written about once and read a few times (a tile's inputs by the runs of it
  // and its neighbours, the results and vertices once by the output), so compaction mostly
  // rewrites data to no use and, on 2 threads, takes a core from the workers: it waits for 64
  // level-0 tables (RocksDB's default: 4; writes slow at 96 and stop at 128, not at 20 and 36).
  // The vertices' memtable is a vector, sorted when flushed (settleVertices), in place of a
  // skip list: putResult appends a few hundred thousand vertices per tile. 10 M hall
  // (scripts/scale-bench.sh 10m), 1 thread, alternated with the defaults: 26.1-26.7 s
  // against 27.7-28.3 s (ingest 4.0 against 4.1-4.8 s, the results' store 1.6 against 2.8 s).
  rocksdb::ColumnFamilyOptions cf_options;
  cf_options.compression = rocksCompression(compression);
  cf_options.level0_file_num_compaction_trigger = 64;
  cf_options.level0_slowdown_writes_trigger = 96;
  cf_options.level0_stop_writes_trigger = 128;
  rocksdb::ColumnFamilyOptions vertex_options = cf_options;
  vertex_options.memtable_factory = std::make_shared<rocksdb::VectorRepFactory>();
  // No bloom filters on the vertex tables: they would spare per-tile output (--tiles-dir) some
  // lookups (3.8 against 4.8 s of the 10 M hall's write), but RocksDB holds an open table's
  // filter in memory, 10 bits a vertex: some 500 MB for a job of a billion points.
  const std::vector<rocksdb::ColumnFamilyDescriptor> families = {
      {rocksdb::kDefaultColumnFamilyName, cf_options},
      {ts::kMeta, cf_options},
      {ts::kInputs, cf_options},
      {ts::kResults, cf_options},
      {ts::kState, cf_options},
      {ts::kVertices, vertex_options},
  };
  rocksdb::DB* db = nullptr;
  const auto s = rocksdb::DB::Open(db_options, dir, families, &store->handles_, &db);
  if (!s.ok()) return rocksError(dir, "opening the tile store", s);
  store->db_.reset(db);
  store->meta_ = store->handles_[1];
  store->inputs_ = store->handles_[2];
  store->results_ = store->handles_[3];
  store->state_ = store->handles_[4];
  store->vertices_ = store->handles_[5];
  MESHFUSE_RETURN_IF_ERROR(store->init(fingerprint));
  return store;
}

Result<bool> TileStore::familyEmpty(rocksdb::ColumnFamilyHandle* cf) {
  std::unique_ptr<rocksdb::Iterator> it(db_->NewIterator(rocksdb::ReadOptions(), cf));
  it->SeekToFirst();
  const bool empty = !it->Valid();
  if (!it->status().ok()) return rocksError(dir_, "reading " + cf->GetName(), it->status());
  return empty;
}

Status TileStore::init(const std::string& fingerprint) {
  std::string value;
  auto s = db_->Get(rocksdb::ReadOptions(), meta_, ts::kSchemaVersionKey, &value);
  if (s.IsNotFound()) {
    for (auto* cf : {meta_, inputs_, results_, state_, vertices_}) {
      auto empty = familyEmpty(cf);
      if (!empty.isOk()) return empty.status();
      if (!*empty) {
        return Status::invalid(dir_ + ": holds data but no schema version (not a tile store)");
      }
    }
    rocksdb::WriteBatch batch;
    s = batch.Put(meta_, ts::kSchemaVersionKey, ts::encodeU32(kTileStoreSchemaVersion));
    if (s.ok()) s = batch.Put(meta_, ts::kFingerprintKey, fingerprint);
    rocksdb::WriteOptions sync;
    sync.sync = true;
    if (s.ok()) s = db_->Write(sync, &batch);
    if (!s.ok()) return rocksError(dir_, "writing the schema version and fingerprint", s);
    return Status::ok();
  }
  if (!s.ok()) return rocksError(dir_, "reading the schema version", s);
  auto version = ts::decodeU32(value);
  if (!version.isOk()) {
    return version.status().withContext(dir_ + ": " +
                                        ts::keyName(ts::kMeta, ts::kSchemaVersionKey));
  }
  if (*version != kTileStoreSchemaVersion) {
    return Status::invalid(dir_ + ": tile store has schema version " + std::to_string(*version) +
                           ", this build reads version " + std::to_string(kTileStoreSchemaVersion));
  }
  s = db_->Get(rocksdb::ReadOptions(), meta_, ts::kFingerprintKey, &value);
  if (s.IsNotFound()) return Status::invalid(dir_ + ": tile store has no job fingerprint");
  if (!s.ok()) return rocksError(dir_, "reading the job fingerprint", s);
  if (value != fingerprint) {
    return Status::invalid(dir_ + ": store was made with other inputs or options");
  }
  return Status::ok();
}

Status TileStore::putScanTable(const std::string& table) {
  return putMeta(ts::kScanTableKey, table);
}

Result<std::string> TileStore::scanTable() { return meta(ts::kScanTableKey); }

Status TileStore::putMeta(const std::string& key, const std::string& value) {
  if (key == ts::kSchemaVersionKey || key == ts::kFingerprintKey)
    return Status::invalid(dir_ + ": " + ts::keyName(ts::kMeta, key) + " is the store's own");
  rocksdb::WriteOptions sync;
  sync.sync = true;
  const auto s = db_->Put(sync, meta_, key, value);
  if (!s.ok()) return rocksError(dir_, "writing " + ts::keyName(ts::kMeta, key), s);
  return Status::ok();
}

Result<std::string> TileStore::meta(const std::string& key) {
  std::string value;
  const auto s = db_->Get(rocksdb::ReadOptions(), meta_, key, &value);
  if (s.IsNotFound()) return Status::notFound(dir_ + ": no " + ts::keyName(ts::kMeta, key));
  if (!s.ok()) return rocksError(dir_, "reading " + ts::keyName(ts::kMeta, key), s);
  return value;
}

Status TileStore::putTileList(const std::string& key, const std::vector<uint64_t>& tiles) {
  std::string value;
  value.reserve(8 * tiles.size());
  for (uint64_t m : tiles) ts::putLe64(m, value);
  return putMeta(key, value);
}

Result<std::vector<uint64_t>> TileStore::tileList(const std::string& key) {
  auto value = meta(key);
  if (!value.isOk()) return value.status();
  if (value->size() % 8)
    return Status::invalid(dir_ + ": " + ts::keyName(ts::kMeta, key) + ": not a list of u64");
  std::vector<uint64_t> tiles(value->size() / 8);
  for (size_t k = 0; k < tiles.size(); ++k) tiles[k] = ts::getLe64(value->data() + 8 * k);
  return tiles;
}

Status TileStore::putTileReach(const std::string& key, const std::map<uint64_t, double>& reach) {
  std::string value;
  value.reserve(16 * reach.size());
  for (const auto& [m, r] : reach) {
    ts::putLe64(m, value);
    ts::putF64(r, value);
  }
  return putMeta(key, value);
}

Result<std::map<uint64_t, double>> TileStore::tileReach(const std::string& key) {
  auto value = meta(key);
  if (!value.isOk()) return value.status();
  const std::string what = dir_ + ": " + ts::keyName(ts::kMeta, key);
  if (value->size() % 16) return Status::invalid(what + ": not a list of (u64, f64)");
  std::map<uint64_t, double> reach;
  for (size_t at = 0; at < value->size(); at += 16) {
    const uint64_t m = ts::getLe64(value->data() + at);
    const double r = ts::getF64(value->data() + at + 8);
    if (!(r >= 0) || !std::isfinite(r) || (!reach.empty() && m <= reach.rbegin()->first))
      return Status::invalid(what + ": entry " + std::to_string(at / 16) +
                             " is not a finite reach >= 0 of a tile after the one before");
    reach.emplace_hint(reach.end(), m, r);
  }
  return reach;
}

// IngestBatch

TileStore::IngestBatch::IngestBatch(TileStore* store, size_t flush_bytes)
    : store_(store), flush_bytes_(flush_bytes), batch_(std::make_unique<rocksdb::WriteBatch>()) {}
TileStore::IngestBatch::~IngestBatch() = default;
TileStore::IngestBatch::IngestBatch(IngestBatch&&) noexcept = default;
TileStore::IngestBatch& TileStore::IngestBatch::operator=(IngestBatch&&) noexcept = default;

TileStore::IngestBatch TileStore::ingest(size_t flush_bytes) { return {this, flush_bytes}; }

Status TileStore::IngestBatch::add(uint64_t morton, const TileInput& input) {
  const std::string key = ts::inputKey(morton, input.scan, input.chunk);
  auto value = ts::encodeInput(input);
  if (!value.isOk()) return value.status().withContext(ts::keyName(ts::kInputs, key));
  const auto s = batch_->Put(store_->inputs_, key, *value);
  if (!s.ok()) return rocksError(store_->dir_, "batching " + ts::keyName(ts::kInputs, key), s);
  if (batch_->GetDataSize() >= flush_bytes_) return write();
  return Status::ok();
}

Status TileStore::IngestBatch::flush() {
  MESHFUSE_RETURN_IF_ERROR(write());
  // The batches skip the write-ahead log (inputs are written once, in bulk); flushing the
  // memtable to a table file is what makes them durable.
  rocksdb::FlushOptions wait;
  wait.wait = true;
  const auto s = store_->db_->Flush(wait, store_->inputs_);
  if (!s.ok()) return rocksError(store_->dir_, "flushing the tile inputs", s);
  return Status::ok();
}

Status TileStore::IngestBatch::write() {
  if (batch_->Count() == 0) return Status::ok();
  rocksdb::WriteOptions options;
  options.disableWAL = true;
  const auto s = store_->db_->Write(options, batch_.get());
  if (!s.ok()) return rocksError(store_->dir_, "writing a batch of tile inputs", s);
  batch_->Clear();
  ++writes_;
  return Status::ok();
}

// Reads

Result<std::vector<TileInput>> TileStore::inputs(uint64_t morton) {
  const std::string prefix = ts::tileKey(morton);
  std::vector<TileInput> out;
  std::unique_ptr<rocksdb::Iterator> it(db_->NewIterator(rocksdb::ReadOptions(), inputs_));
  for (it->Seek(prefix); it->Valid() && it->key().starts_with(prefix); it->Next()) {
    const auto key = view(it->key());
    if (key.size() != 16) {
      return Status::invalid(dir_ + ": " + ts::keyName(ts::kInputs, key) + ": not a 16-byte key");
    }
    auto in = ts::decodeInput(view(it->value()));
    if (!in.isOk()) return in.status().withContext(dir_ + ": " + ts::keyName(ts::kInputs, key));
    in->scan = ts::inputKeyScan(key);
    in->chunk = ts::inputKeyChunk(key);
    out.push_back(std::move(*in));
  }
  if (!it->status().ok()) {
    return rocksError(dir_, "reading the inputs of tile " + std::to_string(morton), it->status());
  }
  return out;
}

Result<std::vector<uint64_t>> TileStore::inputTiles() {
  std::vector<uint64_t> out;
  std::unique_ptr<rocksdb::Iterator> it(db_->NewIterator(rocksdb::ReadOptions(), inputs_));
  it->SeekToFirst();
  while (it->Valid()) {
    const auto key = view(it->key());
    if (key.size() != 16) {
      return Status::invalid(dir_ + ": " + ts::keyName(ts::kInputs, key) + ": not a 16-byte key");
    }
    const uint64_t morton = ts::keyMorton(key);
    out.push_back(morton);
    if (morton == std::numeric_limits<uint64_t>::max()) break;
    it->Seek(ts::tileKey(morton + 1));  // skip the tile's other chunks
  }
  if (!it->status().ok()) return rocksError(dir_, "listing the input tiles", it->status());
  return out;
}

Status TileStore::putResult(uint64_t morton, const TileResult& result,
                             const std::vector<StoredVertex>& vertices) {
  const std::string key = ts::tileKey(morton);
  auto value = ts::encodeResult(result);
  if (!value.isOk())
    return value.status().withContext(dir_ + ": " + ts::keyName(ts::kResults, key));
  rocksdb::WriteBatch batch;
  auto s = batch.Put(results_, key, *value);
  if (s.ok()) s = batch.Put(state_, key, ts::encodeU32(ts::kStateDone));
  std::string vertex_value;
  for (size_t i = 0; i < vertices.size() && s.ok(); ++i) {
    vertex_value.clear();
    ts::encodeStoredVertex(vertices[i], vertex_value);
    s = batch.Put(vertices_, ts::vertexKey(vertices[i].gid), vertex_value);
  }
  rocksdb::WriteOptions sync;
  sync.sync = true;
  if (s.ok()) s = db_->Write(sync, &batch);
  if (!s.ok()) return rocksError(dir_, "writing " + ts::keyName(ts::kResults, key), s);
  if (!vertices.empty()) vertices_unsettled_ = true;
  return Status::ok();
}

Result<bool> TileStore::isDone(uint64_t morton) {
  const std::string key = ts::tileKey(morton);
  std::string value;
  const auto s = db_->Get(rocksdb::ReadOptions(), state_, key, &value);
  if (s.IsNotFound()) return false;
  if (!s.ok()) return rocksError(dir_, "reading " + ts::keyName(ts::kState, key), s);
  auto state = ts::decodeU32(value);
  if (!state.isOk()) return state.status().withContext(dir_ + ": " + ts::keyName(ts::kState, key));
  if (*state != ts::kStateDone) {
    return Status::invalid(dir_ + ": " + ts::keyName(ts::kState, key) + ": unknown tile state " +
                           std::to_string(*state));
  }
  return true;
}

Result<TileResult> TileStore::result(uint64_t morton) {
  const std::string key = ts::tileKey(morton);
  std::string value;
  const auto s = db_->Get(rocksdb::ReadOptions(), results_, key, &value);
  if (s.IsNotFound()) {
    return Status::notFound(dir_ + ": no result for " + ts::keyName(ts::kResults, key));
  }
  if (!s.ok()) return rocksError(dir_, "reading " + ts::keyName(ts::kResults, key), s);
  auto r = ts::decodeResult(value);
  if (!r.isOk()) return r.status().withContext(dir_ + ": " + ts::keyName(ts::kResults, key));
  return r;
}

Status TileStore::forEachResult(const std::function<Status(uint64_t, const TileResult&)>& fn) {
  std::unique_ptr<rocksdb::Iterator> it(db_->NewIterator(rocksdb::ReadOptions(), results_));
  for (it->SeekToFirst(); it->Valid(); it->Next()) {
    const auto key = view(it->key());
    if (key.size() != 8) {
      return Status::invalid(dir_ + ": " + ts::keyName(ts::kResults, key) + ": not an 8-byte key");
    }
    auto r = ts::decodeResult(view(it->value()));
    if (!r.isOk()) return r.status().withContext(dir_ + ": " + ts::keyName(ts::kResults, key));
    MESHFUSE_RETURN_IF_ERROR(fn(ts::keyMorton(key), *r));
  }
  if (!it->status().ok()) return rocksError(dir_, "reading the tile results", it->status());
  return Status::ok();
}

Status TileStore::settleVertices() {
  if (!vertices_unsettled_.exchange(false)) return Status::ok();
  rocksdb::FlushOptions wait;
  wait.wait = true;
  const auto s = db_->Flush(wait, vertices_);
  if (s.ok()) return Status::ok();
  vertices_unsettled_ = true;
  return rocksError(dir_, "flushing the stored vertices", s);
}

Status TileStore::forEachVertex(const std::function<Status(const StoredVertex&)>& fn) {
  MESHFUSE_RETURN_IF_ERROR(settleVertices());
  std::unique_ptr<rocksdb::Iterator> it(db_->NewIterator(rocksdb::ReadOptions(), vertices_));
  for (it->SeekToFirst(); it->Valid(); it->Next()) {
    const auto key = view(it->key());
    if (key.size() != 8) {
      return Status::invalid(dir_ + ": " + ts::keyName(ts::kVertices, key) + ": not an 8-byte key");
    }
    auto v = ts::decodeStoredVertex(view(it->value()));
    if (!v.isOk()) return v.status().withContext(dir_ + ": " + ts::keyName(ts::kVertices, key));
    v->gid = ts::keyMorton(key);
    MESHFUSE_RETURN_IF_ERROR(fn(*v));
  }
  if (!it->status().ok()) return rocksError(dir_, "reading the stored vertices", it->status());
  return Status::ok();
}

Result<std::vector<StoredVertex>> TileStore::vertices(const std::vector<uint64_t>& gids,
                                                      std::vector<std::string>& buffer) {
  MESHFUSE_RETURN_IF_ERROR(settleVertices());
  std::vector<std::string> keys;
  keys.reserve(gids.size());
  for (uint64_t g : gids) keys.push_back(ts::vertexKey(g));
  std::vector<rocksdb::Slice> slices(keys.begin(), keys.end());
  // The batched MultiGet (one pass over the tables for all keys, sorted ones without a sort)
  // rather than the one taking a family per key, which looks each key up on its own.
  std::vector<rocksdb::PinnableSlice> values(keys.size());
  std::vector<rocksdb::Status> statuses(keys.size());
  db_->MultiGet(rocksdb::ReadOptions(), vertices_, keys.size(), slices.data(), values.data(),
                statuses.data(), std::is_sorted(gids.begin(), gids.end()));
  buffer.resize(keys.size());
  for (size_t i = 0; i < keys.size(); ++i) buffer[i].assign(values[i].data(), values[i].size());
  std::vector<StoredVertex> out;
  out.reserve(gids.size());
  for (size_t i = 0; i < gids.size(); ++i) {
    if (statuses[i].IsNotFound()) {
      return Status::notFound(dir_ + ": no " + ts::keyName(ts::kVertices, keys[i]));
    }
    if (!statuses[i].ok()) {
      return rocksError(dir_, "reading " + ts::keyName(ts::kVertices, keys[i]), statuses[i]);
    }
    auto v = ts::decodeStoredVertex(buffer[i]);
    if (!v.isOk()) return v.status().withContext(dir_ + ": " + ts::keyName(ts::kVertices, keys[i]));
    v->gid = gids[i];
    out.push_back(*v);
  }
  return out;
}

}  // namespace meshfuse
