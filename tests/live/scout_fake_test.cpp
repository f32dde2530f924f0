// The live repeat with a Scout base (`--base scout-fake`): the Scout driver over a fake CAN link
// to the simulated firmware, which drives the simulator's robot. On the virtual clock
// (ClockStepper), as the safety rules are: each rule is checked at the tick it must act on.

#include <gtest/gtest.h>

#include <algorithm>
#include <memory>
#include <string>

#include "clock_stepper.hpp"
#include "evtr/app/live_repeat.hpp"
#include "smoke_map.hpp"
#include "temp_dir.hpp"

namespace evtr::app {
namespace {

using Stepper = test::ClockStepper<SimRepeatResult>;

int logged(const RuntimeSnapshot& s, const std::string& text) {
  return static_cast<int>(std::count_if(s.log.begin(), s.log.end(), [&](const LogLine& l) { return l.message.find(text) != std::string::npos; }));
}

// Members in this order: the stepper (declared last) joins the run before the rest go.
struct ScoutRepeat {
  test::TempDir out;
  ManualClock clock;
  ScoutFakeDevices* dev = nullptr;
  std::unique_ptr<LiveRepeat> live;
  std::unique_ptr<Stepper> stepper;
};

std::unique_ptr<ScoutRepeat> start_repeat(const SimMap& map, LiveRepeatOptions o, const scout::ScoutOptions& so = {}) {
  auto r = std::make_unique<ScoutRepeat>();
  r->stepper = std::make_unique<Stepper>(r->clock, o.control_rate_hz);
  o.run.global_localisation = false;
  o.on_snapshot = r->stepper->hook();
  o.interrupt = r->stepper->interrupt();
  const sim::Route* route = map.world.find_route(map.route);
  EXPECT_NE(route, nullptr);
  if (route == nullptr) return nullptr;
  auto dev = ScoutFakeDevices::make(map.world, repeat_sim_config(o.run), route->start, so, r->out.path() / "can.log");
  EXPECT_TRUE(dev) << dev.error().message;
  if (!dev) return nullptr;
  r->dev = dev->get();
  auto live = LiveRepeat::make(map, Config{}, o, r->out.path() / "run", r->clock, std::move(*dev));
  EXPECT_TRUE(live) << live.error().message;
  if (!live) return nullptr;
  r->live = std::move(*live);
  if (!r->stepper->start([l = r->live.get()] { return l->run(); })) return nullptr;
  return r;
}

const RuntimeSnapshot* cruise(Stepper& st) {
  return st.step_until([](const RuntimeSnapshot& s) { return s.state == MissionState::repeating && s.command.v_mps >= 0.5; }, 400,
                       "cruising");
}

class ScoutFake : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { map_ = test::live_smoke_map(); }
  static void TearDownTestSuite() { map_.reset(); }
  void SetUp() override { ASSERT_TRUE(map_) << "could not teach the smoke world"; }
  static std::unique_ptr<SimMap> map_;
};

std::unique_ptr<SimMap> ScoutFake::map_;

// The whole repeat with every command and every odometry reading as CAN frames.
TEST_F(ScoutFake, RepeatsTheSmokeRouteThroughTheDriverAndTheFirmware) {
  LiveRepeatOptions o;
  o.run.seed = 2;
  auto r = start_repeat(*map_, o);
  ASSERT_TRUE(r);
  Stepper& st = *r->stepper;
  ASSERT_TRUE(cruise(st));
  EXPECT_EQ(r->dev->firmware_mode(), scout::ControlMode::can);
  EXPECT_GT(r->dev->firmware_command().linear_mps, 0.4);  // the firmware hears what the pipeline commands
  EXPECT_NE(st.last().base.find("scout-fake: V2, can, normal"), std::string::npos) << st.last().base;
  auto result = st.finish(20'000);
  ASSERT_TRUE(result.has_value());
  ASSERT_TRUE(result->has_value()) << result->error().message;
  const RunSummary& s = (*result)->evaluation.summary;
  EXPECT_TRUE(s.success) << (*result)->detail;
  EXPECT_LE(s.xte_mean_m, 0.05);
  EXPECT_GT(s.corrections, 100u);
  const scout::CanStats can = r->dev->driver().can_stats();
  EXPECT_GT(can.received, 500u);  // 0x221 and 0x311 at 50 Hz, the state frames at 10 Hz
  EXPECT_GT(can.sent, 500u);      // the TX loop at 50 Hz and every new command
  EXPECT_EQ(can.dropped, 0u);
}

// The RC transmitter takes over: the repeat pauses and says why; the operator's resume is refused
// while the RC holds, and taken once it has given control back.
TEST_F(ScoutFake, RcOverridePausesTheRepeatUntilTheOperatorResumes) {
  auto r = start_repeat(*map_, {});
  ASSERT_TRUE(r);
  Stepper& st = *r->stepper;
  ASSERT_TRUE(cruise(st));
  r->dev->set_rc_authority(true);
  const RuntimeSnapshot* p = st.step_until([](const RuntimeSnapshot& s) { return s.state == MissionState::paused; }, 20, "paused");
  ASSERT_TRUE(p);
  EXPECT_EQ(p->reason, "paused: RC override");
  EXPECT_EQ(logged(*p, "paused: RC override"), 1);
  r->live->post(ResumeCommand{});
  ASSERT_TRUE(st.steps(5));
  EXPECT_EQ(st.last().state, MissionState::paused);
  EXPECT_EQ(logged(st.last(), "resume refused: RC override"), 1);
  r->dev->set_rc_authority(false);  // standby; the driver enables CAN mode again
  ASSERT_TRUE(st.step_until([&](const RuntimeSnapshot& s) { return s.base.find("V2, can, normal") != std::string::npos; }, 30,
                            "CAN mode again"));
  EXPECT_EQ(st.last().state, MissionState::paused);  // it does not resume by itself
  r->live->post(ResumeCommand{});
  ASSERT_TRUE(st.step_until([](const RuntimeSnapshot& s) { return s.state == MissionState::repeating && s.command.v_mps > 0.1; }, 100,
                            "repeating again"));
}

// No feedback (the cable pulled): the mission is in fault within the configured link timeout.
TEST_F(ScoutFake, NoFeedbackIsAFaultWithinTheLinkTimeout) {
  scout::ScoutOptions so;
  so.link_timeout_s = 0.1;
  auto r = start_repeat(*map_, {}, so);
  ASSERT_TRUE(r);
  Stepper& st = *r->stepper;
  ASSERT_TRUE(cruise(st));
  const TimeUs cut = st.last().t_us;
  r->dev->pull_cable(true);
  const RuntimeSnapshot* f = st.step_until([](const RuntimeSnapshot& s) { return s.state == MissionState::fault; }, 50, "fault");
  ASSERT_TRUE(f);
  EXPECT_LE(f->t_us - cut, 100'000 + 2 * st.period_us());
  EXPECT_NE(f->reason.find("base: link lost"), std::string::npos) << f->reason;
  EXPECT_EQ(f->command.v_mps, 0.0);
}

// The operator's e-stop reaches the firmware as zero at the next tick.
TEST_F(ScoutFake, AnEStopReachesTheFirmware) {
  auto r = start_repeat(*map_, {});
  ASSERT_TRUE(r);
  Stepper& st = *r->stepper;
  ASSERT_TRUE(cruise(st));
  ASSERT_GT(r->dev->firmware_command().linear_mps, 0.4);
  r->live->post(EStopCommand{});
  ASSERT_TRUE(st.step_until([](const RuntimeSnapshot& s) { return s.state == MissionState::estop; }, 3, "e-stop"));
  ASSERT_TRUE(st.steps(1));  // the devices step on with the zero the e-stop sent
  EXPECT_EQ(r->dev->firmware_command(), scout::MotionCommand{});
}

// The robot's own e-stop pauses the repeat; released, the firmware is in standby with its error
// latched, and the operator's reset clears it and enables CAN mode again.
TEST_F(ScoutFake, TheRobotsOwnEStopPausesAndAResetBringsItBack) {
  auto r = start_repeat(*map_, {});
  ASSERT_TRUE(r);
  Stepper& st = *r->stepper;
  ASSERT_TRUE(cruise(st));
  r->dev->set_estop(true);
  const RuntimeSnapshot* p = st.step_until([](const RuntimeSnapshot& s) { return s.state == MissionState::paused; }, 20, "paused");
  ASSERT_TRUE(p);
  EXPECT_EQ(p->reason, "paused: e-stop on the robot");
  r->dev->set_estop(false);
  ASSERT_TRUE(st.step_until([&](const RuntimeSnapshot& s) { return s.base.find("V2, can, normal") != std::string::npos; }, 30,
                            "standby left again"));
  r->live->post(ResumeCommand{});
  ASSERT_TRUE(st.step_until([](const RuntimeSnapshot& s) { return s.state == MissionState::repeating && s.command.v_mps > 0.1; }, 100,
                            "repeating again"));
}

}  // namespace
}  // namespace evtr::app
