// What the subcommands share: one-line errors, exit codes, number checks, loading inputs.
#pragma once

#include <CLI/CLI.hpp>
#include <string>
#include <vector>

#include "meshfuse/common/status.h"
#include "meshfuse/io/conf_reader.h"
#include "meshfuse/scan/load_scan.h"
#include "terminal_progress.h"

namespace meshfuse::cli {

// Prints "meshfuse <command>: <message>" on stderr and returns `code`.
int fail(const char* command, int code, const std::string& message);
// 2 for bad usage or bad input, 1 when the system failed us (writing, reading a file that exists).
int exitCodeFor(const Status& st);

// Numeric option checks whose message fits on a line (CLI11's print DBL_MAX in full).
extern const CLI::Validator kNonNegative;
extern const CLI::Validator kPositive;

struct LoadedInputs {
  Registration registration;
  std::vector<ScanMesh> scans;     // every scan of every input, in order: scan_id = index
  std::vector<LoadReport> reports;  // one per scan
  double seconds_read = 0, seconds_triangulate = 0;
};

// Loads `inputs` (or, when empty and a .conf is given, every scan it lists). Returns 0, or the
// exit code after printing the error. triangulate = false: points only (LoadOptions).
int loadInputs(const char* command, std::vector<std::string> inputs, const std::string& conf,
               const RangeGridOptions& grid, TerminalProgress& progress, LoadedInputs& out,
               bool triangulate = true);

// True if a and b name the same file: the same existing file, or (for files that do not
// exist yet) the same path once made absolute and normalised.
bool sameFile(const std::string& a, const std::string& b);

}  // namespace meshfuse::cli
