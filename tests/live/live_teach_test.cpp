// The live teach driver on the simulator in real time: teach_stop and Ctrl-C keep a complete
// map, teleop drives a teach and expires, an e-stop stops the robot at once, and every node the
// pipeline made reaches the map through the must-keep queue.

#include <gtest/gtest.h>

#include <atomic>
#include <filesystem>
#include <memory>

#include <unistd.h>

#include "evtr/app/live_teach.hpp"
#include "evtr/hw/sim/world.hpp"
#include "evtr/map/map_store.hpp"

namespace evtr::app {
namespace {

namespace fs = std::filesystem;

struct TeachRun {
  fs::path dir;
  std::unique_ptr<LiveTeach> teach;
};

fs::path fresh_dir(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("evtr-live-teach-" + name + "-" + std::to_string(::getpid()));
  fs::remove_all(d);
  return d;
}

// A teach of the smoke world into a fresh directory.
TeachRun make_teach(const std::string& name, LiveTeachOptions o, const Clock& clock) {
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
  auto made = LiveTeach::make(std::move(*dev), sim, Config{}, o, clock, r.dir);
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

// --drive teleop: the robot moves while teleop commands come, stops 0.25 s (and the braking
// ramp) after the last one, and an e-stop zeroes the command at once; reset ends the teach.
TEST(LiveTeach, TeleopDrivesExpiresAndEStops) {
  SteadyClock clock;
  LiveTeachOptions o;
  o.teleop = true;
  LiveTeach* self = nullptr;
  TimeUs t0 = -1, last_teleop = -1, estop_at = -1;
  bool moved = false, expired = false, estopped = false;
  o.on_snapshot = [&](const RuntimeSnapshot& s) {
    if (t0 < 0) t0 = s.t_us;
    const double t = to_seconds(s.t_us - t0);
    if (t < 2.0) {
      self->post(TeleopCommand{0.5, 0.0});
      last_teleop = s.t_us;
      moved |= s.command.v_mps > 0.4;
      return;
    }
    const double brake_s = 0.5 / Config{}.control.limits.a_max_mps2;
    if (!expired && s.t_us - last_teleop > from_seconds(0.25 + brake_s + 0.1)) {
      expired = !s.teleop_active && s.command.v_mps == 0.0;
      self->post(TeleopCommand{0.5, 0.0});  // moving again ...
    }
    if (expired && estop_at < 0 && s.command.v_mps > 0.0) {
      self->post(EStopCommand{});  // ... then an e-stop
      estop_at = s.t_us;
    }
    if (estop_at >= 0 && s.state == MissionState::estop && !estopped) {
      estopped = s.command.v_mps == 0.0 && s.t_us - estop_at <= 40'000;
      self->post(ResetCommand{});
    }
  };
  auto r = make_teach("teleop", o, clock);
  ASSERT_TRUE(r.teach);
  self = r.teach.get();
  auto sum = r.teach->run();
  ASSERT_TRUE(sum) << sum.error().message;
  EXPECT_TRUE(moved);
  EXPECT_TRUE(expired);
  EXPECT_TRUE(estopped);
  EXPECT_EQ(sum->ended_by, "reset after an e-stop");
  EXPECT_GE(sum->nodes, 3u);  // about a metre at 0.5 m/s
  expect_complete_map(r.dir, sum->nodes);
  fs::remove_all(r.dir);
}

}  // namespace
}  // namespace evtr::app
