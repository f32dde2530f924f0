// The live teach driver on the simulator: teach_stop and Ctrl-C keep a complete map (in real
// time), and every node the pipeline made reaches the map through the must-keep queue. On the
// virtual clock (ClockStepper): teleop drives a teach, expires and is clamped to the limits, an
// e-stop stops the robot at once, and a camera stall ends the teach as a fault.

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <filesystem>
#include <memory>

#include <unistd.h>

#include "clock_stepper.hpp"
#include "evtr/app/live_teach.hpp"
#include "evtr/hw/sim/world.hpp"
#include "evtr/map/map_store.hpp"

namespace evtr::app {
namespace {

namespace fs = std::filesystem;

struct TeachRun {
  fs::path dir;
  sim::LiveSim* sim = nullptr;
  std::unique_ptr<LiveTeach> teach;
};

fs::path fresh_dir(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("evtr-live-teach-" + name + "-" + std::to_string(::getpid()));
  fs::remove_all(d);
  return d;
}

// A teach of the smoke world into a fresh directory.
TeachRun make_teach(const std::string& name, LiveTeachOptions o, const Clock& clock, const Config& config = {}) {
  TeachRun r;
  r.dir = fresh_dir(name);
  auto world = sim::load_world(fs::path(EVTR_SOURCE_DIR) / "assets/worlds/smoke.yaml");
  EXPECT_TRUE(world);
  if (!world) return r;
  sim::SimConfig sc;
  sc.gray = false;
  SimTeachContext sim{*world, world->routes.front(), sc};
  auto dev = SimDevices::make(sim.world, sc, sim.route.start);
  EXPECT_TRUE(dev);
  if (!dev) return r;
  o.sync = false;
  r.sim = &(*dev)->live_sim();
  auto made = LiveTeach::make(std::move(*dev), sim, config, o, clock, r.dir);
  EXPECT_TRUE(made) << (made ? "" : made.error().message);
  if (made) r.teach = std::move(*made);
  return r;
}

void expect_complete_map(const fs::path& dir, std::uint32_t nodes) {
  auto map = read_map_nodes(dir);
  ASSERT_TRUE(map) << map.error().message;
  EXPECT_EQ(map->nodes.size(), nodes);
  const MapReport report = validate_map(dir);
  EXPECT_TRUE(report.complete);
  EXPECT_EQ(report.errors(), 0u);
  EXPECT_TRUE(fs::exists(dir / "odometry.csv"));
  EXPECT_TRUE(fs::exists(dir / "groundtruth.csv"));
  EXPECT_TRUE(fs::exists(dir / "sim.yaml"));
  EXPECT_TRUE(fs::exists(dir / "time" / "000000.png"));
}

TEST(LiveTeach, TeachStopKeepsACompleteMap) {
  SteadyClock clock;
  LiveTeachOptions o;
  LiveTeach* self = nullptr;
  bool stopped = false;
  bool teleop_refused = false;
  o.on_snapshot = [&](const RuntimeSnapshot& s) {
    if (!stopped && s.nodes >= 10) {
      self->post(TeleopCommand{0.3, 0.0});  // the scripted operator drives: refused
      self->post(TeachStopCommand{});
      stopped = true;
    }
    for (const auto& l : s.log) teleop_refused |= l.message.find("teleop refused") != std::string::npos;
  };
  auto r = make_teach("stop", o, clock);
  ASSERT_TRUE(r.teach);
  self = r.teach.get();
  auto sum = r.teach->run();
  ASSERT_TRUE(sum) << sum.error().message;
  EXPECT_EQ(sum->ended_by, "teach_stop");
  EXPECT_FALSE(sum->fault);
  EXPECT_GE(sum->nodes, 10u);
  EXPECT_LT(sum->nodes, 40u) << "stopped early";
  EXPECT_EQ(sum->node_queue.pushed, sum->nodes);  // every node made was stored
  EXPECT_EQ(sum->node_queue.dropped, 0u);
  EXPECT_TRUE(teleop_refused);
  expect_complete_map(r.dir, sum->nodes);
  auto sim_map = load_sim_map(r.dir);  // a map the simulator can repeat
  EXPECT_TRUE(sim_map) << sim_map.error().message;
  fs::remove_all(r.dir);
}

TEST(LiveTeach, InterruptEndsLikeTeachStop) {
  SteadyClock clock;
  std::atomic<bool> interrupt{false};
  LiveTeachOptions o;
  o.interrupt = &interrupt;
  o.on_snapshot = [&](const RuntimeSnapshot& s) {
    if (s.nodes >= 5) interrupt.store(true);
  };
  auto r = make_teach("interrupt", o, clock);
  ASSERT_TRUE(r.teach);
  auto sum = r.teach->run();
  ASSERT_TRUE(sum) << sum.error().message;
  EXPECT_EQ(sum->ended_by, "interrupted");
  expect_complete_map(r.dir, sum->nodes);
  fs::remove_all(r.dir);
}

using Stepper = test::ClockStepper<LiveTeachSummary>;

// --drive teleop on the virtual clock: the robot moves while teleop commands come, the last one
// expires exactly 0.25 s after it was taken, the robot brakes at the acceleration limit, and an
// e-stop zeroes the command at the tick that takes it; reset ends the teach.
TEST(LiveTeach, TeleopDrivesExpiresAndEStops) {
  ManualClock clock;
  Stepper st(clock, 50.0);
  LiveTeachOptions o;
  o.teleop = true;
  o.on_snapshot = st.hook();
  o.interrupt = st.interrupt();
  auto r = make_teach("teleop", o, clock);
  ASSERT_TRUE(r.teach);
  ASSERT_TRUE(st.start([t = r.teach.get()] { return t->run(); }));
  bool moved = false;
  ASSERT_TRUE(st.steps(100, [&](const RuntimeSnapshot& s) {  // 2 s, one message a tick
    r.teach->post(TeleopCommand{0.5, 0.0});
    moved |= s.command.v_mps > 0.4;
  }));
  EXPECT_TRUE(moved);
  const TimeUs last_taken = st.last().t_us + st.period_us();  // the last message is taken at the next tick
  TimeUs expired = -1, still = -1;
  const double a_step = Config{}.control.limits.a_max_mps2 * to_seconds(st.period_us());
  double v_prev = st.last().command.v_mps;
  ASSERT_TRUE(st.steps(40, [&](const RuntimeSnapshot& s) {
    EXPECT_EQ(s.teleop_active, s.t_us - last_taken <= 250'000) << "at +" << s.t_us - last_taken << " us";
    if (!s.teleop_active && expired < 0) expired = s.t_us;
    if (expired >= 0 && s.command.v_mps == 0.0 && still < 0) still = s.t_us;
    EXPECT_LE(std::fabs(s.command.v_mps - v_prev), a_step + 1e-9);
    v_prev = s.command.v_mps;
  }));
  EXPECT_EQ(expired - last_taken, (250'000 / st.period_us() + 1) * st.period_us());  // the first tick more than 0.25 s on
  ASSERT_GE(still, 0);
  EXPECT_LE(to_seconds(still - expired), 0.5 / Config{}.control.limits.a_max_mps2 + 0.021);
  // Moving again, then an e-stop.
  ASSERT_TRUE(st.step_until([&](const RuntimeSnapshot& s) {
    r.teach->post(TeleopCommand{0.5, 0.0});
    return s.command.v_mps > 0.2;
  }, 50, "moving again"));
  r.teach->post(EStopCommand{});
  const RuntimeSnapshot* e = st.step();
  ASSERT_TRUE(e);
  EXPECT_EQ(e->state, MissionState::estop);
  EXPECT_EQ(e->command.v_mps, 0.0);  // at once: no ramp
  EXPECT_FALSE(e->teleop_active);
  r.teach->post(TeleopCommand{0.5, 0.0});  // refused while in e-stop
  ASSERT_TRUE(st.steps(10, [](const RuntimeSnapshot& s) {
    EXPECT_EQ(s.state, MissionState::estop);
    EXPECT_EQ(s.command.v_mps, 0.0);
  }));
  EXPECT_EQ(std::count_if(st.last().log.begin(), st.last().log.end(),
                          [](const LogLine& l) { return l.message == "teleop refused: not allowed while estop"; }),
            1);
  r.teach->post(ResetCommand{});
  auto sum = st.finish(10);
  ASSERT_TRUE(sum && *sum) << (sum && !*sum ? sum->error().message : "no result");
  EXPECT_EQ((*sum)->ended_by, "reset after an e-stop");
  EXPECT_GE((*sum)->nodes, 3u);  // about a metre at 0.5 m/s
  expect_complete_map(r.dir, (*sum)->nodes);
  fs::remove_all(r.dir);
}

// Teleop far beyond the limits (3 m/s, and then backwards) is clamped to control.limits at
// every tick: the speed limit, and the acceleration limit on the way up and down.
TEST(LiveTeach, TeleopIsClampedToTheLimits) {
  ManualClock clock;
  Stepper st(clock, 50.0);
  LiveTeachOptions o;
  o.teleop = true;
  o.teleop_timeout_s = 0.1;  // configurable
  o.on_snapshot = st.hook();
  o.interrupt = st.interrupt();
  Config config;
  config.control.speed_mps = 0.3;  // within the limit, as the config's rules want
  config.control.limits.v_max_mps = 0.4;
  config.control.limits.a_max_mps2 = 0.5;
  auto r = make_teach("clamp", o, clock, config);
  ASSERT_TRUE(r.teach);
  ASSERT_TRUE(st.start([t = r.teach.get()] { return t->run(); }));
  const double dv = 0.5 * to_seconds(st.period_us());
  double v_prev = 0.0, v_peak = 0.0, v_low = 0.0;
  const auto within = [&](const RuntimeSnapshot& s) {
    EXPECT_LE(std::fabs(s.command.v_mps), 0.4 + 1e-9) << "t " << s.t_us;
    EXPECT_LE(std::fabs(s.command.v_mps - v_prev), dv + 1e-9) << "t " << s.t_us;
    v_prev = s.command.v_mps;
    v_peak = std::max(v_peak, s.command.v_mps);
    v_low = std::min(v_low, s.command.v_mps);
  };
  ASSERT_TRUE(st.steps(60, [&](const RuntimeSnapshot& s) {  // 1.2 s forwards: 0.8 s of ramp, then the limit
    r.teach->post(TeleopCommand{3.0, 0.0});
    within(s);
  }));
  EXPECT_NEAR(v_peak, 0.4, 1e-9);
  ASSERT_TRUE(st.steps(70, [&](const RuntimeSnapshot& s) {  // backwards: through zero at the limit (1.4 s)
    r.teach->post(TeleopCommand{-3.0, 0.0});
    within(s);
  }));
  EXPECT_LT(v_low, -0.1);
  r.teach->post(TeachStopCommand{});
  auto sum = st.finish(10);
  ASSERT_TRUE(sum && *sum) << (sum && !*sum ? sum->error().message : "no result");
  EXPECT_EQ((*sum)->ended_by, "teach_stop");
  fs::remove_all(r.dir);
}

// No camera data for 0.5 s: the teach ends as a fault at the first tick after it, the robot
// stopped at once, the map complete up to then.
TEST(LiveTeach, ACameraStallEndsTheTeachAsAFault) {
  ManualClock clock;
  Stepper st(clock, 50.0);
  LiveTeachOptions o;
  o.teleop = true;
  o.on_snapshot = st.hook();
  o.interrupt = st.interrupt();
  auto r = make_teach("stall", o, clock);
  ASSERT_TRUE(r.teach);
  ASSERT_TRUE(st.start([t = r.teach.get()] { return t->run(); }));
  ASSERT_TRUE(st.steps(100, [&](const RuntimeSnapshot&) { r.teach->post(TeleopCommand{0.5, 0.0}); }));
  const TimeUs unplugged = st.last().t_us;
  r.sim->unplug_camera(true);
  const RuntimeSnapshot* f = st.step_until([&](const RuntimeSnapshot& s) {
    r.teach->post(TeleopCommand{0.5, 0.0});
    return s.state == MissionState::fault;
  }, 50, "the fault");
  ASSERT_TRUE(f);
  EXPECT_EQ(f->t_us - unplugged, 500'000 + st.period_us());
  EXPECT_EQ(f->command.v_mps, 0.0);  // at once
  EXPECT_EQ(f->reason, "fault: camera: no data for 0.5 s");
  auto sum = st.finish(10);
  ASSERT_TRUE(sum && *sum) << (sum && !*sum ? sum->error().message : "no result");
  EXPECT_TRUE((*sum)->fault);
  EXPECT_EQ((*sum)->ended_by, "fault: camera: no data for 0.5 s");
  expect_complete_map(r.dir, (*sum)->nodes);
  fs::remove_all(r.dir);
}

}  // namespace
}  // namespace evtr::app
