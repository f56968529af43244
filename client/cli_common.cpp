#include "cli_common.h"

#include <cstdio>
#include <filesystem>

namespace meshfuse::cli {

int fail(const char* command, int code, const std::string& message) {
  std::fprintf(stderr, "meshfuse %s: %s\n", command, message.c_str());
  return code;
}

int exitCodeFor(const Status& st) { return st.code() == StatusCode::kIoError ? 1 : 2; }

namespace {
CLI::Validator numberAtLeast(double lo, bool inclusive, const char* name) {
  return CLI::Validator(
      [lo, inclusive](std::string& in) -> std::string {
        double v;
        if (CLI::detail::lexical_cast(in, v) && (inclusive ? v >= lo : v > lo)) return {};
        return "must be a number " + std::string(inclusive ? ">= " : "> ") +
               CLI::detail::to_string(lo) + ", not '" + in + "'";
      },
      name);
}
}  // namespace

const CLI::Validator kNonNegative = numberAtLeast(0, true, "NONNEGATIVE");
const CLI::Validator kPositive = numberAtLeast(0, false, "POSITIVE");

Result<InputFiles> resolveInputs(std::vector<std::string> inputs, const std::string& conf,
                                 const RangeGridOptions& grid, bool triangulate) {
  InputFiles out;
  out.load.grid = grid;
  out.load.triangulate = triangulate;
  out.conf = conf;
  if (!conf.empty()) {
    auto r = readConf(conf);
    if (!r.isOk()) return r.status();
    out.registration = std::move(r).value();
    if (inputs.empty())
      for (const auto& e : out.registration.entries) inputs.push_back(out.registration.resolve(e));
  }
  out.files = std::move(inputs);
  return out;
}

Result<std::vector<ScanMesh>> loadInputFile(const InputFiles& in, size_t i,
                                            std::vector<LoadReport>* reports) {
  LoadOptions load = in.load;
  // PTX scans carry their own registration; a .conf registers the PLY inputs.
  load.registration = in.conf.empty() || isPtxPath(in.files[i]) ? nullptr : &in.registration;
  return loadScans(in.files[i], load, reports);
}

int loadInputFiles(const char* command, const InputFiles& files, TerminalProgress& progress,
                   LoadedInputs& out) {
  progress.beginPhase("read", files.files.size());
  for (size_t i = 0; i < files.files.size(); ++i) {
    std::vector<LoadReport> reports;
    auto scans = loadInputFile(files, i, &reports);
    if (!scans.isOk()) return fail(command, exitCodeFor(scans.status()), scans.status().message());
    for (size_t k = 0; k < scans->size(); ++k) {
      out.scans.push_back(std::move((*scans)[k]));
      out.reports.push_back(reports[k]);
      out.seconds_read += reports[k].seconds_read;
      out.seconds_triangulate += reports[k].seconds_triangulate;
    }
    progress.advance(i + 1);
  }
  progress.endPhase();
  out.registration = files.registration;
  return 0;
}

int loadInputs(const char* command, std::vector<std::string> inputs, const std::string& conf,
               const RangeGridOptions& grid, TerminalProgress& progress, LoadedInputs& out,
               bool triangulate) {
  auto files = resolveInputs(std::move(inputs), conf, grid, triangulate);
  if (!files.isOk()) return fail(command, exitCodeFor(files.status()), files.status().message());
  return loadInputFiles(command, *files, progress, out);
}

bool sameFile(const std::string& a, const std::string& b) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (a == b || fs::equivalent(a, b, ec)) return true;
  const fs::path x = fs::absolute(a, ec).lexically_normal();
  if (ec) return false;
  const fs::path y = fs::absolute(b, ec).lexically_normal();
  return !ec && x == y;
}

}  // namespace meshfuse::cli
