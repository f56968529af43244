#include "fuse_command.h"

#include <charconv>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string_view>

#include "cli_common.h"
#include "meshfuse/common/seconds.h"
#include "meshfuse/engine/stored_fusion.h"
#include "meshfuse/engine/tiled_fusion.h"
#include "meshfuse/fusion/fuse_scans.h"
#include "meshfuse/io/conf_reader.h"
#include "meshfuse/io/fused_ply_writer.h"
#include "meshfuse/scan/load_scan.h"
#include "terminal_progress.h"

namespace meshfuse::cli {

namespace {

struct FuseArgs {
  std::vector<std::string> inputs;
  std::string output;
  std::string conf;
  double min_gap = 0.001, max_gap = 0.005;
  std::string preset = "tls";
  std::string weights;
  std::string reduce_rule = "hole-free";
  double normal_angle = 60, opposite_angle = 150, max_crease = 90;
  double mesh_max_edge = 0;
  int quality_rings = 2;
  double max_edge = 0, max_edge_factor = 4, max_beam_angle = 85;
  double distance_max = 30, intensity_max = 1;
  std::string stats_json;
  bool ascii = false, quiet = false;
  double tile_size = 0, halo = 0;
  std::string tile_origin;  // "X,Y,Z"; empty: chosen from the data
  int threads = 1;
  std::string store, tiles_dir;
  std::string store_compression = "lz4";
  double store_above_gb = 0.5;
  double stream_ptx_mb = 256;
  double stream_ply_mb = 256;
  double in_flight_m = 6;
};

// --tile-origin: three finite numbers separated by commas, or nothing (chosen from the data).
Result<std::optional<Vec3>> tileOrigin(const FuseArgs& a) {
  if (a.tile_origin.empty()) return std::optional<Vec3>();
  Vec3 o;
  const char* p = a.tile_origin.c_str();
  const char* end = p + a.tile_origin.size();
  for (int k = 0; k < 3; ++k) {
    double v = 0;
    const auto [next, ec] = std::from_chars(p, end, v);
    const bool last = k == 2;
    if (ec != std::errc() || !std::isfinite(v) ||
        (last ? next != end : next == end || *next != ','))
      return Status::invalid("--tile-origin must be X,Y,Z (three finite numbers, metres), not '" +
                             a.tile_origin + "'");
    o[k] = v;
    p = next + 1;
  }
  return std::optional<Vec3>(o);
}

// A non-negative count from an option in units of `unit` (MiB, millions): rounded, and any
// amount past what 64 bits hold (up to inf) is no bound at all.
uint64_t countOf(double value, double unit) {
  const double n = value * unit;
  if (!(n < 9e18)) return UINT64_MAX;
  return static_cast<uint64_t>(std::llround(n));
}

int fail(int code, const std::string& message) { return cli::fail("fuse", code, message); }

// What identifies the inputs of a stored run: each file's name, size and modification time,
// the .conf's, and the load options.
std::string inputFingerprint(const InputFiles& files, const FuseArgs& a) {
  namespace fs = std::filesystem;
  std::string s;
  auto add = [&](const std::string& path) {
    std::error_code ec;
    const auto size = fs::file_size(path, ec);
    const auto time = fs::last_write_time(path, ec).time_since_epoch().count();
    s += "file " + path + " " + std::to_string(size) + " " + std::to_string(time) + "\n";
  };
  if (!files.conf.empty()) add(files.conf);
  for (const auto& f : files.files) add(f);
  char buf[160];
  std::snprintf(buf, sizeof buf, "grid %a %a %a", a.max_edge, a.max_edge_factor, a.max_beam_angle);
  return s + buf;
}

nlohmann::ordered_json widenedJson(const WideningCounts& w) {
  return {{"reduce", w.reduce}, {"merge_edge", w.merge_edge}, {"blind_gap", w.blind_gap}};
}

// At the tiles phase's first call, once: a note when input faces reach far beyond the halo
// (triangles metres long), since the tiles around them load far (README, Performance).
void noteFarReach(const FuseArgs& a, const TiledProgress& p, TerminalProgress& progress,
                  bool& noted) {
  // Reach over halo: 0.46 on scale-bench.sh's 10 M hall, 18 on fins-bench.sh's PLYs (0.57 with
  // --mesh-max-edge 0.25; 2026-12-25).
  constexpr double kFar = 8;
  if (noted || a.quiet || std::string_view(p.phase) != "tiles" || !(p.max_reach > kFar * p.halo))
    return;
  noted = true;
  char line[400];
  std::snprintf(line, sizeof line,
                "note: input faces reach up to %.3g m beyond their tiles, %.0fx the halo (%.3g "
                "m): the tiles around them load far and run long; if these are triangles metres "
                "long, --mesh-max-edge drops them",
                p.max_reach, p.max_reach / p.halo, p.halo);
  progress.note(line);
}

// The "options" section of --stats-json: the fusion options the run used.
nlohmann::ordered_json optionsJson(const FuseArgs& a, const FusionOptions& opt) {
  return {{"min_gap", a.min_gap},
          {"max_gap", a.max_gap},
          {"weights",
           {{"distance", opt.quality.weights.distance},
            {"orientation", opt.quality.weights.orientation},
            {"intensity", opt.quality.weights.intensity},
            {"area", opt.quality.weights.area},
            {"pointedness", opt.quality.weights.pointedness}}},
          {"reduce_rule", a.reduce_rule},
          {"quality_rings", a.quality_rings},
          {"normal_angle", a.normal_angle},
          {"opposite_angle", a.opposite_angle},
          {"max_crease", a.max_crease},
          {"mesh_max_edge", a.mesh_max_edge}};
}

// The "tiles" section of --stats-json, in memory or out of core.
nlohmann::ordered_json tilesJson(const TiledReport& t, int threads) {
  nlohmann::ordered_json largest = nlohmann::ordered_json::array();
  for (const TileRunSummary& s : t.largest)
    largest.push_back({{"tile", {s.tile.x, s.tile.y, s.tile.z}},
                       {"runs", s.runs},
                       {"halo", s.halo},
                       {"halo_sides", s.halo_sides},
                       {"loaded", s.loaded},
                       {"owned", s.owned_inputs},
                       {"widened_by", widenedJson(s.widened_by)}});
  return {{"tile_size", t.tile_size},
          {"halo", t.halo},
          {"max_reach", t.max_reach},
          {"origin", {t.tile_origin.x, t.tile_origin.y, t.tile_origin.z}},
          {"tiles", t.tiles},
          {"runs", t.tile_runs},
          {"widened", t.widened},
          {"max_loaded", t.max_loaded},
          {"loaded", t.loaded},
          {"loaded_discarded", t.loaded_discarded},
          {"loaded_in_flight", t.loaded_in_flight},
          {"waited", t.waited},
          {"created", t.created},
          {"threads", threads},
          {"widened_by", widenedJson(t.widened_by)},
          {"thread_seconds",
           {{"load", t.seconds.load},
            {"gather", t.seconds.gather},
            {"wait", t.seconds.wait},
            {"prepare", t.seconds.prepare},
            {"reduce", t.seconds.reduce},
            {"check", t.seconds.check},
            {"merge", t.seconds.merge},
            {"emit", t.seconds.emit},
            {"store", t.seconds.store}}},
          {"largest", largest}};
}

// Out of core: ingest into the store, fuse tile by tile, stream the output from the store.
int runStored(const FuseArgs& a, const FusionOptions& opt, const TiledOptions& to,
              const InputFiles& files, const std::string& store, bool own_store,
              TerminalProgress& progress, std::chrono::steady_clock::time_point t_start) {
  if (sameFile(store, a.output)) return fail(2, store + ": --store and -o name the same path");
  StoredInputs in;
  in.files = files.files.size();
  in.fingerprint = inputFingerprint(files, a);
  double read_s = 0, tri_s = 0;
  // Triangulated on the engine's threads (the same triangles on any number).
  in.load = [&](size_t i, const ParallelFor& parallel) {
    InputFiles loading = files;
    loading.load.grid.parallel = parallel;
    std::vector<LoadReport> reports;
    auto scans = loadInputFile(loading, i, &reports);
    for (const auto& r : reports) {
      read_s += r.seconds_read;
      tri_s += r.seconds_triangulate;
    }
    return scans;
  };
  // PTX inputs: large ones are triangulated band by band (TiledOptions::stream_ptx_bytes).
  in.ptx = [&](size_t i) -> std::optional<StreamedPtxInput> {
    if (!isPtxPath(files.files[i])) return std::nullopt;
    return StreamedPtxInput{files.files[i], files.load.grid};
  };
  // PLY meshes: large ones are spilled and bucketed window by window (stream_mesh_bytes).
  in.mesh = [&](size_t i) -> std::optional<StreamedMeshInput> {
    const std::string& path = files.files[i];
    if (isPtxPath(path) || !plyIsPlainMesh(path)) return std::nullopt;
    return StreamedMeshInput{path, [&files, path](const PlyMeshSink& sink) {
                               return streamScan(path, files.load, sink);
                             }};
  };
  StoredOutput out;
  out.path = a.output;
  out.tiles_dir = a.tiles_dir;
  out.ply.ascii = a.ascii;
  out.store_compression = parseStoreCompression(a.store_compression).value();  // checked
  StoredReport report;
  std::string phase;
  auto phase_start = std::chrono::steady_clock::now();
  bool noted = false;
  const Status st = fuseStored(in, opt, to, store, out, report, [&](const TiledProgress& p) {
    noteFarReach(a, p, progress, noted);
    if (phase != p.phase) {
      if (!phase.empty()) progress.endPhase();
      phase = p.phase;
      progress.beginPhase(phase, p.total);
      phase_start = std::chrono::steady_clock::now();
    }
    if (phase == "tiles" && p.done > p.resumed) {
      // Rate of this run's tiles; time left from the tiles still to do.
      const double secs = secondsSince(phase_start);
      const double per_tile = secs / static_cast<double>(p.done - p.resumed);
      char detail[160];
      std::snprintf(detail, sizeof detail, "%llu/%llu tiles, %.2f M triangles/s, ETA %.0f s",
                    (unsigned long long)p.done, (unsigned long long)p.total,
                    static_cast<double>(p.triangles_in) / std::max(secs, 1e-9) / 1e6,
                    per_tile * static_cast<double>(p.total - p.done));
      progress.setDetail(detail);
    } else if (phase == "ingest" && p.bytes > 0) {
      // Moves within a large file too (a streamed PTX reports every band).
      char detail[64];
      std::snprintf(detail, sizeof detail, "%.0f MB of tile records",
                    static_cast<double>(p.bytes) / 1e6);
      progress.setDetail(detail);
    } else {
      progress.setDetail("");
    }
    progress.advance(p.done);
    return true;
  });
  if (!phase.empty()) progress.endPhase();
  if (!st.isOk()) {
    std::string message = st.message();
    if (own_store && st.code() != StatusCode::kInvalidArgument)
      message += " (finished work is kept in " + store + "; the same command resumes)";
    return fail(exitCodeFor(st), message);
  }
  if (own_store) {
    std::error_code ec;
    std::filesystem::remove_all(store, ec);
  }
  const TiledReport& t = report.tiles;
  nlohmann::ordered_json j;
  j["inputs"] = nlohmann::json::array();
  for (const InputReport& r : report.inputs)
    j["inputs"].push_back({{"file", r.file},
                           {"vertices", r.vertices},
                           {"triangles", r.triangles},
                           {"deleted", r.deleted},
                           {"repaired_dropped", r.repaired_dropped},
                           {"kept", r.kept}});
  j["created"] = {{"total", t.created}};
  j["output"] = {{"file", a.output},
                 {"vertices", report.output_vertices},
                 {"faces", report.output_faces},
                 {"tile_files", report.tile_files}};
  j["seconds"] = {{"read", read_s},
                  {"triangulate", tri_s},
                  {"ingest", report.seconds_ingest},
                  {"tiles", report.seconds_tiles},
                  {"write", report.seconds_write},
                  {"total", secondsSince(t_start)}};
  j["options"] = optionsJson(a, opt);
  j["tiles"] = tilesJson(t, a.threads);
  j["store"] = {{"dir", store},
                {"kept", !own_store},
                {"bytes", report.store_bytes},
                {"compression", report.compression},
                {"files_ingested", report.files_ingested},
                {"files_resumed", report.files_resumed},
                {"files_streamed", report.files_streamed},
                {"meshes_streamed", report.meshes_streamed},
                {"tiles_fused", report.tiles_fused},
                {"tiles_resumed", report.tiles_resumed},
                {"memory_releases", report.memory_releases}};
  if (!a.stats_json.empty()) {
    Status js = writeFileAtomically(a.stats_json, j.dump(2) + "\n");
    if (!js.isOk()) return fail(exitCodeFor(js), js.message());
  }
  if (!a.quiet) {
    uint64_t deleted = 0;
    for (const auto& r : report.inputs) deleted += r.deleted;
    std::fprintf(stderr,
                 "meshfuse: %zu inputs, %llu triangles; %llu tiles of %.3g m (halo %.3g m, %llu "
                 "resumed, %llu widened), %d threads; deleted %llu, created %llu; wrote %s (%llu "
                 "vertices, %llu faces) in %.2f s\n",
                 report.inputs.size(), (unsigned long long)report.input_triangles,
                 (unsigned long long)t.tiles, t.tile_size, t.halo,
                 (unsigned long long)report.tiles_resumed, (unsigned long long)t.widened, a.threads,
                 (unsigned long long)deleted, (unsigned long long)t.created, a.output.c_str(),
                 (unsigned long long)report.output_vertices,
                 (unsigned long long)report.output_faces, secondsSince(t_start));
  }
  return 0;
}

int runFuse(const FuseArgs& a) {
  const auto t_start = std::chrono::steady_clock::now();
  FusionOptions opt;
  opt.min_gap = a.min_gap;
  opt.max_gap = a.max_gap;
  opt.normal_angle_deg = a.normal_angle;
  opt.opposite_angle_deg = a.opposite_angle;
  opt.max_crease_deg = a.max_crease;
  opt.max_input_edge = a.mesh_max_edge;
  opt.quality_rings = a.quality_rings;
  if (a.reduce_rule == "paper")
    opt.reduce_rule = ReduceRule::kPaper;
  else if (a.reduce_rule == "hole-free")
    opt.reduce_rule = ReduceRule::kHoleFree;
  else
    return fail(2, "--reduce-rule must be 'paper' or 'hole-free', not '" + a.reduce_rule + "'");
  TiledOptions to;
  to.tile_size = a.tile_size;
  to.halo = a.halo;
  to.threads = a.threads;
  to.stream_ptx_bytes = countOf(a.stream_ptx_mb, 1048576.0);
  to.stream_mesh_bytes = countOf(a.stream_ply_mb, 1048576.0);
  to.loaded_in_flight = countOf(a.in_flight_m, 1e6);
  if (auto origin = tileOrigin(a); origin.isOk())
    to.origin = *origin;
  else
    return fail(2, origin.status().message());
  if (!parseStoreCompression(a.store_compression)) {
    return fail(2, "--store-compression must be 'lz4', 'zstd' or 'none', not '" +
                       a.store_compression + "'");
  }
  if (!a.weights.empty()) {
    auto w = parseQualityWeights(a.weights);
    if (!w.isOk()) return fail(2, w.status().message());
    opt.quality.weights = *w;
  } else {
    auto w = qualityPreset(a.preset);
    if (!w) return fail(2, "--preset must be 'bunny' or 'tls', not '" + a.preset + "'");
    opt.quality.weights = *w;
  }
  opt.quality.area_edge = a.max_gap;
  opt.quality.distance_max = a.distance_max;
  opt.quality.intensity_max = a.intensity_max;

  {
    namespace fs = std::filesystem;
    std::error_code ec;
    for (const auto& in : a.inputs) {
      if (fs::equivalent(in, a.output, ec))
        return fail(2, a.output + ": output would overwrite an input");
      if (!a.stats_json.empty() && fs::equivalent(in, a.stats_json, ec))
        return fail(2, a.stats_json + ": --stats-json would overwrite an input");
    }
    if (!a.conf.empty() && fs::equivalent(a.conf, a.output, ec))
      return fail(2, a.output + ": output would overwrite the --conf file");
    if (!a.stats_json.empty()) {
      if (!a.conf.empty() && fs::equivalent(a.conf, a.stats_json, ec))
        return fail(2, a.stats_json + ": --stats-json would overwrite the --conf file");
      if (sameFile(a.output, a.stats_json))
        return fail(2, a.stats_json + ": --stats-json and -o name the same file");
    }
  }
  RangeGridOptions grid;
  grid.max_edge = a.max_edge;
  grid.max_edge_factor = a.max_edge_factor;
  grid.max_beam_angle_deg = a.max_beam_angle;
  auto files = resolveInputs(a.inputs, a.conf, grid);
  if (!files.isOk()) return fail(exitCodeFor(files.status()), files.status().message());
  {
    namespace fs = std::filesystem;
    std::error_code ec;
    for (const auto& in : files->files) {
      if (fs::equivalent(in, a.output, ec))
        return fail(2, a.output + ": output would overwrite an input");
      if (!a.stats_json.empty() && fs::equivalent(in, a.stats_json, ec))
        return fail(2, a.stats_json + ": --stats-json would overwrite an input");
    }
  }
  if (files->files.empty())
    return fail(2,
                "need at least two scans (two inputs, a multi-scan PTX, or a --conf listing them)");
  TerminalProgress progress(!a.quiet);
  {
    // Out of core with a store: when asked, or when the inputs are large.
    std::string store = a.store;
    bool own_store = false;
    if (store.empty() && a.store_above_gb > 0) {
      uint64_t bytes = 0;
      std::error_code ec;
      for (const auto& in : files->files) bytes += std::filesystem::file_size(in, ec);
      if (static_cast<double>(bytes) > a.store_above_gb * 1e9) {
        store = a.output + ".store";
        own_store = true;
      }
    }
    if (!a.tiles_dir.empty() && store.empty())
      return fail(2, "--tiles-dir needs --store (per-tile output is written from the store)");
    if (!store.empty()) return runStored(a, opt, to, *files, store, own_store, progress, t_start);
  }
  LoadedInputs loaded;
  if (int rc = loadInputFiles("fuse", *files, progress, loaded)) return rc;
  std::vector<ScanMesh>& scans = loaded.scans;
  const std::vector<LoadReport>& loads = loaded.reports;
  const double read_s = loaded.seconds_read, tri_s = loaded.seconds_triangulate;
  if (scans.size() < 2)
    return fail(2,
                "need at least two scans (two inputs, a multi-scan PTX, or a --conf listing them)");

  FuseReport report;
  const bool tiled = a.tile_size > 0 || a.threads > 1;
  TiledReport tiled_report;
  Result<std::vector<FusedFace>> fused = Status::internal("not run");
  if (!tiled) {
    fused = fuseScans(scans, opt, report, &progress);
  } else {
    progress.beginPhase("tiles", 0);
    bool noted = false;
    fused = fuseTiled(scans, opt, to, tiled_report, [&](const TiledProgress& p) {
      noteFarReach(a, p, progress, noted);
      if (p.done == 1) progress.beginPhase("tiles", p.total);
      progress.advance(p.done);
      return true;
    });
    progress.endPhase();
    if (fused.isOk()) {
      // What the tiles kept, per input (what the input repair drops, bow-ties too, is in
      // repaired_dropped).
      report.inputs.resize(scans.size());
      for (size_t s = 0; s < scans.size(); ++s) {
        report.inputs[s].file = scans[s].file;
        report.inputs[s].repaired_dropped = tiled_report.repaired_dropped.at(s);
        report.inputs[s].vertices = scans[s].vertexCount();
        report.inputs[s].triangles = scans[s].triangles.size();
      }
      for (const FusedFace& f : *fused)
        if (f.scan >= 0) ++report.inputs[f.scan].kept;
      for (InputReport& in : report.inputs) in.deleted = in.triangles - in.kept;
    }
  }
  if (!fused.isOk()) return fail(exitCodeFor(fused.status()), fused.status().message());

  const auto t_write = std::chrono::steady_clock::now();
  PlyWriteOptions wo;
  wo.ascii = a.ascii;
  uint64_t out_vertices = 0;
  Status st = writeFusedPly(a.output, scans, *fused, wo, &out_vertices);
  if (!st.isOk()) return fail(exitCodeFor(st), st.message());
  const double write_s = secondsSince(t_write);

  nlohmann::ordered_json j;
  j["inputs"] = nlohmann::json::array();
  for (size_t i = 0; i < scans.size(); ++i) {
    const InputReport& in = report.inputs[i];
    j["inputs"].push_back({{"file", in.file},
                           {"vertices", in.vertices},
                           {"triangles", in.triangles},
                           {"deleted", in.deleted},
                           {"dropped_bow_tie", in.dropped_bow_tie},
                           {"repaired_dropped", in.repaired_dropped},
                           {"kept", in.kept},
                           {"triangulated", loads[i].triangulated}});
  }
  j["created"] = {{"seeds", report.seeds},
                  {"stitched", report.stitched},
                  {"seed_pairs", report.seed_pairs},
                  {"removed_bow_tie", report.removed_bow_tie}};
  j["border_edges"] = {{"input", report.border_edges_input},
                       {"before", report.border_edges_before},
                       {"after", report.border_edges_after}};
  j["output"] = {{"file", a.output}, {"vertices", out_vertices}, {"faces", fused->size()}};
  j["seconds"] = {{"read", read_s},
                  {"triangulate", tri_s},
                  {"prepare", report.seconds_prepare},
                  {"prepare_mesh", report.seconds_mesh},
                  {"prepare_frames", report.seconds_frames},
                  {"prepare_index", report.seconds_index},
                  {"reduce", report.seconds_reduce},
                  {"reduce_candidates", report.seconds_candidates},
                  {"reduce_quality", report.seconds_quality},
                  {"reduce_sort", report.seconds_sort},
                  {"reduce_decide", report.seconds_decide},
                  {"reduce_repair", report.seconds_repair},
                  {"merge", report.seconds_merge},
                  {"write", write_s},
                  {"total", secondsSince(t_start)}};
  j["options"] = optionsJson(a, opt);
  if (tiled)
    j["tiles"] = tilesJson(tiled_report, a.threads);
  j["diagnostics"] = {{"candidate_faces", report.candidate_faces},
                      {"redundant_pairs_tested", report.redundant_pairs_tested},
                      {"border_vertices", report.border_vertices},
                      {"merge_candidates_tested", report.merge_candidates_tested}};
  if (!a.stats_json.empty()) {
    Status js = writeFileAtomically(a.stats_json, j.dump(2) + "\n");
    if (!js.isOk()) return fail(exitCodeFor(js), js.message());
  }
  if (!a.quiet) {
    uint64_t in_tri = 0, deleted = 0;
    for (const auto& in : report.inputs) {
      in_tri += in.triangles;
      deleted += in.deleted + in.dropped_bow_tie;
    }
    if (tiled)
      std::fprintf(stderr,
                   "meshfuse: %zu inputs, %llu triangles; %llu tiles of %.3g m (halo %.3g m, %llu "
                   "widened), %d threads; deleted %llu, created %llu; wrote %s (%llu vertices, "
                   "%zu faces) in %.2f s\n",
                   scans.size(), (unsigned long long)in_tri, (unsigned long long)tiled_report.tiles,
                   tiled_report.tile_size, tiled_report.halo,
                   (unsigned long long)tiled_report.widened, a.threads, (unsigned long long)deleted,
                   (unsigned long long)tiled_report.created, a.output.c_str(),
                   (unsigned long long)out_vertices, fused->size(), secondsSince(t_start));
    else
      std::fprintf(stderr,
                   "meshfuse: %zu inputs, %llu triangles; deleted %llu, created %llu (%llu seeds, "
                   "%llu stitched); wrote %s (%llu vertices, %zu faces) in %.2f s\n",
                   scans.size(), (unsigned long long)in_tri, (unsigned long long)deleted,
                   (unsigned long long)(report.seeds + report.stitched),
                   (unsigned long long)report.seeds, (unsigned long long)report.stitched,
                   a.output.c_str(), (unsigned long long)out_vertices, fused->size(),
                   secondsSince(t_start));
  }
  return 0;
}

}  // namespace

void addFuseCommand(CLI::App& app, int& exit_code) {
  auto args = std::make_shared<FuseArgs>();
  CLI::App* cmd = app.add_subcommand(
      "fuse",
      "Fuse registered scans into one triangle mesh whose vertices are all original "
      "measurements.\nInputs: PLY meshes, Stanford range-grid PLYs (with --conf), Leica PTX (each "
      "scan its own input).");
  cmd->add_option("inputs", args->inputs,
                  "input scans IN1 IN2 [IN...] (default with --conf: every bmesh in it)");
  cmd->add_option("-o,--output", args->output,
                  "output PLY (written to a temporary name, then renamed)")
      ->required();
  cmd->add_option("--conf", args->conf,
                  "Stanford .conf registration: bmesh FILE tx ty tz qx qy qz qw");
  cmd->add_option("--min-gap", args->min_gap,
                  "metres; other scans' triangles this close may be redundant")
      ->capture_default_str()
      ->check(kNonNegative);
  cmd->add_option("--max-gap", args->max_gap, "metres; merge closes gaps up to this size")
      ->capture_default_str()
      ->check(kPositive);
  auto* preset = cmd->add_option("--preset", args->preset,
                                 "quality weights: bunny (Table I) or tls (Table II)")
                     ->capture_default_str();
  cmd->add_option("--weights", args->weights,
                  "quality weights distance=..,orientation=..,intensity=..,area=..,pointedness=..")
      ->excludes(preset);
  cmd->add_option("--reduce-rule", args->reduce_rule,
                  "paper: every redundant pair deletes its worse member; hole-free: only if a "
                  "surviving partner covers it")
      ->capture_default_str();
  cmd->add_option("--normal-angle", args->normal_angle,
                  "degrees; redundant only if normals agree this well")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 180.0));
  cmd->add_option("--opposite-angle", args->opposite_angle,
                  "degrees; beams farther apart count as measured from opposite directions")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 180.0));
  cmd->add_option("--max-crease", args->max_crease,
                  "degrees; a created face may bend this much against its neighbours")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 180.0));
  cmd->add_option("--max-edge", args->max_edge,
                  "metres; range-grid triangles with a longer edge are rejected (0: derive)")
      ->capture_default_str()
      ->check(kNonNegative);
  cmd->add_option("--max-edge-factor", args->max_edge_factor,
                  "range grids: max edge = factor x median neighbour spacing")
      ->capture_default_str()
      ->check(kPositive);
  cmd->add_option("--mesh-max-edge", args->mesh_max_edge,
                  "metres; triangles of meshes read with their faces (PLY) with a longer edge "
                  "are dropped before fusing, in core and in tiles alike (0: keep all)")
      ->capture_default_str()
      ->check(kNonNegative);
  cmd->add_option("--max-beam-angle", args->max_beam_angle,
                  "degrees; range-grid triangles more oblique to the beam are rejected")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 90.0));
  cmd->add_option("--tile-size", args->tile_size,
                  "metres; fuse tile by tile (core + halo; in memory, or out of core with "
                  "--store), same result as in one piece (0: one piece in memory, or automatic "
                  "tiles with --threads > 1 or --store)")
      ->capture_default_str()
      ->check(kNonNegative);
  cmd->add_option("--tile-origin", args->tile_origin,
                  "X,Y,Z metres; where the tile lattice is anchored (default: chosen from the "
                  "first input so that few triangles lie within a halo of a tile's side)");
  cmd->add_option("--halo", args->halo,
                  "metres; halo around each tile (0: from minGap, maxGap and the median edge; "
                  "a tile widens it where a decision needs more)")
      ->capture_default_str()
      ->check(kNonNegative);
  cmd->add_option("--threads", args->threads, "worker threads over tiles (> 1 implies tiles)")
      ->capture_default_str()
      ->check(CLI::Range(1, 1024));
  cmd->add_option("--in-flight", args->in_flight_m,
                  "million triangles; with --threads > 1, the tiles fusing at once have loaded "
                  "at most this many between them (a tile over it runs alone), which bounds "
                  "the tiles' memory whatever the thread count; 0: no bound")
      ->capture_default_str()
      ->check(kNonNegative);
  cmd->add_option("--store", args->store,
                  "fuse out of core with a tile store (RocksDB) in this folder: inputs are "
                  "ingested one file at a time, tiles fused from the store, the output streamed "
                  "from it; the same command on the same store resumes a stopped run");
  cmd->add_option("--store-compression", args->store_compression,
                  "how the tile store compresses what it writes: lz4 (fast), zstd (a store "
                  "about a third smaller, ingest slower) or none")
      ->capture_default_str();
  cmd->add_option("--store-above", args->store_above_gb,
                  "GB; inputs larger than this in total are fused out of core without --store, "
                  "with a store in OUTPUT.store (removed when done, kept to resume after a "
                  "failure); 0: never")
      ->capture_default_str()
      ->check(kNonNegative);
  cmd->add_option("--stream-ptx", args->stream_ptx_mb,
                  "MiB; out of core, a PTX file at least this large is triangulated band by "
                  "band from a spill file in the store instead of whole in memory (the same "
                  "triangles; memory a few bands' whatever the scan's size); 0: every PTX file")
      ->capture_default_str()
      ->check(kNonNegative);
  cmd->add_option("--stream-ply", args->stream_ply_mb,
                  "MiB; out of core, a PLY mesh file at least this large is spilled into the "
                  "store folder and bucketed window by window instead of loaded whole (the same "
                  "result, repaired alike; 13 bytes a vertex instead of some 80 a triangle); 0: "
                  "every PLY mesh")
      ->capture_default_str()
      ->check(kNonNegative);
  cmd->add_option("--tiles-dir", args->tiles_dir,
                  "with --store: also write each tile's triangles as DIR/tile_X_Y_Z.ply (own "
                  "vertex numbering, same columns), for viewers that load tiles");
  cmd->add_option("--quality-rings", args->quality_rings,
                  "reduce compares qualities averaged over this many vertex rings (0: per "
                  "triangle, as in the paper); keeps seams between equally good scans clean")
      ->capture_default_str()
      ->check(CLI::Range(0, 8));
  cmd->add_option("--distance-max", args->distance_max,
                  "metres; range at which the distance quality reaches 0 (about the longest range "
                  "of the survey: noise grows with range, and a term that barely changes over the "
                  "survey lets orientation and area outvote it)")
      ->capture_default_str()
      ->check(kPositive);
  cmd->add_option("--intensity-max", args->intensity_max,
                  "intensity at which the intensity quality reaches 1")
      ->capture_default_str()
      ->check(kPositive);
  cmd->add_option("--stats-json", args->stats_json, "write counts and timings as JSON");
  cmd->add_flag("--ascii", args->ascii, "write ascii PLY instead of binary little endian");
  cmd->add_flag("-q,--quiet", args->quiet, "no progress or summary on stderr");
  cmd->callback([args, &exit_code]() { exit_code = runFuse(*args); });
}

}  // namespace meshfuse::cli
