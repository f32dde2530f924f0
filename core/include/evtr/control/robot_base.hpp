#pragma once
/// The robot-base interface shared by the CAN driver and the simulator: velocity command in,
/// odometry out. Pure interface: no devices, no threads.

#include <string>

#include "evtr/common/pose.hpp"
#include "evtr/common/result.hpp"
#include "evtr/common/time.hpp"

namespace evtr {

/// A body-frame velocity command for a differential / skid-steer base.
struct VelocityCommand {
  double v_mps = 0.0;    ///< forward speed, positive forwards
  double w_radps = 0.0;  ///< yaw rate, CCW positive
};

/// One odometry reading: the base pose in the odometry frame and the measured body velocity.
struct OdometrySample {
  TimeUs t_us = 0;        ///< time of the reading (device or virtual clock)
  Pose2 T_odom_base;      ///< integrated pose of the base in the odometry frame
  double v_mps = 0.0;     ///< measured forward speed
  double w_radps = 0.0;   ///< measured yaw rate
};

/// Static limits of a base, which controllers clamp to.
struct BaseLimits {
  double v_max_mps = 2.5;        ///< |v| limit
  double w_max_radps = 2.5;      ///< |w| limit
  double a_max_mps2 = 1.5;       ///< |dv/dt| limit
  double alpha_max_radps2 = 3.0; ///< |dw/dt| limit
};

/// A mobile base: takes velocity commands, reports odometry. Single-threaded: the thread that
/// drives the base owns it (live drivers run their own TX loop behind this interface).
class RobotBase {
 public:
  virtual ~RobotBase() = default;

  /// Sets the command the base should follow until the next call (clamped to the limits).
  virtual Result<void> command(const VelocityCommand& cmd) = 0;

  /// The base's pose now: the newest reading, carried forward to now by the velocity it reported
  /// when the base reads less often than its callers ask (a caller must not see the base stand
  /// still between readings).
  virtual Result<OdometrySample> odometry() = 0;

  /// The limits the base enforces.
  virtual BaseLimits limits() const noexcept = 0;

  /// True while the link to the base works (feedback arrives); false once it was lost.
  virtual bool link_ok() const noexcept = 0;

  /// Stops the base now (zero command), whatever was commanded before.
  virtual Result<void> stop() = 0;

  /// A name for messages: "simulator", "can0".
  virtual const std::string& name() const noexcept = 0;

  /// Why the base does not follow commands now, when it says so ("RC override", "e-stop on the
  /// robot"); empty while it does. A repeat pauses on it and resumes only on the operator's word.
  virtual std::string hold() const { return {}; }

  /// Clears what the base latched (errors after its e-stop) when the operator resets.
  virtual Result<void> reset() { return {}; }
};

}  // namespace evtr
