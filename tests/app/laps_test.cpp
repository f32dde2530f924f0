// Closed routes repeated lap after lap (--laps): a small closed loop taught once, repeated for
// one and for two laps on the stepped runtime with a fixed match latency (deterministic). The
// two-lap run wraps from the last node to node 0, counts its laps, tracks the nearest node and
// the goal-index error across the wrap, and ends after the second lap; a route that does not
// close refuses laps. indoor-1 (65 m) takes over a minute for two laps, hence the small loop.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <numbers>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "built_once.hpp"
#include "evtr/app/config.hpp"
#include "evtr/app/logs.hpp"
#include "evtr/app/observer.hpp"
#include "evtr/app/sim_runs.hpp"
#include "evtr/hw/sim/world.hpp"
#include "temp_dir.hpp"

namespace evtr::app {
namespace {

namespace fs = std::filesystem;

// A 6 x 4 m loop of 1.35 m office hallways (20 m, smoke's walls), driven counter-clockwise from
// (1, 0) back to (1, 0): four left turns.
constexpr const char* kWorld = R"(format: evtr-world/1
name: square-loop
description: closed 6 x 4 m loop of 1.35 m office hallways
seed: 9
lighting: {preset: day}
ceiling: {height_m: 2.6, texture: ceiling}
floor: {default: carpet}
corridors:
  - path: [[0, 0], [6, 0], [6, 4], [0, 4]]
    closed: true
    width_m: 1.35
    height_m: 2.6
    texture: cubicle
routes:
  loop:
    start: [1.0, 0, 0]
    speed_mps: 0.8
    turn_radps: 0.8
    steps: [[6, 0], [6, 4], [0, 4], [0, 0], [1.0, 0]]
)";

class Laps : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = test::built_once("laps-square", "/proc/self/exe", [](const fs::path& dir) {
      auto world = sim::parse_world(kWorld, "square-loop.yaml");
      if (!world) {
        error_ = world.error().message;
        return false;
      }
      SimTeachOptions opt;
      opt.teach = Config{}.teach_config();
      opt.sync = false;
      auto taught = sim_teach(*world, Config{}, opt, dir / "map");
      if (!taught) error_ = taught.error().message;
      return taught.has_value();
    });
    if (dir_.empty()) return;
    auto loaded = load_sim_map(dir_ / "map");
    if (loaded) map_ = std::make_unique<SimMap>(std::move(*loaded));
    else error_ = loaded.error().message;
  }
  static void TearDownTestSuite() { map_.reset(); }
  void SetUp() override { ASSERT_TRUE(map_) << "teach failed: " << error_; }

  // A deterministic repeat from node 0 (fixed 100 us match latency) into `out`.
  static SimRepeatResult repeat(std::uint32_t laps, const fs::path& out) {
    SimRepeatOptions opt;
    opt.laps = laps;
    opt.global_localisation = false;
    opt.latency = {false, 100.0};
    auto run = sim_repeat(*map_, Config{}, opt, out);
    EXPECT_TRUE(run) << (run ? "" : run.error().message);
    if (!run) return {};
    const auto& s = run->evaluation.summary;
    std::printf("%u lap(s): %s (%s), %u completed, XTE mean %.3f max %.3f m, progress %.2f m, goal index error max %.0f, "
                "within one %.3f, %.1f s simulated, %.1f s wall\n",
                laps, s.success ? "success" : "FAILED", run->detail.c_str(), run->laps_completed, s.xte_mean_m, s.xte_max_m,
                run->evaluation.progress_m, run->goal_index_error_max, run->goal_index_within_one, run->duration_s, run->wall_s);
    return std::move(*run);
  }

  // The goal index and the nearest node of every trajectory row while localised.
  struct Row {
    double t_s = 0.0;
    std::int64_t goal = -1, nearest = -1;
  };
  static std::vector<Row> rows(const fs::path& trajectory_csv) {
    std::ifstream in(trajectory_csv);
    std::string line;
    std::getline(in, line);
    std::vector<Row> out;
    while (std::getline(in, line)) {
      std::vector<std::string> f;
      for (std::size_t at = 0;;) {
        const std::size_t end = line.find(',', at);
        f.push_back(line.substr(at, end - at));
        if (end == std::string::npos) break;
        at = end + 1;
      }
      const Row r{std::stod(f[0]) / 1e6, std::stoll(f[7]), std::stoll(f[11])};  // t_us, goal, nearest_node
      if (r.goal >= 0) out.push_back(r);
    }
    return out;
  }

  static inline fs::path dir_;
  static inline std::unique_ptr<SimMap> map_;
  static inline std::string error_;
};

