// The device grammar and a recording as live devices (`--source file:DIR`, `--base file`): every
// event delivered once, in order, with the odometry log's own samples around it; a repeat of the
// recording through the threaded driver, as fast as it goes and paced by the clock.

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <memory>
#include <thread>

#include "built_once.hpp"
#include "temp_dir.hpp"
#include "evtr/app/devices.hpp"
#include "evtr/app/live_repeat.hpp"
#include "evtr/app/logs.hpp"
#include "evtr/hw/sim/recorder.hpp"
#include "evtr/hw/sim/world.hpp"

namespace evtr::app {
namespace {

namespace fs = std::filesystem;

TEST(Devices, TheGrammarNamesTheProblem) {
  auto sim = parse_devices("sim:smoke:main", "");
  ASSERT_TRUE(sim) << sim.error().message;
  EXPECT_EQ(sim->kind, DeviceSpec::Kind::sim);
  EXPECT_EQ(sim->world, "smoke");
  EXPECT_EQ(sim->route, "main");
  auto file = parse_devices("file:/data/rec", "file");
  ASSERT_TRUE(file) << file.error().message;
  EXPECT_EQ(file->kind, DeviceSpec::Kind::file);
  EXPECT_EQ(file->dir, fs::path("/data/rec"));

  const auto message = [](const std::string& source, const std::string& base) {
    auto r = parse_devices(source, base);
    return r ? std::string("accepted") : r.error().message;
  };
  EXPECT_NE(message("sim:smoke", "file").find("--base file"), std::string::npos);
  EXPECT_NE(message("file:/x", "sim").find("--base sim"), std::string::npos);
  EXPECT_NE(message("sim:", "").find("expected sim:WORLD"), std::string::npos);
  EXPECT_NE(message("file:", "").find("expected file:DIR"), std::string::npos);
  EXPECT_NE(message("evk4", "").find("--source evk4: the camera goes with the robot's base: --base scout:IFACE"), std::string::npos);
  EXPECT_NE(message("evk4:0005", "sim").find(", not sim"), std::string::npos);
  EXPECT_NE(message("evk4", "scout:").find("expected scout:IFACE"), std::string::npos);
  EXPECT_NE(message("sim:smoke", "scout:can0").find("the Scout goes with the robot's camera"), std::string::npos);
  if (!evk4::built_with_openeb()) {
    EXPECT_EQ(message("evk4", "scout:can0"), "built without OpenEB (see docs/hardware.md)");
  } else {
    auto robot = parse_devices("evk4:00050423", "scout:can0");
    ASSERT_TRUE(robot) << robot.error().message;
    EXPECT_EQ(robot->serial, "00050423");
    EXPECT_EQ(robot->can_interface, "can0");
  }
  EXPECT_NE(message("camera0", "").find("expected sim:WORLD[:ROUTE], file:DIR or evk4[:SERIAL]"), std::string::npos);
}

TEST(Devices, ARecordingNeedsItsEventsAndOdometry) {
  const fs::path dir = fs::temp_directory_path() / ("evtr-live-file-" + std::to_string(::getpid()));
  fs::remove_all(dir);
  auto missing = find_recording(dir);
  ASSERT_FALSE(missing);
  EXPECT_NE(missing.error().message.find("no such recording directory"), std::string::npos);
  fs::create_directories(dir);
  auto no_events = find_recording(dir);
  ASSERT_FALSE(no_events);
  EXPECT_NE(no_events.error().message.find("no events.raw"), std::string::npos);
  std::ofstream(dir / "events.raw") << "% evt 3.0\n% end\n";
  auto no_odom = find_recording(dir);
  ASSERT_FALSE(no_odom);
  EXPECT_NE(no_odom.error().message.find("no odometry.csv"), std::string::npos);
  std::ofstream(dir / "odometry.csv") << "t_us,x_m,y_m,yaw_rad\n0,0,0,0\n";
  auto found = find_recording(dir);
  ASSERT_TRUE(found) << found.error().message;
  EXPECT_TRUE(found->groundtruth.empty());
  auto one_sample = make_file_devices(dir, {});
  ASSERT_FALSE(one_sample);
  EXPECT_NE(one_sample.error().message.find("fewer than two samples"), std::string::npos);
  fs::remove_all(dir);
}

// Two seconds of the smoke route recorded with another seed than the map's teach, and the map.
class LiveFile : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = test::built_once("live-file-smoke", "/proc/self/exe", [](const fs::path& d) {
      auto world = sim::load_world(fs::path(EVTR_SOURCE_DIR) / "assets/worlds/smoke.yaml");
      if (!world) return false;
      SimTeachOptions opt;
      opt.teach = Config{}.teach_config();
      opt.sync = false;
      if (!sim_teach(*world, Config{}, opt, d / "map")) return false;
      sim::SimConfig sc;
      sc.seed = 2;
      sc.gray = false;
      sim::RecordOptions ro;
      ro.frames = false;
      ro.max_duration_s = 2.0;
      return sim::record_route(*world, world->routes.front(), sc, ro, d / "rec").has_value();
    });
    if (dir_.empty()) return;
    auto loaded = load_sim_map(dir_ / "map");
    if (loaded) map_ = std::make_unique<SimMap>(std::move(*loaded));
  }
  static void TearDownTestSuite() { map_.reset(); }
  void SetUp() override { ASSERT_TRUE(map_) << "could not teach and record the smoke world"; }
  static fs::path dir_;
  static std::unique_ptr<SimMap> map_;
};

