#include "evtr/hw/sim/operator.hpp"

#include <algorithm>
#include <cmath>

namespace evtr::sim {

ScriptedOperator::ScriptedOperator(const Route& route, const OperatorConfig& config)
    : route_(route), config_(config), leg_from_(route.start.t()) {
  // Walk the route backwards: after a drive step the robot keeps going without stopping when
  // the next step is a drive step in nearly the same direction.
  const std::size_t n = route_.steps.size();
  beyond_m_.assign(n, 0.0);
  std::vector<Eigen::Vector2d> from(n);
  Eigen::Vector2d at = route_.start.t();
  for (std::size_t i = 0; i < n; ++i) {
    from[i] = at;
    if (!route_.steps[i].is_turn) at = route_.steps[i].point;
  }
  for (std::size_t i = n; i-- > 0;) {
    if (route_.steps[i].is_turn || i + 1 >= n || route_.steps[i + 1].is_turn) continue;
    const Eigen::Vector2d a = route_.steps[i].point - from[i], b = route_.steps[i + 1].point - route_.steps[i].point;
    if (a.norm() < 1e-9 || b.norm() < 1e-9) continue;
    const double turn = std::fabs(wrap_angle(std::atan2(b.y(), b.x()) - std::atan2(a.y(), a.x())));
    if (turn < config_.align_rad) beyond_m_[i] = b.norm() + beyond_m_[i + 1];
  }
}

double ScriptedOperator::turn_command(double remaining) const noexcept {
  const double mag = std::min(route_.turn_radps, std::sqrt(2.0 * config_.turn_decel_radps2 * std::fabs(remaining)) + 0.02);
  return remaining > 0 ? mag : -mag;
}

void ScriptedOperator::begin_step(const Pose2& pose) noexcept {
  last_yaw_ = pose.yaw_rad;
  turned_rad_ = 0.0;
  if (done()) return;
  const RouteStep& st = route_.steps[step_];
  if (st.is_turn) {
    phase_ = Phase::turn;
    turn_goal_rad_ = st.turn_rad;
    return;
  }
  const Eigen::Vector2d to = st.point - pose.t();
  const double heading_error = wrap_angle(std::atan2(to.y(), to.x()) - pose.yaw_rad);
  if (to.norm() > config_.arrive_m && std::fabs(heading_error) > config_.align_rad) {
    phase_ = Phase::align;
    turn_goal_rad_ = heading_error;
  } else {
    phase_ = Phase::drive;
  }
}

VelocityCommand ScriptedOperator::update(const Pose2& pose) noexcept {
  for (int guard = 0; guard < 4 && !done(); ++guard) {
    if (phase_ == Phase::start) begin_step(pose);
    turned_rad_ += wrap_angle(pose.yaw_rad - last_yaw_);
    last_yaw_ = pose.yaw_rad;
    if (phase_ == Phase::turn || phase_ == Phase::align) {
      const double remaining = turn_goal_rad_ - turned_rad_;
      if (std::fabs(remaining) > config_.turn_tolerance_rad) return {0.0, turn_command(remaining)};
      if (phase_ == Phase::turn) {
        ++step_;
        phase_ = Phase::start;
      } else {
        phase_ = Phase::drive;
      }
      continue;
    }
    // Drive: pure pursuit on the straight leg from the previous waypoint to this one.
    const RouteStep& st = route_.steps[step_];
    const Eigen::Vector2d leg = st.point - leg_from_;
    const double len = leg.norm();
    const Eigen::Vector2d u = len > 1e-9 ? Eigen::Vector2d(leg / len) : Eigen::Vector2d(std::cos(pose.yaw_rad), std::sin(pose.yaw_rad));
    const double along = (pose.t() - leg_from_).dot(u);
    const double remaining = len - along;
    if (remaining <= config_.arrive_m) {
      leg_from_ = st.point;
      ++step_;
      phase_ = Phase::start;
      continue;
    }
    const Eigen::Vector2d target = leg_from_ + std::min(len, along + config_.lookahead_m) * u;
    const Eigen::Vector2d to = target - pose.t();
    const double alpha = wrap_angle(std::atan2(to.y(), to.x()) - pose.yaw_rad);
    const double speed = st.speed_mps > 0 ? st.speed_mps : route_.speed_mps;
    double v = std::min(speed, std::sqrt(2.0 * config_.decel_mps2 * (remaining + beyond_m_[step_])) + 0.03);
    v *= std::max(0.2, std::cos(alpha));
    const double dist = std::max(0.05, to.norm());
    const double w = std::clamp(2.0 * v * std::sin(alpha) / dist, -route_.turn_radps, route_.turn_radps);
    return {v, w};
  }
  return {0.0, 0.0};
}

}  // namespace evtr::sim
