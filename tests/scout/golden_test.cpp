// Every golden frame of reference/scout-mini-can.md (produced by the AgileX SDK's own encoder and
// decoder), numbered as there.
#include <gtest/gtest.h>

#include <type_traits>
#include <variant>
#include <vector>

#include "evtr/hw/scout/codec.hpp"
#include "scout_test_util.hpp"

namespace evtr::test {
namespace {

using namespace evtr::scout;

// The reference lists commands as 8 bytes: DLC 8, zero-padded.
CanFrame command(std::uint32_t id, std::initializer_list<std::uint8_t> bytes) {
  EXPECT_EQ(bytes.size(), 8u);
  return frame(id, bytes);
}

template <class M>
M decoded(const CanFrame& f) {
  auto m = decode_as<M>(f);
  EXPECT_TRUE(m.has_value()) << (m ? "" : m.error().message);
  return m.value_or(M{});
}

TEST(ScoutCanGolden, Encode1ControlModeCan) {
  EXPECT_EQ(encode(ControlModeCommand{HostMode::can}), command(0x421, {0x01, 0, 0, 0, 0, 0, 0, 0}));
}

TEST(ScoutCanGolden, Encode2MotionHalfMetrePerSecond) {
  EXPECT_EQ(encode(MotionCommand{0.5, 0.2}), command(0x111, {0x01, 0xF4, 0x00, 0xC8, 0, 0, 0, 0}));
}

TEST(ScoutCanGolden, Encode3SlowLinearAndAngular) {
  EXPECT_EQ(encode(MotionCommand{0.15, 0.0}), command(0x111, {0x00, 0x96, 0x00, 0x00, 0, 0, 0, 0}));
  EXPECT_EQ(encode(MotionCommand{0.0, 0.05}), command(0x111, {0x00, 0x00, 0x00, 0x32, 0, 0, 0, 0}));
}

TEST(ScoutCanGolden, Encode4NegativeVelocities) {
  EXPECT_EQ(encode(MotionCommand{-0.3, -0.5}), command(0x111, {0xFE, 0xD4, 0xFE, 0x0C, 0, 0, 0, 0}));
  EXPECT_EQ(encode(MotionCommand{0.0, -1.0}), command(0x111, {0x00, 0x00, 0xFC, 0x18, 0, 0, 0, 0}));
}

TEST(ScoutCanGolden, Encode5CustomLightsFirstSend) {
  const LightCommand lights{Lights{true, LightMode::custom, 30, LightMode::custom, 40, 0}};
  EXPECT_EQ(encode(lights), command(0x121, {0x01, 0x03, 0x1E, 0x03, 0x28, 0, 0, 0}));
}

TEST(ScoutCanGolden, Encode6ClearAllErrors) {
  EXPECT_EQ(encode(ErrorClear{ErrorClearTarget::all}), command(0x441, {0, 0, 0, 0, 0, 0, 0, 0}));
}

TEST(ScoutCanGolden, Decode7MotionState) {
  const auto m = decoded<MotionState>(frame(0x221, {0x01, 0xF4, 0xFF, 0x38, 0, 0, 0, 0}));
  EXPECT_EQ(m.linear_mps, 0.5);
  EXPECT_EQ(m.angular_radps, -0.2);
}

TEST(ScoutCanGolden, Decode8SystemStateNormal) {
  const auto s = decoded<SystemState>(frame(0x211, {0x00, 0x01, 0x01, 0x0A, 0x00, 0x05, 0x00, 0x2A}));
  EXPECT_EQ(s.vehicle_state, VehicleState::normal);
  EXPECT_EQ(s.control_mode, ControlMode::can);
  EXPECT_EQ(s.battery_v, 26.6);
  EXPECT_EQ(s.error_code, 0x0005);
  EXPECT_EQ(s.count, 42);
  EXPECT_EQ(system_error_names(s.error_code), (std::vector<std::string>{"battery_fault", "rc_signal_lost"}));
}

TEST(ScoutCanGolden, Decode9SystemStateEStopUnderRc) {
  const auto s = decoded<SystemState>(frame(0x211, {0x01, 0x03, 0x00, 0xF5, 0x01, 0x04, 0x00, 0x07}));
  EXPECT_EQ(s.vehicle_state, VehicleState::estop);
  EXPECT_EQ(s.control_mode, ControlMode::rc);
  EXPECT_EQ(s.battery_v, 24.5);
  EXPECT_EQ(s.error_code, 0x0104);
  EXPECT_EQ(system_error_names(s.error_code), (std::vector<std::string>{"rc_signal_lost", "motor_driver"}));
}

TEST(ScoutCanGolden, Decode10Odometry) {
  const auto o = decoded<Odometry>(frame(0x311, {0x00, 0x00, 0x30, 0x39, 0xFF, 0xFF, 0xFF, 0x9C}));
  EXPECT_EQ(o.left_mm, 12345);
  EXPECT_EQ(o.right_mm, -100);
}

TEST(ScoutCanGolden, Decode11ActuatorHighSpeedMotor1) {
  const auto a = decoded<ActuatorHighSpeed>(frame(0x252, {0xFC, 0x18, 0x00, 0x2D, 0x00, 0x01, 0x86, 0xA0}));
  EXPECT_EQ(a.motor, 1);
  EXPECT_EQ(a.speed_rpm, -1000);
  EXPECT_EQ(a.current_a, 4.5);
  EXPECT_EQ(a.pulses, 100000);
}

TEST(ScoutCanGolden, Decode12ActuatorLowSpeedMotor2) {
  const auto a = decoded<ActuatorLowSpeed>(frame(0x263, {0x00, 0xF5, 0x00, 0x23, 0x1E, 0x40, 0x00, 0x00}));
  EXPECT_EQ(a.motor, 2);
  EXPECT_EQ(a.driver_voltage_v, 24.5);
  EXPECT_EQ(a.driver_temp_c, 35);
  EXPECT_EQ(a.motor_temp_c, 30);
  EXPECT_EQ(a.driver_state, 0x40);
  EXPECT_EQ(driver_state_names(a.driver_state), std::vector<std::string>{"enable_state"});
}

TEST(ScoutCanGolden, Decode13RcState) {
  const auto r = decoded<RcState>(frame(0x241, {0xA6, 0x00, 0x64, 0x9C, 0x00, 0x00, 0x00, 0x05}));
  EXPECT_EQ(r.swa, RcSwitch::up);
  EXPECT_EQ(r.swb, RcSwitch::middle);
  EXPECT_EQ(r.swc, RcSwitch::up);
  EXPECT_EQ(r.swd, RcSwitch::up);
  EXPECT_EQ(r.right_horizontal, 0);
  EXPECT_EQ(r.right_vertical, 100);
  EXPECT_EQ(r.left_vertical, -100);
  EXPECT_EQ(r.left_horizontal, 0);
  EXPECT_EQ(r.count, 5);
}

TEST(ScoutCanGolden, Decode14Bms) {
  const auto b = decoded<BmsState>(frame(0x361, {0x55, 0x64, 0x01, 0x04, 0xFF, 0xEC, 0x01, 0x0E}));
  EXPECT_EQ(b.soc_pct, 85);
  EXPECT_EQ(b.soh_pct, 100);
  EXPECT_EQ(b.voltage_v, 26.0);
  EXPECT_EQ(b.current_a, -2.0);
  EXPECT_EQ(b.temperature_c, 27.0);
}

// The golden command frames decode back to the commands that made them.
TEST(ScoutCanGolden, EncodedCommandsDecodeBack) {
  EXPECT_EQ(decoded<ControlModeCommand>(command(0x421, {0x01, 0, 0, 0, 0, 0, 0, 0})).mode, HostMode::can);
  EXPECT_EQ(decoded<MotionCommand>(command(0x111, {0xFE, 0xD4, 0xFE, 0x0C, 0, 0, 0, 0})), (MotionCommand{-0.3, -0.5}));
  EXPECT_EQ(decoded<LightCommand>(command(0x121, {0x01, 0x03, 0x1E, 0x03, 0x28, 0, 0, 0})).lights,
            (Lights{true, LightMode::custom, 30, LightMode::custom, 40, 0}));
  EXPECT_EQ(decoded<ErrorClear>(command(0x441, {0, 0, 0, 0, 0, 0, 0, 0})).target, ErrorClearTarget::all);
}

// The simulated firmware speaks with the same encoder: every robot-side golden frame decodes and
// encodes back to its bytes.
TEST(ScoutCanGolden, RobotFramesEncodeBackToTheirBytes) {
  const std::vector<CanFrame> frames = {
      frame(0x221, {0x01, 0xF4, 0xFF, 0x38, 0, 0, 0, 0}),          frame(0x211, {0x00, 0x01, 0x01, 0x0A, 0x00, 0x05, 0x00, 0x2A}),
      frame(0x211, {0x01, 0x03, 0x00, 0xF5, 0x01, 0x04, 0x00, 0x07}), frame(0x311, {0x00, 0x00, 0x30, 0x39, 0xFF, 0xFF, 0xFF, 0x9C}),
      frame(0x241, {0xA6, 0x00, 0x64, 0x9C, 0x00, 0x00, 0x00, 0x05}), frame(0x361, {0x55, 0x64, 0x01, 0x04, 0xFF, 0xEC, 0x01, 0x0E}),
  };
  for (const CanFrame& f : frames) {
    auto m = decode(f);
    ASSERT_TRUE(m.has_value()) << format_id(f);
    const CanFrame back = std::visit(
        [](const auto& msg) -> CanFrame {
          using M = std::decay_t<decltype(msg)>;
          if constexpr (std::is_same_v<M, SystemState> || std::is_same_v<M, MotionState> || std::is_same_v<M, Odometry> ||
                        std::is_same_v<M, RcState> || std::is_same_v<M, BmsState>)
            return encode(msg);
          else
            return CanFrame{};
        },
        *m);
    EXPECT_EQ(back, f) << format_id(f) << " " << format_hex(payload(back));
  }
}

}  // namespace
}  // namespace evtr::test
