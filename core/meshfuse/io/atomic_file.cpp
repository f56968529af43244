#include "meshfuse/io/atomic_file.h"

#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstdint>
#include <cstring>
#include <filesystem>

namespace meshfuse {

Status openTemporary(const std::string& path, std::string& tmp, std::FILE*& f) {
  namespace fs = std::filesystem;
  static std::atomic<uint64_t> counter{0};
  const fs::path target(path);
  // Built by appending: GCC 12 warns falsely (-Wrestrict, PR105329) on "." + std::string&&.
  std::string tmp_name(1, '.');
  tmp_name += target.filename().string();
  tmp_name += ".tmp.";
  tmp_name += std::to_string(::getpid());
  tmp_name += '.';
  tmp_name += std::to_string(counter++);
  tmp = (target.parent_path() / tmp_name).string();
  f = std::fopen(tmp.c_str(), "wb");
  if (!f) return Status::ioError(path + ": cannot create: " + std::strerror(errno));
  std::setvbuf(f, nullptr, _IONBF, 0);
  return Status::ok();
}

Status writeAll(const std::string& path, std::FILE* f, const char* data, size_t n) {
  if (std::fwrite(data, 1, n, f) == n) return Status::ok();
  return Status::ioError(path + ": write failed: " + std::strerror(errno));
}

Status commitTemporary(const std::string& path, const std::string& tmp, std::FILE* f) {
  if (std::fclose(f) != 0) {
    const int err = errno;
    std::remove(tmp.c_str());
    return Status::ioError(path + ": write failed: " + std::strerror(err));
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) {
    std::remove(tmp.c_str());
    return Status::ioError(path + ": cannot rename into place: " + ec.message());
  }
  return Status::ok();
}

void discardTemporary(const std::string& tmp, std::FILE* f) {
  std::fclose(f);
  std::remove(tmp.c_str());
}

Status writeFileAtomically(const std::string& path, const std::string& bytes) {
  std::string tmp;
  std::FILE* f = nullptr;
  MESHFUSE_RETURN_IF_ERROR(openTemporary(path, tmp, f));
  if (Status st = writeAll(path, f, bytes.data(), bytes.size()); !st.isOk()) {
    discardTemporary(tmp, f);
    return st;
  }
  return commitTemporary(path, tmp, f);
}

}  // namespace meshfuse
