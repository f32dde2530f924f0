// The live driver on the simulator in real time: a taught smoke map repeated through the three
// threads (acceptance of docs/runtime.md), and an interrupted repeat that still writes its outputs.
// The safety rules are tested on the virtual clock (live_safety_test.cpp).

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <filesystem>
#include <memory>

#include <unistd.h>

#include "smoke_map.hpp"
#include "temp_dir.hpp"
#include "evtr/app/live_repeat.hpp"
#include "evtr/hw/sim/world.hpp"

namespace evtr::app {
namespace {

namespace fs = std::filesystem;

class LiveRepeatSmoke : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { map_ = test::live_smoke_map(); }
  static void TearDownTestSuite() { map_.reset(); }
  void SetUp() override { ASSERT_TRUE(map_) << "could not teach the smoke world"; }
  static std::unique_ptr<SimMap> map_;
};

std::unique_ptr<SimMap> LiveRepeatSmoke::map_;

// The acceptance run, with an operator who pauses a third of the way, drives by hand for one
// teleop message during the pause (it must expire after 0.25 s), and resumes half a second later.
TEST_F(LiveRepeatSmoke, RepeatsInRealTimeWithCorrections) {
  SteadyClock clock;
  test::TempDir out;
  LiveRepeatOptions o;
  o.run.seed = 2;
  LiveRepeat* self = nullptr;
  TimeUs paused_at = -1, teleop_at = -1;
  bool teleop_moved = false, teleop_expired = false, resumed = false;
  o.on_snapshot = [&](const RuntimeSnapshot& s) {
    if (paused_at < 0 && s.state == MissionState::repeating && s.goal >= static_cast<std::int64_t>(s.nodes / 3)) {
      self->post(PauseCommand{});
      paused_at = s.t_us;
    }
    if (s.state != MissionState::paused) return;
    if (teleop_at < 0 && s.command.v_mps == 0.0) {  // once the pause has braked the robot to a stop
      self->post(TeleopCommand{0.2, 0.0});
      teleop_at = s.t_us;
    }
    if (teleop_at >= 0 && s.teleop_active && s.command.v_mps > 0.0) teleop_moved = true;
    // Expired 0.25 s after it was sent, then braked at the acceleration limit.
    const double brake_s = 0.2 / Config{}.control.limits.a_max_mps2;
    if (teleop_at >= 0 && s.t_us - teleop_at > from_seconds(0.25 + brake_s + 0.1) && !resumed) {
      teleop_expired = !s.teleop_active && s.command.v_mps == 0.0;
      std::printf("teleop check at +%.3f s: active %d, v %.4f, w %.4f\n", to_seconds(s.t_us - teleop_at), s.teleop_active,
                  s.command.v_mps, s.command.w_radps);
      self->post(ResumeCommand{});
      resumed = true;
    }
  };
  const Config config;
  auto live = LiveRepeat::make(*map_, config, o, out.path(), clock);
  ASSERT_TRUE(live) << live.error().message;
  self = live->get();
  auto run = (*live)->run();
  ASSERT_TRUE(run) << run.error().message;
  const RunSummary& s = run->evaluation.summary;
  std::printf("live smoke: %s, XTE mean %.2f cm, %.0f corrections/s, %.1f s simulated in %.1f s wall\n", run->detail.c_str(),
              100 * s.xte_mean_m, s.correction_rate_hz, run->duration_s, run->wall_s);
  EXPECT_TRUE(s.success) << run->detail;
  EXPECT_LE(s.xte_mean_m, 0.05);
  EXPECT_GE(run->start_node, 0);
  // Real time: the simulated time took about as long on the wall clock, at a correction rate the
  // machine sets. Neither is checked under a sanitizer, whose 5-15x slowdown the simulator absorbs
  // by slowing the clock it publishes (it never skips physics): under TSan the run took 249 s for
  // 26 s and still succeeded, which is the rule; under ASan it corrected 182 times a second.
#if !defined(__SANITIZE_THREAD__) && !defined(__SANITIZE_ADDRESS__)
  EXPECT_GT(s.correction_rate_hz, 300.0);
  EXPECT_NEAR(run->wall_s, run->duration_s, 0.2 * run->duration_s + 1.0);
#endif
  const auto snap = (*live)->snapshot();
  ASSERT_TRUE(snap);
  EXPECT_GT(snap->seq, 100u);
  EXPECT_EQ(snap->state, MissionState::finished);
  EXPECT_EQ(snap->queues.size(), 2u);
  EXPECT_EQ(snap->queues[0].policy, "newest-wins");
  // The latest match carries every candidate's correlation curve, its peak at the reported offset.
  ASSERT_TRUE(snap->match);
  const MatchSnapshot& mt = *snap->match;
  ASSERT_EQ(mt.curves.candidates, static_cast<int>(mt.nodes.size()));
  // ... and its along-path weight: max(0, value - rho_bar), the value chosen by threshold_on.
  ASSERT_EQ(mt.weights.size(), mt.nodes.size());
  const LocaliserConfig lc = Config{}.localiser_config(map_->map.parameters.delta_d_m, false);
  double best_score = 0.0;
  for (const auto& c : mt.matches) best_score = std::max(best_score, c.score);
  for (std::size_t j = 0; j < mt.weights.size(); ++j) {
    const CandidateMatch& c = mt.matches[j];
    const double v = lc.threshold_on == AlongPathThreshold::score ? c.score
                     : lc.threshold_on == AlongPathThreshold::raw ? c.rho
                                                                  : c.score / (best_score > 0.0 ? best_score : 1.0);
    EXPECT_DOUBLE_EQ(mt.weights[j], std::max(0.0, v - lc.rho_bar)) << "candidate " << j;
  }
  for (int j = 0; j < mt.curves.candidates; ++j) {
    const auto c = mt.curves.curve(j);
    const int at = mt.matches[static_cast<std::size_t>(j)].offset_px + mt.curves.half;
    ASSERT_GE(at, 0);
    ASSERT_LT(at, mt.curves.length());
    EXPECT_EQ(c[static_cast<std::size_t>(at)], *std::max_element(c.begin(), c.end())) << "candidate " << j;
    EXPECT_NEAR(c[static_cast<std::size_t>(at)], mt.matches[static_cast<std::size_t>(j)].rho, 1e-3 * mt.matches[static_cast<std::size_t>(j)].rho + 1e-6);
  }
  EXPECT_GE(paused_at, 0);
  EXPECT_TRUE(teleop_moved);
  EXPECT_TRUE(teleop_expired);
  EXPECT_TRUE(resumed);
}

TEST_F(LiveRepeatSmoke, AnInterruptAbortsWithCompleteOutputs) {
  SteadyClock clock;
  test::TempDir out;
  std::atomic<bool> interrupt{false};
  LiveRepeatOptions o;
  o.interrupt = &interrupt;
  const Config config;
  auto live = LiveRepeat::make(*map_, config, o, out.path(), clock);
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
  EXPECT_FALSE(run->trajectory_series.empty());
  for (const char* f : {"result.json", "trajectory.csv", "corrections.csv"}) EXPECT_TRUE(fs::exists(out / f)) << f;
  EXPECT_FALSE(fs::exists(out / "trajectory.csv.partial"));
}

TEST_F(LiveRepeatSmoke, RefusesWhatItCannotRun) {
  SteadyClock clock;
  test::TempDir out;
  LiveRepeatOptions o;
  o.run.method = RepeatMethod::dallosto;
  auto live = LiveRepeat::make(*map_, Config{}, o, out.path(), clock);
  ASSERT_FALSE(live);
  EXPECT_NE(live.error().message.find("dallosto"), std::string::npos) << live.error().message;
  o.run.method = RepeatMethod::event;
  o.control_rate_hz = 0.0;
  auto bad = LiveRepeat::make(*map_, Config{}, o, out.path(), clock);
  ASSERT_FALSE(bad);
  EXPECT_NE(bad.error().message.find("--control-rate"), std::string::npos) << bad.error().message;
}

}  // namespace
}  // namespace evtr::app
