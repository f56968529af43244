// A tile store's RocksDB database opened raw, for tests that look at or change what the
// TileStore wrote (its schema: meshfuse/store/tile_store.h). The test links RocksDB itself.
#pragma once

#include <gtest/gtest.h>
#include <rocksdb/db.h>
#include <rocksdb/options.h>
#include <rocksdb/table_properties.h>

#include <memory>
#include <set>
#include <string>
#include <vector>

#include "meshfuse/store/tile_store.h"

namespace meshfuse::testing {

class RawDb {
 public:
  explicit RawDb(const std::string& dir) {
    std::vector<rocksdb::ColumnFamilyDescriptor> families;
    for (const char* name :
         {rocksdb::kDefaultColumnFamilyName.c_str(), tile_store::kMeta, tile_store::kInputs,
          tile_store::kResults, tile_store::kState, tile_store::kVertices}) {
      families.emplace_back(name, rocksdb::ColumnFamilyOptions());
    }
    const auto s = rocksdb::DB::Open(rocksdb::DBOptions(), dir, families, &handles_, &db_);
    EXPECT_TRUE(s.ok()) << s.ToString();
  }
  ~RawDb() {
    if (!db_) return;
    for (auto* h : handles_) db_->DestroyColumnFamilyHandle(h).PermitUncheckedError();
    delete db_;
  }
  rocksdb::ColumnFamilyHandle* family(const std::string& name) {
    for (auto* h : handles_) {
      if (h->GetName() == name) return h;
    }
    ADD_FAILURE() << "no column family " << name;
    return handles_[0];
  }
  void put(const std::string& cf, const std::string& key, const std::string& value) {
    ASSERT_TRUE(db_->Put(rocksdb::WriteOptions(), family(cf), key, value).ok());
  }
  // The value under key ("" and a failure if there is none).
  std::string get(const std::string& cf, const std::string& key) {
    std::string value;
    const auto s = db_->Get(rocksdb::ReadOptions(), family(cf), key, &value);
    EXPECT_TRUE(s.ok()) << key << ": " << s.ToString();
    return value;
  }
  void remove(const std::string& cf, const std::string& key) {
    ASSERT_TRUE(db_->Delete(rocksdb::WriteOptions(), family(cf), key).ok());
  }
  // The compression of each table file in the family (RocksDB's names: "LZ4", "ZSTD", ...).
  std::set<std::string> tableCompressions(const std::string& cf) {
    rocksdb::TablePropertiesCollection tables;
    EXPECT_TRUE(db_->GetPropertiesOfAllTables(family(cf), &tables).ok());
    std::set<std::string> out;
    for (const auto& [file, properties] : tables) out.insert(properties->compression_name);
    return out;
  }
  std::vector<std::string> keys(const std::string& cf) {
    std::vector<std::string> out;
    std::unique_ptr<rocksdb::Iterator> it(db_->NewIterator(rocksdb::ReadOptions(), family(cf)));
    for (it->SeekToFirst(); it->Valid(); it->Next()) out.push_back(it->key().ToString());
    EXPECT_TRUE(it->status().ok());
    return out;
  }

 private:
  rocksdb::DB* db_ = nullptr;
  std::vector<rocksdb::ColumnFamilyHandle*> handles_;
};

}  // namespace meshfuse::testing
