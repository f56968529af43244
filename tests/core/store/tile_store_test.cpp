// The tile store, schema v1: records round-trip bit for bit, keys sort in Morton order, a store
// resumes with its fingerprint and refuses another one or another schema version, bad values
// give errors naming their key, and a tile's result and done mark are written together.
#include <gtest/gtest.h>

#include <rocksdb/db.h>
#include <rocksdb/options.h>
#include <rocksdb/table_properties.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <limits>
#include <map>
#include <random>
#include <set>
#include <thread>
#include <tuple>

#include "meshfuse/store/tile_store.h"
#include "support/raw_store.h"
#include "support/test_paths.h"

namespace meshfuse {
namespace {

namespace ts = tile_store;

double randomDouble(std::mt19937_64& rng) {  // any bit pattern but NaN: infinities, -0, denormals
  for (;;) {
    const double d = std::bit_cast<double>(rng());
    if (!std::isnan(d)) return d;
  }
}
bool sameBits(double a, double b) {
  return std::bit_cast<uint64_t>(a) == std::bit_cast<uint64_t>(b);
}

TileFaceRecord randomFace(std::mt19937_64& rng) {
  TileFaceRecord f;
  f.scan = static_cast<uint32_t>(rng());
  f.face = static_cast<uint32_t>(rng());
  for (auto& v : f.v) v = rng();
  return f;
}
TileVertexRecord randomVertex(std::mt19937_64& rng) {
  TileVertexRecord v{rng(), randomDouble(rng), randomDouble(rng), randomDouble(rng)};
  v.source = static_cast<uint32_t>(rng());
  v.degree = static_cast<uint32_t>(rng());
  v.first_tile = rng();
  return v;
}
FusedFace randomFusedFace(std::mt19937_64& rng) {
  FusedFace f;
  for (auto& v : f.v) v = rng();
  f.scan = static_cast<int32_t>(static_cast<uint32_t>(rng()));
  return f;
}
TileInput randomInput(std::mt19937_64& rng, uint32_t scan, uint32_t chunk, size_t faces,
                      size_t vertices, uint32_t stride) {
  TileInput in;
  in.scan = scan;
  in.chunk = chunk;
  in.reach = std::abs(randomDouble(rng));
  for (size_t i = 0; i < faces; ++i) in.faces.push_back(randomFace(rng));
  for (size_t i = 0; i < vertices; ++i) in.vertices.push_back(randomVertex(rng));
  in.attribute_stride = stride;
  for (size_t i = 0; i < vertices * stride; ++i) {
    in.vertex_attributes.push_back(static_cast<uint8_t>(rng()));
  }
  return in;
}
TileResult randomResult(std::mt19937_64& rng, size_t faces) {
  TileResult r;
  for (size_t i = 0; i < faces; ++i) r.faces.push_back(randomFusedFace(rng));
  r.runs = static_cast<uint32_t>(rng());
  r.halo = randomDouble(rng);
  return r;
}

void expectSame(const TileVertexRecord& a, const TileVertexRecord& b) {
  EXPECT_EQ(a.gid, b.gid);
  EXPECT_TRUE(sameBits(a.x, b.x) && sameBits(a.y, b.y) && sameBits(a.z, b.z));
  EXPECT_EQ(a.source, b.source);
  EXPECT_EQ(a.degree, b.degree);
  EXPECT_EQ(a.first_tile, b.first_tile);
}
void expectSame(const TileInput& a, const TileInput& b) {
  EXPECT_EQ(a.scan, b.scan);
  EXPECT_EQ(a.chunk, b.chunk);
  EXPECT_TRUE(sameBits(a.reach, b.reach));
  EXPECT_EQ(a.faces, b.faces);
  ASSERT_EQ(a.vertices.size(), b.vertices.size());
  for (size_t i = 0; i < a.vertices.size(); ++i) expectSame(a.vertices[i], b.vertices[i]);
  EXPECT_EQ(a.attribute_stride, b.attribute_stride);
  EXPECT_EQ(a.vertex_attributes, b.vertex_attributes);
}
void expectSame(const FusedFace& a, const FusedFace& b) {
  EXPECT_EQ(a.v, b.v);
  EXPECT_EQ(a.scan, b.scan);
}
void expectSame(const TileResult& a, const TileResult& b) {
  ASSERT_EQ(a.faces.size(), b.faces.size());
  for (size_t i = 0; i < a.faces.size(); ++i) expectSame(a.faces[i], b.faces[i]);
  EXPECT_EQ(a.runs, b.runs);
  EXPECT_TRUE(sameBits(a.halo, b.halo));
}

std::unique_ptr<TileStore> openStore(const std::string& dir, const std::string& fingerprint) {
  auto store = TileStore::open(dir, fingerprint);
  EXPECT_TRUE(store.isOk()) << store.status().message();
  if (!store.isOk()) return nullptr;
  return std::move(store).value();
}

// The store's database opened directly, to look at (or spoil) what the API wrote.
using testing::RawDb;

TEST(TileStoreRecords, RoundTripBitForBit) {
  std::mt19937_64 rng(7);
  for (int i = 0; i < 1000; ++i) {
    std::string bytes;
    const auto f = randomFace(rng);
    ts::encodeFace(f, bytes);
    ASSERT_EQ(bytes.size(), ts::kFaceRecordBytes);
    EXPECT_EQ(ts::decodeFace(bytes.data()), f);

    bytes.clear();
    const auto v = randomVertex(rng);
    ts::encodeVertex(v, bytes);
    ASSERT_EQ(bytes.size(), ts::kVertexRecordBytes);
    expectSame(ts::decodeVertex(bytes.data()), v);

    bytes.clear();
    const auto ff = randomFusedFace(rng);
    ts::encodeFusedFace(ff, bytes);
    ASSERT_EQ(bytes.size(), ts::kFusedFaceBytes);
    expectSame(ts::decodeFusedFace(bytes.data()), ff);
  }
  for (const auto& [faces, vertices, stride] : std::vector<std::tuple<size_t, size_t, uint32_t>>{
           {0, 0, 0}, {1, 0, 0}, {0, 1, 3}, {17, 9, 0}, {50, 31, 7}, {200, 120, 16}}) {
    auto in = randomInput(rng, 0, 0, faces, vertices, stride);
    auto bytes = ts::encodeInput(in);
    ASSERT_TRUE(bytes.isOk()) << bytes.status().message();
    EXPECT_EQ(bytes->size(), ts::kInputHeaderBytes + faces * ts::kFaceRecordBytes +
                                 vertices * (ts::kVertexRecordBytes + stride));
    auto back = ts::decodeInput(*bytes);
    ASSERT_TRUE(back.isOk()) << back.status().message();
    expectSame(*back, in);

    auto r = randomResult(rng, faces);
    auto rbytes = ts::encodeResult(r);
    ASSERT_TRUE(rbytes.isOk());
    EXPECT_EQ(rbytes->size(), ts::kResultHeaderBytes + faces * ts::kFusedFaceBytes);
    auto rback = ts::decodeResult(*rbytes);
    ASSERT_TRUE(rback.isOk()) << rback.status().message();
    expectSame(*rback, r);
  }
  auto u = ts::decodeU32(ts::encodeU32(0xdeadbeef));
  ASSERT_TRUE(u.isOk());
  EXPECT_EQ(*u, 0xdeadbeefu);
}

TEST(TileStoreRecords, ByteOrder) {
  EXPECT_EQ(ts::encodeU32(0x01020304), std::string("\x04\x03\x02\x01", 4));  // values: little
  EXPECT_EQ(ts::tileKey(0x0102030405060708), std::string("\x01\x02\x03\x04\x05\x06\x07\x08", 8));
  EXPECT_EQ(ts::inputKey(0x0102030405060708, 0x0a0b0c0d, 0x11223344),
            std::string("\x01\x02\x03\x04\x05\x06\x07\x08\x0a\x0b\x0c\x0d\x11\x22\x33\x44", 16));
  std::string bytes;
  ts::encodeVertex({0x0102030405060708, 1.0, 0, 0}, bytes);
  EXPECT_EQ(bytes.substr(0, 16), std::string("\x08\x07\x06\x05\x04\x03\x02\x01"
                                             "\x00\x00\x00\x00\x00\x00\xf0\x3f",
                                             16));
}

TEST(TileStoreRecords, BadValuesAreErrorsNotCrashes) {
  std::mt19937_64 rng(8);
  const auto in = randomInput(rng, 0, 0, 3, 2, 5);
  const std::string good = ts::encodeInput(in).value();
  for (size_t n = 0; n < good.size(); ++n) {
    EXPECT_FALSE(ts::decodeInput(good.substr(0, n)).isOk()) << n;
  }
  EXPECT_FALSE(ts::decodeInput(good + "x").isOk());
  std::string huge = ts::encodeU32(0xffffffff) + ts::encodeU32(0xffffffff) +
                     ts::encodeU32(0xffffffff) + std::string(64, '\0');
  EXPECT_FALSE(ts::decodeInput(huge).isOk());
  EXPECT_FALSE(ts::decodeResult(huge).isOk());
  const std::string rgood = ts::encodeResult(randomResult(rng, 4)).value();
  for (size_t n = 0; n < rgood.size(); ++n) {
    EXPECT_FALSE(ts::decodeResult(rgood.substr(0, n)).isOk()) << n;
  }
  EXPECT_FALSE(ts::decodeResult(rgood + "x").isOk());
  EXPECT_FALSE(ts::decodeU32("abc").isOk());

  auto bad = in;
  bad.vertex_attributes.pop_back();
  EXPECT_FALSE(ts::encodeInput(bad).isOk());
}

TEST(TileStore, IngestWithTinyFlushLimitKeepsEveryChunkInKeyOrder) {
  const auto dir = testing::scratchDir() + "/store";
  auto store = openStore(dir, "job");
  ASSERT_TRUE(store);
  std::mt19937_64 rng(9);
  const std::vector<uint64_t> tiles = {3, 0x100, 0xff, 42};
  std::vector<std::pair<uint64_t, TileInput>> chunks;
  for (uint64_t m : tiles) {
    for (uint32_t scan : {0u, 1u, 0x100u}) {
      for (uint32_t chunk : {0u, 1u, 2u}) {
        chunks.emplace_back(m, randomInput(rng, scan, chunk, rng() % 20, rng() % 12, scan % 5));
      }
    }
  }
  std::vector<std::pair<uint64_t, TileInput>> shuffled = chunks;
  std::shuffle(shuffled.begin(), shuffled.end(), rng);
  auto batch = store->ingest(64);  // bytes: a write every chunk or two
  for (const auto& [m, in] : shuffled) ASSERT_TRUE(batch.add(m, in).isOk());
  ASSERT_TRUE(batch.flush().isOk());
  EXPECT_GT(batch.writes(), chunks.size() / 2);

  for (uint64_t m : tiles) {
    auto got = store->inputs(m);
    ASSERT_TRUE(got.isOk()) << got.status().message();
    std::vector<const TileInput*> want;
    for (const auto& [cm, in] : chunks) {
      if (cm == m) want.push_back(&in);  // chunks was built in key order
    }
    ASSERT_EQ(got->size(), want.size());
    for (size_t i = 0; i < want.size(); ++i) expectSame((*got)[i], *want[i]);
  }
  auto none = store->inputs(4);
  ASSERT_TRUE(none.isOk());
  EXPECT_TRUE(none->empty());

  // The default limit: nothing is written (or seen) until flush().
  auto big = store->ingest();
  ASSERT_TRUE(big.add(7, randomInput(rng, 0, 0, 5, 5, 0)).isOk());
  EXPECT_EQ(big.writes(), 0u);
  EXPECT_TRUE(store->inputs(7)->empty());
  ASSERT_TRUE(big.flush().isOk());
  EXPECT_EQ(big.writes(), 1u);
  EXPECT_EQ(store->inputs(7)->size(), 1u);
}

TEST(TileStore, KeysSortInMortonOrder) {
  const auto dir = testing::scratchDir() + "/store";
  std::mt19937_64 rng(10);
  // Codes whose little-endian bytes would sort differently.
  std::vector<uint64_t> mortons = {0x100,
                                   0xff,
                                   1,
                                   0,
                                   0x0100000000000000,
                                   0x00ffffffffffffff,
                                   std::numeric_limits<uint64_t>::max(),
                                   0x8000000000000000};
  for (int i = 0; i < 40; ++i) mortons.push_back(rng() >> (rng() % 64));
  std::set<std::tuple<uint64_t, uint32_t, uint32_t>> keys;
  {
    auto store = openStore(dir, "job");
    ASSERT_TRUE(store);
    auto batch = store->ingest(256);
    for (uint64_t m : mortons) {
      for (uint32_t scan : {0x100u, 1u}) {
        const uint32_t chunk = static_cast<uint32_t>(rng() >> (rng() % 64));
        keys.emplace(m, scan, chunk);
        ASSERT_TRUE(batch.add(m, randomInput(rng, scan, chunk, 1, 1, 0)).isOk());
      }
      ASSERT_TRUE(store->putResult(m, randomResult(rng, 2)).isOk());
    }
    ASSERT_TRUE(batch.flush().isOk());

    std::vector<uint64_t> sorted(mortons);
    std::sort(sorted.begin(), sorted.end());
    sorted.erase(std::unique(sorted.begin(), sorted.end()), sorted.end());
    auto tiles = store->inputTiles();
    ASSERT_TRUE(tiles.isOk()) << tiles.status().message();
    EXPECT_EQ(*tiles, sorted);
    std::vector<uint64_t> visited;
    ASSERT_TRUE(store
                    ->forEachResult([&](uint64_t m, const TileResult& r) {
                      EXPECT_EQ(r.faces.size(), 2u);
                      visited.push_back(m);
                      return Status::ok();
                    })
                    .isOk());
    EXPECT_EQ(visited, sorted);
  }
  // RocksDB's own iteration order over the raw keys.
  RawDb raw(dir);
  std::vector<std::tuple<uint64_t, uint32_t, uint32_t>> seen;
  for (const auto& k : raw.keys(ts::kInputs)) {
    ASSERT_EQ(k.size(), 16u);
    seen.emplace_back(ts::keyMorton(k), ts::inputKeyScan(k), ts::inputKeyChunk(k));
  }
  EXPECT_EQ(seen, std::vector(keys.begin(), keys.end()));
}

TEST(TileStore, CompressesWithTheChosenCodecAndReadsAnyBack) {
  EXPECT_EQ(parseStoreCompression("lz4"), StoreCompression::kLz4);
  EXPECT_EQ(parseStoreCompression("zstd"), StoreCompression::kZstd);
  EXPECT_EQ(parseStoreCompression("none"), StoreCompression::kNone);
  EXPECT_FALSE(parseStoreCompression("snappy"));
  EXPECT_FALSE(parseStoreCompression("LZ4"));
  const auto dir = testing::scratchDir() + "/store";
  std::mt19937_64 rng(5);
  const std::vector<std::pair<StoreCompression, std::string>> codecs = {
      {StoreCompression::kZstd, "ZSTD"},
      {StoreCompression::kNone, "NoCompression"},
      {StoreCompression::kLz4, "LZ4"}};
  std::vector<TileInput> written;
  std::set<std::string> seen;
  for (size_t k = 0; k < codecs.size(); ++k) {
    const auto [codec, rocks_name] = codecs[k];
    {
      // Each open adds one chunk to the same tile with its own codec; all earlier ones read back.
      auto opened = TileStore::open(dir, "job", codec);
      ASSERT_TRUE(opened.isOk()) << opened.status().message();
      auto& store = **opened;
      EXPECT_EQ(std::string(store.compression()), storeCompressionName(codec));
      written.push_back(randomInput(rng, 0, static_cast<uint32_t>(k), 400, 300, 4));
      auto batch = store.ingest();
      ASSERT_TRUE(batch.add(7, written.back()).isOk());
      ASSERT_TRUE(batch.flush().isOk());
      auto back = store.inputs(7);
      ASSERT_TRUE(back.isOk()) << back.status().message();
      ASSERT_EQ(back->size(), written.size());
      for (size_t i = 0; i < written.size(); ++i) expectSame((*back)[i], written[i]);
    }
    RawDb raw(dir);
    const auto now = raw.tableCompressions(ts::kInputs);
    EXPECT_TRUE(now.count(rocks_name))
        << "no " << rocks_name << " table after opening with " << storeCompressionName(codec);
    seen.insert(now.begin(), now.end());
  }
  EXPECT_EQ(seen, (std::set<std::string>{"ZSTD", "NoCompression", "LZ4"}));
}

TEST(TileStore, ReopenWithTheSameFingerprintResumes) {
  const auto dir = testing::scratchDir() + "/store";
  std::mt19937_64 rng(11);
  const auto r1 = randomResult(rng, 30), r9 = randomResult(rng, 0);
  const auto input = randomInput(rng, 2, 0, 4, 3, 2);
  {
    auto store = openStore(dir, "inputs a.ply 123 456; tile 2");
    ASSERT_TRUE(store);
    EXPECT_EQ(std::string(store->compression()), "lz4");  // the default
    EXPECT_EQ(store->scanTable().status().code(), StatusCode::kNotFound);
    ASSERT_TRUE(store->putScanTable(std::string("scan\0table", 10)).isOk());
    auto batch = store->ingest();
    ASSERT_TRUE(batch.add(1, input).isOk());
    ASSERT_TRUE(batch.flush().isOk());
    ASSERT_TRUE(store->putResult(1, r1).isOk());
    ASSERT_TRUE(store->putResult(9, r9).isOk());
  }
  auto store = openStore(dir, "inputs a.ply 123 456; tile 2");
  ASSERT_TRUE(store);
  for (uint64_t m : {1, 9}) {
    auto done = store->isDone(m);
    ASSERT_TRUE(done.isOk());
    EXPECT_TRUE(*done) << m;
  }
  EXPECT_FALSE(store->isDone(2).value());
  EXPECT_EQ(store->result(2).status().code(), StatusCode::kNotFound);
  expectSame(store->result(1).value(), r1);
  expectSame(store->result(9).value(), r9);
  EXPECT_EQ(store->scanTable().value(), std::string("scan\0table", 10));
  auto inputs = store->inputs(1);
  ASSERT_TRUE(inputs.isOk());
  ASSERT_EQ(inputs->size(), 1u);
  expectSame((*inputs)[0], input);
}

TEST(TileStore, AnotherFingerprintIsRefused) {
  const auto dir = testing::scratchDir() + "/store";
  ASSERT_TRUE(openStore(dir, "job a"));
  auto other = TileStore::open(dir, "job b");
  ASSERT_FALSE(other.isOk());
  EXPECT_EQ(other.status().message(), dir + ": store was made with other inputs or options");
  EXPECT_TRUE(openStore(dir, "job a"));  // the refusal changed nothing
}

TEST(TileStore, AnotherSchemaVersionIsRefused) {
  const auto dir = testing::scratchDir() + "/store";
  ASSERT_TRUE(openStore(dir, "job"));
  {
    RawDb raw(dir);
    raw.put(ts::kMeta, ts::kSchemaVersionKey, ts::encodeU32(2));
  }
  auto store = TileStore::open(dir, "job");
  ASSERT_FALSE(store.isOk());
  const auto& message = store.status().message();
  EXPECT_EQ(message.rfind(dir + ": ", 0), 0u) << message;
  EXPECT_NE(message.find("schema version 2"), std::string::npos) << message;
  EXPECT_NE(message.find("version 1"), std::string::npos) << message;
}

TEST(TileStore, DataWithoutSchemaVersionIsRefused) {
  const auto dir = testing::scratchDir() + "/store";
  {
    rocksdb::DBOptions options;
    options.create_if_missing = true;
    options.create_missing_column_families = true;
    std::vector<rocksdb::ColumnFamilyDescriptor> families = {
        {rocksdb::kDefaultColumnFamilyName, {}},
        {ts::kMeta, {}},
        {ts::kInputs, {}},
        {ts::kResults, {}},
        {ts::kState, {}}};
    std::vector<rocksdb::ColumnFamilyHandle*> handles;
    rocksdb::DB* db = nullptr;
    ASSERT_TRUE(rocksdb::DB::Open(options, dir, families, &handles, &db).ok());
    ASSERT_TRUE(db->Put(rocksdb::WriteOptions(), handles[3], ts::tileKey(1), "x").ok());
    for (auto* h : handles) ASSERT_TRUE(db->DestroyColumnFamilyHandle(h).ok());
    delete db;
  }
  auto store = TileStore::open(dir, "job");
  ASSERT_FALSE(store.isOk());
  EXPECT_NE(store.status().message().find(dir), std::string::npos);
}

TEST(TileStore, CorruptValuesNameTheirKey) {
  const auto dir = testing::scratchDir() + "/store";
  std::mt19937_64 rng(12);
  const auto good = randomResult(rng, 3);
  {
    auto store = openStore(dir, "job");
    ASSERT_TRUE(store);
    ASSERT_TRUE(store->putResult(5, good).isOk());
  }
  {
    RawDb raw(dir);
    raw.put(ts::kResults, ts::tileKey(7), "garbage");
    raw.put(ts::kState, ts::tileKey(8), "garbage");
    raw.put(ts::kInputs, ts::inputKey(9, 2, 3), "garbage, long enough for a header");
  }
  auto store = openStore(dir, "job");
  ASSERT_TRUE(store);
  expectSame(store->result(5).value(), good);

  auto r = store->result(7);
  ASSERT_FALSE(r.isOk());
  EXPECT_NE(r.status().message().find(dir + ": results/0x0000000000000007"), std::string::npos)
      << r.status().message();
  const Status all = store->forEachResult([](uint64_t, const TileResult&) { return Status::ok(); });
  ASSERT_FALSE(all.isOk());
  EXPECT_NE(all.message().find("results/0x0000000000000007"), std::string::npos) << all.message();

  auto done = store->isDone(8);
  ASSERT_FALSE(done.isOk());
  EXPECT_NE(done.status().message().find("state/0x0000000000000008"), std::string::npos)
      << done.status().message();

  auto in = store->inputs(9);
  ASSERT_FALSE(in.isOk());
  EXPECT_NE(in.status().message().find("inputs/0x0000000000000009/2/3"), std::string::npos)
      << in.status().message();
}

TEST(TileStore, ResultAndDoneMarkAreWrittenTogether) {
  const auto dir = testing::scratchDir() + "/store";
  std::mt19937_64 rng(13);
  {
    auto store = openStore(dir, "job");
    ASSERT_TRUE(store);
    ASSERT_TRUE(store->putScanTable("table").isOk());
    auto batch = store->ingest(100);
    for (uint64_t m = 0; m < 20; ++m) {
      ASSERT_TRUE(batch.add(m, randomInput(rng, 0, 0, 3, 3, 1)).isOk());
      EXPECT_FALSE(store->isDone(m).value());
    }
    ASSERT_TRUE(batch.flush().isOk());
    for (uint64_t m = 0; m < 20; m += 3) {
      const auto r = randomResult(rng, m);
      ASSERT_TRUE(store->putResult(m, r).isOk());
      EXPECT_TRUE(store->isDone(m).value());
      expectSame(store->result(m).value(), r);
    }
    ASSERT_TRUE(store->putResult(3, randomResult(rng, 1)).isOk());  // again
  }
  // Every write of the API above: the results and state families hold the same tiles.
  RawDb raw(dir);
  const auto results = raw.keys(ts::kResults);
  EXPECT_EQ(results.size(), 7u);
  EXPECT_EQ(results, raw.keys(ts::kState));
  EXPECT_TRUE(raw.keys(rocksdb::kDefaultColumnFamilyName).empty());
}

TEST(TileStore, TileListsRoundTripLittleEndianAndABadLengthIsRefused) {
  const auto dir = testing::scratchDir() + "/store";
  const std::vector<uint64_t> tiles = {0, 1, 0x0102030405060708ull, ~uint64_t{0}};
  {
    auto store = openStore(dir, "job");
    ASSERT_TRUE(store);
    ASSERT_TRUE(store->putTileList("tiles", tiles).isOk());
    ASSERT_TRUE(store->putMeta("odd", std::string(12, '\0')).isOk());
  }
  auto store = openStore(dir, "job");
  ASSERT_TRUE(store);
  EXPECT_EQ(store->tileList("tiles").value(), tiles);
  // The bytes: 8 per tile, least significant first.
  const std::string raw = store->meta("tiles").value();
  ASSERT_EQ(raw.size(), 32u);
  EXPECT_EQ(raw.substr(16, 8), std::string("\x08\x07\x06\x05\x04\x03\x02\x01", 8));
  EXPECT_EQ(store->tileList("none").status().code(), StatusCode::kNotFound);
  const auto odd = store->tileList("odd");
  EXPECT_EQ(odd.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(odd.status().message().find("not a list of u64"), std::string::npos);
}

TEST(TileStore, TileReachRoundTripsLittleEndianAndBadRecordsAreRefusedNamingTheKey) {
  const auto dir = testing::scratchDir() + "/store";
  const std::map<uint64_t, double> reach = {{0, 0}, {5, 0.25}, {0x0102030405060708ull, 3.5}};
  auto entry = [](uint64_t m, double r) {
    std::string e;
    for (int b = 0; b < 8; ++b) e.push_back(static_cast<char>(m >> (8 * b)));
    const auto bits = std::bit_cast<uint64_t>(r);
    for (int b = 0; b < 8; ++b) e.push_back(static_cast<char>(bits >> (8 * b)));
    return e;
  };
  {
    auto store = openStore(dir, "job");
    ASSERT_TRUE(store);
    ASSERT_TRUE(store->putTileReach("reach/0", reach).isOk());
    ASSERT_TRUE(store->putMeta("short", std::string(15, '\0')).isOk());
    ASSERT_TRUE(store->putMeta("descending", entry(5, 1) + entry(4, 1)).isOk());
    ASSERT_TRUE(store->putMeta("repeated", entry(5, 1) + entry(5, 1)).isOk());
    ASSERT_TRUE(store->putMeta("negative", entry(5, -1)).isOk());
    ASSERT_TRUE(store->putMeta("nan", entry(5, std::nan(""))).isOk());
    ASSERT_TRUE(store->putMeta("infinite", entry(5, HUGE_VAL)).isOk());
  }
  auto store = openStore(dir, "job");
  ASSERT_TRUE(store);
  EXPECT_EQ(store->tileReach("reach/0").value(), reach);
  // The bytes: (morton, reach) per tile, least significant first, Morton ascending.
  EXPECT_EQ(store->meta("reach/0").value(),
            entry(0, 0) + entry(5, 0.25) + entry(0x0102030405060708ull, 3.5));
  EXPECT_EQ(store->tileReach("none").status().code(), StatusCode::kNotFound);
  for (const char* key : {"short", "descending", "repeated", "negative", "nan", "infinite"}) {
    SCOPED_TRACE(key);
    const auto bad = store->tileReach(key);
    EXPECT_EQ(bad.status().code(), StatusCode::kInvalidArgument);
    EXPECT_NE(bad.status().message().find(std::string("meta/") + key), std::string::npos)
        << bad.status().message();
  }
}

TEST(TileStore, VerticesLandWithTheirResultAndReadBackInGidOrder) {
  const auto dir = testing::scratchDir() + "/store";
  std::mt19937_64 rng(17);
  // Two tiles sharing vertex 7 (written by both, same value); gids out of order.
  const std::string attrs_a("\x01\x02\x03", 3), attrs_b;
  const std::vector<StoredVertex> tile1 = {{9, 1.5, -2, 3, 90, attrs_a}, {7, 0.25, 0, -0.0, 70, attrs_b}};
  const std::vector<StoredVertex> tile2 = {{7, 0.25, 0, -0.0, 70, attrs_b},
                                           {(uint64_t{3} << 32) | 1, 4, 5, 6, 11, attrs_a}};
  {
    auto store = openStore(dir, "job");
    ASSERT_TRUE(store);
    ASSERT_TRUE(store->putResult(1, randomResult(rng, 2), tile1).isOk());
    ASSERT_TRUE(store->putResult(2, randomResult(rng, 2), tile2).isOk());
    ASSERT_TRUE(store->putMeta("ingested/0", "yes").isOk());
    EXPECT_FALSE(store->putMeta(ts::kFingerprintKey, "other").isOk());
    EXPECT_FALSE(store->putMeta(ts::kSchemaVersionKey, ts::encodeU32(1)).isOk());
  }
  auto store = openStore(dir, "job");
  ASSERT_TRUE(store);
  EXPECT_EQ(store->meta("ingested/0").value(), "yes");
  EXPECT_EQ(store->meta("ingested/1").status().code(), StatusCode::kNotFound);
  std::vector<std::tuple<uint64_t, double, uint32_t, std::string>> seen;
  ASSERT_TRUE(store
                  ->forEachVertex([&](const StoredVertex& v) {
                    seen.emplace_back(v.gid, v.x, v.source, std::string(v.attributes));
                    return Status::ok();
                  })
                  .isOk());
  const std::vector<std::tuple<uint64_t, double, uint32_t, std::string>> want = {
      {7, 0.25, 70, ""}, {9, 1.5, 90, attrs_a}, {(uint64_t{3} << 32) | 1, 4, 11, attrs_a}};
  EXPECT_EQ(seen, want);
  std::vector<std::string> buffer;
  auto got = store->vertices({(uint64_t{3} << 32) | 1, 7}, buffer);
  ASSERT_TRUE(got.isOk()) << got.status().message();
  ASSERT_EQ(got->size(), 2u);
  EXPECT_EQ((*got)[0].y, 5);
  EXPECT_EQ((*got)[0].attributes, attrs_a);
  EXPECT_EQ((*got)[1].gid, 7u);
  EXPECT_TRUE(std::signbit((*got)[1].z));
  auto missing = store->vertices({7, 8}, buffer);
  ASSERT_EQ(missing.status().code(), StatusCode::kNotFound);
  EXPECT_NE(missing.status().message().find("vertices/0x0000000000000008"), std::string::npos)
      << missing.status().message();
}

// Reads between puts and after reopening: the vertices' memtable (a vector, flushed before a
// read) and the tables it was flushed to give every vertex put so far, whichever order the
// gids are asked in; oracle: a map of what was put.
TEST(TileStore, VerticesReadBackBetweenPutsAndAfterReopening) {
  const auto dir = testing::scratchDir() + "/store";
  std::mt19937_64 rng(23);
  std::map<uint64_t, std::tuple<double, uint32_t, std::string>> want;
  std::vector<std::string> attrs;  // StoredVertex views its attributes
  auto checkAll = [&](TileStore& store) {
    std::vector<std::pair<uint64_t, std::tuple<double, uint32_t, std::string>>> seen;
    ASSERT_TRUE(store
                    .forEachVertex([&](const StoredVertex& v) {
                      seen.emplace_back(v.gid,
                                        std::tuple(v.x, v.source, std::string(v.attributes)));
                      return Status::ok();
                    })
                    .isOk());
    const std::vector<std::pair<uint64_t, std::tuple<double, uint32_t, std::string>>> all(
        want.begin(), want.end());
    EXPECT_EQ(seen, all);
  };
  {
    auto store = openStore(dir, "job");
    ASSERT_TRUE(store);
    for (uint64_t tile = 0; tile < 6; ++tile) {
      std::vector<StoredVertex> vertices;
      attrs.clear();
      attrs.reserve(3000);
      for (int i = 0; i < 3000; ++i) {
        // A third of them again from earlier tiles (the same value), the rest new.
        uint64_t gid = (uint64_t{rng() % 3} << 32) | (rng() % 100000);
        if (!want.empty() && i % 3 == 0) gid = std::next(want.begin(), rng() % want.size())->first;
        auto it = want.find(gid);
        if (it == want.end())
          it = want.emplace(gid, std::tuple(randomDouble(rng), static_cast<uint32_t>(rng()),
                                            std::string(rng() % 4, static_cast<char>(rng()))))
                   .first;
        attrs.push_back(std::get<2>(it->second));
        vertices.push_back(
            {gid, std::get<0>(it->second), 0, 0, std::get<1>(it->second), attrs.back()});
      }
      ASSERT_TRUE(store->putResult(tile, randomResult(rng, 3), vertices).isOk());
      // Some of every vertex so far, in random order, then sorted.
      std::vector<uint64_t> gids;
      for (const auto& [g, v] : want)
        if (rng() % 4 == 0) gids.push_back(g);
      std::shuffle(gids.begin(), gids.end(), rng);
      for (int sorted = 0; sorted < 2; ++sorted) {
        if (sorted) std::sort(gids.begin(), gids.end());
        std::vector<std::string> buffer;
        auto got = store->vertices(gids, buffer);
        ASSERT_TRUE(got.isOk()) << got.status().message();
        ASSERT_EQ(got->size(), gids.size());
        for (size_t i = 0; i < gids.size(); ++i) {
          EXPECT_EQ((*got)[i].gid, gids[i]);
          EXPECT_EQ(std::tuple((*got)[i].x, (*got)[i].source, std::string((*got)[i].attributes)),
                    want.at(gids[i]));
        }
      }
      if (tile % 2 == 1) checkAll(*store);
    }
  }
  auto store = openStore(dir, "job");
  ASSERT_TRUE(store);
  checkAll(*store);
}

TEST(TileStore, ConcurrentPutResultOfDistinctTilesAllLand) {
  const auto dir = testing::scratchDir() + "/store";
  auto store = openStore(dir, "job");
  ASSERT_TRUE(store);
  constexpr int kThreads = 4, kPerThread = 40;
  std::vector<std::vector<TileResult>> want(kThreads);
  std::mt19937_64 rng(14);
  for (auto& w : want) {
    for (int i = 0; i < kPerThread; ++i) w.push_back(randomResult(rng, rng() % 50));
  }
  std::vector<std::thread> threads;
  std::vector<int> failures(kThreads, 0);
  for (int t = 0; t < kThreads; ++t) {
    threads.emplace_back([&, t] {
      for (int i = 0; i < kPerThread; ++i) {
        const uint64_t m = static_cast<uint64_t>(i * kThreads + t);
        if (!store->putResult(m, want[t][i]).isOk()) ++failures[t];
        auto done = store->isDone(m);
        if (!done.isOk() || !*done) ++failures[t];
        auto other = store->isDone(static_cast<uint64_t>(i * kThreads + (t + 1) % kThreads));
        if (!other.isOk()) ++failures[t];
      }
    });
  }
  for (auto& th : threads) th.join();
  EXPECT_EQ(failures, std::vector<int>(kThreads, 0));
  uint64_t count = 0;
  ASSERT_TRUE(store
                  ->forEachResult([&](uint64_t m, const TileResult& r) {
                    EXPECT_EQ(m, count);
                    expectSame(r, want[m % kThreads][m / kThreads]);
                    ++count;
                    return Status::ok();
                  })
                  .isOk());
  EXPECT_EQ(count, uint64_t{kThreads * kPerThread});
}

}  // namespace
}  // namespace meshfuse
