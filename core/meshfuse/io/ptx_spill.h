// A PTX scan spilled to a binary file, column by column, to be read again a few columns at a
// time: the GridColumnSource a scan too large to hold whole is triangulated from
// (triangulateRangeGridStream). One record of 32 bytes per point line, little-endian: x, y, z
// (registered, f64), intensity (f32), red, green, blue, has-return (u8); a no-return point's
// record is all zeros. Memory: the column offsets (4 bytes a column) and what a read returns.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "meshfuse/common/status.h"
#include "meshfuse/io/ptx.h"
#include "meshfuse/mesh/scan_mesh.h"
#include "meshfuse/scan/range_grid_triangulation.h"

namespace meshfuse {

class PtxSpill : public GridColumnSource {
 public:
  // Reads the columns of the scan whose header `reader` has just returned into a new file at
  // `spill_path` (removed again when the PtxSpill goes). `file` names the input in messages
  // (and becomes the scan's name: file, or file#k for the k-th scan of a file).
  static Result<std::unique_ptr<PtxSpill>> write(PtxReader& reader, const PtxScanHeader& header,
                                                 const std::string& file,
                                                 const std::string& spill_path);
  ~PtxSpill() override;
  PtxSpill(const PtxSpill&) = delete;
  PtxSpill& operator=(const PtxSpill&) = delete;

  uint32_t cols() const override { return cols_; }
  uint32_t rows() const override { return rows_; }
  uint32_t firstVertex(uint32_t c) const override { return first_[c]; }
  Status read(uint32_t c0, uint32_t c1, GridColumns& out) override;

  // The scan without its points, as readPtxScans names and describes it (ptxScanShell).
  const ScanMesh& header() const { return header_; }

 private:
  PtxSpill() = default;
  std::string path_;
  int fd_ = -1;
  uint32_t cols_ = 0, rows_ = 0;
  bool rgb_ = false;
  std::vector<uint32_t> first_;  // cols + 1
  ScanMesh header_;
};

}  // namespace meshfuse
