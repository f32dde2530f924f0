// evtr: the command-line front door. Exceptions from start-up are caught here; every failure
// prints one line and exits non-zero.
#include <cstdio>
#include <exception>

#include <CLI/CLI.hpp>

#include "commands.hpp"

int main(int argc, char** argv) {
  CLI::App app{"evtr: event-camera visual teach-and-repeat"};
  app.require_subcommand(1);
  app.set_version_flag("--version", "evtr 0.1.0");
  evtr::cli::Registry registry;
  evtr::cli::register_all(app, registry);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  try {
    return registry.run();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "evtr: error: %s\n", e.what());
    return 1;
  }
}
