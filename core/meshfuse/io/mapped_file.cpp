#include "meshfuse/io/mapped_file.h"

#include <algorithm>
#include <cerrno>
#include <cstring>

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

namespace meshfuse {

namespace {
size_t pageSize() { return static_cast<size_t>(::sysconf(_SC_PAGESIZE)); }
}  // namespace

Status MappedFile::map(const std::string& path, size_t min_bytes, Access access) {
  unmap();
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return Status::ioError(path + ": cannot open: " + std::strerror(errno));
  struct stat st;
  if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
    ::close(fd);
    return Status::ioError(path + ": not a regular file");
  }
  const auto size = static_cast<uint64_t>(st.st_size);
  if (size == 0 || size < min_bytes) {
    ::close(fd);
    return Status::ok();
  }
  void* p = ::mmap(nullptr, static_cast<size_t>(size), PROT_READ, MAP_SHARED, fd, 0);
  const int error = errno;
  ::close(fd);  // (the mapping keeps the file)
  if (p == MAP_FAILED) return Status::ioError(path + ": cannot map: " + std::strerror(error));
  data_ = static_cast<const char*>(p);
  size_ = static_cast<size_t>(size);
  if (access == Access::kSequential) ::madvise(p, size_, MADV_SEQUENTIAL);
  return Status::ok();
}

void MappedFile::unmap() {
  if (data_) ::munmap(const_cast<char*>(data_), size_);
  data_ = nullptr;
  size_ = released_ = 0;
}

void MappedFile::release(size_t begin, size_t end) {
  const size_t page = pageSize();
  begin = (begin + page - 1) / page * page;
  end = std::min(end, size_) / page * page;
  if (data_ && begin < end)
    ::madvise(const_cast<char*>(data_) + begin, end - begin, MADV_DONTNEED);
}

void MappedFile::releaseBefore(size_t offset) {
  const size_t end = std::min(offset, size_) / pageSize() * pageSize();
  if (end > released_) {
    release(released_, end);
    released_ = end;
  }
}

}  // namespace meshfuse
