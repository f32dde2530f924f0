// Closed-loop teach and repeat in the simulator (sim_teach -> sim_repeat, the stepped runtime):
// the corrections pull a robot started off the path onto it, keep the goal on the true node
// against a 10 % odometry scale error (where odometry alone falls behind or runs ahead), global
// localisation finds a robot put down part-way along the route and refuses one put elsewhere.
// One teach of a straight 25 m corridor for the whole suite; every repeat has a fixed match
// latency, so the runs are deterministic.
#include <gtest/gtest.h>

#include <fmt/format.h>

#include "built_once.hpp"
#include "temp_dir.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>
#include <numbers>
#include <optional>
#include <string>

#include "evtr/app/config.hpp"
#include "evtr/app/sim_runs.hpp"
#include "evtr/hw/sim/world.hpp"

namespace evtr::app {
namespace {

namespace fs = std::filesystem;

// A straight hallway 1.6 m wide (0.5 m clearance either side of the 0.58 m robot), closed at
// both ends, with non-repetitive walls (so the position along it is observable) and a ceiling,
// like smoke.yaml's. A second, differently textured hallway 20 m away is the "elsewhere" of the
// refusal test; the route never sees it.
constexpr const char* kWorld = R"(format: evtr-world/1
name: corridor
description: straight 25 m hallway, 1.6 m wide, plus a separate hallway elsewhere
seed: 7
lighting: {preset: day}
ceiling: {height_m: 2.6, texture: ceiling}
floor: {default: carpet}
corridors:
  - {path: [[-1.0, 0.0], [26.0, 0.0]], width_m: 1.6, height_m: 2.6, texture_left: noise, texture_right: bark}
  - {path: [[-1.0, 20.0], [12.0, 20.0]], width_m: 1.6, height_m: 2.6, texture_left: stripes, texture_right: foliage}
walls:
  - {from: [-1.0, -0.8], to: [-1.0, 0.8], height_m: 2.6, texture: plain}
  - {from: [26.0, -0.8], to: [26.0, 0.8], height_m: 2.6, texture: plain}
  - {from: [-1.0, 19.2], to: [-1.0, 20.8], height_m: 2.6, texture: plain}
  - {from: [12.0, 19.2], to: [12.0, 20.8], height_m: 2.6, texture: plain}
routes:
  main:
    start: [0.0, 0.0, 0.0]
    speed_mps: 0.8
    steps:
      - [25.0, 0.0]
)";

constexpr double kDeg = std::numbers::pi / 180.0;

class ClosedLoop : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    // Taught once per build (each test runs in its own process under ctest).
    dir_ = test::built_once("closed-loop-corridor", "/proc/self/exe", [](const fs::path& dir) {
      auto world = sim::parse_world(kWorld, "corridor.yaml");
      if (!world) {
        error_ = world.error().message;
        return false;
      }
      SimTeachOptions opt;
      opt.teach = config_.teach_config();
      opt.sync = false;
      auto taught = sim_teach(*world, config_, opt, dir / "map");
      if (!taught) {
        error_ = taught.error().message;
        return false;
      }
      std::printf("teach: %u nodes over %.2f m, %.1f s simulated, %.1f s wall\n", taught->nodes, taught->length_m,
                  taught->duration_s, taught->wall_s);
      return true;
    });
    if (dir_.empty()) return;
    auto loaded = load_sim_map(dir_ / "map");
    if (!loaded) {
      error_ = loaded.error().message;
      return;
    }
    map_ = std::make_unique<SimMap>(std::move(*loaded));
  }
  static void TearDownTestSuite() { map_.reset(); }
  void SetUp() override { ASSERT_TRUE(map_) << "teach failed: " << error_; }

  // A deterministic repeat (fixed 100 us match latency) with its figures printed; its run
  // directory is `out` (default: a temporary one).
  static SimRepeatResult repeat(const std::string& label, SimRepeatOptions opt, const fs::path& out = {}) {
    opt.latency = {false, 100.0};
    test::TempDir tmp;
    auto run = sim_repeat(*map_, config_, opt, out.empty() ? tmp.path() : out);
    EXPECT_TRUE(run) << label << ": " << (run ? "" : run.error().message);
    if (!run) return {};
    const auto& s = run->evaluation.summary;
    std::printf("%s: %s (%s), start node %lld, XTE mean %.3f max %.3f m, goal index error max %.0f, within one %.3f, "
                "%lld corrections, %.1f s simulated, %.1f s wall\n",
                label.c_str(), s.success ? "success" : "FAILED", run->detail.c_str(), static_cast<long long>(run->start_node),
                s.xte_mean_m, s.xte_max_m, run->goal_index_error_max, run->goal_index_within_one,
                static_cast<long long>(s.corrections), run->duration_s, run->wall_s);
    return std::move(*run);
  }

  // The taught start composed with an offset in its own frame.
  static Pose2 from_start(const Pose2& offset) { return map_->world.find_route(map_->route)->start * offset; }

  static inline Config config_{};
  static inline fs::path dir_;
  static inline std::unique_ptr<SimMap> map_;
  static inline std::string error_;
};

