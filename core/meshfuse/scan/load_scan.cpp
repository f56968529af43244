#include "meshfuse/scan/load_scan.h"

#include <algorithm>
#include <cctype>
#include <chrono>

#include "meshfuse/common/seconds.h"
#include "meshfuse/io/ply_reader.h"
#include "meshfuse/io/ptx.h"
#include "meshfuse/scan/registration.h"

namespace meshfuse {

namespace {

// The file's .conf entry (nullptr without a .conf); fails for a file the .conf does not list.
Result<const ConfEntry*> registrationOf(const std::string& path, const LoadOptions& options) {
  if (!options.registration) return static_cast<const ConfEntry*>(nullptr);
  const ConfEntry* entry = options.registration->find(path);
  if (!entry)
    return Status::invalid(path + ": not listed in " + options.registration->conf_path +
                           " (every input needs a 'bmesh' line there)");
  return entry;
}

}  // namespace

Result<ScanMesh> loadScan(const std::string& path, const LoadOptions& options, LoadReport* report) {
  LoadReport local;
  LoadReport& rep = report ? *report : local;
  auto t0 = std::chrono::steady_clock::now();
  auto registered = registrationOf(path, options);
  if (!registered.isOk()) return registered.status();
  const ConfEntry* entry = *registered;
  auto read = readPly(path);
  if (!read.isOk()) return read.status();
  ScanMesh scan = std::move(read).value();
  if (entry) {
    applyRegistration(scan, entry->transform);
    scan.sensor = stanfordSensor(entry->transform);
  } else if (scan.grid) {
    scan.sensor = stanfordSensor(RigidTransform{});
  }
  rep.seconds_read = secondsSince(t0);
  if (!options.triangulate) return scan;
  if (scan.triangles.empty() && scan.grid) {
    t0 = std::chrono::steady_clock::now();
    MESHFUSE_RETURN_IF_ERROR(triangulateRangeGrid(scan, options.grid, &rep.grid));
    rep.triangulated = true;
    rep.seconds_triangulate = secondsSince(t0);
  }
  if (scan.triangles.empty())
    return Status::invalid(path + (scan.grid ? ": range grid yields no triangles"
                                             : ": no triangles (no faces and no range_grid)"));
  scan.grid.reset();  // triangulated: nothing reads it again (memory for the next scan)
  return scan;
}

Result<uint64_t> streamScan(const std::string& path, const LoadOptions& options,
                            const PlyMeshSink& sink) {
  auto registered = registrationOf(path, options);
  if (!registered.isOk()) return registered.status();
  const ConfEntry* entry = *registered;
  PlyMeshSink moving = sink;
  if (entry) {
    moving.begin = [&](const ScanMesh& columns, uint32_t vertex_count) {
      ScanMesh c = columns;
      applyRegistration(c, entry->transform);  // (no positions yet: the types it gives them)
      c.sensor = stanfordSensor(entry->transform);
      return sink.begin ? sink.begin(c, vertex_count) : Status::ok();
    };
    ScanMesh moved;  // a block, registered
    moving.vertices = [&, moved](uint32_t first, const ScanMesh& block) mutable {
      moved.position_type = block.position_type;
      moved.positions = block.positions;
      moved.attributes = block.attributes;
      applyRegistration(moved, entry->transform);
      return sink.vertices ? sink.vertices(first, moved) : Status::ok();
    };
  }
  return streamPly(path, moving);
}

bool isPtxPath(const std::string& path) {
  if (path.size() < 4) return false;
  std::string ext = path.substr(path.size() - 4);
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  return ext == ".ptx";
}

Result<std::vector<ScanMesh>> loadScans(const std::string& path, const LoadOptions& options,
                                        std::vector<LoadReport>* reports) {
  std::vector<ScanMesh> scans;
  if (!isPtxPath(path)) {
    LoadReport rep;
    auto s = loadScan(path, options, &rep);
    if (!s.isOk()) return s.status();
    scans.push_back(std::move(s).value());
    if (reports) reports->push_back(rep);
    return scans;
  }
  auto t0 = std::chrono::steady_clock::now();
  auto read = readPtxScans(path);
  if (!read.isOk()) return read.status();
  scans = std::move(read).value();
  const double read_s = secondsSince(t0);
  for (size_t k = 0; k < scans.size(); ++k) {
    LoadReport rep;
    rep.seconds_read = read_s / static_cast<double>(scans.size());
    if (!options.triangulate) {
      if (reports) reports->push_back(rep);
      continue;
    }
    t0 = std::chrono::steady_clock::now();
    MESHFUSE_RETURN_IF_ERROR(triangulateRangeGrid(scans[k], options.grid, &rep.grid));
    rep.triangulated = true;
    rep.seconds_triangulate = secondsSince(t0);
    if (scans[k].triangles.empty())
      return Status::invalid(scans[k].file + ": range grid yields no triangles");
    scans[k].grid.reset();
    if (reports) reports->push_back(rep);
  }
  return scans;
}

}  // namespace meshfuse
