// Per-vertex error = distance to the nearest surface of the scene, summarised (mean, RMS, p95,
// max) for all vertices, per source scan, and per region: "overlap" where two or more stations
// see the surface, "single" elsewhere; plus mesh statistics.
#include "eval_command.h"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>

#include "cli_common.h"
#include "meshfuse/eval/mesh_evaluation.h"
#include "meshfuse/io/fused_ply_writer.h"
#include "meshfuse/io/ply_reader.h"
#include "meshfuse/mesh/mesh_stats.h"
#include "meshfuse/scene/scene.h"

namespace meshfuse::cli {

namespace {

struct EvalArgs {
  std::string mesh, scene, json, cells_csv;
  std::vector<std::string> stations;
  double visibility_tolerance = 0.02;
  double cell = 0.25;
  bool quiet = false;
};

nlohmann::ordered_json toJson(const ErrorSummary& s) {
  return {{"vertices", s.count}, {"mean", s.mean}, {"rms", s.rms}, {"p95", s.p95}, {"max", s.max}};
}

// "X,Y,Z": three finite numbers and nothing else (sscanf would take "1,2,3junk" or "1,2,3,4").
bool parseStation(const std::string& text, Vec3& p) {
  const char* s = text.c_str();
  for (int a = 0; a < 3; ++a) {
    if (a > 0 && *s++ != ',') return false;
    while (*s == ' ') ++s;
    if (*s == '+' && (std::isdigit(static_cast<unsigned char>(s[1])) || s[1] == '.'))
      ++s;  // from_chars takes "-1" but not "+1"
    const char* begin = s;
    while (*s && *s != ',' && *s != ' ') ++s;
    const auto [end, ec] = std::from_chars(begin, s, p[a]);
    if (ec != std::errc() || end != s || begin == s) return false;
    while (*s == ' ') ++s;
  }
  return *s == '\0' && isFinite(p);
}

// The scene file's "stations" (scansim writes [x, y, z, yaw_deg] per station): absent means
// none; anything else malformed is an error naming the entry, not a silently smaller list.
Status stationsFromScene(const std::string& text, const std::string& file, std::vector<Vec3>& out) {
  const auto j = nlohmann::json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (!j.is_object() || !j.contains("stations")) return Status::ok();
  const auto& list = j["stations"];
  if (!list.is_array()) return Status::invalid(file + ": stations: must be an array");
  for (size_t i = 0; i < list.size(); ++i) {
    const auto& s = list[i];
    bool ok = s.is_array() && (s.size() == 3 || s.size() == 4);
    for (size_t k = 0; ok && k < s.size(); ++k) ok = s[k].is_number();
    Vec3 p;
    if (ok) p = {s[0].get<double>(), s[1].get<double>(), s[2].get<double>()};
    if (!ok || !isFinite(p))
      return Status::invalid(file + ": stations[" + std::to_string(i) +
                             "]: must be [x, y, z] or [x, y, z, yaw_deg], numbers");
    out.push_back(p);
  }
  return Status::ok();
}

int runEval(const EvalArgs& a) {
  // Outputs never overwrite an input or each other.
  for (const std::string* out : {&a.json, &a.cells_csv}) {
    if (out->empty()) continue;
    for (const std::string* in : {&a.mesh, &a.scene})
      if (sameFile(*out, *in)) return fail("eval", 2, *out + ": output would overwrite an input");
  }
  if (!a.json.empty() && sameFile(a.json, a.cells_csv))
    return fail("eval", 2, a.json + ": given as both --json and --cells-csv");
  auto mesh = readPly(a.mesh);
  if (!mesh.isOk()) return fail("eval", exitCodeFor(mesh.status()), mesh.status().message());
  auto text = readWholeFile(a.scene);
  if (!text.isOk()) return fail("eval", exitCodeFor(text.status()), text.status().message());
  auto scene = Scene::fromJson(*text, a.scene);
  if (!scene.isOk()) return fail("eval", 2, scene.status().message());
  // Stations: given, or listed in the scene file under "stations".
  std::vector<Vec3> stations;
  for (const auto& s : a.stations) {
    Vec3 p;
    if (!parseStation(s, p)) return fail("eval", 2, "--station must be X,Y,Z, not '" + s + "'");
    stations.push_back(p);
  }
  {
    std::vector<Vec3> listed;
    const Status st = stationsFromScene(*text, a.scene, listed);
    if (!st.isOk()) return fail("eval", 2, st.message());
    if (stations.empty()) stations = std::move(listed);
  }
  {
    // Cells are numbered with 21 bits per axis (mesh_evaluation.cpp): the scene must fit.
    const double reach = std::ldexp(1.0, 20) * a.cell;
    const Aabb b = scene->bounds();
    for (int k = 0; k < 3; ++k)
      if (!(b.lo[k] > -reach && b.hi[k] < reach)) {
        char msg[160];
        std::snprintf(msg, sizeof msg,
                      "--cell %g is too small for this scene (at most 2^20 cells from the origin "
                      "per axis)",
                      a.cell);
        return fail("eval", 2, msg);
      }
  }
  EvalOptions eo;
  eo.stations = stations;
  eo.visibility_tolerance = a.visibility_tolerance;
  eo.cell = a.cell;
  eo.keep_cells = !a.cells_csv.empty();
  const MeshEvaluation ev = evaluateMesh(mesh->positions, mesh->triangles, mesh->attribute("scan_id"),
                                         mesh->faceAttribute("scan_id"), *scene, eo);
  const MeshStats& ms = ev.stats;

  nlohmann::ordered_json j;
  j["mesh"] = a.mesh;
  j["scene"] = a.scene;
  j["stations"] = nlohmann::json::array();
  for (const Vec3& s : stations) j["stations"].push_back({s.x, s.y, s.z});
  j["error_m"]["all"] = toJson(ev.all);
  if (ev.has_regions) {
    j["error_m"]["overlap"] = toJson(ev.overlap);
    j["error_m"]["single"] = toJson(ev.single);
  }
  j["error_m"]["by_scan"] = nlohmann::json::object();
  for (const auto& [scan, e] : ev.by_scan) j["error_m"]["by_scan"][std::to_string(scan)] = toJson(e);
  const CellErrors& c = ev.overlap_cells;
  j["error_m"]["overlap_cells"] = {{"cell", a.cell},
                                   {"cells", c.cells},
                                   {"rms", c.rms},
                                   {"multi_scan_cells", c.multi_scan_cells},
                                   {"best_scan_rms", c.best_scan_rms},
                                   {"worst_scan_rms", c.worst_scan_rms}};
  j["stats"] = {{"vertices", ms.vertices},
                {"faces", ms.faces},
                {"created_faces", ev.created_faces},
                {"border_edges", ms.border_edges},
                {"nonmanifold_edges", ms.nonmanifold_edges},
                {"nonmanifold_vertices", ms.nonmanifold_vertices},
                {"inconsistent_edges", ms.inconsistent_edges},
                {"degenerate_faces", ms.degenerate_faces},
                {"components", ms.components},
                {"pointedness_mean", ms.pointedness_mean},
                {"pointedness_p95", ms.pointedness_p95},
                {"pointedness_max", ms.pointedness_max}};
  if (!a.cells_csv.empty()) {
    std::string csv = "ix,iy,iz,x,y,z,scan,vertices,rms_m\n";
    char line[256];
    for (const CellRecord& r : ev.cells) {
      std::snprintf(line, sizeof line, "%lld,%lld,%lld,%.3f,%.3f,%.3f,%lld,%llu,%.6g\n", (long long)r.ix,
                    (long long)r.iy, (long long)r.iz, (static_cast<double>(r.ix) + 0.5) * a.cell,
                    (static_cast<double>(r.iy) + 0.5) * a.cell, (static_cast<double>(r.iz) + 0.5) * a.cell,
                    (long long)r.scan, (unsigned long long)r.vertices, r.rms);
      csv += line;
    }
    const Status st = writeFileAtomically(a.cells_csv, csv);
    if (!st.isOk()) return fail("eval", exitCodeFor(st), st.message());
  }
  if (!a.json.empty()) {
    const Status st = writeFileAtomically(a.json, j.dump(2) + "\n");
    if (!st.isOk()) return fail("eval", exitCodeFor(st), st.message());
  }
  if (!a.quiet) {
    std::printf("%-12s %10s %9s %9s %9s %9s  (error, mm)\n", "", "vertices", "mean", "rms", "p95", "max");
    auto row = [](const std::string& name, const ErrorSummary& s) {
      std::printf("%-12s %10llu %9.3f %9.3f %9.3f %9.3f\n", name.c_str(), (unsigned long long)s.count,
                  s.mean * 1e3, s.rms * 1e3, s.p95 * 1e3, s.max * 1e3);
    };
    row("all", ev.all);
    if (ev.has_regions) {
      row("overlap", ev.overlap);
      row("single", ev.single);
    }
    for (const auto& [scan, e] : ev.by_scan) row("scan " + std::to_string(scan), e);
    std::printf("%s cells of %.2f m: %llu, rms %.3f mm; per cell best scan %.3f mm, worst %.3f mm "
                "(%llu cells with two or more scans)\n",
                ev.has_regions ? "overlap" : "all", a.cell, (unsigned long long)c.cells, c.rms * 1e3,
                c.best_scan_rms * 1e3, c.worst_scan_rms * 1e3, (unsigned long long)c.multi_scan_cells);
    std::printf("mesh: %llu faces (%llu created), %llu border edges, %llu non-manifold edges, %llu "
                "non-manifold vertices, %llu components, pointedness mean %.2f p95 %.2f\n",
                (unsigned long long)ms.faces, (unsigned long long)ev.created_faces, (unsigned long long)ms.border_edges,
                (unsigned long long)ms.nonmanifold_edges, (unsigned long long)ms.nonmanifold_vertices,
                (unsigned long long)ms.components, ms.pointedness_mean, ms.pointedness_p95);
  }
  return 0;
}

}  // namespace

void addEvalCommand(CLI::App& app, int& exit_code) {
  auto args = std::make_shared<EvalArgs>();
  CLI::App* cmd = app.add_subcommand(
      "eval",
      "Measure a mesh against the ground truth of a simulated scene (the .scene.json scansim\n"
      "writes): per-vertex distance to the true surface, overall, per scan and where two or\n"
      "more stations overlap; and mesh statistics.");
  cmd->add_option("mesh", args->mesh,
                  "PLY mesh (a fused result, or `convert` output); with faces, only the vertices "
                  "they use are measured")
      ->required();
  cmd->add_option("--scene", args->scene, "scene JSON written by meshfuse-scansim")
      ->required()
      ->option_text("FILE REQUIRED");
  cmd->add_option("--station", args->stations,
                  "a scanner station, for the overlap region; repeat for every station "
                  "(default: the scene file's \"stations\")")
      ->option_text("X,Y,Z ...");
  cmd->add_option("--visibility-tolerance", args->visibility_tolerance,
                  "metres; a surface point counts as seen from a station if nothing is hit closer than this before it")
      ->capture_default_str()
      ->check(kPositive);
  cmd->add_option("--cell", args->cell,
                  "metres; edge of the cells that weigh every piece of the overlap the same")
      ->capture_default_str()
      ->check(kPositive);
  cmd->add_option("--cells-csv", args->cells_csv,
                  "write every cell's error (all vertices: scan -1, then per scan) as CSV; cell "
                  "centres in x, y, z")
      ->option_text("FILE");
  cmd->add_option("--json", args->json,
                  "write the results as JSON: mesh, scene, stations, error_m {all, overlap, "
                  "single, by_scan, overlap_cells} (metres), stats (mesh statistics)")
      ->option_text("FILE");
  cmd->add_flag("-q,--quiet", args->quiet, "no table on stdout");
  cmd->callback([args, &exit_code]() { exit_code = runEval(*args); });
}

}  // namespace meshfuse::cli