// Largest XTE over the samples at or beyond `from_m` travelled, and the distance after which
// every sample stays below `below_m` (infinity when the last sample is not below it).
struct Convergence {
  double max_after_m = 0.0;
  double settled_at_m = 0.0;
};
Convergence convergence(const RunEvaluation& ev, double from_m, double below_m) {
  Convergence c;
  c.settled_at_m = ev.samples.empty() ? INFINITY : 0.0;
  for (const auto& s : ev.samples) {
    if (s.travelled_m >= from_m) c.max_after_m = std::max(c.max_after_m, s.xte_m);
    if (s.xte_m >= below_m) c.settled_at_m = INFINITY;
    else if (std::isinf(c.settled_at_m)) c.settled_at_m = s.travelled_m;
  }
  return c;
}

TEST_F(ClosedLoop, StartOffTheSideAndTurnedConvergesWithinTenMetres) {
  // 0.3 m to the left of the taught start, turned 10 degrees right (towards the path: the
  // other way the robot's corner is 0.16 m from the wall and no correction of the paper's
  // size can turn it in time).
  // The start is known (put down beside it): the corridor's first metres are too alike for
  // global localisation to tell them apart reliably from an offset pose.
  SimRepeatOptions opt;
  opt.method = RepeatMethod::event;
  opt.global_localisation = false;
  opt.start = from_start(Pose2{0.0, 0.3, -10.0 * kDeg});
  test::TempDir out;
  const auto run = repeat("offset start, event", opt, out.path());
  const auto c = convergence(run.evaluation, 10.0, 0.05);
  std::printf("offset start: XTE max after 10 m %.4f m; below 5 cm for good after %.2f m travelled\n", c.max_after_m,
              c.settled_at_m);
  EXPECT_TRUE(run.evaluation.summary.success) << run.detail;
  ASSERT_FALSE(run.evaluation.samples.empty());
  EXPECT_GT(run.evaluation.samples.back().travelled_m, 20.0);
  EXPECT_LT(c.max_after_m, 0.05) << "every sample with travelled_m >= 10 must have XTE < 5 cm";
  EXPECT_LE(c.settled_at_m, 10.0);

  // The frame statistics of result.json and the raw rho of every candidate in corrections.csv.
  EXPECT_GT(run.best_score_p50, 0.1);
  EXPECT_LE(run.best_score_p50, 1.0);
  EXPECT_GT(run.best_rho_p50, 1.0);  // raw: a count of coinciding event pixels, not a normalised score
  const std::string json = result_json(run);
  EXPECT_NE(json.find("\"best_rho_p50\""), std::string::npos);
  EXPECT_NE(json.find("\"best_score_p50\""), std::string::npos);
  // The first correction's candidates, node:offset:score:rho separated by ';' in the last column.
  std::ifstream csv(out / "corrections.csv");
  std::string header, first;
  ASSERT_TRUE(std::getline(csv, header) && std::getline(csv, first)) << "no correction in corrections.csv";
  const std::string candidates = first.substr(first.rfind(',') + 1);
  int seen = 0;
  for (std::size_t at = 0; at < candidates.size(); ++seen) {
    const std::size_t end = std::min(candidates.find(';', at), candidates.size());
    const std::string cand = candidates.substr(at, end - at);
    const double score = std::stod(cand.substr(cand.find(':', cand.find(':') + 1) + 1));
    const double rho = std::stod(cand.substr(cand.rfind(':') + 1));
    EXPECT_GT(rho, 0.0) << cand;
    EXPECT_GE(rho, score) << cand;
    at = end + 1;
  }
  EXPECT_GE(seen, 5);
}

