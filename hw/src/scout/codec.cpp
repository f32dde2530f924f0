#include "evtr/hw/scout/codec.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <optional>

#include <fmt/format.h>

#include "bit_names.hpp"

namespace evtr::scout {

namespace {

// Per Message alternative, in variant order: the CLI's type name and the bytes its layout uses.
struct Layout {
  std::string_view type;
  std::uint8_t min_dlc;
};
constexpr std::array<Layout, 15> kLayouts{{
    {"control_mode", 1},
    {"motion_command", 4},
    {"light_command", 8},
    {"error_clear", 1},
    {"version_request", 1},
    {"version_reply", 1},
    {"system_state", 8},
    {"motion_state", 4},
    {"light_state", 8},
    {"rc_state", 8},
    {"actuator_high_speed", 8},
    {"actuator_low_speed", 6},
    {"odometry", 8},
    {"bms", 8},
    {"bms_status", 4},
}};
static_assert(kLayouts.size() == std::variant_size_v<Message>);

// The largest velocity an int16 field in milli-units holds.
constexpr double kMaxMilliField = 32.767;

std::uint8_t u8(const CanFrame& f, std::size_t at) { return f.data[at]; }
std::int8_t s8(const CanFrame& f, std::size_t at) { return static_cast<std::int8_t>(f.data[at]); }
std::uint16_t u16(const CanFrame& f, std::size_t at) {
  return static_cast<std::uint16_t>(f.data[at] << 8 | f.data[at + 1]);
}
std::int16_t s16(const CanFrame& f, std::size_t at) { return static_cast<std::int16_t>(u16(f, at)); }
std::int32_t s32(const CanFrame& f, std::size_t at) {
  return static_cast<std::int32_t>(std::uint32_t{u16(f, at)} << 16 | u16(f, at + 2));
}

void put16(CanFrame& f, std::size_t at, std::int16_t value) {
  const auto v = static_cast<std::uint16_t>(value);
  f.data[at] = static_cast<std::uint8_t>(v >> 8);
  f.data[at + 1] = static_cast<std::uint8_t>(v & 0xFF);
}

void put32(CanFrame& f, std::size_t at, std::int32_t value) {
  const auto v = static_cast<std::uint32_t>(value);
  put16(f, at, static_cast<std::int16_t>(v >> 16));
  put16(f, at + 2, static_cast<std::int16_t>(v & 0xFFFF));
}

// A value in `unit` steps, rounded and clamped to what an int16 (or uint16) field holds.
std::int16_t to_s16(double value, double unit) {
  if (std::isnan(value)) return 0;
  return static_cast<std::int16_t>(std::clamp<long>(std::lround(value / unit), -32768, 32767));
}
std::int16_t to_u16(double value, double unit) {  // stored in put16's int16 as its bit pattern
  if (std::isnan(value)) return 0;
  return static_cast<std::int16_t>(static_cast<std::uint16_t>(std::clamp<long>(std::lround(value / unit), 0, 65535)));
}

CanFrame command_frame(std::uint32_t id) {
  CanFrame f;
  f.id = id;
  f.dlc = kCanMaxDlc;
  return f;
}

// Clamps to +-limit (itself kept within what the field holds) and rounds to milli-units.
std::int16_t to_milli(double value, double limit) {
  if (std::isnan(value)) return 0;
  const double lim = std::isnan(limit) ? 0.0 : std::clamp(limit, 0.0, kMaxMilliField);
  return static_cast<std::int16_t>(std::lround(std::clamp(value, -lim, lim) * 1000.0));
}

// Division, not multiplication by 0.1, so that 266 gives exactly the double nearest 26.6.
double tenths(int raw) { return raw / 10.0; }
double thousandths(int raw) { return raw / 1000.0; }

RcSwitch rc_switch(std::uint8_t bits, int shift) { return static_cast<RcSwitch>((bits >> shift) & 0x3); }

Lights decode_lights(const CanFrame& f) {
  return Lights{u8(f, 0) != 0, static_cast<LightMode>(u8(f, 1)), u8(f, 2), static_cast<LightMode>(u8(f, 3)),
                u8(f, 4), u8(f, 7)};
}

void encode_lights(CanFrame& f, const Lights& l) {
  f.data[0] = l.host_control ? 1 : 0;
  f.data[1] = static_cast<std::uint8_t>(l.front_mode);
  f.data[2] = std::min<std::uint8_t>(l.front_brightness_pct, 100);
  f.data[3] = static_cast<std::uint8_t>(l.rear_mode);
  f.data[4] = std::min<std::uint8_t>(l.rear_brightness_pct, 100);
  f.data[7] = l.count;
}

VersionReply decode_version_text(const CanFrame& f) {
  auto bytes = payload(f);
  std::string text(bytes.begin(), bytes.end());
  while (!text.empty() && text.back() == '\0') text.pop_back();
  return VersionReply{std::move(text)};
}

// The message an identifier carries, read from the full 8 bytes; nullopt for unknown identifiers.
std::optional<Message> decode_layout(const CanFrame& f) {
  const std::uint32_t id = f.id;
  if (id >= can_id::actuator_high_speed && id < can_id::actuator_high_speed + kMotorCount)
    return ActuatorHighSpeed{static_cast<int>(id - can_id::actuator_high_speed), s16(f, 0), tenths(s16(f, 2)),
                             s32(f, 4)};
  if (id >= can_id::actuator_low_speed && id < can_id::actuator_low_speed + kMotorCount)
    return ActuatorLowSpeed{static_cast<int>(id - can_id::actuator_low_speed), tenths(u16(f, 0)), s16(f, 2),
                            s8(f, 4), u8(f, 5)};
  switch (id) {
    case can_id::control_mode: return ControlModeCommand{static_cast<HostMode>(u8(f, 0))};
    case can_id::motion_command: return MotionCommand{thousandths(s16(f, 0)), thousandths(s16(f, 2))};
    case can_id::light_command: return LightCommand{decode_lights(f)};
    case can_id::error_clear: return ErrorClear{static_cast<ErrorClearTarget>(u8(f, 0))};
    case can_id::version:
      if (f.dlc == 1 && f.data[0] == 0x01) return VersionRequest{};
      return decode_version_text(f);
    case can_id::system_state:
      return SystemState{static_cast<VehicleState>(u8(f, 0)), static_cast<ControlMode>(u8(f, 1)),
                         tenths(u16(f, 2)), u16(f, 4), u8(f, 7)};
    case can_id::motion_state: return MotionState{thousandths(s16(f, 0)), thousandths(s16(f, 2))};
    case can_id::light_state: return LightState{decode_lights(f)};
    case can_id::rc_state: {
      const std::uint8_t sw = u8(f, 0);
      return RcState{rc_switch(sw, 0), rc_switch(sw, 2), rc_switch(sw, 4), rc_switch(sw, 6), s8(f, 1),
                     s8(f, 2),         s8(f, 3),         s8(f, 4),         s8(f, 5),         u8(f, 7)};
    }
    case can_id::odometry: return Odometry{s32(f, 0), s32(f, 4)};
    case can_id::bms:
      return BmsState{u8(f, 0), u8(f, 1), tenths(s16(f, 2)), tenths(s16(f, 4)), tenths(s16(f, 6))};
    case can_id::bms_status: return BmsStatus{u8(f, 0), u8(f, 1), u8(f, 2), u8(f, 3)};
    default: return std::nullopt;
  }
}

}  // namespace

std::string_view to_string(HostMode mode) noexcept {
  switch (mode) {
    case HostMode::standby: return "standby";
    case HostMode::can: return "can";
    case HostMode::uart: return "uart";
  }
  return "unknown";
}

std::string_view to_string(ControlMode mode) noexcept {
  switch (mode) {
    case ControlMode::standby: return "standby";
    case ControlMode::can: return "can";
    case ControlMode::uart: return "uart";
    case ControlMode::rc: return "rc";
  }
  return "unknown";
}

std::string_view to_string(VehicleState state) noexcept {
  switch (state) {
    case VehicleState::normal: return "normal";
    case VehicleState::estop: return "estop";
    case VehicleState::exception: return "exception";
  }
  return "unknown";
}

std::string_view to_string(LightMode mode) noexcept {
  switch (mode) {
    case LightMode::off: return "off";
    case LightMode::on: return "on";
    case LightMode::breathing: return "breathing";
    case LightMode::custom: return "custom";
  }
  return "unknown";
}

std::string_view to_string(RcSwitch position) noexcept {
  switch (position) {
    case RcSwitch::unknown: return "unknown";
    case RcSwitch::middle: return "middle";
    case RcSwitch::up: return "up";
    case RcSwitch::down: return "down";
  }
  return "unknown";
}

std::string_view to_string(ErrorClearTarget target) noexcept {
  switch (target) {
    case ErrorClearTarget::all: return "all";
    case ErrorClearTarget::motor1: return "motor1";
    case ErrorClearTarget::motor2: return "motor2";
    case ErrorClearTarget::motor3: return "motor3";
    case ErrorClearTarget::motor4: return "motor4";
  }
  return "unknown";
}

std::string_view type_name(const Message& message) noexcept { return kLayouts[message.index()].type; }

CanFrame encode(const ControlModeCommand& command) noexcept {
  CanFrame f = command_frame(can_id::control_mode);
  f.data[0] = static_cast<std::uint8_t>(command.mode);
  return f;
}

CanFrame encode(const MotionCommand& command, const CommandLimits& limits) noexcept {
  CanFrame f = command_frame(can_id::motion_command);
  put16(f, 0, to_milli(command.linear_mps, limits.linear_mps));
  put16(f, 2, to_milli(command.angular_radps, limits.angular_radps));
  return f;
}

CanFrame encode(const LightCommand& command) noexcept {
  CanFrame f = command_frame(can_id::light_command);
  encode_lights(f, command.lights);
  return f;
}

CanFrame encode(const ErrorClear& command) noexcept {
  CanFrame f = command_frame(can_id::error_clear);
  f.data[0] = static_cast<std::uint8_t>(command.target);
  return f;
}

CanFrame encode(const VersionRequest&) noexcept {
  CanFrame f;
  f.id = can_id::version;
  f.dlc = 1;
  f.data[0] = 0x01;
  return f;
}

Result<Message> decode(const CanFrame& frame) {
  const std::string id = format_id(frame);
  if (frame.extended) return fail(ErrorCode::unsupported, id + ": extended identifiers are not part of protocol V2");
  if (frame.dlc > kCanMaxDlc) return fail(ErrorCode::format, fmt::format("{}: DLC {} is more than 8", id, frame.dlc));
  if (frame.id == can_id::v1_motion_state)
    return fail(ErrorCode::unsupported, id + ": a protocol V1 frame (V1 robots are not supported)");
  auto message = decode_layout(frame);
  if (!message) return fail(ErrorCode::unsupported, id + ": unknown identifier");
  const Layout& layout = kLayouts[message->index()];
  if (frame.dlc < layout.min_dlc)
    return fail(ErrorCode::format, fmt::format("{} {}: DLC {}, the layout needs at least {} bytes", id, layout.type,
                                               frame.dlc, layout.min_dlc));
  return *std::move(message);
}

std::vector<std::string> system_error_names(std::uint16_t error_code) {
  static constexpr std::array<detail::BitName, 10> kNames{{
      {system_error::battery_fault, "battery_fault"},
      {system_error::battery_warning, "battery_warning"},
      {system_error::rc_signal_lost, "rc_signal_lost"},
      {system_error::motor1_comm, "motor1_comm"},
      {system_error::motor2_comm, "motor2_comm"},
      {system_error::motor3_comm, "motor3_comm"},
      {system_error::motor4_comm, "motor4_comm"},
      {system_error::steering_encoder, "steering_encoder"},
      {system_error::motor_driver, "motor_driver"},
      {system_error::high_level_comm, "high_level_comm"},
  }};
  return detail::bit_names(error_code, kNames);
}

std::vector<std::string> driver_state_names(std::uint8_t state) {
  static constexpr std::array<detail::BitName, 8> kNames{{
      {driver_state::undervoltage, "undervoltage"},
      {driver_state::motor_overtemperature, "motor_overtemperature"},
      {driver_state::overcurrent, "overcurrent"},
      {driver_state::driver_overtemperature, "driver_overtemperature"},
      {driver_state::sensor_fault, "sensor_fault"},
      {driver_state::driver_error, "driver_error"},
      {driver_state::enable_state, "enable_state"},
      {driver_state::reset, "reset"},
  }};
  return detail::bit_names(state, kNames);
}

CanFrame encode(const SystemState& m) noexcept {
  CanFrame f = command_frame(can_id::system_state);
  f.data[0] = static_cast<std::uint8_t>(m.vehicle_state);
  f.data[1] = static_cast<std::uint8_t>(m.control_mode);
  put16(f, 2, to_u16(m.battery_v, 0.1));
  put16(f, 4, static_cast<std::int16_t>(m.error_code));
  f.data[7] = m.count;
  return f;
}

CanFrame encode(const MotionState& m) noexcept {
  CanFrame f = command_frame(can_id::motion_state);
  put16(f, 0, to_s16(m.linear_mps, 0.001));
  put16(f, 2, to_s16(m.angular_radps, 0.001));
  return f;
}

CanFrame encode(const RcState& m) noexcept {
  CanFrame f = command_frame(can_id::rc_state);
  auto bits = [](RcSwitch s, int shift) { return static_cast<std::uint8_t>((static_cast<std::uint8_t>(s) & 0x3) << shift); };
  f.data[0] = static_cast<std::uint8_t>(bits(m.swa, 0) | bits(m.swb, 2) | bits(m.swc, 4) | bits(m.swd, 6));
  const std::int8_t sticks[] = {m.right_horizontal, m.right_vertical, m.left_vertical, m.left_horizontal, m.vra};
  for (std::size_t i = 0; i < 5; ++i) f.data[1 + i] = static_cast<std::uint8_t>(sticks[i]);
  f.data[7] = m.count;
  return f;
}

CanFrame encode(const Odometry& m) noexcept {
  CanFrame f = command_frame(can_id::odometry);
  put32(f, 0, m.left_mm);
  put32(f, 4, m.right_mm);
  return f;
}

CanFrame encode(const BmsState& m) noexcept {
  CanFrame f = command_frame(can_id::bms);
  f.data[0] = m.soc_pct;
  f.data[1] = m.soh_pct;
  put16(f, 2, to_s16(m.voltage_v, 0.1));
  put16(f, 4, to_s16(m.current_a, 0.1));
  put16(f, 6, to_s16(m.temperature_c, 0.1));
  return f;
}

CanFrame encode(const VersionReply& m) noexcept {
  CanFrame f;
  f.id = can_id::version;
  f.dlc = static_cast<std::uint8_t>(std::min<std::size_t>(m.text.size(), kCanMaxDlc));
  std::copy_n(m.text.begin(), f.dlc, f.data.begin());
  return f;
}

}  // namespace evtr::scout