fs::path LiveFile::dir_;
std::unique_ptr<SimMap> LiveFile::map_;

TEST_F(LiveFile, DeliversEveryEventOnceWithTheLogsOwnSamples) {
  auto dev = make_file_devices(dir_ / "rec", {});
  ASSERT_TRUE(dev) << dev.error().message;
  auto log = read_odometry(dir_ / "rec" / "odometry.csv");
  ASSERT_TRUE(log) << log.error().message;
  auto all = open_event_file(dir_ / "rec" / "events.raw");
  ASSERT_TRUE(all) << all.error().message;
  std::uint64_t total = 0;  // events within the log's time span (none after its last sample is delivered)
  std::vector<Event> buf(1 << 16);
  for (auto n = (*all)->read(buf); n && *n > 0; n = (*all)->read(buf))
    total += static_cast<std::uint64_t>(std::count_if(buf.begin(), buf.begin() + static_cast<std::ptrdiff_t>(*n),
                                                      [&](const Event& e) { return e.t_us <= log->back().t_us; }));
  ASSERT_GT(total, 1'000'000u);

  std::uint64_t delivered = 0, bad = 0;
  TimeUs last = -1;
  const auto is_sample = [&](const OdometrySample& s, std::size_t& at) {
    const auto it = std::find_if(log->begin(), log->end(), [&](const OdomSample& o) { return o.t_us == s.t_us; });
    at = static_cast<std::size_t>(it - log->begin());
    return it != log->end() && it->pose.x_m == s.T_odom_base.x_m && it->pose.y_m == s.T_odom_base.y_m &&
           it->pose.yaw_rad == s.T_odom_base.yaw_rad;
  };
  const Devices::EventSink sink = [&](std::span<const Event> ev, const OdometrySpan& odometry) {
    const OdometrySample& a = odometry.before;
    const OdometrySample& b = odometry.after;
    std::size_t ia = 0, ib = 0;
    if (!is_sample(a, ia) || !is_sample(b, ib) || !(ib == ia + 1 || (ia == 0 && ib == 0))) ++bad;
    if (odometry.known != (ib > 0 || ev.front().t_us >= a.t_us)) ++bad;  // unknown only before the log
    for (const Event& e : ev) {
      if (e.t_us < last) ++bad;  // time order
      if (ib > 0 && (e.t_us < a.t_us || e.t_us > b.t_us)) ++bad;  // within its segment
      if (ib == 0 && e.t_us > b.t_us) ++bad;                     // before the log: with its first sample
      last = e.t_us;
    }
    delivered += ev.size();
  };
  Devices& d = **dev;
  EXPECT_FALSE(d.paced());
  EXPECT_FALSE(d.driven());
  ASSERT_TRUE(d.truth());
  for (TimeUs t = d.now_us() + 20'000; !d.ended() && t < from_seconds(10.0); t += 20'000) {
    ASSERT_TRUE(d.step_to(t, sink));
    auto o = d.base().odometry();
    ASSERT_TRUE(o);
    EXPECT_EQ(o->t_us, std::min(t, log->back().t_us));
    const auto expect = pose_at(*log, o->t_us);
    ASSERT_TRUE(expect);
    EXPECT_DOUBLE_EQ(o->T_odom_base.x_m, expect->x_m);
  }
  EXPECT_TRUE(d.ended());
  EXPECT_EQ(bad, 0u);
  EXPECT_EQ(delivered, total);
  EXPECT_NE(d.camera_status().find("(ended)"), std::string::npos) << d.camera_status();
}

