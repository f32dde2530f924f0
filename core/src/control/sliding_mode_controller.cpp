#include "evtr/control/sliding_mode_controller.hpp"

#include <algorithm>
#include <cmath>

namespace evtr {

namespace {

// The boundary-layer saturation that replaces sign() against chattering.
double sat(double x) noexcept { return std::clamp(x, -1.0, 1.0); }

// |x| limited to `limit`; a limit of 0 is none.
double saturate(double x, double limit) noexcept { return limit > 0.0 ? std::clamp(x, -limit, limit) : x; }

}  // namespace

SlidingModeController::SlidingModeController(const SmcConfig& config, const VelocityLimits& limits) noexcept
    : config_(config), limits_(limits) {}

SmcTerms SlidingModeController::law(const Pose2& T_odom_base, const Pose2& T_odom_goal, double v_d, double w_d,
                                    double v, double w) const noexcept {
  const SmcConfig& p = config_;
  const double dx = T_odom_goal.x_m - T_odom_base.x_m, dy = T_odom_goal.y_m - T_odom_base.y_m;
  const double c = std::cos(T_odom_base.yaw_rad), s = std::sin(T_odom_base.yaw_rad);
  SmcTerms t;
  t.e1_m = c * dx + s * dy;
  t.e2_m = -s * dx + c * dy;
  t.e3_rad = wrap_angle(T_odom_goal.yaw_rad - T_odom_base.yaw_rad);
  const double e1 = t.e1_m, e2 = t.e2_m, se = std::sin(t.e3_rad), ce = std::cos(t.e3_rad);
  const double x0 = p.x0_m, x0max = p.x0_max_m, l1 = p.lambda1, l2 = p.lambda2;
  // Bounds of c1..c6 for the robust terms; only the ones the law uses.
  const double r = p.uncertainty;
  const double C1min = p.c1 * (1 - r), C1max = p.c1 * (1 + r), C2min = p.c2 * (1 - r), C2max = p.c2 * (1 + r);
  const double C3max = p.c3 * (1 + r), C4max = p.c4 * (1 + r), C5max = p.c5 * (1 + r), C6max = p.c6 * (1 + r);
  // The desired trajectory has constant velocity: its accelerations are zero.
  constexpr double dv_d = 0.0, dw_d = 0.0;

  // Drift terms h1, h2 (the identified dynamics along the error) and their bounds.
  const double w_dyn = -p.c5 / p.c2 * v * w - p.c6 / p.c2 * w;
  const double h1 = w_dyn * e2 + w * (-w * e1 + v_d * se - w_d * x0 * ce + w * x0 + l1 * e2) - v * l1 -
                    (p.c3 / p.c1 * w * w - p.c4 / p.c1 * v) + v_d * (-(w_d - w) * se + l1 * ce) + dv_d * ce +
                    dw_d * x0 * se + w_d * (x0 * (w_d - w) * ce + l1 * x0 * se);
  const double h1max = -std::abs((C5max / C2min * v * w + C6max / C2min * w) * e2) +
                       std::abs(w * (-w * e1 + v_d * se - w_d * x0max * ce + w * x0max + l1 * e2)) -
                       std::abs(v * l1) - std::abs(C3max / C1min * w * w - C4max / C1min * v) +
                       std::abs(v_d * (-(w_d - w) * se + l1 * ce)) + std::abs(dv_d * ce) +
                       std::abs(dw_d * x0max * se) + std::abs(w_d * (x0max * (w_d - w) * ce + l1 * x0max * se));
  const double h2 = -(w * e2 + v_d * ce + w_d * x0 * se - v) * w + (x0 - e1) * w_dyn + dv_d * se +
                    (w_d - w) * v_d * ce - dw_d * x0 * ce + (w_d - w) * w_d * x0 * se +
                    l2 * ((x0 - e1) * w + v_d * se - w_d * x0 * ce);
  const double h2max = (w * std::abs(e2) + v_d * ce + w_d * x0max * std::abs(se) - v) * std::abs(w) +
                       (x0max - std::abs(e1)) * std::abs(-C5max / C2min * v * w - C6max / C2min * w) +
                       dv_d * std::abs(se) + std::abs(w_d - w) * v_d * ce + std::abs(dw_d) * x0max * ce +
                       std::abs((w_d - w) * w_d * x0max * std::abs(se)) +
                       l2 * ((x0max + std::abs(e1)) * w + v_d * std::abs(se) + std::abs(w_d * x0max * ce));

  t.s1 = l1 * e1 + w * e2 + v_d * ce + w_d * x0 * se - v;
  t.s2 = l2 * e2 + w * (x0 - e1) + v_d * se - w_d * x0 * ce;

  // x0_min - |e1| < 0 always (x0_min < 0), so the division is safe.
  const double den = p.x0_min_m - std::abs(e1);
  const double w_eq = -p.c2 * h2 / den;
  const double w_bar = -(C2max / den * (p.k2 - h2max)) * sat(t.s2 / p.phi2);
  const double v_eq = p.c1 * (h1 + e2 * w_eq / p.c2);
  const double v_bar = -(C1max * (std::abs(h1max) + std::abs(e2) * std::abs(w_bar) / C2min - p.k1)) * sat(t.s1 / p.phi1);
  // Their controller.py saturates the output: threshold * sat(x / threshold).
  t.raw = {saturate(v_eq + v_bar, p.max_v_mps), saturate(w_eq + w_bar, p.max_w_radps)};
  return t;
}

VelocityCommand SlidingModeController::track(const Pose2& T_odom_base, const Pose2& T_odom_desired, double v_d_mps,
                                             double w_d_radps, double v_mps, double w_radps, double dt_s) noexcept {
  last_ = law(T_odom_base, T_odom_desired, v_d_mps, w_d_radps, v_mps, w_radps);
  previous_ = clamp_command(last_.raw, previous_, dt_s, limits_);
  return previous_;
}

VelocityCommand SlidingModeController::update(const Pose2& T_odom_base, const Pose2& T_odom_goal, bool stop_at_goal,
                                              double v_mps, double w_radps, double dt_s) noexcept {
  const double v_max = config_.max_v_mps > 0.0 ? std::min(config_.max_v_mps, limits_.v_max_mps) : limits_.v_max_mps;
  const double v_d = stop_at_goal ? 0.0 : std::min(config_.speed_mps, v_max);
  if (stop_at_goal && (T_odom_goal.t() - T_odom_base.t()).norm() < config_.turn_radius_m) {
    last_ = law(T_odom_base, T_odom_goal, 0.0, 0.0, v_mps, w_radps);
    last_.raw = {0.0, saturate(config_.k_turn * last_.e3_rad, config_.max_w_radps)};
    previous_ = clamp_command(last_.raw, previous_, dt_s, limits_);
    return previous_;
  }
  return track(T_odom_base, T_odom_goal, v_d, 0.0, v_mps, w_radps, dt_s);
}

}  // namespace evtr
