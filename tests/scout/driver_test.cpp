// The Scout base driver against the simulated firmware over the fake link, on a manual clock:
// every timeout is the clock's, so no test sleeps through one.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <stdexcept>
#include <thread>

#include "evtr/hw/clock.hpp"
#include "evtr/hw/scout/candump.hpp"
#include "evtr/hw/scout/driver.hpp"
#include "evtr/hw/scout/fake_can.hpp"
#include "evtr/hw/scout/fake_robot.hpp"
#include "scout_test_util.hpp"
#include "test_plant.hpp"
#include "temp_dir.hpp"

namespace evtr::test {
namespace {

using namespace evtr::scout;

template <class F>
bool eventually(F&& done) {  // real-time bound for another thread to catch up
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(2);
  while (!done()) {
    if (std::chrono::steady_clock::now() > until) return false;
    std::this_thread::sleep_for(std::chrono::microseconds(100));
  }
  return true;
}

// The driver, the firmware and the plant on one manual clock, stepped 20 ms at a time (the TX
// period): the clock moves, the TX loop ticks, the robot hears it, steps and answers, and the
// driver's reader has read the answer before the next step.
struct Rig {
  ManualClock clock;
  TestPlant plant;
  std::unique_ptr<FakeScoutRobot> robot;
  std::unique_ptr<ScoutBase> base;
  TimeUs t = 0;

  explicit Rig(ScoutOptions options = {}, std::unique_ptr<CanLog> log = nullptr) {
    auto pair = make_fake_can_pair();
    EXPECT_TRUE(pair.has_value());
    robot = std::make_unique<FakeScoutRobot>(std::move(pair->robot), plant);
    EXPECT_TRUE(robot->step(0).has_value());  // the robot's frames are on the bus before we open
    auto b = ScoutBase::open(std::move(pair->host), clock, options, std::move(log));
    EXPECT_TRUE(b.has_value()) << (b ? "" : b.error().message);
    base = std::move(*b);
  }
  ~Rig() { base.reset(); }

