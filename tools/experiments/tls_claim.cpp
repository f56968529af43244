#include "experiments/tls_claim.h"

#include <chrono>
#include <cstring>
#include <unordered_map>

#include "meshfuse/common/seconds.h"
#include "meshfuse/io/ptx.h"
#include "meshfuse/scan/load_scan.h"

namespace meshfuse::experiments {

namespace {

AttributeColumn int32Column(const char* name) {
  AttributeColumn c;
  c.name = name;
  c.type = ScalarType::kInt32;
  return c;
}

void push(AttributeColumn& c, int32_t v) {
  const size_t at = c.bytes.size();
  c.bytes.resize(at + sizeof v);
  std::memcpy(c.bytes.data() + at, &v, sizeof v);
}

MeshEvaluation evaluate(const FlatMesh& m, const Scene& scene, EvalOptions eo,
                        const std::vector<uint64_t>* cells) {
  eo.reference_cells = cells;
  return evaluateMesh(m.positions, m.triangles, &m.vertex_scan, &m.face_scan, scene, eo);
}

}  // namespace

TlsClaimSetup defaultTlsClaimSetup(double step_deg, const std::string& ptx_path) {
  TlsClaimSetup s;
  s.stations = {{{5, 4, 1.5}, 0}, {{25, 12, 1.5}, 0}};
  s.scan.pattern.h_step_deg = step_deg;
  s.scan.pattern.v_step_deg = step_deg;
  s.scan.sensor.sigma0 = 0.0005;
  s.scan.sensor.k = 1e-5;
  s.ptx_path = ptx_path;
  return s;
}

FlatMesh flattenFused(const std::vector<ScanMesh>& scans, const std::vector<FusedFace>& faces) {
  FlatMesh m;
  m.vertex_scan = int32Column("scan_id");
  m.face_scan = int32Column("scan_id");
  std::unordered_map<uint64_t, uint32_t> index;
  index.reserve(faces.size());
  for (const FusedFace& f : faces) {
    Triangle t;
    for (int k = 0; k < 3; ++k) {
      auto [it, fresh] = index.try_emplace(f.v[k], static_cast<uint32_t>(m.positions.size()));
      if (fresh) {
        m.positions.push_back(scans[scanOf(f.v[k])].positions[vertexOf(f.v[k])]);
        push(m.vertex_scan, static_cast<int32_t>(scanOf(f.v[k])));
      }
      t[k] = it->second;
    }
    m.triangles.push_back(t);
    push(m.face_scan, f.scan);
  }
  return m;
}

FlatMesh unionOf(const std::vector<ScanMesh>& scans, int only_scan) {
  FlatMesh m;
  m.vertex_scan = int32Column("scan_id");
  m.face_scan = int32Column("scan_id");
  for (size_t s = 0; s < scans.size(); ++s) {
    if (only_scan >= 0 && static_cast<size_t>(only_scan) != s) continue;
    const auto base = static_cast<uint32_t>(m.positions.size());
    m.positions.insert(m.positions.end(), scans[s].positions.begin(), scans[s].positions.end());
    for (size_t v = 0; v < scans[s].positions.size(); ++v) push(m.vertex_scan, static_cast<int32_t>(s));
    for (const Triangle& t : scans[s].triangles) {
      m.triangles.push_back({t[0] + base, t[1] + base, t[2] + base});
      push(m.face_scan, static_cast<int32_t>(s));
    }
  }
  return m;
}

Result<TlsClaimResult> runTlsClaim(const TlsClaimSetup& setup, ProgressSink* progress) {
  MESHFUSE_RETURN_IF_ERROR(scansim::checkSettings(setup.scan));
  auto scene = Scene::tryHall(setup.hall);
  if (!scene.isOk()) return scene.status();
  TlsClaimResult out;

  // Simulate: one multi-scan PTX, a column at a time.
  auto t0 = std::chrono::steady_clock::now();
  {
    auto writer = PtxWriter::create(setup.ptx_path, setup.scan.sensor.rgb);
    if (!writer.isOk()) return writer.status();
    const scansim::ScanSimulator sim(*scene, setup.scan);
    std::vector<PtxPoint> column;
    for (uint32_t s = 0; s < setup.stations.size(); ++s) {
      MESHFUSE_RETURN_IF_ERROR(scene->checkFreeSpace(setup.stations[s].position));
      MESHFUSE_RETURN_IF_ERROR((*writer)->beginScan(sim.header(setup.stations[s])));
      for (uint32_t c = 0; c < sim.grid().cols; ++c) {
        out.returns += sim.column(setup.stations[s], s, c, column);
        MESHFUSE_RETURN_IF_ERROR((*writer)->writeColumn(column));
      }
      out.points += uint64_t(sim.grid().cols) * sim.grid().rows;
    }
    MESHFUSE_RETURN_IF_ERROR((*writer)->commit());
  }
  out.seconds_simulate = secondsSince(t0);

  // Ingest as `meshfuse fuse` does.
  t0 = std::chrono::steady_clock::now();
  LoadOptions lo;
  auto scans = loadScans(setup.ptx_path, lo);
  if (!scans.isOk()) return scans.status();
  out.seconds_load = secondsSince(t0);

  EvalOptions eo;
  for (const auto& st : setup.stations) eo.stations.push_back(st.position);
  eo.cell = setup.cell;

  // The union first: fuseScans repairs its inputs in place, and the union must be the same
  // triangles the fusion starts from, so repair a copy the same way.
  std::vector<ScanMesh> repaired = *scans;
  for (ScanMesh& s : repaired) repairInputMesh(s);
  // Every mesh is measured on the union's cells: the same pieces of surface.
  {
    TlsClaimRow row;
    row.name = "union";
    row.eval = evaluate(unionOf(repaired), *scene, eo, nullptr);
    out.rows.push_back(std::move(row));
  }
  const std::vector<uint64_t> union_cells = out.rows[0].eval.cell_keys;  // a copy: rows grows
  const std::vector<uint64_t>* cells = &union_cells;
  for (size_t s = 0; s < repaired.size(); ++s)
    out.inputs.push_back(evaluate(unionOf(repaired, static_cast<int>(s)), *scene, eo, cells));

  for (const char* preset : {"tls", "bunny"}) {
    FusionOptions fo;
    fo.min_gap = setup.min_gap;
    fo.max_gap = setup.max_gap;
    fo.quality.weights = *qualityPreset(preset);
    fo.quality.area_edge = setup.max_gap;
    fo.quality.distance_max = setup.distance_max;
    std::vector<ScanMesh> input = *scans;
    FuseReport report;
    t0 = std::chrono::steady_clock::now();
    auto fused = fuseScans(input, fo, report, progress);
    if (!fused.isOk()) return fused.status();
    TlsClaimRow row;
    row.name = preset;
    row.seconds = secondsSince(t0);
    for (const InputReport& in : report.inputs) row.deleted += in.deleted + in.dropped_bow_tie;
    row.created = report.seeds + report.stitched;
    row.eval = evaluate(flattenFused(input, *fused), *scene, eo, cells);
    out.rows.push_back(std::move(row));
    if (std::string(preset) == "tls") {
      out.scans = std::move(input);
      out.tls_faces = std::move(fused).value();
    }
  }
  return out;
}

}  // namespace meshfuse::experiments
