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

// The input files of a run: `inputs`, or when empty and a .conf is given, every scan it lists;
// with the options to load each (a .conf registers PLY inputs, PTX scans carry their own).
struct InputFiles {
  Registration registration;
  std::vector<std::string> files;
  LoadOptions load;
  std::string conf;
};
Result<InputFiles> resolveInputs(std::vector<std::string> inputs, const std::string& conf,
                                 const RangeGridOptions& grid, bool triangulate = true);
// Every scan of input file i.
Result<std::vector<ScanMesh>> loadInputFile(const InputFiles& in, size_t i,
                                            std::vector<LoadReport>* reports);

// Loads every scan of `files` (0, or the exit code after printing the error).
int loadInputFiles(const char* command, const InputFiles& files, TerminalProgress& progress,
                   LoadedInputs& out);
// Loads `inputs` (or, when empty and a .conf is given, every scan it lists). Returns 0, or the
// exit code after printing the error. triangulate = false: points only (LoadOptions).
int loadInputs(const char* command, std::vector<std::string> inputs, const std::string& conf,
               const RangeGridOptions& grid, TerminalProgress& progress, LoadedInputs& out,
               bool triangulate = true);

// True if a and b name the same file: the same existing file, or (for files that do not
// exist yet) the same path once made absolute and normalised.
bool sameFile(const std::string& a, const std::string& b);

}  // namespace meshfuse::cli
