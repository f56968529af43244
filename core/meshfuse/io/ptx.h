// Leica PTX (ascii), single- and multi-scan files.
//
// A scan is a header of 10 lines - cols, rows, the registered scanner position, the three
// registered scanner axes, a 4x4 transform (row-vector convention: world = [x y z 1] * M, the
// last row holds the translation) - then cols x rows point lines `x y z intensity [r g b]`,
// column by column (all rows of column 0 first). `0 0 0` (with any intensity) is a pixel
// without a return. A file may hold several scans one after another.
//
// Coordinates stay in double end to end: georeferenced scans sit at 1e5 .. 1e6 m, where float
// loses millimetres. The reader streams: memory is one column of points (the caller decides
// what to keep), and every error names the file and the line.
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "meshfuse/common/status.h"
#include "meshfuse/geometry/vec3.h"
#include "meshfuse/mesh/scan_mesh.h"

namespace meshfuse {

struct PtxScanHeader {
  uint32_t cols = 0, rows = 0;
  Vec3 scanner;                 // registered scanner position (line 3)
  std::array<Vec3, 3> axes;     // registered scanner axes (lines 4-6)
  double transform[4][4] = {};  // lines 7-10, row-vector convention
  uint32_t index_in_file = 0;   // 0 for the first scan of the file
  uint64_t header_line = 0;     // 1-based line of the scan's first header line
  bool has_rgb = false;         // known after the first point line
};

// A rigid pose as a PTX header: axes = the rows of r (the scanner's local axes in the world
// frame), transform = [r | 0; scanner 1] in the row-vector convention.
PtxScanHeader rigidPtxHeader(uint32_t cols, uint32_t rows, const double (&r)[3][3],
                             const Vec3& scanner);

struct PtxPoint {
  Vec3 position;        // registered (transform applied), double
  float intensity = 0;  // as in the file
  uint8_t rgb[3] = {0, 0, 0};
  bool valid = false;  // false for a no-return pixel (0 0 0 in the file)
};

struct PtxReadOptions {
  // Bytes read from the file at a time. The reader holds at most this plus one line (lines are
  // limited to 64 KiB), whatever the file's size. Tests make it tiny so that chunk boundaries
  // fall inside numbers, inside CRLF pairs and inside lines.
  size_t chunk_bytes = size_t(4) << 20;
};

// Streaming reader. Usage (readPtxScans in ptx.cpp checks every Result on the way):
//   auto r = PtxReader::open(path); PtxScanHeader h; std::vector<PtxPoint> col;
//   while ((*r)->nextScan(h).value())
//     while ((*r)->nextColumn(col).value()) use(col);  // col.size() == h.rows
class PtxReader {
 public:
  static Result<std::unique_ptr<PtxReader>> open(const std::string& path);
  static Result<std::unique_ptr<PtxReader>> open(const std::string& path,
                                                 const PtxReadOptions& options);
  virtual ~PtxReader() = default;
  // Reads the next scan's header; false at the end of the file. The previous scan must have
  // been read to its end (or it is skipped, its lines still checked). header.has_rgb is set
  // from the scan's first point line, which nextScan looks at without consuming it. Blank lines
  // (only spaces, tabs, CR) are allowed before a scan header and at the end of the file, nowhere
  // else. A file without any scan is an error.
  virtual Result<bool> nextScan(PtxScanHeader& header) = 0;
  // Reads the current scan's next column (header.rows points); false when the scan is done.
  // A no-return point has valid = false and position (0, 0, 0), untransformed.
  virtual Result<bool> nextColumn(std::vector<PtxPoint>& column) = 0;
  // Bytes of the file parsed so far (whole lines), for progress.
  virtual uint64_t bytesRead() const = 0;
  // Errors are Status::invalid with "<path>: line N: ..." (N 1-based); scans are named
  // "scan #k", k 0-based as in readPtxScans' "path#k". After an error every call returns it.
};

struct PtxWriteOptions {
  // Colour (r g b) on every point line, for every scan of the file (header.has_rgb is ignored).
  bool rgb = false;
  // How point lines write the local coordinates and the intensity (headers always get shortest
  // round-trip digits: the transform stays exact).
  //  - unset: shortest round-trip digits (std::to_chars), the local coordinates refined against
  //    the reader's transform arithmetic; reading back gives the world coordinates to the
  //    spacing of doubles (under 5e-10 m up to 1e6 m) and the intensity exactly.
  //  - kMinFixedDecimals..kMaxFixedDecimals: fixed notation with that many decimals, as scanner
  //    software writes PTX (Leica Cyclone: 6 for metres, 1 micrometre). Each number is its exact
  //    binary value rounded to the nearest multiple of 10^-d, ties to even: the characters of
  //    std::printf("%.*f", d, v), a negative value that rounds to zero included ("-0.000000").
  //    Each local coordinate is then off by at most 0.5 10^-d, so reading back gives world
  //    coordinates within 0.5 10^-d sqrt(3) m (Euclidean; 0.87 um for d = 6) plus a few spacings
  //    of doubles at the coordinates' magnitude (about 1e-9 m at 1e6 m), and the intensity
  //    within 0.5 10^-d plus half a float spacing. No refinement against the reader's
  //    transform: the quantisation dominates it. About 2.5 times as fast as shortest digits
  //    (meshfuse-ptx-bench), and 0.6 times the bytes for d = 6.
  std::optional<int> fixed_decimals;
  static constexpr int kMinFixedDecimals = 1, kMaxFixedDecimals = 8;
};

// Streaming writer (scansim). Points are given column by column, in registered coordinates;
// the writer stores them in scanner-local coordinates with the scan's transform, as Leica does.
class PtxWriter {
 public:
  // Writes to `path` through a temporary name in the same folder; commit() renames it into
  // place; a writer destroyed without commit() removes it. Memory is one fixed buffer.
  // Refuses (Status::invalid) fixed_decimals outside [kMinFixedDecimals, kMaxFixedDecimals].
  static Result<std::unique_ptr<PtxWriter>> create(const std::string& path,
                                                   const PtxWriteOptions& options);
  // Shortest round-trip digits, with or without colour.
  static Result<std::unique_ptr<PtxWriter>> create(const std::string& path, bool rgb);
  virtual ~PtxWriter() = default;
  // Writes cols, rows, scanner, axes and transform (index_in_file, header_line and has_rgb
  // are ignored). The transform must be rigid (rotation rows orthonormal within 1e-9) with
  // last column 0 0 0 1: local = (world - t) * R^T. The previous scan must be complete.
  virtual Status beginScan(const PtxScanHeader& header) = 0;
  // header.rows points of the next column. Valid points need finite coordinates and intensity
  // and must not be written as 0 0 0, which reads back as no return: with shortest digits a
  // point exactly at the scanner (local 0 0 0) is refused, with fixed decimals also one whose
  // local coordinates all round to zero (within 0.5 10^-d of the scanner on each axis; the
  // writer does not move it). Invalid points are written `0 0 0 0` (`0 0 0 0 0 0 0` with rgb).
  // Numbers as PtxWriteOptions says. A refused column writes nothing; the writer stays usable.
  virtual Status writeColumn(const std::vector<PtxPoint>& column) = 0;
  // Every scan must be complete and at least one written.
  virtual Status commit() = 0;
};

// Every scan of a PTX file as a ScanMesh: a range grid (row r, column c -> cell r * cols + c),
// vertices for the points with a return only (source_index = position among the point
// lines), double positions, attributes `float intensity` and, if the file has colour,
// `uchar red, green, blue`, a viewpoint sensor at the registered scanner position. Not
// triangulated (see triangulateRangeGrid). Files are read through PtxReader.
Result<std::vector<ScanMesh>> readPtxScans(const std::string& path);

// The ScanMesh readPtxScans makes of a scan, without its points: the name (path, or path#k for
// the k-th scan of the file), double positions, the viewpoint sensor and the attribute columns
// (empty): intensity, and red, green, blue if the scan has colour.
ScanMesh ptxScanShell(const PtxScanHeader& header, const std::string& path);

}  // namespace meshfuse
