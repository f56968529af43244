#include "convert_command.h"

#include <cstdio>
#include <filesystem>
#include <memory>

#include "cli_common.h"
#include "meshfuse/fusion/fuse_scans.h"
#include "meshfuse/io/fused_ply_writer.h"

namespace meshfuse::cli {

namespace {

struct ConvertArgs {
  std::string input, output, conf;
  bool points_only = false, ascii = false, quiet = false;
  double max_edge = 0, max_edge_factor = 4, max_beam_angle = 85;
  double mesh_max_edge = 0;
};

int runConvert(const ConvertArgs& a) {
  {
    namespace fs = std::filesystem;
    std::error_code ec;
    if (fs::equivalent(a.input, a.output, ec))
      return fail("convert", 2, a.output + ": output would overwrite the input");
    if (!a.conf.empty() && fs::equivalent(a.conf, a.output, ec))
      return fail("convert", 2, a.output + ": output would overwrite the --conf file");
  }
  // A PTX scan carries its own registration; a .conf given with one would be silently unused.
  if (!a.conf.empty() && isPtxPath(a.input))
    return fail("convert", 2,
                "--conf registers PLY inputs; " + a.input + " is a PTX, registered by its headers");
  RangeGridOptions grid;
  grid.max_edge = a.max_edge;
  grid.max_edge_factor = a.max_edge_factor;
  grid.max_beam_angle_deg = a.max_beam_angle;
  TerminalProgress progress(!a.quiet);
  LoadedInputs in;
  if (int rc = loadInputs("convert", {a.input}, a.conf, grid, progress, in, !a.points_only))
    return rc;
  // The faces as the fusion would see them: triangulated, input repair applied.
  std::vector<FusedFace> faces;
  uint64_t repaired = 0;
  for (uint32_t s = 0; s < in.scans.size(); ++s) {
    if (a.points_only) continue;
    repaired += repairScan(in.scans[s], a.mesh_max_edge);
    for (const Triangle& t : in.scans[s].triangles)
      faces.push_back({{globalVertexId(s, t[0]), globalVertexId(s, t[1]), globalVertexId(s, t[2])},
                       static_cast<int32_t>(s)});
  }
  PlyWriteOptions wo;
  wo.ascii = a.ascii;
  wo.all_vertices = a.points_only;
  uint64_t vertices = 0;
  const Status st = writeFusedPly(a.output, in.scans, faces, wo, &vertices);
  if (!st.isOk()) return fail("convert", exitCodeFor(st), st.message());
  if (!a.quiet) {
    const std::string dropped =
        repaired ? ", " + std::to_string(repaired) + " dropped before fusing" : std::string();
    std::fprintf(stderr, "meshfuse: %zu scan%s; wrote %s (%llu vertices, %zu faces%s)\n",
                 in.scans.size(), in.scans.size() == 1 ? "" : "s", a.output.c_str(),
                 (unsigned long long)vertices, faces.size(), dropped.c_str());
  }
  return 0;
}

}  // namespace

void addConvertCommand(CLI::App& app, int& exit_code) {
  auto args = std::make_shared<ConvertArgs>();
  CLI::App* cmd = app.add_subcommand(
      "convert",
      "Write one input as meshfuse sees it: registered, triangulated and repaired as `fuse`\n"
      "does, with the provenance and attribute columns of `fuse` (every scan of a multi-scan\n"
      "PTX gets its own scan_id). Only the vertices of faces are written, unless --points-only.");
  cmd->add_option("input", args->input, "PLY mesh, Stanford range-grid PLY (with --conf) or PTX")->required();
  cmd->add_option("-o,--output", args->output,
                  "output PLY (written to a temporary name, then renamed)")
      ->required();
  cmd->add_option("--conf", args->conf, "Stanford .conf registration for a PLY input");
  cmd->add_flag("--points-only", args->points_only,
                "every vertex (for a PTX every point with a return), no faces; nothing is "
                "triangulated");
  cmd->add_option("--max-edge", args->max_edge, "metres; see `fuse --help`")->capture_default_str()->check(kNonNegative);
  cmd->add_option("--max-edge-factor", args->max_edge_factor, "see `fuse --help`")->capture_default_str()->check(kPositive);
  cmd->add_option("--mesh-max-edge", args->mesh_max_edge, "metres; see `fuse --help`")
      ->capture_default_str()
      ->check(kNonNegative);
  cmd->add_option("--max-beam-angle", args->max_beam_angle, "degrees; see `fuse --help`")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 90.0));
  cmd->add_flag("--ascii", args->ascii, "write ascii PLY");
  cmd->add_flag("-q,--quiet", args->quiet, "no progress or summary on stderr");
  cmd->callback([args, &exit_code]() { exit_code = runConvert(*args); });
}

}  // namespace meshfuse::cli
