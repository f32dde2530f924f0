// The live driver on the simulator in real time: a taught smoke map repeated through the three
// threads (acceptance of docs/runtime.md), and an interrupted repeat that still writes its outputs.

#include <gtest/gtest.h>

#include <atomic>
#include <filesystem>
#include <memory>

#include <unistd.h>

#include "built_once.hpp"
#include "evtr/app/live_repeat.hpp"
#include "evtr/hw/sim/world.hpp"

namespace evtr::app {
namespace {

namespace fs = std::filesystem;

class LiveRepeatSmoke : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    const fs::path dir = test::built_once("live-smoke", "/proc/self/exe", [](const fs::path& d) {
      auto world = sim::load_world(fs::path(EVTR_SOURCE_DIR) / "assets/worlds/smoke.yaml");
      if (!world) return false;
      SimTeachOptions opt;
      opt.teach = Config{}.teach_config();
      opt.sync = false;
      return sim_teach(*world, Config{}, opt, d / "map").has_value();
    });
    if (dir.empty()) return;
    auto loaded = load_sim_map(dir / "map");
    if (loaded) map_ = std::make_unique<SimMap>(std::move(*loaded));
  }
  static void TearDownTestSuite() { map_.reset(); }
  void SetUp() override { ASSERT_TRUE(map_) << "could not teach the smoke world"; }
  static std::unique_ptr<SimMap> map_;
};

std::unique_ptr<SimMap> LiveRepeatSmoke::map_;

TEST_F(LiveRepeatSmoke, RepeatsInRealTimeWithCorrections) {
  SteadyClock clock;
  LiveRepeatOptions o;
  o.run.seed = 2;
  const Config config;
  auto live = LiveRepeat::make(*map_, config, o, clock);
  ASSERT_TRUE(live) << live.error().message;
  auto run = (*live)->run();
  ASSERT_TRUE(run) << run.error().message;
  const RunSummary& s = run->evaluation.summary;
  std::printf("live smoke: %s, XTE mean %.2f cm, %.0f corrections/s, %.1f s simulated in %.1f s wall\n", run->detail.c_str(),
              100 * s.xte_mean_m, s.correction_rate_hz, run->duration_s, run->wall_s);
  EXPECT_TRUE(s.success) << run->detail;
  EXPECT_LE(s.xte_mean_m, 0.05);
  EXPECT_GT(s.correction_rate_hz, 300.0);
  EXPECT_GE(run->start_node, 0);
  // Real time: the simulated time took about as long on the wall clock.
  EXPECT_NEAR(run->wall_s, run->duration_s, 0.2 * run->duration_s + 1.0);
  const auto snap = (*live)->snapshot();
  ASSERT_TRUE(snap);
  EXPECT_GT(snap->seq, 100u);
  EXPECT_EQ(snap->state, MissionState::finished);
  EXPECT_EQ(snap->queues.size(), 2u);
  EXPECT_EQ(snap->queues[0].policy, "newest-wins");
}

TEST_F(LiveRepeatSmoke, AnInterruptAbortsWithCompleteOutputs) {
  SteadyClock clock;
  std::atomic<bool> interrupt{false};
  LiveRepeatOptions o;
  o.interrupt = &interrupt;
  const Config config;
  auto live = LiveRepeat::make(*map_, config, o, clock);
  ASSERT_TRUE(live) << live.error().message;
  // Ctrl-C a fifth of the way along the route (the progress callback runs on the control loop).
  auto run = (*live)->run([&](double f) {
    if (f >= 0.2) interrupt = true;
  });
  ASSERT_TRUE(run) << run.error().message;
  EXPECT_FALSE(run->evaluation.summary.success);
  EXPECT_EQ(run->evaluation.summary.failure_reason, "aborted");
  EXPECT_GT(run->evaluation.summary.length_fraction, 0.1);
  EXPECT_LT(run->evaluation.summary.length_fraction, 0.6);
  EXPECT_FALSE(run->trajectory.empty());
  const fs::path out = fs::temp_directory_path() / ("evtr-live-test-" + std::to_string(::getpid()));
  ASSERT_TRUE(write_repeat_outputs(*run, out));
  EXPECT_TRUE(fs::exists(out / "result.json"));
  EXPECT_TRUE(fs::exists(out / "trajectory.csv"));
  std::error_code ec;
  fs::remove_all(out, ec);
}

TEST_F(LiveRepeatSmoke, RefusesWhatItCannotRun) {
  SteadyClock clock;
  LiveRepeatOptions o;
  o.run.method = RepeatMethod::dallosto;
  auto live = LiveRepeat::make(*map_, Config{}, o, clock);
  ASSERT_FALSE(live);
  EXPECT_NE(live.error().message.find("dallosto"), std::string::npos) << live.error().message;
  o.run.method = RepeatMethod::event;
  o.control_rate_hz = 0.0;
  auto bad = LiveRepeat::make(*map_, Config{}, o, clock);
  ASSERT_FALSE(bad);
  EXPECT_NE(bad.error().message.find("--control-rate"), std::string::npos) << bad.error().message;
}

}  // namespace
}  // namespace evtr::app