  // Throws when the driver's threads do not catch up (gtest reports it and ends the test).
  void step() {
    t += 20'000;
    clock.set(t);
    if (!eventually([&] { return base->last_tick_us() >= t; })) throw std::runtime_error("the TX loop did not tick");
    plant.advance_to(t);
    auto sent = robot->step(t);
    if (!sent) throw std::runtime_error(sent.error().message);
    const std::uint64_t want = robot->sent();
    if (!eventually([&] { return base->handled() >= want; })) throw std::runtime_error("the reader did not read the feedback");
  }
  void run_for(double seconds) {
    for (const TimeUs end = t + static_cast<TimeUs>(seconds * 1e6); t < end;) step();
  }
  ScoutFirmware& firmware() { return robot->firmware(); }
};

TEST(ScoutDriver, EnablesCanModeFollowsCommandsAndIntegratesOdometry) {
  Rig rig;
  EXPECT_EQ(rig.firmware().mode(), ControlMode::standby);  // until the host's 0x421
  rig.step();
  EXPECT_EQ(rig.firmware().mode(), ControlMode::can);
  EXPECT_NE(rig.base->status().version.find("scout-fake"), std::string::npos) << rig.base->status().version;
  for (int i = 0; i < 100; ++i) {  // two seconds of an arc, a command every tick
    ASSERT_TRUE(rig.base->command({0.5, 0.3}).has_value());
    rig.step();
  }
  EXPECT_EQ(rig.firmware().last_command(), (MotionCommand{0.5, 0.3}));
  const OdometrySample o = rig.base->odometry().value();
  const Pose2& truth = rig.plant.truth().T_odom_base;
  EXPECT_NEAR(truth.x_m, 0.96, 0.05);  // about 1 m of arc driven
  EXPECT_NEAR(o.T_odom_base.x_m, truth.x_m, 1e-3);
  EXPECT_NEAR(o.T_odom_base.y_m, truth.y_m, 1e-3);
  EXPECT_NEAR(o.T_odom_base.yaw_rad, truth.yaw_rad, 1e-3);
  EXPECT_NEAR(o.v_mps, 0.5, 1e-9);
  EXPECT_TRUE(rig.base->link_ok());
  EXPECT_TRUE(rig.base->hold().empty());
  EXPECT_NE(rig.base->status().line().find("V2, can, normal, 26.6 V"), std::string::npos) << rig.base->status().line();
}

// Between two 50 Hz readings the pose moves on with the clock: a caller asking every 5 ms (the
// matcher, the control loop) does not see the base stand still for 20 ms and then jump.
TEST(ScoutDriver, OdometryBetweenReadingsIsCarriedForwardToNow) {
  Rig rig;
  for (int i = 0; i < 50; ++i) {
    ASSERT_TRUE(rig.base->command({0.8, 0.0}).has_value());
    rig.step();
  }
  const OdometrySample at_reading = rig.base->odometry().value();
  EXPECT_EQ(at_reading.t_us, rig.t);
  rig.clock.set(rig.t + 5'000);
  const OdometrySample later = rig.base->odometry().value();
  EXPECT_EQ(later.t_us, rig.t + 5'000);
  const double moved = (later.T_odom_base.t() - at_reading.T_odom_base.t()).norm();
  EXPECT_NEAR(moved, 0.8 * 0.005, 1e-4);
  // Not beyond the link timeout: a silent robot is not driven on by extrapolation.
  rig.clock.set(rig.t + 2'000'000);
  const double far = (rig.base->odometry().value().T_odom_base.t() - at_reading.T_odom_base.t()).norm();
  EXPECT_NEAR(far, 0.8 * ScoutOptions{}.link_timeout_s, 1e-3);
}

// A camera's events arrive after the odometry readings of their time: odometry_at() in the
// recent past is between the two readings around it, not the newest.
TEST(ScoutDriver, OdometryInTheRecentPastIsInterpolatedBetweenReadings) {
  Rig rig;
  for (int i = 0; i < 50; ++i) {
    ASSERT_TRUE(rig.base->command({0.8, 0.0}).has_value());
    rig.step();
  }
  const OdometrySample now = rig.base->odometry().value();
  const OdometrySample past = rig.base->odometry_at(rig.t - 30'000);  // between the readings 40 and 20 ms ago
  EXPECT_EQ(past.t_us, rig.t - 30'000);
  EXPECT_NEAR(now.T_odom_base.x_m - past.T_odom_base.x_m, 0.8 * 0.030, 1e-3);
  EXPECT_NEAR(past.T_odom_base.y_m, 0.0, 1e-9);
  // Before the oldest reading kept: the oldest (the driver keeps 5 s).
  EXPECT_EQ(rig.base->odometry_at(-1'000'000).t_us, rig.base->odometry_at(0).t_us);
}

TEST(ScoutDriver, WheelDistanceOdometryAgreesWithTheVelocities) {
  ScoutOptions o;
  o.odometry = OdometryFeed::wheels;
  Rig rig(o);
  for (int i = 0; i < 100; ++i) {
    ASSERT_TRUE(rig.base->command({0.8, -0.5}).has_value());
    rig.step();
  }
  const Pose2 p = rig.base->odometry().value().T_odom_base, truth = rig.plant.truth().T_odom_base;
  EXPECT_NEAR(p.x_m, truth.x_m, 0.01);
  EXPECT_NEAR(p.y_m, truth.y_m, 0.01);
  EXPECT_NEAR(p.yaw_rad, truth.yaw_rad, 0.01);
}

TEST(ScoutDriver, CommandsThatStopAreZeroAtTheFirmwareWithin250msAndTheRobotStandsBy500ms) {
  Rig rig;
  for (int i = 0; i < 10; ++i) {
    ASSERT_TRUE(rig.base->command({0.6, 0.0}).has_value());
    rig.step();
  }
  const TimeUs last = rig.t;  // the application goes quiet: the TX loop keeps the keep-alive going
  TimeUs zero_at = -1;
  while (rig.t < last + 600'000) {
    rig.step();
    if (zero_at < 0 && rig.firmware().last_command() == MotionCommand{}) zero_at = rig.t;
  }
  ASSERT_GE(zero_at, 0);
  EXPECT_GT(zero_at - last, 200'000);  // the newest command held until its timeout ...
  EXPECT_LE(zero_at - last, 250'000 + 20'000);  // ... and zero within a TX period of it
  EXPECT_EQ(rig.plant.commanded().v_mps, 0.0);
  EXPECT_GE(rig.firmware().last_command_us(), last + 500'000);  // zero keeps coming: the link stays alive
}

TEST(ScoutDriver, ARobotThatHearsNothingStopsByItself500msAfterTheLastCommand) {
  Rig rig;
  for (int i = 0; i < 10; ++i) {
    ASSERT_TRUE(rig.base->command({0.6, 0.0}).has_value());
    rig.step();
  }
  rig.robot->mute(true);  // the cable is pulled
  const TimeUs cut = rig.t;
  TimeUs still_at = -1;
  while (rig.t < cut + 700'000) {
    ASSERT_TRUE(rig.base->command({0.6, 0.0}).has_value());  // the host keeps asking
    rig.step();
    if (still_at < 0 && rig.plant.commanded().v_mps == 0.0) still_at = rig.t;
  }
  ASSERT_GE(still_at, 0);
  EXPECT_GT(still_at - cut, 480'000);
  EXPECT_LE(still_at - cut, 520'000);
}

TEST(ScoutDriver, NoFeedbackIsALostLinkWithinTheConfiguredTime) {
  ScoutOptions o;
  o.link_timeout_s = 0.1;
  Rig rig(o);
  rig.run_for(0.2);
  EXPECT_TRUE(rig.base->link_ok());
  rig.robot->mute(true);
  const TimeUs cut = rig.t;
  while (rig.base->link_ok() && rig.t < cut + 1'000'000) rig.step();
  EXPECT_FALSE(rig.base->link_ok());
  EXPECT_LE(rig.t - cut, 100'000 + 20'000);
  EXPECT_GE(rig.t - cut, 100'000);
  EXPECT_NE(rig.base->status().line().find("link lost"), std::string::npos);
  rig.robot->mute(false);
  rig.step();
  EXPECT_TRUE(rig.base->link_ok());  // it comes back when the feedback does
}

TEST(ScoutDriver, TheRcTransmitterHoldsTheRobotUntilItGivesControlBack) {
  Rig rig;
  rig.run_for(0.1);
  rig.firmware().set_rc_authority(true);
  rig.run_for(0.12);  // the next 0x211 says so
  EXPECT_EQ(rig.base->hold(), "RC override");
  ASSERT_TRUE(rig.base->command({0.5, 0.0}).has_value());
  rig.step();
  EXPECT_EQ(rig.firmware().last_command(), MotionCommand{});  // zero while held: no fighting the RC
  EXPECT_EQ(rig.plant.commanded().v_mps, 0.0);
  rig.firmware().set_rc_authority(false);  // given back: standby, and the driver enables CAN again
  rig.run_for(0.3);
  EXPECT_EQ(rig.firmware().mode(), ControlMode::can);
  EXPECT_TRUE(rig.base->hold().empty()) << rig.base->hold();
}

TEST(ScoutDriver, StopReachesTheFirmwareAtOnce) {
  Rig rig;
  for (int i = 0; i < 5; ++i) {
    ASSERT_TRUE(rig.base->command({1.0, 0.2}).has_value());
    rig.step();
  }
  ASSERT_TRUE(rig.base->stop().has_value());
  rig.robot->step(rig.t);  // the same instant: no TX tick in between
  EXPECT_EQ(rig.firmware().last_command(), MotionCommand{});
  EXPECT_EQ(rig.plant.commanded().v_mps, 0.0);
}

TEST(ScoutDriver, TheRobotsEStopHoldsAndItsLatchedErrorsClearOnReset) {
  Rig rig;
  rig.run_for(0.1);
  rig.firmware().set_estop(true);
  rig.firmware().raise_errors(system_error::motor_driver);
  rig.run_for(0.12);
  EXPECT_EQ(rig.base->hold(), "e-stop on the robot");
  ASSERT_TRUE(rig.base->command({0.5, 0.0}).has_value());
  rig.step();
  EXPECT_EQ(rig.plant.commanded().v_mps, 0.0);
  rig.firmware().set_estop(false);  // released: standby with the error latched
  rig.run_for(0.3);
  EXPECT_EQ(rig.base->hold(), "robot exception (motor_driver)");
  EXPECT_EQ(rig.firmware().clears(), 0u);
  ASSERT_TRUE(rig.base->reset().has_value());
  rig.run_for(0.3);
  EXPECT_EQ(rig.firmware().clears(), 1u);
  EXPECT_EQ(rig.firmware().errors(), 0);
  EXPECT_EQ(rig.firmware().mode(), ControlMode::can);
  EXPECT_TRUE(rig.base->hold().empty()) << rig.base->hold();
  ASSERT_TRUE(rig.base->command({0.5, 0.0}).has_value());
  rig.step();
  EXPECT_EQ(rig.plant.commanded().v_mps, 0.5);
}

TEST(ScoutDriver, StandbyIsLeftAgain) {
  Rig rig;
  rig.run_for(0.1);
  const std::uint64_t enables = rig.base->status().enables;
  rig.firmware().fall_to_standby();
  rig.run_for(0.3);
  EXPECT_EQ(rig.firmware().mode(), ControlMode::can);
  EXPECT_GT(rig.base->status().enables, enables);
}

TEST(ScoutDriver, AV1RobotIsRefusedAndSilenceNamesTheLink) {
  ManualClock clock;
  ScoutOptions o;
  o.detect_timeout_s = 0.05;
  {
    auto pair = make_fake_can_pair().value();
    ASSERT_TRUE(pair.robot->send(frame(0x151, {0, 0, 0, 0, 0, 0, 0, 0})).has_value());
    auto b = ScoutBase::open(std::move(pair.host), clock, o);
    ASSERT_FALSE(b.has_value());
    EXPECT_EQ(b.error().code, ErrorCode::unsupported);
    EXPECT_NE(b.error().message.find("protocol V1"), std::string::npos) << b.error().message;
  }
  {
    auto pair = make_fake_can_pair().value();
    auto b = ScoutBase::open(std::move(pair.host), clock, o);
    ASSERT_FALSE(b.has_value());
    EXPECT_NE(b.error().message.find("scout fake-host: no frames from the robot in 0.1 s"), std::string::npos)
        << b.error().message;
  }
}

TEST(ScoutDriver, TheOtherEndGoneIsALostLinkNotACrash) {
  Rig rig;
  rig.run_for(0.1);
  rig.robot.reset();  // the robot's end closes
  EXPECT_TRUE(eventually([&] { return !rig.base->link_ok(); }));
  auto c = rig.base->command({0.5, 0.0});
  ASSERT_FALSE(c.has_value());
  EXPECT_NE(c.error().message.find("scout fake-host"), std::string::npos) << c.error().message;
  EXPECT_FALSE(rig.base->odometry().has_value());
}

TEST(ScoutDriver, OptionsOutOfRangeNameTheirKey) {
  ScoutOptions o;
  o.command_timeout_s = 0.8;
  EXPECT_NE(check(o).error().message.find("scout.command_timeout_s"), std::string::npos);
  o = {};
  o.link_timeout_s = 0.01;
  EXPECT_NE(check(o).error().message.find("scout.link_timeout_s"), std::string::npos);
  EXPECT_TRUE(check(ScoutOptions{}).has_value());
}

TEST(ScoutDriver, ItsCanLogIsACandumpLogOfBothDirections) {
  TempDir dir;
  const auto path = dir.path() / "can.log";
  {
    Rig rig({}, CanLog::open(path, "fake0").value());
    for (int i = 0; i < 10; ++i) {
      ASSERT_TRUE(rig.base->command({0.25, 0.0}).has_value());
      rig.step();
    }
  }
  auto reader = CandumpReader::open(path).value();
  int lines = 0, commands = 0, motion = 0;
  while (auto line = reader.next()) {
    ASSERT_TRUE(line->record.has_value()) << line->record.error().message;
    EXPECT_EQ(line->record->interface, "fake0");
    ++lines;
    if (const auto* f = std::get_if<CanFrame>(&line->record->event)) {
      if (f->id == 0x111 && f->data[1] == 0xFA) ++commands;  // 250 mm/s
      if (f->id == 0x221) ++motion;
    }
  }
  EXPECT_GE(commands, 10);
  EXPECT_GE(motion, 10);
  EXPECT_GT(lines, commands + motion);
}

}  // namespace
}  // namespace evtr::test
