#pragma once
// Subcommand registration and what every command shares: the global options, the effective
// config, and one-line error reporting.

#include <functional>
#include <string>

#include <CLI/CLI.hpp>

#include "evtr/app/config.hpp"
#include "evtr/common/result.hpp"

namespace evtr::cli {

/// Options that apply to every subcommand.
struct GlobalOptions {
  std::string config_path;  ///< --config FILE (empty: built-in defaults)
  std::string log_level;    ///< --log-level (empty: from config)
};

/// The action chosen by parsing; set by the subcommand's callback.
struct Registry {
  GlobalOptions global;          ///< filled by the top-level options
  std::function<int()> action;   ///< runs the chosen subcommand, returns the exit code
  /// Runs the chosen action (0 when none was chosen, e.g. --help).
  int run() const { return action ? action() : 0; }
};

/// The config from --config (or defaults), with --log-level applied; logs at the chosen level.
Result<app::Config> effective_config(const GlobalOptions& global);

/// Prints "evtr: error: <message>" to stderr and returns the exit code for errors (1).
int report(const Error& error);

/// True when stderr is a terminal (progress lines are shown only then, or when forced).
bool stderr_is_tty() noexcept;

/// Adds every subcommand.
void register_all(CLI::App& app, Registry& registry);

void register_info(CLI::App& app, Registry& registry);     ///< evtr info
void register_convert(CLI::App& app, Registry& registry);  ///< evtr convert
void register_match(CLI::App& app, Registry& registry);    ///< evtr match
void register_bench(CLI::App& app, Registry& registry);    ///< evtr bench
void register_config(CLI::App& app, Registry& registry);   ///< evtr config
void register_sim(CLI::App& app, Registry& registry);      ///< evtr sim render / record
void register_map(CLI::App& app, Registry& registry);      ///< evtr map info / validate / build
void register_eval(CLI::App& app, Registry& registry);     ///< evtr eval (open-loop replay of a recorded repeat)
void register_live(CLI::App& app, Registry& registry);     ///< evtr repeat (the live runtime, headless)
void register_can(CLI::App& app, Registry& registry);      ///< evtr can decode (candump logs of the Scout Mini)
void register_hw(CLI::App& app, Registry& registry);       ///< evtr hw check (app/src/cmd_hw.cpp)
void register_serve(CLI::App& app, Registry& registry);    ///< evtr serve (the runtime with the operator server, app/src/cmd_serve.cpp)
void register_gui(CLI::App& app, Registry& registry);      ///< evtr gui (the desktop GUI, when built)
/// evtr bench sim: call with the `bench` subcommand (app/src/cmd_sim.cpp).
void register_bench_sim(CLI::App& bench, Registry& registry);
void register_bench_live(CLI::App& bench, Registry& registry);  ///< evtr bench live (app/src/cmd_bench_live.cpp)
void register_bench_record(CLI::App& bench, Registry& registry);  ///< evtr bench record (app/src/cmd_bench_record.cpp)

}  // namespace evtr::cli
