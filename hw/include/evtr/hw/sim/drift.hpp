#pragma once
/// The odometry-only baseline in the simulator: teach a route on ground truth, then repeat the
/// taught odometry with odometry alone (another run, other run-to-run errors) until the route
/// ends or the robot hits something. Calibrates the odometry error model against the paper.

#include <cstdint>

#include "evtr/common/result.hpp"
#include "evtr/hw/sim/operator.hpp"
#include "evtr/hw/sim/robot.hpp"
#include "evtr/hw/sim/world.hpp"

namespace evtr::sim {

/// The outcome of one odometry-only repeat.
struct DriftResult {
  double route_m = 0.0;          ///< taught route length
  double travelled_m = 0.0;      ///< ground-truth distance driven in the repeat
  double fraction = 0.0;         ///< travelled / route, capped at 1
  bool collided = false;         ///< the repeat ended in a collision
  double final_error_m = 0.0;    ///< distance from the taught end when the repeat stopped
};

/// Teaches `route` with `teach_seed` and repeats it from odometry with `repeat_seed`
/// (no cameras: fast). Errors only for an unusable world.
Result<DriftResult> odometry_only_repeat(const World& world, const Route& route, std::uint64_t teach_seed,
                                         std::uint64_t repeat_seed, const RobotConfig& robot = {});

}  // namespace evtr::sim
