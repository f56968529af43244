// meshfuse-tls-claim: the paper's claim on simulated terrestrial scans (see
// experiments/tls_claim.h). Prints the table the README shows and writes the fused mesh (for
// meshfuse-render) and the numbers as JSON into --work-dir.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "experiments/tls_claim.h"
#include "meshfuse/io/fused_ply_writer.h"

using namespace meshfuse;

namespace {

nlohmann::ordered_json cellJson(const MeshEvaluation& e) {
  return {{"cells", e.overlap_cells.cells},
          {"missing_cells", e.overlap_cells.missing_cells},
          {"cell_rms_m", e.overlap_cells.rms},
          {"best_scan_cell_rms_m", e.overlap_cells.best_scan_rms},
          {"worst_scan_cell_rms_m", e.overlap_cells.worst_scan_rms},
          {"overlap_vertices", e.overlap.count},
          {"overlap_rms_m", e.overlap.rms},
          {"overlap_p95_m", e.overlap.p95},
          {"overlap_max_m", e.overlap.max},
          {"faces", e.stats.faces},
          {"border_edges", e.stats.border_edges},
          {"nonmanifold_edges", e.stats.nonmanifold_edges},
          {"nonmanifold_vertices", e.stats.nonmanifold_vertices},
          {"created_faces", e.created_faces}};
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"meshfuse-tls-claim - fuse simulated TLS scans of a hall with the tls and bunny "
               "weights and measure the error in the overlap against the scene"};
  double step = 0.1;
  std::string work = "tls-claim";
  app.add_option("--step-deg", step, "angular step of both stations")->capture_default_str();
  app.add_option("--work-dir", work, "where hall.ptx, tls.ply and claim.json go")->capture_default_str();
  double min_gap = 0.02, max_gap = 0.08, cell = 0.5;
  app.add_option("--min-gap", min_gap, "metres")->capture_default_str();
  app.add_option("--max-gap", max_gap, "metres")->capture_default_str();
  app.add_option("--cell", cell, "metres, eval cells")->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  std::error_code ec;
  std::filesystem::create_directories(work, ec);
  if (ec) {
    std::fprintf(stderr, "meshfuse-tls-claim: %s: %s\n", work.c_str(), ec.message().c_str());
    return 1;
  }
  auto setup = experiments::defaultTlsClaimSetup(step, work + "/hall.ptx");
  setup.min_gap = min_gap;
  setup.max_gap = max_gap;
  setup.cell = cell;
  auto r = experiments::runTlsClaim(setup);
  if (!r.isOk()) {
    std::fprintf(stderr, "meshfuse-tls-claim: %s\n", r.status().message().c_str());
    return 1;
  }
  if (Status st = writeFusedPly(work + "/tls.ply", r->scans, r->tls_faces, {}); !st.isOk()) {
    std::fprintf(stderr, "meshfuse-tls-claim: %s\n", st.message().c_str());
    return 1;
  }
  nlohmann::ordered_json j;
  j["step_deg"] = step;
  j["points"] = r->points;
  j["returns"] = r->returns;
  j["min_gap"] = setup.min_gap;
  j["max_gap"] = setup.max_gap;
  j["cell"] = setup.cell;
  for (size_t s = 0; s < r->inputs.size(); ++s) j["inputs"].push_back(cellJson(r->inputs[s]));
  for (const auto& row : r->rows) {
    auto o = cellJson(row.eval);
    o["deleted"] = row.deleted;
    o["created"] = row.created;
    o["seconds"] = row.seconds;
    j["rows"][row.name] = o;
  }
  if (Status st = writeFileAtomically(work + "/claim.json", j.dump(2) + "\n"); !st.isOk()) {
    std::fprintf(stderr, "meshfuse-tls-claim: %s\n", st.message().c_str());
    return 1;
  }

  std::printf("%llu points simulated (%llu returns) from %zu stations, step %.3f deg\n\n",
              (unsigned long long)r->points, (unsigned long long)r->returns, setup.stations.size(), step);
  std::printf("| mesh | faces | overlap cells covered | overlap RMS, cell-weighted (mm) | vertex RMS in overlap (mm) | p95 (mm) | border edges | non-manifold edges |\n");
  std::printf("|---|---:|---:|---:|---:|---:|---:|---:|\n");
  auto row = [](const std::string& name, const MeshEvaluation& e, double cell_rms) {
    std::printf("| %s | %llu | %llu | %.3f | %.3f | %.3f | %llu | %llu |\n", name.c_str(),
                (unsigned long long)e.stats.faces, (unsigned long long)e.overlap_cells.cells, cell_rms * 1e3, e.overlap.rms * 1e3,
                e.overlap.p95 * 1e3, (unsigned long long)e.stats.border_edges,
                (unsigned long long)e.stats.nonmanifold_edges);
  };
  for (size_t s = 0; s < r->inputs.size(); ++s)
    row("scan " + std::to_string(s) + " alone", r->inputs[s], r->inputs[s].overlap_cells.rms);
  const MeshEvaluation& u = r->rows[0].eval;
  std::printf("| better input per cell (oracle) | - | - | %.3f | - | - | - | - |\n", u.overlap_cells.best_scan_rms * 1e3);
  for (const auto& rw : r->rows) row(rw.name == "union" ? "union (no fusion)" : "fused, " + rw.name + " weights", rw.eval, rw.eval.overlap_cells.rms);
  std::printf("\ncells of %.2f m in the overlap: %llu; tls fusion %.2fx the oracle, union %.2fx, bunny %.2fx\n",
              setup.cell, (unsigned long long)u.overlap_cells.cells,
              r->rows[1].eval.overlap_cells.rms / u.overlap_cells.best_scan_rms,
              u.overlap_cells.rms / u.overlap_cells.best_scan_rms,
              r->rows[2].eval.overlap_cells.rms / u.overlap_cells.best_scan_rms);
  return 0;
}
