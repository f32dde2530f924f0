// The codec beyond the golden frames: rounding and clamping of commands, every decoded layout,
// and the errors for frames that are not protocol V2.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "evtr/hw/scout/codec.hpp"
#include "scout_test_util.hpp"

namespace evtr::test {
namespace {

using namespace evtr::scout;

std::int16_t linear_field(const CanFrame& f) { return static_cast<std::int16_t>(f.data[0] << 8 | f.data[1]); }
std::int16_t angular_field(const CanFrame& f) { return static_cast<std::int16_t>(f.data[2] << 8 | f.data[3]); }

TEST(ScoutCanCodec, MotionRoundsToNearestWhereTheSdkTruncates) {
  // 0.251 * 1000 is 250.99999999999997 in doubles: the SDK's cast sends 250.
  const CanFrame f = encode(MotionCommand{0.251, -0.251});
  EXPECT_EQ(linear_field(f), 251);
  EXPECT_EQ(angular_field(f), -251);
  EXPECT_EQ(linear_field(encode(MotionCommand{0.0004, 0.0})), 0);
  EXPECT_EQ(linear_field(encode(MotionCommand{0.0006, 0.0})), 1);
}

TEST(ScoutCanCodec, MotionClampsToTheRobotLimits) {
  // The SDK wraps 40 m/s (40000 does not fit int16); we clamp to 2.5 m/s and 2.5 rad/s.
  const CanFrame f = encode(MotionCommand{40.0, -3.0});
  EXPECT_EQ(linear_field(f), 2500);
  EXPECT_EQ(angular_field(f), -2500);
  EXPECT_EQ(linear_field(encode(MotionCommand{-40.0, 0.0})), -2500);
  EXPECT_EQ(linear_field(encode(MotionCommand{2.5, 0.0})), 2500);
}

TEST(ScoutCanCodec, MotionHonoursTighterLimits) {
  const CanFrame f = encode(MotionCommand{1.7, -2.0}, CommandLimits{1.0, 0.5});
  EXPECT_EQ(linear_field(f), 1000);
  EXPECT_EQ(angular_field(f), -500);
}

TEST(ScoutCanCodec, MotionNeverWrapsOrSendsNaN) {
  const double inf = std::numeric_limits<double>::infinity();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const CanFrame unlimited = encode(MotionCommand{100.0, -inf}, CommandLimits{inf, inf});
  EXPECT_EQ(linear_field(unlimited), 32767);
  EXPECT_EQ(angular_field(unlimited), -32767);
  const CanFrame not_numbers = encode(MotionCommand{nan, nan});
  EXPECT_EQ(linear_field(not_numbers), 0);
  EXPECT_EQ(angular_field(not_numbers), 0);
  EXPECT_EQ(linear_field(encode(MotionCommand{1.0, 0.0}, CommandLimits{nan, nan})), 0);
  EXPECT_EQ(linear_field(encode(MotionCommand{1.0, 0.0}, CommandLimits{-1.0, -1.0})), 0);
}

TEST(ScoutCanCodec, MotionRoundTripsEveryMillimetrePerSecond) {
  for (int mm = -2500; mm <= 2500; ++mm) {
    const double v = mm / 1000.0;
    auto m = decode_as<MotionCommand>(encode(MotionCommand{v, -v}));
    ASSERT_TRUE(m) << mm;
    EXPECT_EQ(m->linear_mps, v) << mm;
    EXPECT_EQ(m->angular_radps, -v) << mm;
  }
}

TEST(ScoutCanCodec, CommandsAreDlc8ZeroPadded) {
  for (const CanFrame& f : {encode(ControlModeCommand{HostMode::standby}), encode(MotionCommand{0.1, 0.1}),
                            encode(LightCommand{}), encode(ErrorClear{ErrorClearTarget::motor2})}) {
    EXPECT_EQ(f.dlc, 8) << format_id(f);
    EXPECT_FALSE(f.extended);
  }
  EXPECT_EQ(encode(MotionCommand{0.1, 0.1}).data[4], 0);
  EXPECT_EQ(encode(ErrorClear{ErrorClearTarget::motor3}), frame(0x441, {0x03, 0, 0, 0, 0, 0, 0, 0}));
  EXPECT_EQ(encode(ControlModeCommand{HostMode::standby}), frame(0x421, {0, 0, 0, 0, 0, 0, 0, 0}));
}

TEST(ScoutCanCodec, VersionRequestIsDlc1) {
  EXPECT_EQ(encode(VersionRequest{}), frame(0x4A1, {0x01}));
  EXPECT_TRUE(decode_as<VersionRequest>(frame(0x4A1, {0x01})));
}

TEST(ScoutCanCodec, VersionReplyIsText) {
  auto r = decode_as<VersionReply>(frame(0x4A1, {'S', 'C', 'O', 'U', 'T', ' ', 'V', '2'}));
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_EQ(r->text, "SCOUT V2");
  auto padded = decode_as<VersionReply>(frame(0x4A1, {'1', '.', '2', 0, 0, 0, 0, 0}));
  ASSERT_TRUE(padded);
  EXPECT_EQ(padded->text, "1.2");
  // One byte that is not the request byte is one character of a reply.
  auto one = decode_as<VersionReply>(frame(0x4A1, {'7'}));
  ASSERT_TRUE(one);
  EXPECT_EQ(one->text, "7");
}

TEST(ScoutCanCodec, LightBrightnessIsClampedAndCountCarried) {
  const LightCommand cmd{Lights{true, LightMode::custom, 150, LightMode::breathing, 255, 9}};
  EXPECT_EQ(encode(cmd), frame(0x121, {0x01, 0x03, 0x64, 0x02, 0x64, 0x00, 0x00, 0x09}));
  const LightCommand release{Lights{false, LightMode::on, 0, LightMode::off, 0, 10}};
  EXPECT_EQ(encode(release), frame(0x121, {0x00, 0x01, 0x00, 0x00, 0x00, 0x00, 0x00, 0x0A}));
}

TEST(ScoutCanCodec, LightStateSharesTheCommandLayout) {
  auto s = decode_as<LightState>(frame(0x231, {0x01, 0x02, 0x00, 0x03, 0x32, 0x00, 0x00, 0x11}));
  ASSERT_TRUE(s) << s.error().message;
  EXPECT_EQ(s->lights, (Lights{true, LightMode::breathing, 0, LightMode::custom, 50, 0x11}));
}

TEST(ScoutCanCodec, RcSwitchPositionsAndSticks) {
  // SWD down (11), SWC middle (01), SWB down (11), SWA unknown (00); sticks and VRA signed.
  auto r = decode_as<RcState>(frame(0x241, {0xDC, 0x81, 0x7F, 0x01, 0xFF, 0xCE, 0x00, 0xFF}));
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_EQ(r->swa, RcSwitch::unknown);
  EXPECT_EQ(r->swb, RcSwitch::down);
  EXPECT_EQ(r->swc, RcSwitch::middle);
  EXPECT_EQ(r->swd, RcSwitch::down);
  EXPECT_EQ(r->right_horizontal, -127);
  EXPECT_EQ(r->right_vertical, 127);
  EXPECT_EQ(r->left_vertical, 1);
  EXPECT_EQ(r->left_horizontal, -1);
  EXPECT_EQ(r->vra, -50);
  EXPECT_EQ(r->count, 255);
}

TEST(ScoutCanCodec, ActuatorFramesCoverFourMotors) {
  for (int motor = 0; motor < kMotorCount; ++motor) {
    const auto id = static_cast<std::uint32_t>(motor);
    auto hs = decode_as<ActuatorHighSpeed>(frame(0x251 + id, {0x00, 0x64, 0xFF, 0xFB, 0xFF, 0xFF, 0xFF, 0xFE}));
    ASSERT_TRUE(hs) << motor;
    EXPECT_EQ(hs->motor, motor);
    EXPECT_EQ(hs->speed_rpm, 100);
    EXPECT_EQ(hs->current_a, -0.5);
    EXPECT_EQ(hs->pulses, -2);
    auto ls = decode_as<ActuatorLowSpeed>(frame(0x261 + id, {0x01, 0x00, 0xFF, 0xF6, 0xFB, 0x81}));
    ASSERT_TRUE(ls) << motor;
    EXPECT_EQ(ls->motor, motor);
    EXPECT_EQ(ls->driver_voltage_v, 25.6);
    EXPECT_EQ(ls->driver_temp_c, -10);
    EXPECT_EQ(ls->motor_temp_c, -5);
    EXPECT_EQ(driver_state_names(ls->driver_state), (std::vector<std::string>{"undervoltage", "reset"}));
  }
  EXPECT_EQ(decode(frame(0x255, {0, 0, 0, 0, 0, 0, 0, 0})).error().code, ErrorCode::unsupported);
  EXPECT_EQ(decode(frame(0x265, {0, 0, 0, 0, 0, 0, 0, 0})).error().code, ErrorCode::unsupported);
}

TEST(ScoutCanCodec, BmsStatusBitSets) {
  auto s = decode_as<BmsStatus>(frame(0x362, {0x01, 0x80, 0x10, 0x03}));
  ASSERT_TRUE(s) << s.error().message;
  EXPECT_EQ(*s, (BmsStatus{0x01, 0x80, 0x10, 0x03}));
}

TEST(ScoutCanCodec, UnnamedErrorBitsAreNamedByPosition) {
  EXPECT_EQ(system_error_names(0x8201), (std::vector<std::string>{"battery_fault", "high_level_comm", "bit_15"}));
  EXPECT_TRUE(system_error_names(0).empty());
}

TEST(ScoutCanCodec, ShortFramesAreFormatErrors) {
  auto short_motion = decode(frame(0x221, {0x01, 0xF4}));
  ASSERT_FALSE(short_motion);
  EXPECT_EQ(short_motion.error().code, ErrorCode::format);
  EXPECT_NE(short_motion.error().message.find("0x221 motion_state"), std::string::npos) << short_motion.error().message;
  EXPECT_NE(short_motion.error().message.find("DLC 2"), std::string::npos) << short_motion.error().message;
  EXPECT_FALSE(decode(frame(0x211, {0, 1, 1, 0x0A, 0, 5, 0})));
  EXPECT_FALSE(decode(frame(0x311, {0, 0, 0, 0})));
  EXPECT_FALSE(decode(frame(0x4A1, {})));
  // The least each layout uses is enough.
  EXPECT_TRUE(decode(frame(0x221, {0x01, 0xF4, 0xFF, 0x38})));
  EXPECT_TRUE(decode(frame(0x441, {0x00})));
}

TEST(ScoutCanCodec, DlcOverEightIsAFormatError) {
  CanFrame f = frame(0x221, {0, 0, 0, 0, 0, 0, 0, 0});
  f.dlc = 9;
  auto m = decode(f);
  ASSERT_FALSE(m);
  EXPECT_EQ(m.error().code, ErrorCode::format);
  EXPECT_NE(m.error().message.find("DLC 9"), std::string::npos) << m.error().message;
}

TEST(ScoutCanCodec, FramesOutsideProtocolV2AreUnsupported) {
  auto unknown = decode(frame(0x123, {1, 2, 3}));
  ASSERT_FALSE(unknown);
  EXPECT_EQ(unknown.error().code, ErrorCode::unsupported);
  EXPECT_NE(unknown.error().message.find("0x123"), std::string::npos) << unknown.error().message;

  auto v1 = decode(frame(0x151, {0, 0, 0, 0, 0, 0, 0, 0}));
  ASSERT_FALSE(v1);
  EXPECT_EQ(v1.error().code, ErrorCode::unsupported);
  EXPECT_NE(v1.error().message.find("V1"), std::string::npos) << v1.error().message;

  CanFrame extended = frame(0x221, {0x01, 0xF4, 0xFF, 0x38, 0, 0, 0, 0});
  extended.extended = true;
  auto ext = decode(extended);
  ASSERT_FALSE(ext);
  EXPECT_EQ(ext.error().code, ErrorCode::unsupported);
  EXPECT_NE(ext.error().message.find("0x00000221"), std::string::npos) << ext.error().message;
}

TEST(ScoutCanCodec, DecodeAsNamesBothTypes) {
  auto wrong = decode_as<SystemState>(frame(0x221, {0, 0, 0, 0, 0, 0, 0, 0}));
  ASSERT_FALSE(wrong);
  EXPECT_NE(wrong.error().message.find("0x221 is motion_state, not system_state"), std::string::npos)
      << wrong.error().message;
}

TEST(ScoutCanCodec, UndefinedValuesAreKeptAndNamedUnknown) {
  auto s = decode_as<SystemState>(frame(0x211, {0x07, 0x09, 0, 0, 0, 0, 0, 0}));
  ASSERT_TRUE(s);
  EXPECT_EQ(static_cast<int>(s->vehicle_state), 7);
  EXPECT_EQ(static_cast<int>(s->control_mode), 9);
  EXPECT_EQ(to_string(s->vehicle_state), "unknown");
  EXPECT_EQ(to_string(s->control_mode), "unknown");
  EXPECT_EQ(to_string(ControlMode::rc), "rc");
}

TEST(ScoutCanCodec, OdometryDifferencesSurviveWrapAround) {
  EXPECT_EQ(odometry_delta_mm(100, 250), 150);
  EXPECT_EQ(odometry_delta_mm(250, 100), -150);
  EXPECT_EQ(odometry_delta_mm(std::numeric_limits<std::int32_t>::max() - 5, std::numeric_limits<std::int32_t>::min() + 4),
            10);
  EXPECT_EQ(odometry_delta_mm(std::numeric_limits<std::int32_t>::min() + 4, std::numeric_limits<std::int32_t>::max() - 5),
            -10);
}

TEST(ScoutCanCodec, TypeNamesFollowTheMessage) {
  EXPECT_EQ(type_name(Message{MotionState{}}), "motion_state");
  EXPECT_EQ(type_name(Message{SystemState{}}), "system_state");
  EXPECT_EQ(type_name(Message{Odometry{}}), "odometry");
  EXPECT_EQ(type_name(Message{MotionCommand{}}), "motion_command");
  EXPECT_EQ(type_name(Message{BmsStatus{}}), "bms_status");
}

}  // namespace
}  // namespace evtr::test
