// A file mapped read-only, whose pages can be given back as they are passed (they leave the
// process; the page cache keeps them, so touching them again costs a soft fault, not a read).
// Used for large input files (the PLY reader) and for spills written once, then read (the
// streamed mesh ingest).
#pragma once

#include <cstddef>
#include <string>
#include <string_view>

#include "meshfuse/common/status.h"

namespace meshfuse {

class MappedFile {
 public:
  MappedFile() = default;
  ~MappedFile() { unmap(); }
  MappedFile(const MappedFile&) = delete;
  MappedFile& operator=(const MappedFile&) = delete;

  // How the pages will be read: kSequential has the kernel read ahead far and drop pages
  // behind (madvise MADV_SEQUENTIAL), for a file parsed front to back; kAsNeeded leaves the
  // default, for a file read at random.
  enum class Access { kAsNeeded, kSequential };
  // Maps `path` if it is a regular file of at least min_bytes (and not empty); otherwise, or
  // if it cannot be opened or mapped, nothing is mapped, and the status says why (ok for a
  // file too small or empty).
  Status map(const std::string& path, size_t min_bytes = 1, Access access = Access::kAsNeeded);
  bool mapped() const { return data_ != nullptr; }
  const char* data() const { return data_; }
  size_t size() const { return size_; }
  std::string_view bytes() const { return {data_, size_}; }

  // The whole pages within [begin, end) go.
  void release(size_t begin, size_t end);
  void release() { release(0, size_); }
  // The pages wholly before `offset` go, those given back before by this call not again.
  void releaseBefore(size_t offset);

 private:
  void unmap();
  const char* data_ = nullptr;
  size_t size_ = 0, released_ = 0;
};

}  // namespace meshfuse
