#pragma once
/// The scripted operator: drives a Route the way a careful human teleoperator would during teach
/// (straight legs by pure pursuit, slowing to stop at each waypoint, turning in place).

#include <cstddef>
#include <vector>

#include "evtr/common/pose.hpp"
#include "evtr/control/robot_base.hpp"
#include "evtr/hw/sim/world.hpp"

namespace evtr::sim {

/// Driving style of the scripted operator.
struct OperatorConfig {
  double lookahead_m = 0.6;         ///< pure-pursuit look-ahead along the leg
  double decel_mps2 = 0.6;          ///< planned deceleration towards a waypoint
  double turn_decel_radps2 = 1.2;   ///< planned angular deceleration at the end of a turn
  double arrive_m = 0.03;           ///< a waypoint is reached this close (along the leg)
  double turn_tolerance_rad = 0.005;///< a turn is finished this close
  double align_rad = 0.12;          ///< turn in place first when a leg starts this far off heading
};

/// Follows a route step by step from poses given in the route's frame (ground truth during
/// teach; odometry for an odometry-only repeat). It stops only where it must (before a turn, a
/// sharp heading change, or the end), so a dense path of waypoints is driven smoothly.
/// Single-threaded.
class ScriptedOperator {
 public:
  /// Drives `route` (copied).
  ScriptedOperator(const Route& route, const OperatorConfig& config = {});

  /// The command for the current pose; call at the control rate (e.g. 50 Hz).
  VelocityCommand update(const Pose2& pose) noexcept;

  /// True once the last step is complete (the command is then zero).
  bool done() const noexcept { return step_ >= route_.steps.size(); }
  /// Steps completed so far.
  std::size_t steps_done() const noexcept { return step_; }
  /// The route being driven.
  const Route& route() const noexcept { return route_; }

 private:
  enum class Phase { start, align, drive, turn };
  void begin_step(const Pose2& pose) noexcept;
  double turn_command(double remaining_rad) const noexcept;

  Route route_;
  OperatorConfig config_;
  std::vector<double> beyond_m_;  // per step: distance driven after it before the next stop
  std::size_t step_ = 0;
  Phase phase_ = Phase::start;
  Eigen::Vector2d leg_from_{0, 0};
  double turned_rad_ = 0.0, turn_goal_rad_ = 0.0, last_yaw_ = 0.0;
};

}  // namespace evtr::sim
