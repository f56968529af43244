// meshfuse: the command-line client. `fuse` runs locally; later subcommands talk to a server.
#include <CLI/CLI.hpp>
#include <cstdio>

#include "fuse_command.h"

int main(int argc, char** argv) {
  CLI::App app{
      "meshfuse - quality preserving fusion of 3D scan meshes (every output vertex is an "
      "original measurement)"};
  app.require_subcommand(1);
  app.set_version_flag("--version", "meshfuse 0.1.0");
  int exit_code = 0;
  meshfuse::cli::addFuseCommand(app, exit_code);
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
  }
  return exit_code;
}
