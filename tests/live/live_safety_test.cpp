// The live repeat's safety rules (docs/runtime.md, "Safety rules"), each on the virtual clock:
// the driver runs against a ManualClock that the test moves one control period at a time
// (ClockStepper), so every rule is checked at the tick it must act on, and nothing sleeps.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include "clock_stepper.hpp"
#include "smoke_map.hpp"
#include "temp_dir.hpp"
#include "evtr/app/live_repeat.hpp"

namespace evtr::app {
namespace {

using Stepper = test::ClockStepper<SimRepeatResult>;

// How often a line containing `text` is in the snapshot's log.
int logged(const RuntimeSnapshot& s, const std::string& text) {
  return static_cast<int>(std::count_if(s.log.begin(), s.log.end(), [&](const LogLine& l) { return l.message.find(text) != std::string::npos; }));
}

// A live repeat of the smoke map on the simulator and a virtual clock, started at node 0 (no
// global localisation: it repeats from the first tick). Members in this order: the stepper
// (declared last) joins the run before the driver, the clock and the run directory go.
struct VirtualRepeat {
  test::TempDir out;
  ManualClock clock;
  sim::LiveSim* sim = nullptr;
  std::unique_ptr<LiveRepeat> live;
  std::unique_ptr<Stepper> stepper;
};

std::unique_ptr<VirtualRepeat> start_repeat(const SimMap& map, LiveRepeatOptions o, const Config& config = {}, bool localise = false) {
  auto r = std::make_unique<VirtualRepeat>();
  r->stepper = std::make_unique<Stepper>(r->clock, o.control_rate_hz);
  o.run.global_localisation = localise;
  o.on_snapshot = r->stepper->hook();
  o.interrupt = r->stepper->interrupt();
  auto dev = repeat_sim_devices(map, o);
  EXPECT_TRUE(dev) << dev.error().message;
  if (!dev) return nullptr;
  r->sim = &(*dev)->live_sim();
  auto live = LiveRepeat::make(map, config, o, r->out.path(), r->clock, std::move(*dev));
  EXPECT_TRUE(live) << live.error().message;
  if (!live) return nullptr;
  r->live = std::move(*live);
  if (!r->stepper->start([l = r->live.get()] { return l->run(); })) return nullptr;
  EXPECT_EQ(r->stepper->last().state, localise ? MissionState::localising : MissionState::repeating);
  return r;
}

// Steps until the robot cruises (repeating, commanded at least `v_mps`).
const RuntimeSnapshot* cruise(Stepper& st, double v_mps = 0.7) {
  return st.step_until([&](const RuntimeSnapshot& s) { return s.state == MissionState::repeating && s.command.v_mps >= v_mps; }, 250,
                       "cruising");
}

class LiveSafety : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { map_ = test::live_smoke_map(); }
  static void TearDownTestSuite() { map_.reset(); }
  void SetUp() override { ASSERT_TRUE(map_) << "could not teach the smoke world"; }
  static std::unique_ptr<SimMap> map_;
};

std::unique_ptr<SimMap> LiveSafety::map_;

// Teleop while paused drives until its timeout (configured: 0.1 s) after the message, not a tick
// longer, then brakes at the acceleration limit.
TEST_F(LiveSafety, TeleopExpiresAfterItsTimeout) {
  LiveRepeatOptions o;
  o.teleop_timeout_s = 0.1;
  auto r = start_repeat(*map_, o);
  ASSERT_TRUE(r);
  Stepper& st = *r->stepper;
  ASSERT_TRUE(st.step_until([](const RuntimeSnapshot& s) { return s.goal >= 1; }, 250, "under way"));
  r->live->post(PauseCommand{});
  ASSERT_TRUE(st.step_until([](const RuntimeSnapshot& s) { return s.state == MissionState::paused && s.command.v_mps == 0.0; }, 100,
                            "paused and braked"));
  r->live->post(TeleopCommand{0.3, 0.0});
  const RuntimeSnapshot* first = st.step();  // the tick that takes it
  ASSERT_TRUE(first);
  const TimeUs sent = first->t_us;
  EXPECT_TRUE(first->teleop_active);
  const double a_step = Config{}.control.limits.a_max_mps2 * to_seconds(st.period_us());
  double v_prev = first->command.v_mps, v_peak = v_prev;
  TimeUs expired_at = -1, still_at = -1;
  ASSERT_TRUE(st.steps(30, [&](const RuntimeSnapshot& s) {
    const TimeUs age = s.t_us - sent;
    EXPECT_EQ(s.teleop_active, age <= 100'000) << "at +" << age << " us";
    if (!s.teleop_active && expired_at < 0) expired_at = s.t_us;
    if (s.teleop_active) {
      EXPECT_GT(s.command.v_mps, v_prev) << "ramping up at +" << age << " us";
    }
    EXPECT_LE(std::fabs(s.command.v_mps - v_prev), a_step + 1e-9) << "at +" << age << " us";
    if (s.command.v_mps == 0.0 && expired_at >= 0 && still_at < 0) still_at = s.t_us;
    v_peak = std::max(v_peak, s.command.v_mps);
    v_prev = s.command.v_mps;
  }));
  EXPECT_EQ(expired_at - sent, 100'000 + st.period_us());  // the first tick after the timeout
  EXPECT_GT(v_peak, 0.1);
  // Braked at the limit from the peak: at rest within v / a_max (and a tick) of the expiry.
  ASSERT_GE(still_at, 0);
  EXPECT_LE(to_seconds(still_at - expired_at), v_peak / Config{}.control.limits.a_max_mps2 + 0.021);
  EXPECT_EQ(st.last().state, MissionState::paused);
}

// Every command is clamped to control.limits: the repeat's (after a live set_param lowers the
// speed limit) and a teleop command far beyond them (speed cut, curvature kept, accelerations
// limited at every tick).
TEST_F(LiveSafety, EveryCommandIsClampedToTheLimits) {
  LiveRepeatOptions o;
  auto r = start_repeat(*map_, o);
  ASSERT_TRUE(r);
  Stepper& st = *r->stepper;
  ASSERT_TRUE(cruise(st));
  const VelocityLimits lim = Config{}.control.limits;
  const double dt = to_seconds(st.period_us());
  VelocityCommand prev = st.last().command;
  const auto within = [&](const RuntimeSnapshot& s, double v_max) {
    EXPECT_LE(std::fabs(s.command.v_mps), v_max + 1e-9) << "t " << s.t_us;
    EXPECT_LE(std::fabs(s.command.w_radps), lim.w_max_radps + 1e-9) << "t " << s.t_us;
    EXPECT_LE(std::fabs(s.command.v_mps - prev.v_mps), lim.a_max_mps2 * dt + 1e-9) << "t " << s.t_us;
    EXPECT_LE(std::fabs(s.command.w_radps - prev.w_radps), lim.alpha_max_radps2 * dt + 1e-9) << "t " << s.t_us;
    prev = s.command;
  };
  r->live->post(SetParamCommand{"control.speed_mps", "0.3"});  // first: it may not exceed the limit
  r->live->post(SetParamCommand{"control.limits.v_max_mps", "0.3"});
  // From about 0.8 m/s down to 0.3 at the acceleration limit (0.5 s), then never above it.
  ASSERT_TRUE(st.steps(30, [&](const RuntimeSnapshot& s) { within(s, lim.v_max_mps); }));
  EXPECT_LE(st.last().command.v_mps, 0.3 + 1e-9);
  ASSERT_TRUE(st.steps(50, [&](const RuntimeSnapshot& s) { within(s, 0.3); }));
  EXPECT_EQ(logged(st.last(), "refused"), 0) << "the live setting was taken";
  // A teleop command of 3 m/s on a curvature of 1 while paused: 0.3 m/s and 0.3 rad/s.
  r->live->post(PauseCommand{});
  ASSERT_TRUE(st.step_until([&](const RuntimeSnapshot& s) {
    within(s, 0.3);
    return s.state == MissionState::paused && s.command.v_mps == 0.0;
  }, 100, "paused and braked"));
  bool plateau = false;
  ASSERT_TRUE(st.steps(40, [&](const RuntimeSnapshot& s) {
    r->live->post(TeleopCommand{3.0, 3.0});  // kept fresh: one a tick
    within(s, 0.3);
    if (std::fabs(s.command.v_mps - 0.3) < 1e-9) {
      plateau = true;
      EXPECT_NEAR(s.command.w_radps, 0.3, 1e-9) << "the curvature is kept";
    }
  }));
  EXPECT_TRUE(plateau) << "teleop reached the speed limit (v " << st.last().command.v_mps << ")";
}

// While repeating, no fresh match for match_slow_s (here 0.4 s) halves the speed, and for
// match_stop_s (1.2 s) stops the robot with the reason in the snapshot and one warning; matches
// again (the camera plugged back) lift both.
TEST_F(LiveSafety, NoFreshMatchSlowsThenStops) {
  LiveRepeatOptions o;
  o.match_slow_s = 0.4;
  o.match_stop_s = 1.2;
  o.camera_stall_s = 30.0;  // not this rule's test
  auto r = start_repeat(*map_, o);
  ASSERT_TRUE(r);
  Stepper& st = *r->stepper;
  ASSERT_TRUE(cruise(st));
  ASSERT_TRUE(st.steps(10, [](const RuntimeSnapshot& s) {
    EXPECT_EQ(s.safety, "") << "t " << s.t_us;
    EXPECT_LT(s.match_age_s, 0.1) << "t " << s.t_us;
  }));
  const double cruise_v = st.last().command.v_mps;
  const TimeUs unplugged = st.last().t_us;
  r->sim->unplug_camera(true);
  TimeUs slowed = -1, stopped = -1, still = -1;
  double v_before_stop = 0.0;
  ASSERT_TRUE(st.steps(100, [&](const RuntimeSnapshot& s) {
    EXPECT_EQ(s.state, MissionState::repeating);
    const bool slow = s.safety.rfind("slowed: no fresh match for ", 0) == 0;
    const bool stop = s.safety.rfind("stopped: no fresh match for ", 0) == 0;
    // The rule by the age it saw.
    EXPECT_EQ(slow, s.match_age_s > 0.4 && s.match_age_s <= 1.2) << "t " << s.t_us << ": " << s.safety;
    EXPECT_EQ(stop, s.match_age_s > 1.2) << "t " << s.t_us << ": " << s.safety;
    if (slow && slowed < 0) slowed = s.t_us;
    if (!stop) v_before_stop = s.command.v_mps;
    if (stop && stopped < 0) stopped = s.t_us;
    if (stop && s.command.v_mps == 0.0 && s.command.w_radps == 0.0 && still < 0) still = s.t_us;
    if (still >= 0) {
      EXPECT_EQ(s.command.v_mps, 0.0) << "t " << s.t_us;
    }
  }));
  ASSERT_GE(slowed, 0);
  ASSERT_GE(stopped, 0);
  ASSERT_GE(still, 0);
  // The last match came at most a few ticks after the unplug (a frame already on its way).
  EXPECT_GT(slowed - unplugged, 400'000);
  EXPECT_LE(slowed - unplugged, 400'000 + 5 * st.period_us());
  EXPECT_EQ(stopped - slowed, 800'000);
  EXPECT_LE(v_before_stop, 0.5 * cruise_v + 0.05) << "halved (the controller's command, braked at the limit)";
  EXPECT_LE(to_seconds(still - stopped), v_before_stop / Config{}.control.limits.a_max_mps2 + 0.021);
  EXPECT_EQ(logged(st.last(), "no fresh match for 1.2 s: stopped"), 1);
  // Matches again: the rule lets go.
  r->sim->unplug_camera(false);
  ASSERT_TRUE(st.step_until([](const RuntimeSnapshot& s) { return s.safety.empty() && s.command.v_mps > 0.0; }, 150, "moving again"));
  EXPECT_LT(st.last().match_age_s, 0.4);
  EXPECT_EQ(logged(st.last(), "no fresh match"), 1);
}

// No data from the camera for camera_stall_s (0.5 s): the mission goes to `fault` at the first
// tick after it, the command is zero at once, and the fault latches (the camera plugged back,
// resume and teleop refused) until a reset, which ends the run as a fault.
TEST_F(LiveSafety, ACameraStallFaultsAndLatchesUntilReset) {
  LiveRepeatOptions o;
  o.end_on_fault = false;
  auto r = start_repeat(*map_, o);
  ASSERT_TRUE(r);
  Stepper& st = *r->stepper;
  ASSERT_TRUE(cruise(st));
  const TimeUs unplugged = st.last().t_us;
  r->sim->unplug_camera(true);
  const RuntimeSnapshot* f = st.step_until([](const RuntimeSnapshot& s) { return s.state == MissionState::fault; }, 100, "the fault");
  ASSERT_TRUE(f);
  EXPECT_EQ(f->t_us - unplugged, 500'000 + st.period_us());  // the first tick more than 0.5 s after the last data
  EXPECT_EQ(f->reason, "fault: camera: no data for 0.5 s (latched until reset)");
  EXPECT_EQ(f->command.v_mps, 0.0);  // at once: no ramp
  EXPECT_EQ(f->command.w_radps, 0.0);
  EXPECT_EQ(f->camera, "sim: unplugged");
  EXPECT_EQ(f->allowed, (std::vector<std::string>{"estop", "reset", "set_param"}));
  r->sim->unplug_camera(false);
  r->live->post(ResumeCommand{});
  r->live->post(TeleopCommand{0.3, 0.0});
  ASSERT_TRUE(st.steps(50, [](const RuntimeSnapshot& s) {
    EXPECT_EQ(s.state, MissionState::fault) << "t " << s.t_us;
    EXPECT_EQ(s.command.v_mps, 0.0) << "t " << s.t_us;
    EXPECT_FALSE(s.teleop_active);
  }));
  EXPECT_EQ(st.last().camera, "sim: ok");
  EXPECT_EQ(logged(st.last(), "resume refused: not allowed while fault"), 1);
  EXPECT_EQ(logged(st.last(), "teleop refused: not allowed while fault"), 1);
  r->live->post(ResetCommand{});
  auto run = st.finish(10);
  ASSERT_TRUE(run && *run) << (run && !*run ? run->error().message : "no result");
  EXPECT_EQ((*run)->evaluation.summary.failure_reason, "fault") << (*run)->detail;
  EXPECT_NE((*run)->detail.find("camera: no data for 0.5 s"), std::string::npos) << (*run)->detail;
  EXPECT_NE((*run)->detail.find("reset by the operator"), std::string::npos) << (*run)->detail;
}

// A lost base link: `fault` at the next tick, and the simulated robot stops by its own watchdog
// 0.5 s after the cut (the link being down, no command reaches it). Headless (end_on_fault, the
// default), the run ends there with failure_reason `fault`.
TEST_F(LiveSafety, ALostBaseLinkFaults) {
  for (const bool headless : {false, true}) {
    SCOPED_TRACE(headless ? "headless" : "latched");
    LiveRepeatOptions o;
    o.end_on_fault = headless;
    auto r = start_repeat(*map_, o);
    ASSERT_TRUE(r);
    Stepper& st = *r->stepper;
    ASSERT_TRUE(cruise(st));
    const TimeUs cut = st.last().t_us;
    r->sim->cut_base_link(true);
    const RuntimeSnapshot* f = st.step();
    ASSERT_TRUE(f);
    EXPECT_EQ(f->t_us - cut, st.period_us());
    EXPECT_EQ(f->state, MissionState::fault);
    EXPECT_EQ(f->reason, "fault: base: link lost (sim: the base link is down) (latched until reset)");
    EXPECT_EQ(f->command.v_mps, 0.0);
    EXPECT_EQ(f->base, "sim: link cut");
    if (headless) {
      auto run = st.finish(10);
      ASSERT_TRUE(run && *run) << (run && !*run ? run->error().message : "no result");
      EXPECT_EQ((*run)->evaluation.summary.failure_reason, "fault") << (*run)->detail;
      EXPECT_NE((*run)->detail.find("base: link lost"), std::string::npos) << (*run)->detail;
      continue;
    }
    // The watchdog: still moving up to 0.5 s after the cut, at rest once it has braked.
    ASSERT_TRUE(st.steps(20));
    ASSERT_TRUE(st.last().truth);
    const Pose2 at_04 = *st.last().truth;
    ASSERT_TRUE(st.steps(35));  // +1.1 s
    ASSERT_TRUE(st.last().truth);
    const Pose2 at_11 = *st.last().truth;
    EXPECT_GT(std::hypot(at_11.x_m - at_04.x_m, at_11.y_m - at_04.y_m), 0.02) << "moving until the watchdog";
    ASSERT_TRUE(st.steps(25));  // +1.6 s
    const Pose2 at_16 = *st.last().truth;
    EXPECT_LT(std::hypot(at_16.x_m - at_11.x_m, at_16.y_m - at_11.y_m), 1e-6) << "at rest";
    r->sim->cut_base_link(false);
    ASSERT_TRUE(st.steps(10, [](const RuntimeSnapshot& s) { EXPECT_EQ(s.state, MissionState::fault) << "latched"; }));
    r->live->post(ResetCommand{});
    auto run = st.finish(10);
    ASSERT_TRUE(run && *run);
    EXPECT_EQ((*run)->evaluation.summary.failure_reason, "fault") << (*run)->detail;
  }
}

// An e-stop zeroes the command at the tick that takes it (no ramp) and latches: resume, pause and
// teleop are refused with the reason, a live setting is still taken (a map's setting and an
// out-of-range value are refused), until reset leaves the repeat (headless: the run ends, aborted).
TEST_F(LiveSafety, AnEStopLatchesUntilReset) {
  LiveRepeatOptions o;
  auto r = start_repeat(*map_, o);
  ASSERT_TRUE(r);
  Stepper& st = *r->stepper;
  ASSERT_TRUE(cruise(st));
  r->live->post(EStopCommand{});
  const RuntimeSnapshot* e = st.step();
  ASSERT_TRUE(e);
  EXPECT_EQ(e->state, MissionState::estop);
  EXPECT_EQ(e->reason, "e-stop: latched until reset");
  EXPECT_EQ(e->command.v_mps, 0.0);
  EXPECT_EQ(e->command.w_radps, 0.0);
  EXPECT_EQ(e->allowed, (std::vector<std::string>{"estop", "reset", "set_param"}));
  r->live->post(ResumeCommand{});
  r->live->post(PauseCommand{});
  r->live->post(TeleopCommand{0.3, 0.0});
  r->live->post(SetParamCommand{"repeat.g_theta", "0.007"});         // a live setting: taken
  r->live->post(SetParamCommand{"frames.n_events", "5000"});         // the map's: refused
  r->live->post(SetParamCommand{"control.limits.v_max_mps", "-1"});  // out of range: refused
  ASSERT_TRUE(st.steps(50, [](const RuntimeSnapshot& s) {
    EXPECT_EQ(s.state, MissionState::estop) << "t " << s.t_us;
    EXPECT_EQ(s.command.v_mps, 0.0) << "t " << s.t_us;
    EXPECT_EQ(s.command.w_radps, 0.0) << "t " << s.t_us;
  }));
  const RuntimeSnapshot& s = st.last();
  EXPECT_EQ(logged(s, "resume refused: not allowed while estop"), 1);
  EXPECT_EQ(logged(s, "pause refused: not allowed while estop"), 1);
  EXPECT_EQ(logged(s, "teleop refused: not allowed while estop"), 1);
  EXPECT_EQ(logged(s, "set_param frames.n_events refused"), 1);
  EXPECT_EQ(logged(s, "set_param control.limits.v_max_mps refused"), 1);
  EXPECT_EQ(logged(s, "set_param repeat.g_theta"), 0);
  r->live->post(ResetCommand{});
  auto run = st.finish(10);
  ASSERT_TRUE(run && *run) << (run && !*run ? run->error().message : "no result");
  EXPECT_EQ((*run)->evaluation.summary.failure_reason, "aborted") << (*run)->detail;
}

// A command not allowed in the current state is refused, with the reason in the snapshot's log,
// and changes nothing: the repeat goes on.
TEST_F(LiveSafety, ACommandNotAllowedIsRefusedWithTheReason) {
  LiveRepeatOptions o;
  auto r = start_repeat(*map_, o);
  ASSERT_TRUE(r);
  Stepper& st = *r->stepper;
  ASSERT_TRUE(cruise(st));
  EXPECT_EQ(st.last().allowed, (std::vector<std::string>{"pause", "abort", "estop", "set_param"}));
  r->live->post(ResumeCommand{});
  r->live->post(ResetCommand{});
  r->live->post(TeleopCommand{0.0, 1.0});
  r->live->post(TeachStopCommand{});
  ASSERT_TRUE(st.steps(10, [](const RuntimeSnapshot& s) {
    EXPECT_EQ(s.state, MissionState::repeating);
    EXPECT_FALSE(s.teleop_active);
    EXPECT_GT(s.command.v_mps, 0.5);
  }));
  const RuntimeSnapshot& s = st.last();
  for (const char* c : {"resume", "reset", "teleop", "teach_stop"})
    EXPECT_EQ(logged(s, std::string(c) + " refused: not allowed while repeating"), 1) << c;
  EXPECT_EQ(s.log.size(), 4u);
}

// A refused start with a front-end's operator (end_on_refusal off): the robot stops and waits,
// localising, with the best hypotheses in the snapshot; localise_at starts the repeat there.
TEST_F(LiveSafety, ARefusedStartWaitsForTheOperatorsLocaliseAt) {
  Config config;
  config.localise.margin = 1.0;        // no margin can be reached: it refuses ...
  config.localise.max_creep_m = 0.4;   // ... after creeping 0.4 m
  LiveRepeatOptions o;
  o.end_on_refusal = false;
  auto r = start_repeat(*map_, o, config, true);
  ASSERT_TRUE(r);
  Stepper& st = *r->stepper;
  const RuntimeSnapshot* creeping = st.step_until([](const RuntimeSnapshot& s) { return s.localisation && s.localisation->frames > 3; }, 200, "creeping");
  ASSERT_TRUE(creeping);
  EXPECT_EQ(creeping->localisation->prior, "at-start");
  EXPECT_GT(creeping->command.v_mps, 0.1);  // creeping
  EXPECT_NEAR(creeping->localisation->max_creep_m, 0.4, 1e-12);
  EXPECT_GT(creeping->localisation->hypotheses, 5u);
  EXPECT_LT(creeping->localisation->hypotheses, map_->map.nodes.size());  // near the start only
  const RuntimeSnapshot* refused = st.step_until([](const RuntimeSnapshot& s) { return s.localisation && s.localisation->refused; }, 400, "refused");
  ASSERT_TRUE(refused);
  EXPECT_EQ(refused->state, MissionState::localising);
  EXPECT_NE(refused->reason.find("waiting for the operator"), std::string::npos) << refused->reason;
  EXPECT_NE(refused->reason.find("the best hypotheses: node "), std::string::npos) << refused->reason;
  ASSERT_FALSE(refused->localisation->best.empty());
  EXPECT_NE(std::find(refused->allowed.begin(), refused->allowed.end(), "localise_at"), refused->allowed.end());
  EXPECT_NE(refused->frame, nullptr);  // the live frame to compare with the stored ones
  // It brakes (at the acceleration limit) and stands still while it waits.
  double v_before = refused->command.v_mps;
  ASSERT_TRUE(st.steps(25, [&](const RuntimeSnapshot& s) {
    EXPECT_EQ(s.state, MissionState::localising);
    EXPECT_LE(s.command.v_mps, v_before + 1e-12);
    v_before = s.command.v_mps;
  }));
  EXPECT_EQ(st.last().command.v_mps, 0.0);
  // A node outside the map is refused with the reason; the best hypothesis starts the repeat.
  r->live->post(LocaliseAtCommand{100000});
  const std::uint32_t node = refused->localisation->best.front().node;
  r->live->post(LocaliseAtCommand{node});
  const RuntimeSnapshot* started = st.step_until([](const RuntimeSnapshot& s) { return s.state == MissionState::repeating; }, 20, "started");
  ASSERT_TRUE(started);
  EXPECT_FALSE(started->localisation.has_value());
  EXPECT_GE(started->goal, static_cast<std::int64_t>(node));
  EXPECT_EQ(logged(*started, "localise_at: node 100000 is not in the map"), 1);
  ASSERT_TRUE(cruise(st));
}

}  // namespace
}  // namespace evtr::app
