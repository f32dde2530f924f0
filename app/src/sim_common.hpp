#pragma once
// What the simulator's commands share (app/src/cmd_sim.cpp, app/src/cmd_sim_runs.cpp).

#include <filesystem>
#include <memory>
#include <string>

#include <CLI/CLI.hpp>

#include "commands.hpp"
#include "evtr/common/pose.hpp"
#include "evtr/common/result.hpp"
#include "evtr/app/live_repeat.hpp"
#include "evtr/app/runtime.hpp"
#include "evtr/hw/sim/world.hpp"

namespace evtr::cli {

/// The directory of the shipped worlds: $EVTR_WORLDS, else assets/worlds beside the working
/// directory, else the installed share/evtr/worlds, else assets/worlds above the executable; an
/// error lists where it looked.
Result<std::filesystem::path> worlds_dir();
/// A world argument is a path, or the name of a shipped world ("smoke", "indoor-1").
Result<sim::World> load_named_world(const std::string& arg);
/// "X,Y,YAW_DEG" (metres, degrees) -> pose; the message names --pose.
Result<Pose2> parse_pose(const std::string& s);

/// --start-prior and --start-node of `sim repeat` and `repeat` into `run` (errors name the flag).
/// start_node < 0: not given.
Result<void> start_flags(const std::string& prior, long long start_node, app::SimRepeatOptions& run);
/// Adds them to `cmd`.
void add_start_flags(CLI::App& cmd, std::string& prior, long long& start_node);
/// The devices of `--source` and `--base` for a live repeat of `map` (app/src/cmd_live.cpp): the
/// simulator of the map's world, a recording (paced when `realtime`), or the robot on `clock`;
/// a Scout base logs its CAN traffic to `can_log` (empty: nowhere).
Result<std::unique_ptr<app::Devices>> repeat_devices(const std::string& source, const std::string& base, bool realtime,
                                                     const app::SimMap& map, const app::LiveRepeatOptions& options,
                                                     const app::Config& config, const std::string& can_log, const Clock& clock);
/// The devices and folders of a long-lived runtime from the command line (`evtr serve`, `evtr gui`,
/// `evtr demo`): `sim` (WORLD[:ROUTE]) is shorthand for `--source sim:WORLD --base sim`.
struct RuntimeCli {
  std::string sim, source, base, maps = "maps", runs = "runs";
  bool realtime = false;  ///< --source file: paced by the clock
};
/// The runtime's options for `cli` (app/src/cmd_serve.cpp): the devices parsed, the simulator's
/// world loaded, and, when `plots`, each repeat's plots drawn into its run directory.
Result<app::RuntimeOptions> runtime_options(const RuntimeCli& cli, bool plots);
/// evtr sim teach / repeat / table / ablation, under the `sim` subcommand.
void register_sim_runs(CLI::App& sim, Registry& registry);
/// evtr sim table / ablation (app/src/cmd_suite.cpp); called by register_sim_runs.
void register_suite(CLI::App& sim, Registry& registry);

}  // namespace evtr::cli
