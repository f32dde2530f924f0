#pragma once
/// A simulated Scout Mini firmware (`--base scout-fake`, docs/hardware.md): the robot's side of
/// protocol V2 on a fake CAN link, driving a plant (the simulator's robot, or a test's). It
/// behaves as shared/reference/scout-mini-can.md says: standby until 0x421, 0x111 followed in CAN
/// mode and zero 500 ms after the last one, 0x221 and 0x311 with every odometry reading (50 Hz),
/// 0x211 and 0x241 every 100 ms, 0x361 every second, the version text on request; the RC
/// transmitter takes authority (mode 3); its e-stop stops the motors and, once released, leaves
/// the robot in standby with its errors latched until 0x441.
///
/// ScoutFirmware is pure (frames and readings in with their time, frames and the motor command
/// out). FakeScoutRobot couples it to a link end and a plant; whoever steps the plant calls it.

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "evtr/common/result.hpp"
#include "evtr/control/robot_base.hpp"
#include "evtr/hw/scout/can_transport.hpp"
#include "evtr/hw/scout/codec.hpp"

namespace evtr::scout {

/// The firmware's settings.
struct FirmwareOptions {
  double command_timeout_s = 0.5;   ///< the motors stop this long after the last 0x111
  double b_eff_m = 0.60;            ///< effective track: splits odometry into 0x311 wheel distances
  double battery_v = 26.6;          ///< reported in 0x211 and 0x361
  std::string version = "evtr simulated Scout Mini, protocol V2 (scout-fake)";  ///< the 0x4A1 answer
};

/// The firmware (see the file comment). Single-threaded; every call carries its time.
class ScoutFirmware {
 public:
  explicit ScoutFirmware(FirmwareOptions options = {});

  /// A frame from the host at t_us.
  void receive(const CanFrame& frame, TimeUs t_us);
  /// The command the motors follow at t_us: the host's in CAN mode (zero once it is older than
  /// the command timeout), zero in standby, under the e-stop, with errors latched or under RC.
  VelocityCommand motors(TimeUs t_us) const;
  /// The frames due at t_us, given the plant's newest odometry reading: 0x221 and 0x311 when the
  /// reading is new, the periodic state frames when their period has passed, version replies.
  std::vector<CanFrame> feedback(TimeUs t_us, const OdometrySample& odometry);

  /// The RC transmitter takes (true) or gives back (false) authority; given back, the robot is in
  /// standby until the host enables CAN mode again.
  void set_rc_authority(bool rc) noexcept;
  /// The e-stop button: pressed stops everything; released leaves standby and the latched errors.
  void set_estop(bool pressed) noexcept;
  /// Latches error bits (system_error::*) until the host clears them with 0x441.
  void raise_errors(std::uint16_t bits) noexcept { errors_ |= bits; }
  /// Drops to standby, as after a firmware restart.
  void fall_to_standby() noexcept { mode_ = ControlMode::standby; }

  /// The control mode now.
  ControlMode mode() const noexcept { return mode_; }
  /// The vehicle state now.
  VehicleState vehicle_state() const noexcept;
  /// The newest 0x111 heard, and when (-1: none yet).
  const MotionCommand& last_command() const noexcept { return command_; }
  TimeUs last_command_us() const noexcept { return command_us_; }
  /// The latched error bits.
  std::uint16_t errors() const noexcept { return errors_; }
  /// 0x441 frames heard.
  std::uint64_t clears() const noexcept { return clears_; }

 private:
  FirmwareOptions options_;
  ControlMode mode_ = ControlMode::standby;
  bool rc_ = false, estop_ = false;
  std::uint16_t errors_ = 0;
  MotionCommand command_{};
  TimeUs command_us_ = -1;
  std::uint64_t clears_ = 0;
  TimeUs last_odom_us_ = -1;
  Pose2 last_pose_{};
  double left_m_ = 0.0, right_m_ = 0.0;  // cumulative wheel travel
  TimeUs next_state_us_ = 0, next_bms_us_ = 0;
  std::uint8_t count_ = 0;
  bool version_requested_ = false;
};

/// The firmware on one end of a fake link, driving `plant` (commands in, odometry out).
/// Single-threaded: the thread that steps the plant calls step().
class FakeScoutRobot {
 public:
  FakeScoutRobot(std::unique_ptr<CanTransport> link, RobotBase& plant, FirmwareOptions options = {});

  /// At t_us: reads what the host sent, sets the plant's command from the firmware, and sends
  /// the feedback due. Returns how many frames it sent. Errors: the host's end is gone.
  Result<std::uint64_t> step(TimeUs t_us);
  /// Stops (true) or restores (false) the feedback, as a pulled CAN cable does (the commands
  /// are not heard either).
  void mute(bool muted) noexcept { muted_ = muted; }
  /// Frames sent so far.
  std::uint64_t sent() const noexcept { return sent_; }
  /// The firmware, to press its buttons (tests, demonstrations).
  ScoutFirmware& firmware() noexcept { return firmware_; }

 private:
  std::unique_ptr<CanTransport> link_;
  RobotBase& plant_;
  ScoutFirmware firmware_;
  bool muted_ = false;
  std::uint64_t sent_ = 0;
};

}  // namespace evtr::scout