// As fast as it goes: the source never waits for the clock (a manual clock that never moves).
TEST_F(LiveFile, RepeatsARecordingAsFastAsItGoes) {
  ManualClock clock;
  auto dev = make_file_devices(dir_ / "rec", {});
  ASSERT_TRUE(dev) << dev.error().message;
  LiveRepeatOptions o;
  test::TempDir out;
  auto live = LiveRepeat::make(*map_, Config{}, o, out.path(), clock, std::move(*dev));
  ASSERT_TRUE(live) << live.error().message;
  auto run = (*live)->run();
  ASSERT_TRUE(run) << run.error().message;
  EXPECT_NE(run->detail.find("the recording ended"), std::string::npos) << run->detail;
  EXPECT_EQ(run->evaluation.summary.failure_reason, "incomplete");
  EXPECT_GE(run->start_node, 0) << run->localisation;
  EXPECT_GT(run->evaluation.summary.corrections, 10);
  const LiveRunStats s = (*live)->stats();
  EXPECT_GT(s.events, 1'000'000u);
  EXPECT_NEAR(s.devices_s, 2.0, 0.05);
  EXPECT_EQ(s.corrections, static_cast<std::uint64_t>(run->evaluation.summary.corrections));
  EXPECT_EQ(s.frame_slot.policy, "newest-wins");
  EXPECT_EQ(s.frame_slot.pushed, s.frames);
  // The commands were recorded (trajectory.csv), not driven: the recording's odometry is the pose.
  auto log = read_odometry(dir_ / "rec" / "odometry.csv");
  ASSERT_TRUE(log);
  ASSERT_FALSE(run->trajectory_series.empty());
  const TrajectoryRow& r = run->trajectory_series[run->trajectory_series.size() / 2];
  const auto p = pose_at(*log, r.t_us);
  ASSERT_TRUE(p);
  EXPECT_NEAR(r.odom.x_m, p->x_m, 1e-9);
}

// --realtime: the recording's time follows the clock, never ahead of it by more than a control
// period, whatever the clock does.
TEST_F(LiveFile, ARealtimeReplayFollowsTheClock) {
  ManualClock clock;
  auto dev = make_file_devices(dir_ / "rec", {.realtime = true, .open = {}});
  ASSERT_TRUE(dev) << dev.error().message;
  const TimeUs t0 = (*dev)->now_us();
  test::TempDir out;
  auto live = LiveRepeat::make(*map_, Config{}, LiveRepeatOptions{}, out.path(), clock, std::move(*dev));
  ASSERT_TRUE(live) << live.error().message;
  Result<SimRepeatResult> run = fail(ErrorCode::state, "not run");
  std::atomic<bool> done{false};
  std::jthread runner([&] {
    run = (*live)->run();
    done.store(true);
  });
  // Bounded waits (real time) for the replay.
  const auto wait_for = [&](auto&& ready, int ms) {
    for (int i = 0; i < ms && !done.load() && !ready(); ++i) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  };
  // run() reads the clock's start before its first snapshot (seq 1; the board starts with an
  // empty one, seq 0): only then may the clock move.
  wait_for([&] { return (*live)->snapshot()->seq > 0; }, 60'000);
  ASSERT_GT((*live)->snapshot()->seq, 0u);
  int ahead = 0, steps = 0;
  for (TimeUs c = 100'000; c <= 2'100'000 && !done.load(); c += 100'000) {
    clock.set(c);
    ++steps;
    wait_for([&] { return (*live)->snapshot()->t_us - t0 >= c - 25'000; }, 2000);
    if (auto s = (*live)->snapshot(); s->t_us - t0 > c + 20'000) ++ahead;
  }
  for (int i = 0; i < 100 && !done.load(); ++i) {  // the recording's end is within the last steps
    clock.advance(100'000);
    wait_for([] { return false; }, 2000);
  }
  runner.join();
  ASSERT_TRUE(run) << run.error().message;
  EXPECT_EQ(ahead, 0) << "of " << steps << " clock steps";
  EXPECT_NE(run->detail.find("the recording ended"), std::string::npos) << run->detail;
}

}  // namespace
}  // namespace evtr::app
