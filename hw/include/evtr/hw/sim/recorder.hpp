#pragma once
/// `evtr sim record`: drives a route with the scripted operator and writes a dataset like the
/// paper's: events.raw (EVT3), odometry.csv, groundtruth.csv, frames/ (conventional camera),
/// world.yaml and params.yaml (everything needed to reproduce it), summary.yaml.

#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>

#include "evtr/common/result.hpp"
#include "evtr/hw/sim/operator.hpp"
#include "evtr/hw/sim/simulator.hpp"
#include "evtr/hw/sim/world.hpp"

namespace evtr::sim {

/// What to record and for how long.
struct RecordOptions {
  bool frames = true;              ///< write the conventional camera's PNGs
  double control_rate_hz = 50.0;   ///< operator and log rate
  double max_duration_s = 0.0;     ///< stop after this much simulated time (0: 3x the nominal drive time + 60 s)
  OperatorConfig driver{};         ///< the scripted operator's style
};

/// What happened.
struct RecordSummary {
  double duration_s = 0.0;        ///< simulated time
  double wall_s = 0.0;            ///< wall-clock time
  double distance_m = 0.0;        ///< ground-truth distance driven
  std::uint64_t events = 0;       ///< events written
  std::uint64_t frames = 0;       ///< conventional frames written
  bool completed = false;         ///< the route was finished
  bool collided = false;          ///< the run ended in a collision
};

/// Called with the fraction done (0..1) now and then.
using ProgressFn = std::function<void(double)>;

/// Records `route` of `world` into `dir` (created; existing files are replaced).
Result<RecordSummary> record_route(const World& world, const Route& route, const SimConfig& config,
                                   const RecordOptions& options, const std::filesystem::path& dir,
                                   const ProgressFn& progress = {});

/// The simulation parameters as YAML (params.yaml).
std::string sim_config_yaml(const SimConfig& config, const World& world, const Route& route);

}  // namespace evtr::sim
