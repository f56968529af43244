#include "meshfuse/io/ptx_spill.h"

#include <fcntl.h>
#include <unistd.h>

#include <bit>
#include <cerrno>
#include <cstring>

namespace meshfuse {

namespace {

constexpr size_t kRecordBytes = 32;
static_assert(std::endian::native == std::endian::little, "records are written as in memory");

Status ioError(const std::string& path, const char* what) {
  return Status::invalid(path + ": " + what + ": " + std::strerror(errno));
}

}  // namespace

PtxSpill::~PtxSpill() {
  if (fd_ >= 0) ::close(fd_);
  if (!path_.empty()) ::unlink(path_.c_str());
}

Result<std::unique_ptr<PtxSpill>> PtxSpill::write(PtxReader& reader, const PtxScanHeader& h,
                                                  const std::string& file,
                                                  const std::string& spill_path) {
  std::unique_ptr<PtxSpill> s(new PtxSpill());
  s->fd_ = ::open(spill_path.c_str(), O_RDWR | O_CREAT | O_TRUNC | O_CLOEXEC, 0600);
  if (s->fd_ < 0) return ioError(spill_path, "cannot create the spill file");
  s->path_ = spill_path;
  s->cols_ = h.cols;
  s->rows_ = h.rows;
  s->rgb_ = h.has_rgb;
  s->first_.assign(size_t(h.cols) + 1, 0);
  s->header_ = ptxScanShell(h, file);
  const ScanMesh& m = s->header_;
  std::vector<PtxPoint> points;
  std::vector<unsigned char> buf(size_t(h.rows) * kRecordBytes);
  uint32_t c = 0;
  uint64_t offset = 0;
  while (true) {
    Result<bool> more = reader.nextColumn(points);
    if (!more.isOk()) return more.status();
    if (!*more) break;
    std::memset(buf.data(), 0, buf.size());
    uint32_t n = 0;
    for (uint32_t r = 0; r < h.rows; ++r) {
      const PtxPoint& p = points[r];
      if (!p.valid) continue;
      unsigned char* rec = buf.data() + size_t(r) * kRecordBytes;
      const double xyz[3] = {p.position.x, p.position.y, p.position.z};
      std::memcpy(rec, xyz, 24);
      std::memcpy(rec + 24, &p.intensity, 4);
      std::memcpy(rec + 28, p.rgb, 3);
      rec[31] = 1;
      ++n;
    }
    s->first_[c + 1] = s->first_[c] + n;
    for (size_t done = 0; done < buf.size();) {
      const ssize_t w =
          ::pwrite(s->fd_, buf.data() + done, buf.size() - done, static_cast<off_t>(offset + done));
      if (w < 0 && errno == EINTR) continue;
      if (w <= 0) return ioError(spill_path, "cannot write the spill file");
      done += static_cast<size_t>(w);
    }
    offset += buf.size();
    ++c;
  }
  if (c != h.cols)
    return Status::invalid(m.file + ": " + std::to_string(c) + " of " + std::to_string(h.cols) +
                           " columns");  // the reader reports a short scan first
  return s;
}

Status PtxSpill::read(uint32_t c0, uint32_t c1, GridColumns& out) {
  if (c0 > c1 || c1 > cols_) return Status::invalid(path_ + ": columns out of range");
  out = GridColumns{};
  out.c0 = c0;
  out.c1 = c1;
  out.first_vertex = first_[c0];
  const size_t cells = size_t(c1 - c0) * rows_, points = first_[c1] - first_[c0];
  std::vector<unsigned char> buf(cells * kRecordBytes);
  const uint64_t offset = uint64_t(c0) * rows_ * kRecordBytes;
  for (size_t done = 0; done < buf.size();) {
    const ssize_t r =
        ::pread(fd_, buf.data() + done, buf.size() - done, static_cast<off_t>(offset + done));
    if (r < 0 && errno == EINTR) continue;
    if (r < 0) return ioError(path_, "cannot read the spill file");
    if (r == 0) return Status::invalid(path_ + ": spill file shorter than written");
    done += static_cast<size_t>(r);
  }
  out.cell.resize(cells);
  out.positions.reserve(points);
  out.source.reserve(points);
  std::vector<float> intensity;
  intensity.reserve(points);
  std::vector<uint8_t> rgb[3];
  if (rgb_)
    for (auto& v : rgb) v.reserve(points);
  for (size_t i = 0; i < cells; ++i) {
    const unsigned char* rec = buf.data() + i * kRecordBytes;
    if (!rec[31]) {
      out.cell[i] = kNoIndex;
      continue;
    }
    out.cell[i] = static_cast<uint32_t>(out.positions.size());
    double xyz[3];
    std::memcpy(xyz, rec, 24);
    out.positions.push_back({xyz[0], xyz[1], xyz[2]});
    out.source.push_back(static_cast<uint32_t>(uint64_t(c0) * rows_ + i));
    float f;
    std::memcpy(&f, rec + 24, 4);
    intensity.push_back(f);
    if (rgb_)
      for (int k = 0; k < 3; ++k) rgb[k].push_back(rec[28 + k]);
  }
  if (out.positions.size() != points)
    return Status::invalid(path_ + ": spill file does not hold what was written");
  out.attributes = header_.attributes;
  out.attributes[0].bytes.resize(intensity.size() * 4);
  if (!intensity.empty())
    std::memcpy(out.attributes[0].bytes.data(), intensity.data(), 4 * intensity.size());
  if (rgb_)
    for (int k = 0; k < 3; ++k) out.attributes[1 + k].bytes.assign(rgb[k].begin(), rgb[k].end());
  return Status::ok();
}

}  // namespace meshfuse
