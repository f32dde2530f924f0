#pragma once
/// Nourizadeh et al.'s sliding mode trajectory-tracking controller for skid-steer bases
/// (reference/baselines.md; arXiv 2309.08863, Section IV): the paper's repeat controller.

#include "evtr/common/pose.hpp"
#include "evtr/control/robot_base.hpp"
#include "evtr/control/velocity_limits.hpp"

namespace evtr {

/// SMC parameters; defaults are the published Jackal values (the Scout Mini was not identified).
struct SmcConfig {
  double c1 = 0.26038;       ///< identified velocity dynamics: dv/dt = (c3 w^2 - c4 v + v_r) / c1
  double c2 = 0.25095;       ///< dw/dt = (-c5 v w - c6 w + w_r) / c2
  double c3 = -0.00049969;   ///< see c1
  double c4 = 0.99646;       ///< see c1
  double c5 = 0.002629;      ///< see c2
  double c6 = 1.0768;        ///< see c2
  double uncertainty = 0.0;  ///< relative bound on c1..c6 for the robust terms (0 as the original node)
  double x0_m = 0.05;        ///< nominal x of the instantaneous centre of rotation in the base frame
  double x0_min_m = -0.12;   ///< lower bound of x0
  double x0_max_m = 0.15;    ///< upper bound of x0
  double lambda1 = 1.2;      ///< surface s1 constant (longitudinal)
  double lambda2 = 2.6;      ///< surface s2 constant (lateral / heading)
  double k1 = 6.5;           ///< robustness gain of v
  double k2 = 9.5;           ///< robustness gain of w
  double phi1 = 3.5;         ///< boundary layer of sat(s1 / phi1)
  double phi2 = 2.5;         ///< boundary layer of sat(s2 / phi2)
  double max_v_mps = 0.0;    ///< output saturation of |v_r|, 0 none (their default.yaml threshold_vx: 0.4); v_d is capped to it too
  double max_w_radps = 0.0;  ///< output saturation of |w_r|, 0 none (their threshold_omega: 0.9425)
  double speed_mps = 0.5;    ///< repeat speed: v_d towards non-stop goals
  double turn_radius_m = 0.1;  ///< within this of a stop goal, turn on the spot (not in the published law)
  double k_turn = 7.0;       ///< w = k_turn * heading error when turning on the spot (Dall'Osto's value)
};

/// The sliding surfaces and commands of one step, for plots and tests.
struct SmcTerms {
  double e1_m = 0.0, e2_m = 0.0, e3_rad = 0.0;  ///< tracking error in the base frame
  double s1 = 0.0, s2 = 0.0;                    ///< sliding surfaces
  VelocityCommand raw;                          ///< v_r, w_r (their output saturation applied) before the limits
};

/// The SMC plus limits. Single-threaded: owned by the control loop.
class SlidingModeController {
 public:
  /// A controller with the given parameters and limits, starting at rest.
  SlidingModeController(const SmcConfig& config, const VelocityLimits& limits) noexcept;

  /// The unclamped law: desired pose T_odom_goal with desired v_d, w_d (constant: zero
  /// accelerations), measured body velocity v, w.
  SmcTerms law(const Pose2& T_odom_base, const Pose2& T_odom_goal, double v_d_mps, double w_d_radps,
               double v_mps, double w_radps) const noexcept;

  /// The command for this step tracking a desired pose moving at v_d, w_d (the SMC's own use):
  /// the law clamped to the speed and acceleration limits relative to the previous command.
  VelocityCommand track(const Pose2& T_odom_base, const Pose2& T_odom_desired, double v_d_mps, double w_d_radps,
                        double v_mps, double w_radps, double dt_s) noexcept;

  /// The command for this step towards a goal of the route: v_d = the repeat speed (0 for a stop
  /// goal), w_d = 0; clamped to the speed and acceleration limits relative to the previous command.
  /// With v_d = w_d = 0 the surfaces do not see the heading error, so within turn_radius_m of a
  /// stop goal (a turning node, the end) it turns on the spot to the goal heading instead.
  VelocityCommand update(const Pose2& T_odom_base, const Pose2& T_odom_goal, bool stop_at_goal, double v_mps,
                         double w_radps, double dt_s) noexcept;

  /// Forgets the previous command (the base is at `current`).
  void reset(const VelocityCommand& current = {}) noexcept { previous_ = current; }

  /// The terms of the last update().
  const SmcTerms& last() const noexcept { return last_; }

  /// The parameters.
  const SmcConfig& config() const noexcept { return config_; }

 private:
  SmcConfig config_;
  VelocityLimits limits_;
  VelocityCommand previous_;
  SmcTerms last_;
};

}  // namespace evtr
