#include "meshfuse/scan/load_scan.h"

#include <chrono>

#include "meshfuse/io/ply_reader.h"
#include "meshfuse/scan/registration.h"

namespace meshfuse {

Result<ScanMesh> loadScan(const std::string& path, const LoadOptions& options, LoadReport* report) {
  LoadReport local;
  LoadReport& rep = report ? *report : local;
  auto t0 = std::chrono::steady_clock::now();
  const ConfEntry* entry = nullptr;
  if (options.registration) {
    entry = options.registration->find(path);
    if (!entry)
      return Status::invalid(path + ": not listed in " + options.registration->conf_path +
                             " (every input needs a 'bmesh' line there)");
  }
  auto read = readPly(path);
  if (!read.isOk()) return read.status();
  ScanMesh scan = std::move(read).value();
  if (entry) {
    applyRegistration(scan, entry->transform);
    scan.sensor = stanfordSensor(entry->transform);
  } else if (scan.grid) {
    scan.sensor = stanfordSensor(RigidTransform{});
  }
  rep.seconds_read = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (scan.triangles.empty() && scan.grid) {
    t0 = std::chrono::steady_clock::now();
    MESHFUSE_RETURN_IF_ERROR(triangulateRangeGrid(scan, options.grid, &rep.grid));
    rep.triangulated = true;
    rep.seconds_triangulate =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  }
  if (scan.triangles.empty())
    return Status::invalid(path + (scan.grid ? ": range grid yields no triangles"
                                             : ": no triangles (no faces and no range_grid)"));
  return scan;
}

}  // namespace meshfuse
