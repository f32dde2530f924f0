#pragma once
// Subcommand registration: each command file adds its subcommand and the action to run.

#include <functional>

#include <CLI/CLI.hpp>

namespace evtr::cli {

/// The action chosen by parsing; set by the subcommand's callback.
struct Registry {
  std::function<int()> action;  ///< runs the chosen subcommand, returns the exit code
  /// Runs the chosen action (0 when none was chosen, e.g. --help).
  int run() const { return action ? action() : 0; }
};

/// Adds every subcommand.
void register_all(CLI::App& app, Registry& registry);

void register_info(CLI::App& app, Registry& registry);     ///< evtr info
void register_convert(CLI::App& app, Registry& registry);  ///< evtr convert
void register_match(CLI::App& app, Registry& registry);    ///< evtr match
void register_bench(CLI::App& app, Registry& registry);    ///< evtr bench

}  // namespace evtr::cli
