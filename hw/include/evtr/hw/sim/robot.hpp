#pragma once
/// The simulated AgileX Scout Mini: velocity and acceleration limits, skid-steer slip, wheel
/// encoders with per-floor scale errors and noise, a global odometry scale error, 50 Hz odometry,
/// and ground truth.

#include <cstdint>
#include <vector>

#include "evtr/common/pose.hpp"
#include "evtr/common/time.hpp"
#include "evtr/control/robot_base.hpp"
#include "evtr/hw/sim/rng.hpp"
#include "evtr/hw/sim/world.hpp"

namespace evtr::sim {

/// Scout Mini dimensions and limits (shared/reference/scout-mini-can.md) and the error model's
/// global knobs.
struct RobotConfig {
  double length_m = 0.61;       ///< footprint along the heading
  double width_m = 0.58;        ///< footprint across
  double b_eff_m = 0.60;        ///< effective track used by the firmware and the odometry (> 0.49 m track: skid)
  BaseLimits limits{};          ///< 2.5 m/s, 2.5 rad/s, 1.5 m/s^2, 3 rad/s^2
  double odom_rate_hz = 50.0;   ///< odometry tick rate (the 0x221 / 0x311 period)
  double error_scale = 1.0;     ///< multiplies every run-to-run error (sigmas, noise); 0 = repeatable
  double odom_scale = 1.0;      ///< multiplies the measured wheel travel (1.1: odometry reports 10 % more distance than driven)
};

/// The robot's true and measured state. Single-threaded; owned by the Simulator.
class SimRobot {
 public:
  /// Draws the run's per-surface errors from `surfaces` with `seed`.
  SimRobot(const RobotConfig& config, const std::vector<Surface>& surfaces, std::uint64_t seed);

  /// Puts the robot at rest at `start`; the odometry frame starts at the same pose.
  void reset(const Pose2& start, TimeUs t_us) noexcept;
  /// Sets the command (clamped to the limits).
  void set_command(const VelocityCommand& cmd) noexcept;
  /// Integrates dt seconds of motion on surface `s` (index into the world's surfaces).
  void advance(double dt_s, int surface) noexcept;
  /// Integrates the odometry from the encoder counts since the last tick (noise per tick).
  void odometry_tick(TimeUs t_us, int surface) noexcept;
  /// Sets the current velocity (and command) at once, bypassing the ramps: starts a tool or
  /// test already moving.
  void set_velocity(const VelocityCommand& vel) noexcept;
  /// Stops dead (after a collision).
  void halt() noexcept;

  /// Ground-truth pose in the world.
  const Pose2& truth() const noexcept { return truth_; }
  /// Newest odometry reading (pose in the odometry frame, measured velocity).
  const OdometrySample& odometry() const noexcept { return odom_; }
  /// True body velocity: forward.
  double true_v_mps() const noexcept { return v_true_; }
  /// True body velocity: yaw rate.
  double true_w_radps() const noexcept { return w_true_; }
  /// The clamped command in force.
  const VelocityCommand& command() const noexcept { return cmd_; }
  /// Distance driven (ground truth).
  double distance_m() const noexcept { return distance_m_; }
  /// The configuration.
  const RobotConfig& config() const noexcept { return config_; }

 private:
  struct RunSurface { double scale_left, scale_right, yaw_slip, long_slip, noise_mps; };
  RobotConfig config_;
  std::vector<RunSurface> run_;
  Rng noise_rng_;
  VelocityCommand cmd_{};
  double v_ = 0.0, w_ = 0.0;           // wheel-level (firmware) velocity after the ramps
  double v_true_ = 0.0, w_true_ = 0.0; // what the body does after slip
  Pose2 truth_;
  OdometrySample odom_;
  double enc_left_m_ = 0.0, enc_right_m_ = 0.0;  // encoder travel since the last tick
  TimeUs last_tick_us_ = 0;
  double distance_m_ = 0.0;
};

}  // namespace evtr::sim
