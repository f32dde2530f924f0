#include "evtr/hw/sim/robot.hpp"

#include <algorithm>
#include <cmath>

namespace evtr::sim {

SimRobot::SimRobot(const RobotConfig& config, const std::vector<Surface>& surfaces, std::uint64_t seed)
    : config_(config), noise_rng_(hash_mix(seed, 0x0D0)) {
  Rng draw(hash_mix(seed, 0x5C41E));
  const double k = config.error_scale;
  for (const auto& s : surfaces) {
    RunSurface r{};
    r.scale_left = s.scale_left + k * s.scale_sigma * draw.normal();
    r.scale_right = s.scale_right + k * s.scale_sigma * draw.normal();
    r.yaw_slip = std::clamp(s.yaw_slip + k * s.yaw_slip_sigma * draw.normal(), 0.0, 0.9);
    r.long_slip = s.long_slip;
    r.noise_mps = k * s.noise_mps;
    run_.push_back(r);
  }
}

void SimRobot::reset(const Pose2& start, TimeUs t_us) noexcept {
  truth_ = start;
  odom_ = OdometrySample{t_us, start, 0.0, 0.0};
  v_ = w_ = v_true_ = w_true_ = 0.0;
  cmd_ = {};
  enc_left_m_ = enc_right_m_ = 0.0;
  last_tick_us_ = t_us;
  distance_m_ = 0.0;
}

void SimRobot::set_command(const VelocityCommand& cmd) noexcept {
  const auto& l = config_.limits;
  cmd_.v_mps = std::clamp(std::isfinite(cmd.v_mps) ? cmd.v_mps : 0.0, -l.v_max_mps, l.v_max_mps);
  cmd_.w_radps = std::clamp(std::isfinite(cmd.w_radps) ? cmd.w_radps : 0.0, -l.w_max_radps, l.w_max_radps);
}

void SimRobot::set_velocity(const VelocityCommand& vel) noexcept {
  set_command(vel);
  v_ = cmd_.v_mps;
  w_ = cmd_.w_radps;
}

void SimRobot::halt() noexcept {
  cmd_ = {};
  v_ = w_ = v_true_ = w_true_ = 0.0;
}

void SimRobot::advance(double dt_s, int surface) noexcept {
  if (dt_s <= 0) return;
  const auto& l = config_.limits;
  const RunSurface& s = run_[static_cast<std::size_t>(surface)];
  const double v0 = v_, w0 = w_;
  v_ += std::clamp(cmd_.v_mps - v_, -l.a_max_mps2 * dt_s, l.a_max_mps2 * dt_s);
  w_ += std::clamp(cmd_.w_radps - w_, -l.alpha_max_radps2 * dt_s, l.alpha_max_radps2 * dt_s);
  const double vm = 0.5 * (v0 + v_), wm = 0.5 * (w0 + w_);  // the ramps are linear in the step
  // The firmware spins the wheels for (v, w) on its nominal track; the body loses some of the
  // yaw rate to skid (more on carpet and grass) and a little of the speed to slip.
  const double half_b = 0.5 * config_.b_eff_m;
  enc_left_m_ += (vm - wm * half_b) * (1.0 + s.scale_left) * dt_s;
  enc_right_m_ += (vm + wm * half_b) * (1.0 + s.scale_right) * dt_s;
  v_true_ = vm * (1.0 - s.long_slip);
  w_true_ = wm * (1.0 - s.yaw_slip);
  const double dth = w_true_ * dt_s, ds = v_true_ * dt_s;
  const double mid = truth_.yaw_rad + 0.5 * dth;
  truth_.x_m += ds * std::cos(mid);
  truth_.y_m += ds * std::sin(mid);
  truth_.yaw_rad = wrap_angle(truth_.yaw_rad + dth);
  distance_m_ += std::fabs(ds);
}

void SimRobot::odometry_tick(TimeUs t_us, int surface) noexcept {
  const double dt_s = to_seconds(t_us - last_tick_us_);
  if (dt_s <= 0) return;
  const double noise = run_[static_cast<std::size_t>(surface)].noise_mps;
  // odom_scale is a calibration error of the whole base (a wrong wheel radius): both wheels alike,
  // so distances and turns read k times what was driven while straight legs stay straight.
  const double k = config_.odom_scale;
  const double dl = k * (enc_left_m_ + noise * dt_s * noise_rng_.normal());
  const double dr = k * (enc_right_m_ + noise * dt_s * noise_rng_.normal());
  enc_left_m_ = enc_right_m_ = 0.0;
  const double ds = 0.5 * (dl + dr), dth = (dr - dl) / config_.b_eff_m;
  Pose2& p = odom_.T_odom_base;
  const double mid = p.yaw_rad + 0.5 * dth;
  p.x_m += ds * std::cos(mid);
  p.y_m += ds * std::sin(mid);
  p.yaw_rad = wrap_angle(p.yaw_rad + dth);
  odom_.t_us = t_us;
  odom_.v_mps = ds / dt_s;
  odom_.w_radps = dth / dt_s;
  last_tick_us_ = t_us;
}

}  // namespace evtr::sim
