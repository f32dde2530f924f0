// The long-lived runtime on the simulator in real time, as a front-end uses it: it publishes while
// idle, refuses what is not allowed with the reason, teaches a map into the maps folder on
// teach_start, repeats it on repeat_start into a new run directory, latches an e-stop between
// runs, and on shutdown in the middle of a teach keeps the map complete.

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <fstream>
#include <filesystem>
#include <functional>
#include <memory>
#include <thread>

#include "temp_dir.hpp"
#include "evtr/app/runtime.hpp"
#include "evtr/hw/sim/world.hpp"
#include "evtr/map/map_store.hpp"

namespace evtr::app {
namespace {

namespace fs = std::filesystem;

std::unique_ptr<Runtime> make_runtime(const test::TempDir& dir, const Clock& clock) {
  auto world = sim::load_world(fs::path(EVTR_SOURCE_DIR) / "assets/worlds/smoke.yaml");
  EXPECT_TRUE(world) << (world ? "" : world.error().message);
  if (!world) return nullptr;
  RuntimeOptions o;
  o.devices = parse_devices("sim:smoke", "").value();
  o.world = std::move(*world);
  o.maps = dir / "maps";
  o.runs = dir / "runs";
  o.teach.sync = false;
  auto rt = Runtime::make(Config{}, std::move(o), clock);
  EXPECT_TRUE(rt) << (rt ? "" : rt.error().message);
  return rt ? std::move(*rt) : nullptr;
}

// Waits (polling the snapshot, at most `seconds` of real time) until `done` holds; the last
// snapshot seen is returned either way.
std::shared_ptr<const RuntimeSnapshot> wait_for(const Runtime& rt, double seconds,
                                                const std::function<bool(const RuntimeSnapshot&)>& done) {
  const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  auto s = rt.snapshot();
  while (!done(*s) && std::chrono::steady_clock::now() < until) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
    s = rt.snapshot();
  }
  return s;
}

bool has(const std::vector<std::string>& v, const std::string& x) { return std::find(v.begin(), v.end(), x) != v.end(); }

TEST(Runtime, TeachesAndRepeatsOnCommandsAndRefusesWithReasons) {
  test::TempDir dir;
  SteadyClock clock;
  auto rt = make_runtime(dir, clock);
  ASSERT_TRUE(rt);

  // Idle: published at about 20 Hz, and only what idle allows.
  const std::uint64_t seq0 = rt->snapshot()->seq;
  auto s = wait_for(*rt, 5.0, [&](const RuntimeSnapshot& x) { return x.seq >= seq0 + 3; });
  EXPECT_GE(s->seq, seq0 + 3);
  EXPECT_EQ(s->state, MissionState::idle);
  EXPECT_TRUE(has(s->allowed, "teach_start"));
  EXPECT_TRUE(has(s->allowed, "repeat_start"));
  EXPECT_FALSE(has(s->allowed, "teleop"));  // nothing is driven between runs
  EXPECT_FALSE(has(s->allowed, "pause"));

  auto pause = rt->post(PauseCommand{});
  ASSERT_FALSE(pause);
  EXPECT_EQ(pause.error().code, ErrorCode::state);
  EXPECT_EQ(pause.error().message, "pause: not allowed while idle");
  auto unknown = rt->post(RepeatStartCommand{.map = "nope"});
  ASSERT_FALSE(unknown);
  EXPECT_EQ(unknown.error().code, ErrorCode::not_found);
  EXPECT_NE(unknown.error().message.find("no map 'nope'"), std::string::npos) << unknown.error().message;
  auto escape = rt->post(TeachStartCommand{.map = "../outside"});
  ASSERT_FALSE(escape);
  EXPECT_EQ(escape.error().code, ErrorCode::invalid_argument);
  EXPECT_FALSE(fs::exists(dir / "outside"));
  EXPECT_FALSE(rt->post(SetParamCommand{"frames.binning", "2"}));   // not a run-time setting
  EXPECT_FALSE(rt->post(SetParamCommand{"repeat.g_theta", "-1"}));  // the config's own rule
  ASSERT_TRUE(rt->post(SetParamCommand{"repeat.g_theta", "0.005"}));
  EXPECT_EQ(rt->config().repeat.g_theta, 0.005);

  // teach_start: the scripted operator drives; teach_stop after 15 nodes keeps a complete map.
  ASSERT_TRUE(rt->post(TeachStartCommand{.map = "m"}));
  auto again = rt->post(TeachStartCommand{.map = "m2"});
  ASSERT_FALSE(again);  // one run at a time
  EXPECT_EQ(again.error().code, ErrorCode::state);
  // Bounded by wall time; it returns as soon as the teach has 15 nodes (about 4 s of the
  // simulator, over 30 s under TSan).
  s = wait_for(*rt, 120.0, [](const RuntimeSnapshot& x) { return x.state == MissionState::teaching && x.nodes >= 15; });
  ASSERT_EQ(s->state, MissionState::teaching) << s->reason;
  ASSERT_GE(s->nodes, 15u) << "the teach did not reach 15 nodes in time";
  EXPECT_EQ(s->map, "m");
  EXPECT_TRUE(s->frame) << "a teach shows its newest node's frame";
  EXPECT_GT(s->event_rate_hz, 0.0);
  const std::uint64_t seq_teach = s->seq;
  ASSERT_TRUE(rt->post(TeachStopCommand{}));
  s = wait_for(*rt, 10.0, [](const RuntimeSnapshot& x) { return x.state == MissionState::idle; });
  ASSERT_EQ(s->state, MissionState::idle);
  EXPECT_GT(s->seq, seq_teach);  // the numbers keep counting across runs
  EXPECT_NE(s->reason.find("taught m: "), std::string::npos) << s->reason;
  EXPECT_NE(s->reason.find("teach_stop"), std::string::npos) << s->reason;
  const auto maps = rt->maps();
  ASSERT_EQ(maps.size(), 1u);
  EXPECT_EQ(maps[0].name, "m");
  EXPECT_GE(maps[0].nodes, 15u);
  EXPECT_EQ(maps[0].world, "smoke");
  EXPECT_TRUE(maps[0].error.empty()) << maps[0].error;
  EXPECT_TRUE(validate_map(dir / "maps" / "m").complete);
  auto taken = rt->post(TeachStartCommand{.map = "m"});
  ASSERT_FALSE(taken);  // never over a map
  EXPECT_NE(taken.error().message.find("exists"), std::string::npos);

  // repeat_start of it (from node 0, so that the test does not wait for the localisation creep),
  // then abort: the run directory has its outputs.
  ASSERT_TRUE(rt->post(RepeatStartCommand{.map = "m", .global_localisation = false}));
  s = wait_for(*rt, 60.0, [](const RuntimeSnapshot& x) { return x.state == MissionState::repeating && x.match.has_value(); });
  ASSERT_EQ(s->state, MissionState::repeating) << s->reason;
  EXPECT_EQ(s->run, (dir / "runs" / "m-1").string());
  EXPECT_TRUE(s->frame);
  EXPECT_FALSE(rt->post(TeleopCommand{0.3, 0.0}));  // the pipeline drives
  ASSERT_TRUE(rt->post(AbortCommand{}));
  s = wait_for(*rt, 10.0, [](const RuntimeSnapshot& x) { return x.reason.starts_with("repeat of m"); });
  ASSERT_EQ(s->state, MissionState::idle);
  EXPECT_NE(s->reason.find("FAILED (aborted)"), std::string::npos) << s->reason;
  EXPECT_TRUE(fs::exists(dir / "runs" / "m-1" / "result.json"));
  EXPECT_TRUE(fs::exists(dir / "runs" / "m-1" / "trajectory.csv"));

  // An e-stop between runs latches until reset.
  ASSERT_TRUE(rt->post(EStopCommand{}));
  EXPECT_EQ(wait_for(*rt, 2.0, [](const RuntimeSnapshot& x) { return x.state == MissionState::estop; })->state, MissionState::estop);
  auto blocked = rt->post(RepeatStartCommand{.map = "m"});
  ASSERT_FALSE(blocked);
  EXPECT_EQ(blocked.error().message, "repeat_start: not allowed while estop");
  ASSERT_TRUE(rt->post(ResetCommand{}));
  EXPECT_EQ(wait_for(*rt, 2.0, [](const RuntimeSnapshot& x) { return x.state == MissionState::idle; })->state, MissionState::idle);
}

TEST(Runtime, ShutdownDuringATeachKeepsTheMapComplete) {
  test::TempDir dir;
  SteadyClock clock;
  auto rt = make_runtime(dir, clock);
  ASSERT_TRUE(rt);
  ASSERT_TRUE(rt->post(TeachStartCommand{.map = "cut"}));
  auto s = wait_for(*rt, 60.0, [](const RuntimeSnapshot& x) { return x.nodes >= 5; });
  ASSERT_GE(s->nodes, 5u) << s->reason;
  rt.reset();  // shutdown: the teach ends like teach_stop
  const MapReport report = validate_map(dir / "maps" / "cut");
  EXPECT_TRUE(report.complete);
  EXPECT_EQ(report.errors(), 0u);
  auto map = read_map_nodes(dir / "maps" / "cut");
  ASSERT_TRUE(map) << map.error().message;
  EXPECT_GE(map->nodes.size(), 5u);
}

TEST(Runtime, RefusesOptionsItCannotRunWith) {
  test::TempDir dir;
  SteadyClock clock;
  RuntimeOptions o;
  o.devices = parse_devices("sim:smoke", "").value();
  o.maps = dir / "maps";
  auto no_world = Runtime::make(Config{}, o, clock);
  ASSERT_FALSE(no_world);
  EXPECT_NE(no_world.error().message.find("world"), std::string::npos);
  o.world = sim::World{};
  o.idle_rate_hz = 0.0;
  EXPECT_FALSE(Runtime::make(Config{}, o, clock));
  o.idle_rate_hz = 20.0;
  {
    std::ofstream f(dir / "file");
  }
  o.maps = dir / "file" / "maps";  // under a file
  auto bad = Runtime::make(Config{}, o, clock);
  ASSERT_FALSE(bad);
  EXPECT_EQ(bad.error().code, ErrorCode::io);
}

// Every client goes through the runtime's one arbiter: a command that needs control only from the
// holder, an e-stop from anyone; the holder's command is carried out.
TEST(Runtime, PostAsGoesThroughTheOneControlArbiter) {
  test::TempDir dir;
  ManualClock clock;
  auto rt = make_runtime(dir, clock);
  ASSERT_TRUE(rt);
  auto refused = rt->post_as("tab-a", TeachStartCommand{.map = "m"});
  ASSERT_FALSE(refused);
  EXPECT_EQ(refused.error().code, ErrorCode::state);
  EXPECT_NE(refused.error().message.find("teach_start needs control: nobody holds it"), std::string::npos) << refused.error().message;
  ASSERT_TRUE(rt->control().take("desktop", false));
  auto other = rt->post_as("tab-a", ResetCommand{});
  ASSERT_FALSE(other);
  EXPECT_NE(other.error().message.find("'desktop' holds it"), std::string::npos) << other.error().message;
  EXPECT_TRUE(rt->post_as("tab-a", EStopCommand{}));  // stopping the robot needs no control
  EXPECT_EQ(wait_for(*rt, 5.0, [](const RuntimeSnapshot& s) { return s.state == MissionState::estop; })->state, MissionState::estop);
  EXPECT_TRUE(rt->post_as("desktop", ResetCommand{}));
  EXPECT_EQ(wait_for(*rt, 5.0, [](const RuntimeSnapshot& s) { return s.state == MissionState::idle; })->state, MissionState::idle);
  // The runtime's own clock decides silence: 2 s without a word and another client may take over.
  EXPECT_FALSE(rt->control().take("tab-a", false));
  clock.advance(2'000'000);
  auto grant = rt->control().take("tab-a", false);
  ASSERT_TRUE(grant) << grant.error().message;
  EXPECT_EQ(grant->previous, "desktop");
  EXPECT_FALSE(grant->forced);
}

}  // namespace
}  // namespace evtr::app
