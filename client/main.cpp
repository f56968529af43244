// meshfuse: the command-line client. `fuse` runs locally; later subcommands talk to a server.
#include <malloc.h>

#include <CLI/CLI.hpp>
#include <cstdio>
#include <exception>
#include <string>

#include "convert_command.h"
#include "eval_command.h"
#include "fuse_command.h"

int main(int argc, char** argv) {
  // A run allocates and frees large buffers phase after phase. Serve them from the heap and keep
  // freed memory mapped, so later phases reuse pages instead of faulting in fresh ones (page
  // faults were a quarter of the demo's time on a virtual machine).
  mallopt(M_MMAP_THRESHOLD, 32 << 20);
  mallopt(M_TRIM_THRESHOLD, 1 << 30);
  CLI::App app{
      "meshfuse - quality preserving fusion of 3D scan meshes (every output vertex is an "
      "original measurement)"};
  app.require_subcommand(1);
  // One line per error, like the errors of a run (scripts read the first line of stderr).
  app.failure_message([](const CLI::App*, const CLI::Error& e) {
    return std::string("meshfuse: ") + e.what() + " (see --help)\n";
  });
  app.set_version_flag("--version", "meshfuse 0.1.0");
  int exit_code = 0;
  meshfuse::cli::addFuseCommand(app, exit_code);
  meshfuse::cli::addConvertCommand(app, exit_code);
  meshfuse::cli::addEvalCommand(app, exit_code);
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    app.exit(e);
    return 2;
  } catch (const std::exception& e) {
    // A run reports its failures as Status; this is the last resort that keeps a crash out.
    std::fprintf(stderr, "meshfuse: internal error: %s\n", e.what());
    return 1;
  }
  return exit_code;
}
