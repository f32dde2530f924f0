#pragma once
/// The AgileX Scout Mini CAN protocol V2 (docs/hardware.md): typed messages and a pure codec
/// between them and CanFrame. No I/O. Multi-byte fields are big-endian; commands go out as DLC 8,
/// zero-padded (the version request alone is DLC 1).

#include <cstdint>
#include <string>
#include <string_view>
#include <utility>
#include <variant>
#include <vector>

#include "evtr/common/result.hpp"
#include "evtr/hw/scout/can_frame.hpp"

namespace evtr::scout {

/// Protocol V2 identifiers (standard 11-bit).
namespace can_id {
inline constexpr std::uint32_t motion_command = 0x111;       ///< host: linear and angular velocity
inline constexpr std::uint32_t light_command = 0x121;        ///< host: lights
inline constexpr std::uint32_t v1_motion_state = 0x151;      ///< seen on a protocol V1 robot (not supported)
inline constexpr std::uint32_t system_state = 0x211;         ///< robot: state, mode, battery, errors
inline constexpr std::uint32_t motion_state = 0x221;         ///< robot: measured velocity
inline constexpr std::uint32_t light_state = 0x231;          ///< robot: lights
inline constexpr std::uint32_t rc_state = 0x241;             ///< robot: RC transmitter switches and sticks
inline constexpr std::uint32_t actuator_high_speed = 0x251;  ///< robot: motor 0 speed; 0x252-0x254 motors 1-3
inline constexpr std::uint32_t actuator_low_speed = 0x261;   ///< robot: motor 0 driver; 0x262-0x264 motors 1-3
inline constexpr std::uint32_t odometry = 0x311;             ///< robot: cumulative wheel distances
inline constexpr std::uint32_t bms = 0x361;                  ///< robot: battery management
inline constexpr std::uint32_t bms_status = 0x362;           ///< robot: battery alarms and warnings
inline constexpr std::uint32_t control_mode = 0x421;         ///< host: control mode
inline constexpr std::uint32_t error_clear = 0x441;          ///< host: clear latched errors
inline constexpr std::uint32_t version = 0x4A1;              ///< host request (DLC 1) and the robot's ASCII reply
}  // namespace can_id

/// Motors (and actuator frames) per robot.
inline constexpr int kMotorCount = 4;

/// Velocity limits a motion command is clamped to; V2 firmware clamps nothing itself.
struct CommandLimits {
  double linear_mps = 2.5;     ///< |linear velocity| limit
  double angular_radps = 2.5;  ///< |angular velocity| limit
};

/// The mode the host asks for in 0x421.
enum class HostMode : std::uint8_t { standby = 0, can = 1, uart = 2 };
/// Who commands the robot, as 0x211 reports it.
enum class ControlMode : std::uint8_t { standby = 0, can = 1, uart = 2, rc = 3 };
/// The robot's state in 0x211.
enum class VehicleState : std::uint8_t { normal = 0, estop = 1, exception = 2 };
/// A light's mode in 0x121 / 0x231.
enum class LightMode : std::uint8_t { off = 0, on = 1, breathing = 2, custom = 3 };
/// An RC switch position in 0x241 (two-position switches use up and down only).
enum class RcSwitch : std::uint8_t { unknown = 0, middle = 1, up = 2, down = 3 };
/// What 0x441 clears (motors are numbered 1-4 here, unlike the 0-3 of the actuator frames).
enum class ErrorClearTarget : std::uint8_t { all = 0, motor1 = 1, motor2 = 2, motor3 = 3, motor4 = 4 };

/// The name of a value ("can", "estop", ...); "unknown" for values the protocol does not define.
std::string_view to_string(HostMode mode) noexcept;
/// The name of a control mode ("standby", "can", "uart", "rc").
std::string_view to_string(ControlMode mode) noexcept;
/// The name of a vehicle state ("normal", "estop", "exception").
std::string_view to_string(VehicleState state) noexcept;
/// The name of a light mode ("off", "on", "breathing", "custom").
std::string_view to_string(LightMode mode) noexcept;
/// The name of a switch position ("up", "middle", "down", "unknown").
std::string_view to_string(RcSwitch position) noexcept;
/// The name of an error-clear target ("all", "motor1" .. "motor4").
std::string_view to_string(ErrorClearTarget target) noexcept;

/// 0x421: take (or release) control.
struct ControlModeCommand {
  HostMode mode = HostMode::can;  ///< requested mode
  /// Field-wise equality.
  bool operator==(const ControlModeCommand&) const = default;
};

/// 0x111: the velocity command, resent every 20 ms as the keep-alive.
struct MotionCommand {
  double linear_mps = 0.0;     ///< forward velocity
  double angular_radps = 0.0;  ///< yaw rate, CCW positive
  /// Field-wise equality.
  bool operator==(const MotionCommand&) const = default;
};

/// The light settings shared by 0x121 (command) and 0x231 (state).
struct Lights {
  bool host_control = false;                ///< true: the host drives the lights; false: released to the robot
  LightMode front_mode = LightMode::off;    ///< front light mode
  std::uint8_t front_brightness_pct = 0;    ///< front brightness in custom mode, 0-100
  LightMode rear_mode = LightMode::off;     ///< rear light mode
  std::uint8_t rear_brightness_pct = 0;     ///< rear brightness in custom mode, 0-100
  std::uint8_t count = 0;                   ///< rolling count (b7)
  /// Field-wise equality.
  bool operator==(const Lights&) const = default;
};

/// 0x121: set the lights.
struct LightCommand {
  Lights lights;  ///< what to set
  /// Field-wise equality.
  bool operator==(const LightCommand&) const = default;
};

/// 0x441: clear latched errors (after an E-stop is released).
struct ErrorClear {
  ErrorClearTarget target = ErrorClearTarget::all;  ///< what to clear
  /// Field-wise equality.
  bool operator==(const ErrorClear&) const = default;
};

/// 0x4A1 from the host (DLC 1, data 0x01): ask for the firmware version.
struct VersionRequest {
  /// Always equal.
  bool operator==(const VersionRequest&) const = default;
};

/// 0x4A1 from the robot: one frame's piece of the ASCII version text (about 80 characters in all).
struct VersionReply {
  std::string text;  ///< this frame's bytes, trailing zero padding removed
  /// Field-wise equality.
  bool operator==(const VersionReply&) const = default;
};

/// Bits of SystemState::error_code (read as b4 << 8 | b5; early V2 manuals put some in b4 alone).
namespace system_error {
inline constexpr std::uint16_t battery_fault = 0x0001;        ///< battery fault
inline constexpr std::uint16_t battery_warning = 0x0002;      ///< battery low warning
inline constexpr std::uint16_t rc_signal_lost = 0x0004;       ///< RC transmitter signal lost
inline constexpr std::uint16_t motor1_comm = 0x0008;          ///< motor 1 communication
inline constexpr std::uint16_t motor2_comm = 0x0010;          ///< motor 2 communication
inline constexpr std::uint16_t motor3_comm = 0x0020;          ///< motor 3 communication
inline constexpr std::uint16_t motor4_comm = 0x0040;          ///< motor 4 communication
inline constexpr std::uint16_t steering_encoder = 0x0080;     ///< steering encoder (Ackermann bases)
inline constexpr std::uint16_t motor_driver = 0x0100;         ///< motor driver
inline constexpr std::uint16_t high_level_comm = 0x0200;      ///< host communication
}  // namespace system_error

/// 0x211, every 100 ms.
struct SystemState {
  VehicleState vehicle_state = VehicleState::normal;  ///< normal, E-stop or exception
  ControlMode control_mode = ControlMode::standby;    ///< who commands the robot
  double battery_v = 0.0;                             ///< battery voltage (0.1 V steps)
  std::uint16_t error_code = 0;                       ///< raw system_error bits
  std::uint8_t count = 0;                             ///< rolling count (b7)
  /// Field-wise equality.
  bool operator==(const SystemState&) const = default;
};

/// 0x221, every 20 ms: the measured velocity; its absence for 100-200 ms means link loss.
struct MotionState {
  double linear_mps = 0.0;     ///< forward velocity
  double angular_radps = 0.0;  ///< yaw rate, CCW positive
  /// Field-wise equality.
  bool operator==(const MotionState&) const = default;
};

/// 0x231: the lights as the robot reports them (the layout of 0x121).
struct LightState {
  Lights lights;  ///< current settings
  /// Field-wise equality.
  bool operator==(const LightState&) const = default;
};

/// 0x241: the RC transmitter.
struct RcState {
  RcSwitch swa = RcSwitch::unknown;  ///< switch A (two positions)
  RcSwitch swb = RcSwitch::unknown;  ///< switch B (three positions)
  RcSwitch swc = RcSwitch::unknown;  ///< switch C (three positions)
  RcSwitch swd = RcSwitch::unknown;  ///< switch D (two positions)
  std::int8_t right_horizontal = 0;  ///< right stick, horizontal
  std::int8_t right_vertical = 0;    ///< right stick, vertical
  std::int8_t left_vertical = 0;     ///< left stick, vertical
  std::int8_t left_horizontal = 0;   ///< left stick, horizontal
  std::int8_t vra = 0;               ///< knob VRA
  std::uint8_t count = 0;            ///< rolling count (b7)
  /// Field-wise equality.
  bool operator==(const RcState&) const = default;
};

/// 0x251-0x254, every 20 ms: one motor's speed, current and encoder.
struct ActuatorHighSpeed {
  int motor = 0;               ///< 0-3 (the identifier minus 0x251)
  std::int16_t speed_rpm = 0;  ///< motor speed
  double current_a = 0.0;      ///< motor current (0.1 A steps)
  std::int32_t pulses = 0;     ///< encoder pulses
  /// Field-wise equality.
  bool operator==(const ActuatorHighSpeed&) const = default;
};

/// Bits of ActuatorLowSpeed::driver_state.
namespace driver_state {
inline constexpr std::uint8_t undervoltage = 0x01;             ///< supply undervoltage
inline constexpr std::uint8_t motor_overtemperature = 0x02;    ///< motor over-temperature
inline constexpr std::uint8_t overcurrent = 0x04;              ///< over-current
inline constexpr std::uint8_t driver_overtemperature = 0x08;   ///< driver over-temperature
inline constexpr std::uint8_t sensor_fault = 0x10;             ///< sensor fault / driver CAN offline
inline constexpr std::uint8_t driver_error = 0x20;             ///< driver error
inline constexpr std::uint8_t enable_state = 0x40;             ///< enable state (sources disagree on its sense)
inline constexpr std::uint8_t reset = 0x80;                    ///< reset
}  // namespace driver_state

/// 0x261-0x264, every 20 ms: one motor driver's voltage, temperatures and state.
struct ActuatorLowSpeed {
  int motor = 0;                     ///< 0-3 (the identifier minus 0x261)
  double driver_voltage_v = 0.0;     ///< driver supply voltage (0.1 V steps)
  std::int16_t driver_temp_c = 0;    ///< driver temperature
  std::int8_t motor_temp_c = 0;      ///< motor temperature
  std::uint8_t driver_state = 0;     ///< raw driver_state bits
  /// Field-wise equality.
  bool operator==(const ActuatorLowSpeed&) const = default;
};

/// 0x311, every 20 ms: cumulative wheel distances (take differences with odometry_delta_mm).
struct Odometry {
  std::int32_t left_mm = 0;   ///< left wheels
  std::int32_t right_mm = 0;  ///< right wheels
  /// Field-wise equality.
  bool operator==(const Odometry&) const = default;
};

/// 0x361: the battery management system.
struct BmsState {
  std::uint8_t soc_pct = 0;    ///< state of charge
  std::uint8_t soh_pct = 0;    ///< state of health
  double voltage_v = 0.0;      ///< battery voltage (0.1 V steps)
  double current_a = 0.0;      ///< battery current (0.1 A steps, signed)
  double temperature_c = 0.0;  ///< battery temperature (0.1 degC steps)
  /// Field-wise equality.
  bool operator==(const BmsState&) const = default;
};

/// 0x362: battery alarm and warning bit sets (their bits are not documented in the reference).
struct BmsStatus {
  std::uint8_t alarm1 = 0;    ///< b0
  std::uint8_t alarm2 = 0;    ///< b1
  std::uint8_t warning1 = 0;  ///< b2
  std::uint8_t warning2 = 0;  ///< b3
  /// Field-wise equality.
  bool operator==(const BmsStatus&) const = default;
};

/// Every protocol V2 message, host -> robot and robot -> host.
using Message = std::variant<ControlModeCommand, MotionCommand, LightCommand, ErrorClear, VersionRequest,
                             VersionReply, SystemState, MotionState, LightState, RcState, ActuatorHighSpeed,
                             ActuatorLowSpeed, Odometry, BmsState, BmsStatus>;

/// The message's type name as the CLI prints it ("motion_state", "system_state", ...).
std::string_view type_name(const Message& message) noexcept;

/// 0x421, b0 = mode.
CanFrame encode(const ControlModeCommand& command) noexcept;
/// 0x111: velocities clamped to `limits`, then rounded to the nearest mm/s and mrad/s; NaN sends 0.
CanFrame encode(const MotionCommand& command, const CommandLimits& limits = {}) noexcept;
/// 0x121: brightness clamped to 100; the caller keeps the rolling count.
CanFrame encode(const LightCommand& command) noexcept;
/// 0x441, b0 = target.
CanFrame encode(const ErrorClear& command) noexcept;
/// 0x4A1, DLC 1, data 0x01.
CanFrame encode(const VersionRequest& command) noexcept;

/// The robot's side, for the simulated firmware (hw/scout/fake_robot.hpp): each message in its
/// layout, DLC 8 (a version reply: its text, up to 8 bytes). Values are clamped to what their
/// fields hold and rounded to the field's unit.
CanFrame encode(const SystemState& message) noexcept;
/// 0x221, the layout of 0x111 (no limits but the field's).
CanFrame encode(const MotionState& message) noexcept;
/// 0x241.
CanFrame encode(const RcState& message) noexcept;
/// 0x311.
CanFrame encode(const Odometry& message) noexcept;
/// 0x361.
CanFrame encode(const BmsState& message) noexcept;
/// 0x4A1 from the robot: the first 8 bytes of `text`.
CanFrame encode(const VersionReply& message) noexcept;

/// Decodes one frame. Errors: `unsupported` for identifiers that are not protocol V2 (unknown,
/// extended, or the V1 0x151), `format` for a DLC over 8 or too short for the message's layout.
Result<Message> decode(const CanFrame& frame);

/// Decodes one frame that must be an M ("0x211 is system_state, not motion_state" otherwise).
template <class M>
Result<M> decode_as(const CanFrame& frame) {
  auto message = decode(frame);
  if (!message) return std::unexpected(message.error());
  if (auto* m = std::get_if<M>(&*message)) return std::move(*m);
  return fail(ErrorCode::format, format_id(frame) + " is " + std::string(type_name(*message)) + ", not " +
                                     std::string(type_name(Message{M{}})));
}

/// Names of the system_error bits set in `error_code` ("battery_fault", ...); others as "bit_N".
std::vector<std::string> system_error_names(std::uint16_t error_code);

/// Names of the driver_state bits set in `state` ("undervoltage", ...).
std::vector<std::string> driver_state_names(std::uint8_t state);

/// Distance travelled between two cumulative odometry readings, correct across int32 wrap-around.
constexpr std::int32_t odometry_delta_mm(std::int32_t before_mm, std::int32_t after_mm) noexcept {
  return static_cast<std::int32_t>(static_cast<std::uint32_t>(after_mm) - static_cast<std::uint32_t>(before_mm));
}

}  // namespace evtr::scout