TEST_F(ClosedLoop, OdometryScaleErrorKeepsTheGoalOnTheTrueNode) {
  for (const double scale : {1.1, 0.9}) {
    SCOPED_TRACE(scale);
    SimRepeatOptions opt;
    opt.odom_scale = scale;
    opt.global_localisation = false;  // put down at the taught start
    opt.method = RepeatMethod::event;
    const auto event = repeat("odom scale " + std::to_string(scale) + ", event", opt);
    opt.method = RepeatMethod::odom;
    const auto odom = repeat("odom scale " + std::to_string(scale) + ", odom", opt);

    EXPECT_TRUE(event.evaluation.summary.success) << event.detail;
    EXPECT_LE(event.goal_index_error_max, 1.0) << "|goal - nearest node| while repeating";
    EXPECT_GT(event.goal_index_within_one, 0.999);
    // Without the corrections the goal index error grows with the distance (0.1 * d / 0.2 m):
    // the correction is what keeps it within one node.
    EXPECT_GE(odom.goal_index_error_max, 4.0);
    EXPECT_GT(odom.goal_index_error_max, event.goal_index_error_max + 3.0);
  }
}

// The taught pose at the node 40 % along: ground truth at the node's time, heading of the
// taught path there.
Pose2 pose_part_way(const SimMap& m, std::size_t& node) {
  node = (m.map.nodes.size() * 2) / 5;
  const auto& truth = m.truth;
  auto at = [&](TimeUs t) {
    auto it = std::lower_bound(truth.begin(), truth.end(), t, [](const TrackSample& s, TimeUs v) { return s.t_us < v; });
    if (it == truth.end()) --it;
    return it;
  };
  const auto here = at(m.map.nodes[node].t_us);
  const auto ahead = at(m.map.nodes[node].t_us + 500'000);
  EXPECT_GT(std::hypot(ahead->x_m - here->x_m, ahead->y_m - here->y_m), 0.1);
  return {here->x_m, here->y_m, std::atan2(ahead->y_m - here->y_m, ahead->x_m - here->x_m)};
}

// The true node when localisation picked its node: the first trajectory row with a goal.
std::int64_t true_node_at_localisation(const SimRepeatResult& run) {
  for (const auto& r : run.trajectory_series)  // every row: the run is shorter than the series
    if (r.goal >= 0) return r.nearest;
  return -1;
}

TEST_F(ClosedLoop, GlobalLocalisationFindsAStartPartWayAlongTheRoute) {
  std::size_t k = 0;
  SimRepeatOptions opt;
  opt.method = RepeatMethod::event;
  opt.global_localisation = true;
  opt.start = pose_part_way(*map_, k);
  opt.prior = StartPrior::anywhere;  // the operator does not say where
  opt.max_duration_s = 3.0;  // the pick is made in the first fraction of a second
  const auto run = repeat("start 40 % along, event, 3 s", opt);
  const std::int64_t truth_node = true_node_at_localisation(run);
  std::printf("start 40 %% along: put down at node %zu of %zu (%.2f, %.2f, %.1f deg); localised at node %lld, "
              "true node then %lld\n",
              k, map_->map.nodes.size(), opt.start->x_m, opt.start->y_m, opt.start->yaw_rad / kDeg,
              static_cast<long long>(run.start_node), static_cast<long long>(truth_node));
  ASSERT_GE(run.start_node, 0) << run.detail;
  ASSERT_GE(truth_node, 0);
  EXPECT_LE(std::abs(run.start_node - truth_node), 2);
  // result.json's start check says the same: the node it truly stood at, and how far off.
  EXPECT_LE(std::abs(run.start_node - run.start_truth_node), 2);
  ASSERT_TRUE(run.start_error_m.has_value());
  EXPECT_LT(*run.start_error_m, 0.5);
  EXPECT_EQ(run.start_prior, "anywhere");
  ASSERT_TRUE(run.start_fix.has_value());
  EXPECT_EQ(run.start_fix->hypotheses, map_->map.nodes.size());
}

TEST_F(ClosedLoop, TheStartPriorDecidesWhereGlobalLocalisationLooks) {
  std::size_t k = 0;
  SimRepeatOptions opt;
  opt.method = RepeatMethod::event;
  opt.start = pose_part_way(*map_, k);
  opt.max_duration_s = 130.0;  // creeping localise.max_creep_m (15 m) at 0.15 m/s takes 100 s
  // at-start (the default): the robot is 40 % along, far from every hypothesis near the start.
  const auto at_start = repeat("start 40 % along, at-start prior", opt);
  EXPECT_EQ(at_start.start_node, -1) << at_start.detail;
  EXPECT_EQ(at_start.evaluation.summary.failure_reason.value_or("none"), "not_localised");
  EXPECT_NE(at_start.detail.find("not localised after creeping"), std::string::npos) << at_start.detail;
  EXPECT_NE(at_start.detail.find("the best hypotheses: node "), std::string::npos) << at_start.detail;
  EXPECT_NE(at_start.detail.find("localise_at"), std::string::npos) << at_start.detail;
  // near the node it was put down at: it finds it.
  opt.prior = StartPrior::near;
  opt.prior_node = k;
  opt.max_duration_s = 3.0;
  const auto near = repeat("start 40 % along, near prior", opt);
  ASSERT_GE(near.start_node, 0) << near.detail;
  EXPECT_LE(std::abs(near.start_node - near.start_truth_node), 2);
  EXPECT_EQ(near.start_prior, fmt::format("near:{}", k));
  EXPECT_LT(near.start_fix->hypotheses, map_->map.nodes.size());
  // The operator's word (--start-node, localise_at): it starts there without localising.
  SimRepeatOptions told = opt;
  told.start_node = k;
  const auto at = repeat("start 40 % along, start node given", told);
  EXPECT_EQ(at.start_node, static_cast<std::int64_t>(k));
  EXPECT_FALSE(at.start_fix.has_value());
  EXPECT_TRUE(at.start_prior.empty());
}

TEST_F(ClosedLoop, RepeatsToTheEndFromAStartPartWayAlongTheRoute) {
  std::size_t k = 0;
  SimRepeatOptions opt;
  opt.method = RepeatMethod::event;
  opt.global_localisation = true;
  opt.start = pose_part_way(*map_, k);
  opt.prior = StartPrior::anywhere;
  const auto run = repeat("start 40 % along, event", opt);
  const std::int64_t truth_node = true_node_at_localisation(run);
  ASSERT_GE(run.start_node, 0) << run.detail;
  EXPECT_LE(std::abs(run.start_node - truth_node), 2);
  EXPECT_TRUE(run.evaluation.summary.success) << run.detail;
}

TEST_F(ClosedLoop, GlobalLocalisationRefusesARobotOffTheRoute) {
  // In the other hallway: nothing there looks like the route but its end. The creep nears that
  // hallway's plain end wall as the route's last nodes near theirs, and the route's end leads
  // (margin 0.027 after 5.8 m, more than anywhere_late_margin): the end of an open route does not
  // start (GlobalLocaliser::kEndOfRouteM), and the robot stops before the wall.
  SimRepeatOptions opt;
  opt.method = RepeatMethod::event;
  opt.global_localisation = true;
  opt.start = Pose2{5.0, 20.0, 0.0};
  opt.prior = StartPrior::anywhere;
  const auto run = repeat("off the route, event", opt);
  EXPECT_FALSE(run.evaluation.summary.success);
  EXPECT_EQ(run.start_node, -1);
  EXPECT_NE(run.detail.find("not localised after creeping"), std::string::npos) << run.detail;
  // A refusal is its own failure, told apart from losing the route.
  EXPECT_EQ(run.evaluation.summary.failure_reason.value_or("none"), "not_localised");
}

}  // namespace
}  // namespace evtr::app