TEST_F(Laps, TheLoopClosesByItsGroundTruthButNotByItsOdometry) {
  const RouteClosure c = map_closure(*map_);
  std::printf("closure: %s\n", c.why.c_str());
  EXPECT_TRUE(c.closed) << c.why;
  EXPECT_LT(c.gap_m, 0.3);
  EXPECT_GT(c.T_last_first.x_m, -0.1);  // node 0 lies ahead of the last node, or at it
  // The same rule on the teach's odometry, for the record: it drifts around the loop.
  std::vector<Pose2> odom;
  for (const MapNode& n : map_->map.nodes) odom.push_back(n.T_odom_base);
  const RouteClosure o = route_closure(odom, map_->map.parameters.delta_d_m, map_->map.parameters.delta_alpha_rad);
  std::printf("closure by odometry: %s\n", o.why.c_str());
  EXPECT_GT(o.gap_m, c.gap_m);
}

TEST_F(Laps, OneLapOnAClosedRouteEndsAtItsLastNode) {
  test::TempDir out;
  const SimRepeatResult one = repeat(1, out.path());
  EXPECT_TRUE(one.evaluation.summary.success) << one.detail;
  EXPECT_EQ(one.laps, 1u);
  EXPECT_EQ(one.laps_completed, 1u);
  EXPECT_EQ(one.detail, "reached the end of the route");
  const auto r = rows(out / "trajectory.csv");
  ASSERT_FALSE(r.empty());
  EXPECT_EQ(r.back().goal, static_cast<std::int64_t>(map_->map.nodes.size()) - 1);
  for (std::size_t i = 1; i < r.size(); ++i) ASSERT_GE(r[i].goal, r[i - 1].goal) << "row " << i;  // no wrap
}

TEST_F(Laps, TwoLapsWrapOnceAndEndAfterTheSecond) {
  test::TempDir out;
  const SimRepeatResult two = repeat(2, out.path());
  const auto n = static_cast<std::int64_t>(map_->map.nodes.size());
  EXPECT_TRUE(two.evaluation.summary.success) << two.detail;
  EXPECT_EQ(two.laps, 2u);
  EXPECT_EQ(two.laps_completed, 2u);
  EXPECT_EQ(two.detail, "reached the end of the route after 2 laps");
  // The goal wraps once from the last node to node 0, and the run ends at the last node.
  const auto r = rows(out / "trajectory.csv");
  ASSERT_FALSE(r.empty());
  std::size_t wrap = 0;
  for (std::size_t i = 1; i < r.size(); ++i) {
    if (r[i].goal >= r[i - 1].goal) continue;
    EXPECT_EQ(wrap, 0u) << "a second wrap at t = " << r[i].t_s << " s";
    wrap = i;
    EXPECT_EQ(r[i - 1].goal, n - 1);
    EXPECT_EQ(r[i].goal, 0);
  }
  ASSERT_GT(wrap, 0u) << "the goal never wrapped";
  EXPECT_EQ(r.back().goal, n - 1);
  // The nearest node follows across the seam (it never jumps back n nodes), and the goal-index
  // error is taken round the loop: within one node over the second either side of the wrap.
  for (std::size_t i = 0; i < r.size(); ++i) {
    const std::int64_t d = ((r[i].goal - 1 - r[i].nearest) % n + n) % n;
    const std::int64_t err = std::min(d, n - d);
    if (std::abs(r[i].t_s - r[wrap].t_s) <= 1.0) {
      EXPECT_LE(err, 1) << "t = " << r[i].t_s << " s";
    }
    if (i > 0) {
      const std::int64_t step = ((r[i].nearest - r[i - 1].nearest) % n + n) % n;
      EXPECT_LE(std::min(step, n - step), 8) << "the nearest node jumped at t = " << r[i].t_s << " s";
    }
  }
  EXPECT_LE(two.goal_index_error_max, 8.0);  // at the corners: the turning nodes of a turn share a place
  // Twice the route in about twice the teach's time; the progress counts on past the loop's end.
  const double length = two.evaluation.teach_length_m;
  EXPECT_NEAR(two.evaluation.progress_m, 2.0 * length, 0.5);
  EXPECT_EQ(two.evaluation.summary.length_fraction, 1.0);
  const double teach_s = to_seconds(map_->map.nodes.back().t_us - map_->map.nodes.front().t_us);
  EXPECT_GT(two.duration_s, 2.0 * 0.8 * teach_s);  // one lap repeats in 0.87 of the teach's time (faster turns)
  EXPECT_LT(two.duration_s, 2.0 * 1.1 * teach_s);
  EXPECT_LT(two.evaluation.summary.xte_mean_m, 0.06);
  std::ifstream in(out / "result.json");
  const auto j = nlohmann::json::parse(in);
  EXPECT_EQ(j["laps"].get<int>(), 2);
  EXPECT_EQ(j["laps_completed"].get<int>(), 2);
  EXPECT_TRUE(j["success"].get<bool>());
}

