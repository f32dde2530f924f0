#pragma once
/// Dall'Osto et al.'s polar drive-to-pose controller (reference/baselines.md): drives the base
/// to a goal pose; non-stop goals at a constant speed.

#include "evtr/common/pose.hpp"
#include "evtr/control/robot_base.hpp"
#include "evtr/control/velocity_limits.hpp"

namespace evtr {

/// Polar controller gains (Dall'Osto's defaults) and the repeat speed.
struct PolarConfig {
  double k_rho = 0.5;            ///< v = k_rho * rho
  double k_alpha = 5.0;          ///< w gain on the bearing of the goal
  double k_beta = -3.0;          ///< w gain on the goal heading seen from the goal direction
  double turn_radius_m = 0.1;    ///< closer than this: turn on the spot to the goal heading
  double k_turn = 7.0;           ///< w = k_turn * heading error when turning on the spot
  double min_w_radps = 0.15;     ///< slowest turn on the spot (so a small error still closes)
  double max_w_radps = 0.93;     ///< fastest turn (their max_w); the base's own limit applies too
  double max_v_mps = 2.5;        ///< their max_v: the repeat speed is capped to it (Jackal launch file: 0.35)
  double speed_mps = 0.5;        ///< repeat speed: v of non-stop goals, cap of stop goals
};

/// The polar law plus limits. Single-threaded: owned by the control loop.
class PolarController {
 public:
  /// A controller with the given gains and limits, starting at rest.
  PolarController(const PolarConfig& config, const VelocityLimits& limits) noexcept;

  /// The unclamped polar law for the base at T_odom_base driving to T_odom_goal.
  VelocityCommand law(const Pose2& T_odom_base, const Pose2& T_odom_goal, bool stop_at_goal) const noexcept;

  /// The command for this control step: the law clamped to the speed and acceleration limits
  /// relative to the previous command, dt_s after it.
  VelocityCommand update(const Pose2& T_odom_base, const Pose2& T_odom_goal, bool stop_at_goal,
                         double dt_s) noexcept;

  /// Forgets the previous command (the base is at `current`, e.g. at rest after a stop).
  void reset(const VelocityCommand& current = {}) noexcept { previous_ = current; }

  /// The gains.
  const PolarConfig& config() const noexcept { return config_; }

 private:
  PolarConfig config_;
  VelocityLimits limits_;
  VelocityCommand previous_;
};

}  // namespace evtr
