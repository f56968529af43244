// MappedFile: the bytes of the file, mapped only from min_bytes up; pages given back read the
// same again; a missing file or a folder is an error naming the path.
#include "meshfuse/io/mapped_file.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "support/test_paths.h"

namespace meshfuse {
namespace {

namespace fs = std::filesystem;

TEST(MappedFile, MapsTheBytesAndReadsThemAgainAfterRelease) {
  const std::string dir = testing::scratchDir();
  const std::string path = dir + "/bytes.bin";
  std::string want(3 * 4096 + 123, '\0');
  for (size_t i = 0; i < want.size(); ++i) want[i] = static_cast<char>(i * 7 + i / 4096);
  std::ofstream(path, std::ios::binary) << want;

  MappedFile m;
  ASSERT_TRUE(m.map(path).isOk());
  ASSERT_TRUE(m.mapped());
  EXPECT_EQ(m.size(), want.size());
  EXPECT_TRUE(m.bytes() == want);
  m.releaseBefore(5000);  // the first page
  m.release(4096, 9000);  // the second (the third is not whole within)
  m.release();
  m.releaseBefore(want.size());
  EXPECT_TRUE(m.bytes() == want);

  // Below min_bytes, or empty: nothing mapped, no error.
  MappedFile small;
  EXPECT_TRUE(small.map(path, want.size() + 1).isOk());
  EXPECT_FALSE(small.mapped());
  EXPECT_TRUE(small.map(path, want.size()).isOk());
  EXPECT_TRUE(small.mapped());
  const std::string empty = dir + "/empty.bin";
  std::ofstream(empty, std::ios::binary).flush();
  EXPECT_TRUE(small.map(empty).isOk());
  EXPECT_FALSE(small.mapped());

  for (const std::string& bad : {dir + "/missing.bin", dir}) {
    MappedFile none;
    const Status st = none.map(bad);
    EXPECT_FALSE(st.isOk());
    EXPECT_NE(st.message().find(bad), std::string::npos) << st.message();
    EXPECT_FALSE(none.mapped());
  }
  fs::remove_all(dir);
}

}  // namespace
}  // namespace meshfuse