TEST_F(Laps, ARouteThatDoesNotCloseRefusesLaps) {
  // The loop without its last third is an open route.
  SimMap open = *map_;
  const std::size_t keep = open.map.nodes.size() * 2 / 3;
  open.map.nodes.resize(keep);
  open.map.frames.resize(keep);
  open.node_truth.resize(keep);
  EXPECT_FALSE(map_closure(open).closed);
  SimRepeatOptions opt;
  opt.laps = 2;
  auto ok = check_repeat_options(opt, open);
  ASSERT_FALSE(ok);
  EXPECT_NE(ok.error().message.find("--laps 2: the route of "), std::string::npos) << ok.error().message;
  EXPECT_NE(ok.error().message.find("does not close on itself"), std::string::npos) << ok.error().message;
  test::TempDir tmp;
  auto run = sim_repeat(open, Config{}, opt, tmp / "run");
  ASSERT_FALSE(run);
  EXPECT_EQ(run.error().message, ok.error().message);
  EXPECT_FALSE(fs::exists(tmp / "run"));
  opt.laps = 0;
  EXPECT_FALSE(check_repeat_options(opt));
  opt.laps = 1;
  EXPECT_TRUE(check_repeat_options(opt, open));
}

TEST(NodeTracker, WrapsAroundACircularRoute) {
  // 100 nodes round a circle of 20 m circumference.
  std::vector<Eigen::Vector2d> nodes;
  const double r = 20.0 / (2.0 * std::numbers::pi);
  for (int i = 0; i < 100; ++i) {
    const double a = 2.0 * std::numbers::pi * i / 100.0;
    nodes.emplace_back(r * std::cos(a), r * std::sin(a));
  }
  const auto at = [&](double node) {
    const double a = 2.0 * std::numbers::pi * node / 100.0;
    return Eigen::Vector2d(r * std::cos(a), r * std::sin(a));
  };
  NodeTracker round(nodes, true), open(nodes, false);
  for (const double k : {90.0, 96.0, 99.0}) {
    EXPECT_EQ(round.nearest(at(k)), static_cast<std::int64_t>(k));
    EXPECT_EQ(open.nearest(at(k)), static_cast<std::int64_t>(k));
  }
  // Past the seam: the circular tracker follows to node 2, the open one stays at the end.
  EXPECT_EQ(round.nearest(at(2.1)), 2);
  EXPECT_EQ(open.nearest(at(2.1)), 99);
  EXPECT_EQ(round.nearest(at(20.0)), 20);
}

}  // namespace
}  // namespace evtr::app
