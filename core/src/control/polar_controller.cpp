#include "evtr/control/polar_controller.hpp"

#include <algorithm>
#include <cmath>

namespace evtr {

PolarController::PolarController(const PolarConfig& config, const VelocityLimits& limits) noexcept
    : config_(config), limits_(limits) {}

VelocityCommand PolarController::law(const Pose2& T_odom_base, const Pose2& T_odom_goal,
                                     bool stop_at_goal) const noexcept {
  const double dx = T_odom_goal.x_m - T_odom_base.x_m, dy = T_odom_goal.y_m - T_odom_base.y_m;
  const double rho = std::hypot(dx, dy);
  // Their max_w bounds every turn (drive_to_pose_controller.py); the base's limit bounds it too.
  const double w_cap = std::min(config_.max_w_radps, limits_.w_max_radps);
  if (rho < config_.turn_radius_m || rho <= 0.0) {
    const double err = wrap_angle(T_odom_goal.yaw_rad - T_odom_base.yaw_rad);
    double w = config_.k_turn * err;
    if (err != 0.0 && std::abs(w) < config_.min_w_radps) w = std::copysign(config_.min_w_radps, err);
    return {0.0, std::clamp(w, -w_cap, w_cap)};
  }
  const double alpha = wrap_angle(std::atan2(dy, dx) - T_odom_base.yaw_rad);
  const double beta = wrap_angle(-T_odom_base.yaw_rad - alpha + T_odom_goal.yaw_rad);
  double v = config_.k_rho * rho;
  double w = config_.k_alpha * alpha + config_.k_beta * beta;
  const double v_cap = std::min({config_.speed_mps, config_.max_v_mps, limits_.v_max_mps});
  // Both cases keep w / v, so the robot follows the arc the law chose; non-stop goals run at the
  // repeat speed so it does not slow down at every goal (Dall'Osto's constant-speed mode).
  double scale = stop_at_goal ? std::min(1.0, v_cap / v) : v_cap / v;
  if (std::abs(w) * scale > w_cap) scale = w_cap / std::abs(w);
  v *= scale;
  w *= scale;
  return {v, w};
}

VelocityCommand PolarController::update(const Pose2& T_odom_base, const Pose2& T_odom_goal, bool stop_at_goal,
                                        double dt_s) noexcept {
  previous_ = clamp_command(law(T_odom_base, T_odom_goal, stop_at_goal), previous_, dt_s, limits_);
  return previous_;
}

}  // namespace evtr
