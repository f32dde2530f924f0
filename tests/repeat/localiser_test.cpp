// The repeat localiser: each formula of paper III-C on hand-computed cases, then the goal chain,
// windows, global localisation, lost detection, the end of the route and circular routes.

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <optional>
#include <vector>

#include "evtr/repeat/localiser.hpp"

namespace evtr {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;
constexpr double kK_theta = 1.5e-3 * 300.0;  // the paper's g_theta per second
constexpr double kK_rho = 1.5e-5 * 300.0;    // the paper's g_rho per second

// A straight route along x, nodes every 0.2 m; `turning` lists nodes that turn on the spot by 15 deg.
std::vector<MapNode> straight(std::size_t n, std::vector<std::size_t> turning = {}) {
  std::vector<MapNode> nodes;
  Pose2 p;
  for (std::size_t i = 0; i < n; ++i) {
    bool turn = false;
    for (auto t : turning) turn = turn || t == i;
    if (i > 0) p = turn ? p * Pose2{0.0, 0.0, 15.0 * kDeg} : p * Pose2{0.2, 0.0, 0.0};
    nodes.push_back({static_cast<std::uint32_t>(i), static_cast<TimeUs>(i) * 400'000, p,
                     turn ? NodeKind::turning : NodeKind::normal});
  }
  return nodes;
}

LocaliserConfig test_config() {
  LocaliserConfig c;
  c.T_base_camera = {0.05, 0.0, 0.0};
  c.min_correction_speed_mps = 0.0;  // the hand-computed cases hold the robot still
  return c;
}

Localiser make(std::vector<MapNode> nodes, const LocaliserConfig& c = test_config()) {
  auto l = Localiser::make(std::move(nodes), c);
  EXPECT_TRUE(l.has_value()) << l.error().message;
  return std::move(*l);
}

// Starts the localiser at `node` (where global localisation found the robot).
void start_at(Localiser& l, std::size_t node, const Pose2& pose, TimeUs t_us = 0) {
  auto r = l.start(node, pose, t_us);
  ASSERT_TRUE(r.has_value()) << r.error().message;
}

// Matches for the current window: score and theta per node, defaults elsewhere.
std::vector<CandidateMatch> matches_for(const Localiser& l, double score = 0.05,
                                        std::vector<std::pair<std::uint32_t, CandidateMatch>> set = {}) {
  std::vector<CandidateMatch> m;
  for (auto j : l.window()) {
    CandidateMatch c;
    c.score = score;
    c.rho = score * 1000.0;
    for (auto& [node, value] : set)
      if (node == j) c = value;
    m.push_back(c);
  }
  return m;
}

CandidateMatch cm(double score, double theta_rad = 0.0, double rho = 0.0) {
  CandidateMatch c;
  c.score = score;
  c.theta_rad = theta_rad;
  c.rho = rho;
  return c;
}

TEST(Formulas, ProgressBeforeOnAndAfterTheSegment) {
  const Eigen::Vector2d a{1.0, 1.0}, b{3.0, 1.0};
  EXPECT_DOUBLE_EQ(Localiser::progress(a, b, {0.0, 2.0}), -0.5);
  EXPECT_DOUBLE_EQ(Localiser::progress(a, b, {1.0, 1.0}), 0.0);
  EXPECT_DOUBLE_EQ(Localiser::progress(a, b, {2.0, -4.0}), 0.5);  // the lateral part does not count
  EXPECT_DOUBLE_EQ(Localiser::progress(a, b, {3.0, 1.0}), 1.0);
  EXPECT_DOUBLE_EQ(Localiser::progress(a, b, {4.0, 1.0}), 1.5);
  EXPECT_DOUBLE_EQ(Localiser::progress(a, a, {4.0, 1.0}), 0.0);  // degenerate: turning node
  // Oblique segment: (0,0) -> (1,1), point (1,0): (1*1 + 1*0) / 2.
  EXPECT_DOUBLE_EQ(Localiser::progress({0.0, 0.0}, {1.0, 1.0}, {1.0, 0.0}), 0.5);
}

TEST(Formulas, RotationAboutTheRobot) {
  // Robot at (1, 2) facing +y, goal 1 m ahead. +90 deg about the robot puts the goal 1 m to its
  // left, (0, 2), facing -x.
  const Pose2 r = Localiser::rotate_about({1.0, 2.0, std::numbers::pi / 2}, {1.0, 3.0, std::numbers::pi / 2},
                                          std::numbers::pi / 2);
  EXPECT_NEAR(r.x_m, 0.0, 1e-12);
  EXPECT_NEAR(r.y_m, 2.0, 1e-12);
  EXPECT_NEAR(std::abs(r.yaw_rad), std::numbers::pi, 1e-12);
  // Small angle: goal (1.2, 0) from the robot at (1, 0) by -0.1 rad.
  const Pose2 s = Localiser::rotate_about({1.0, 0.0, 0.0}, {1.2, 0.0, 0.0}, -0.1);
  EXPECT_NEAR(s.x_m, 1.0 + 0.2 * std::cos(0.1), 1e-12);
  EXPECT_NEAR(s.y_m, -0.2 * std::sin(0.1), 1e-12);
  EXPECT_NEAR(s.yaw_rad, -0.1, 1e-12);
}

TEST(Formulas, ScalingOfTheRobotToGoalVector) {
  // |T| = 5: a shift of -1 scales by 4/5; the heading stays.
  const Pose2 g = Localiser::scale_towards({0.0, 0.0, 1.0}, {3.0, 4.0, 0.5}, -1.0);
  EXPECT_NEAR(g.x_m, 2.4, 1e-12);
  EXPECT_NEAR(g.y_m, 3.2, 1e-12);
  EXPECT_EQ(g.yaw_rad, 0.5);
  const Pose2 far = Localiser::scale_towards({1.0, 1.0, 0.0}, {1.0, 3.0, 0.0}, 0.5);
  EXPECT_NEAR(far.y_m, 3.5, 1e-12);
  const Pose2 past = Localiser::scale_towards({1.0, 1.0, 0.0}, {1.0, 3.0, 0.0}, -7.0);  // never behind the robot
  EXPECT_NEAR(past.x_m, 1.0, 1e-12);
  EXPECT_NEAR(past.y_m, 1.0, 1e-12);
}

TEST(Formulas, AlongPathOffsetOnScoresAndRawRho) {
  const std::vector<double> offsets{-1, 0, 1, 2};
  double drho = 0.0;
  // Scores: hat = {0, 0.2, 0.6, 0}; mean offset (0 * 0.2 + 1 * 0.6) / 0.8 = 0.75; minus u = 0.5.
  ASSERT_TRUE(Localiser::along_path_offset(offsets, std::vector<double>{0.2, 0.5, 0.9, 0.1}, 0.3, 0.5, drho));
  EXPECT_NEAR(drho, 0.25, 1e-12);
  // Raw rho with rho_bar = 200: hat = {0, 100, 300, 0}: the same 0.75.
  ASSERT_TRUE(Localiser::along_path_offset(offsets, std::vector<double>{100, 300, 500, 50}, 200.0, 0.0, drho));
  EXPECT_NEAR(drho, 0.75, 1e-12);
  // Equal weights on -1 and 2: mean 0.5.
  ASSERT_TRUE(Localiser::along_path_offset(offsets, std::vector<double>{0.4, 0.1, 0.1, 0.4}, 0.1, 0.0, drho));
  EXPECT_NEAR(drho, 0.5, 1e-12);
  // Nothing above the threshold: no along-path correction.
  EXPECT_FALSE(Localiser::along_path_offset(offsets, std::vector<double>{0.1, 0.2, 0.3, 0.1}, 0.3, 0.5, drho));
}

TEST(Config, Validation) {
  EXPECT_TRUE(validate(LocaliserConfig{}).has_value());
  LocaliserConfig c;
  c.search_half_width = 0;
  EXPECT_FALSE(validate(c).has_value());
  c = {};
  c.rho_bar = 5.0;  // fine on raw rho, not on the score
  EXPECT_FALSE(validate(c).has_value());
  c.threshold_on = AlongPathThreshold::raw;
  EXPECT_TRUE(validate(c).has_value());
  EXPECT_FALSE(Localiser::make({}, LocaliserConfig{}).has_value());
}

TEST(Localiser, OneCorrectionByHand) {
  Localiser l = make(straight(20));
  start_at(l, 5, {1.0, 0.0, 0.0});
  ASSERT_EQ(l.goal().index, 6u);
  // The base moved on to x = 1.05: its camera is 0.05 m past where it was at goal k-1 (the
  // camera positions of goals 5 and 6 are 1.05 and 1.25): u = 0.05 / 0.2 = 0.25.
  // theta_5 = 0.1, theta_6 = 0.3: dtheta = 0.75 * 0.1 + 0.25 * 0.3 = 0.15.
  // Scores 0.5 (node 5), 0.3 (node 6), 0.05 elsewhere, rho_bar 0.1 on scores: hat 0.4, 0.2, offsets
  // 0 and 1: mean 1/3, drho = 1/3 - 1/4 = 1/12.
  const auto m = matches_for(l, 0.05, {{5, cm(0.5, 0.1)}, {6, cm(0.3, 0.3)}});
  EXPECT_EQ(l.update({1.05, 0.0, 0.0}, 50'000, m), LocaliserState::repeating);
  const Correction& c = l.last_correction();
  ASSERT_TRUE(c.applied);
  EXPECT_NEAR(c.u, 0.25, 1e-12);
  EXPECT_NEAR(c.dtheta_rad, 0.15, 1e-12);
  EXPECT_NEAR(c.drho, 1.0 / 12.0, 1e-12);
  EXPECT_NEAR(c.dt_s, 0.05, 1e-12);
  EXPECT_NEAR(c.rotation_rad, -kK_theta * 0.15 * 0.05, 1e-15);
  EXPECT_NEAR(c.shift_m, -kK_rho * (1.0 / 12.0) * 0.2 * 0.05, 1e-15);
  EXPECT_EQ(c.best_node, 5u);
  const double a = c.rotation_rad, d = 0.15 + c.shift_m;  // the base is 0.15 m from goal 6
  EXPECT_NEAR(l.goal().T_odom_goal.x_m, 1.05 + d * std::cos(a), 1e-12);
  EXPECT_NEAR(l.goal().T_odom_goal.y_m, d * std::sin(a), 1e-12);
  EXPECT_NEAR(l.goal().T_odom_goal.yaw_rad, a, 1e-12);
}

TEST(Localiser, NoAlongPathCorrectionWhileTheGoalIsOffToTheSide) {
  // The scores of OneCorrectionByHand (drho = 1/12 there); goal 6 at (1.2, 0).
  {  // the goal 8 degrees off the heading: Eq. 9 applies
    Localiser l = make(straight(20));
    start_at(l, 5, {1.0, 0.0, 0.0});
    l.update({1.05, 0.02, 0.0}, 50'000, matches_for(l, 0.05, {{5, cm(0.5, 0.1)}, {6, cm(0.3, 0.3)}}));
    ASSERT_TRUE(l.last_correction().applied);
    EXPECT_NE(l.last_correction().shift_m, 0.0);
  }
  {  // the goal 45 degrees to the right: the lateral correction applies, Eq. 9 does not
    Localiser l = make(straight(20));
    start_at(l, 5, {1.0, 0.0, 0.0});
    l.update({1.05, 0.15, 0.0}, 50'000, matches_for(l, 0.05, {{5, cm(0.5, 0.1)}, {6, cm(0.3, 0.3)}}));
    const Correction& c = l.last_correction();
    ASSERT_TRUE(c.applied);
    EXPECT_NE(c.rotation_rad, 0.0);
    EXPECT_EQ(c.shift_m, 0.0);
    EXPECT_EQ(c.drho, 0.0);
  }
}

TEST(Localiser, NoAlongPathCorrectionTowardsTheEndOfTheRoute) {
  // Goal 9 is the last node of an open route: a stop goal. Matches that put the robot behind
  // (node 7 best) would push the goal on; it stays where it is, the lateral correction applies.
  Localiser l = make(straight(10));
  start_at(l, 8, {1.6, 0.0, 0.0});
  ASSERT_EQ(l.goal().index, 9u);
  ASSERT_TRUE(l.goal().stop);
  const double x_before = l.goal().T_odom_goal.x_m;
  l.update({1.65, 0.0, 0.0}, 50'000, matches_for(l, 0.05, {{7, cm(0.6, 0.1)}, {8, cm(0.3, 0.1)}, {9, cm(0.2, 0.1)}}));
  const Correction& c = l.last_correction();
  ASSERT_TRUE(c.applied);
  EXPECT_NE(c.rotation_rad, 0.0);
  EXPECT_EQ(c.shift_m, 0.0);
  EXPECT_NEAR(std::hypot(l.goal().T_odom_goal.x_m - 1.65, l.goal().T_odom_goal.y_m), x_before - 1.65, 1e-12);
}

TEST(Localiser, OneGoalIsPushedAtMostOneNodeSpacing) {
  // Frames that keep putting the robot two nodes behind (node 3 best while the goal is 6) push the
  // goal further away. With a large gain the first push would take the goal to 2 steps ahead of
  // the robot (0.4 m); one goal is pushed 1 node spacing (0.2 m) in all, so it stops 0.35 m ahead.
  LocaliserConfig c = test_config();
  c.g_rho = 1.0;
  Localiser l = make(straight(20), c);
  start_at(l, 5, {1.0, 0.0, 0.0});
  ASSERT_EQ(l.goal().index, 6u);
  // Nodes k-1 and k above min_score (the correction applies), node 3 far better.
  const auto behind = [&] {
    return matches_for(l, 0.05, {{3, cm(0.6)}, {static_cast<std::uint32_t>(l.goal().index - 1), cm(0.15)},
                                 {static_cast<std::uint32_t>(l.goal().index), cm(0.15)}});
  };
  l.update({1.05, 0.0, 0.0}, 50'000, behind());
  EXPECT_NEAR(l.last_correction().shift_m, 0.2, 1e-12);
  EXPECT_NEAR(l.goal().T_odom_goal.x_m, 1.4, 1e-12);
  for (TimeUs t = 100'000; t <= 500'000; t += 50'000) {
    l.update({1.05, 0.0, 0.0}, t, behind());
    EXPECT_LT(l.last_correction().drho, 0.0);
    EXPECT_EQ(l.last_correction().shift_m, 0.0) << "t = " << t;
  }
  EXPECT_NEAR(l.goal().T_odom_goal.x_m, 1.4, 1e-12);
  // The next goal may be pushed again, by as much.
  l.advance(l.goal().T_odom_goal);
  ASSERT_EQ(l.goal().index, 7u);
  const double x7 = l.goal().T_odom_goal.x_m;
  l.update(l.previous_goal(), 600'000, behind());
  EXPECT_GT(l.last_correction().shift_m, 0.0);
  EXPECT_LE(l.goal().T_odom_goal.x_m - x7, 0.2 + 1e-12);

  // Pulling the goal back (frames put the robot ahead: node 9 best) is not bounded by it.
  Localiser back = make(straight(20), c);
  start_at(back, 5, {1.0, 0.0, 0.0});
  back.update({1.05, 0.0, 0.0}, 50'000, matches_for(back, 0.05, {{9, cm(0.6)}, {5, cm(0.15)}, {6, cm(0.15)}}));
  EXPECT_GT(back.last_correction().drho, 0.0);
  EXPECT_LT(back.last_correction().shift_m, -0.1);
}

TEST(Localiser, RawRhoThreshold) {
  LocaliserConfig cfg = test_config();
  cfg.threshold_on = AlongPathThreshold::raw;
  cfg.rho_bar = 1000.0;
  Localiser l = make(straight(20), cfg);
  start_at(l, 5, {1.0, 0.0, 0.0});
  // Only node 7 (offset 2) passes rho_bar: drho = 2 - 0.25 (u = 0.25 at x = 1.05).
  const auto m = matches_for(l, 0.05, {{5, cm(0.5, 0.0, 900.0)}, {6, cm(0.3, 0.0, 800.0)}, {7, cm(0.2, 0.0, 1500.0)}});
  l.update({1.05, 0.0, 0.0}, 10'000, m);
  ASSERT_TRUE(l.last_correction().applied);
  EXPECT_NEAR(l.last_correction().drho, 1.75, 1e-12);
}

// Corrections from a constant offset over one second at `rate_hz`: the total rotation and the goal.
Pose2 one_second_at(double rate_hz, double& total_rad) {
  Localiser l = make(straight(20));
  start_at(l, 5, {1.0, 0.0, 0.0});
  total_rad = 0.0;
  const int n = static_cast<int>(rate_hz);
  for (int i = 1; i <= n; ++i) {
    const auto m = matches_for(l, 0.05, {{5, cm(0.5, 0.1)}, {6, cm(0.5, 0.1)}});
    l.update({1.0, 0.0, 0.0}, from_seconds(i / rate_hz), m);
    EXPECT_TRUE(l.last_correction().applied);
    total_rad += l.last_correction().rotation_rad;
  }
  return l.goal().T_odom_goal;
}

TEST(Localiser, GainsPerSecondDoNotDependOnTheFrameRate) {
  double slow = 0.0, fast = 0.0;
  const Pose2 a = one_second_at(100.0, slow), b = one_second_at(1000.0, fast);
  // k * dtheta * 1 s = the paper's 300 corrections of g * dtheta.
  EXPECT_NEAR(slow, -kK_theta * 0.1, 1e-12);
  EXPECT_NEAR(fast, -kK_theta * 0.1, 1e-12);
  EXPECT_NEAR(slow, -300 * 1.5e-3 * 0.1, 1e-12);
  EXPECT_NEAR(a.x_m, b.x_m, 1e-9);
  EXPECT_NEAR(a.y_m, b.y_m, 1e-9);
  EXPECT_NEAR(a.yaw_rad, b.yaw_rad, 1e-12);
}

TEST(Localiser, LongGapsAreClampedToMaxDt) {
  Localiser l = make(straight(20));
  start_at(l, 5, {1.0, 0.0, 0.0});
  l.update({1.0, 0.0, 0.0}, 5'000'000, matches_for(l, 0.05, {{5, cm(0.5, 0.1)}, {6, cm(0.5, 0.1)}}));
  EXPECT_NEAR(l.last_correction().dt_s, 0.1, 1e-12);
}

TEST(Localiser, NoCorrectionAtLowScoreTurningNodesOrOutsideTheSegment) {
  {  // low score: the best of nodes k-1, k is below min_score
    Localiser l = make(straight(20));
    start_at(l, 5, {1.0, 0.0, 0.0});
    l.update({1.0, 0.0, 0.0}, 10'000, matches_for(l, 0.05, {{5, cm(0.09, 0.1)}, {6, cm(0.08, 0.1)}, {8, cm(0.9)}}));
    EXPECT_FALSE(l.last_correction().applied);
    EXPECT_NEAR(l.goal().T_odom_goal.y_m, 0.0, 0.0);
  }
  {  // turning node (without the turn correction: the paper's rule)
    LocaliserConfig cfg = test_config();
    cfg.turn_correction = false;
    Localiser l = make(straight(20, {6}), cfg);
    start_at(l, 5, {1.0, 0.0, 0.0});
    ASSERT_TRUE(l.goal().stop);
    l.update({1.0, 0.0, 0.0}, 10'000, matches_for(l, 0.5, {{5, cm(0.5, 0.1)}, {6, cm(0.5, 0.1)}}));
    EXPECT_FALSE(l.last_correction().applied);
  }
  {  // u < 0: camera behind where it was at goal k-1
    Localiser l = make(straight(20));
    start_at(l, 5, {1.0, 0.0, 0.0});
    l.update({0.95, 0.0, 0.0}, 10'000, matches_for(l, 0.5, {{5, cm(0.5, 0.1)}, {6, cm(0.5, 0.1)}}));
    EXPECT_NEAR(l.last_correction().u, -0.25, 1e-12);
    EXPECT_FALSE(l.last_correction().applied);
  }
  {  // u > 1: camera past where it was at goal k (the goal then advances)
    Localiser l = make(straight(20));
    start_at(l, 5, {1.0, 0.0, 0.0});
    l.update({1.25, 0.0, 0.0}, 10'000, matches_for(l, 0.5, {{5, cm(0.5, 0.1)}, {6, cm(0.5, 0.1)}}));
    EXPECT_NEAR(l.last_correction().u, 1.25, 1e-12);
    EXPECT_FALSE(l.last_correction().applied);
    EXPECT_EQ(l.goal().index, 7u);
  }
  {  // wrong number of matches: skipped
    Localiser l = make(straight(20));
    start_at(l, 5, {1.0, 0.0, 0.0});
    std::vector<CandidateMatch> two(2, cm(0.9, 0.1));
    l.update({1.0, 0.0, 0.0}, 10'000, two);
    EXPECT_FALSE(l.last_correction().applied);
  }
}

std::vector<std::uint32_t> window_of(const Localiser& l) { return {l.window().begin(), l.window().end()}; }

TEST(Localiser, WindowClampedAtBothEnds) {
  Localiser l = make(straight(20));
  start_at(l, 0, {});
  EXPECT_EQ(l.goal().index, 1u);
  EXPECT_EQ(window_of(l), (std::vector<std::uint32_t>{0, 1, 2, 3, 4, 5}));
  start_at(l, 10, {});
  EXPECT_EQ(window_of(l), (std::vector<std::uint32_t>{7, 8, 9, 10, 11, 12, 13, 14, 15}));
  start_at(l, 17, {});
  EXPECT_EQ(window_of(l), (std::vector<std::uint32_t>{14, 15, 16, 17, 18, 19}));
}

TEST(Localiser, GoalChainAdvancesWithinTheLookahead) {
  Localiser l = make(straight(20));
  // Odometry frame unrelated to the teach's: the chain is built from increments.
  start_at(l, 5, {10.0, 5.0, std::numbers::pi / 2});
  EXPECT_NEAR(l.goal().T_odom_goal.x_m, 10.0, 1e-12);
  EXPECT_NEAR(l.goal().T_odom_goal.y_m, 5.2, 1e-12);
  EXPECT_FALSE(l.goal().stop);
  EXPECT_EQ(l.advance({10.0, 5.06, std::numbers::pi / 2}), LocaliserState::repeating);  // 0.14 m > 0.13 m
  EXPECT_EQ(l.goal().index, 6u);
  l.advance({10.0, 5.08, std::numbers::pi / 2 + 6.0 * kDeg});  // close enough, heading off by 6 deg
  EXPECT_EQ(l.goal().index, 6u);
  l.advance({10.0, 5.08, std::numbers::pi / 2 + 4.0 * kDeg});
  EXPECT_EQ(l.goal().index, 7u);
  EXPECT_NEAR(l.previous_goal().y_m, 5.2, 1e-12);
  EXPECT_NEAR(l.goal().T_odom_goal.x_m, 10.0, 1e-12);
  EXPECT_NEAR(l.goal().T_odom_goal.y_m, 5.4, 1e-12);
  EXPECT_EQ(window_of(l), (std::vector<std::uint32_t>{3, 4, 5, 6, 7, 8, 9, 10, 11}));
}

// Dall'Osto's virtual waypoint (localiser.py, publish_goal): the controller drives to the point
// waypoint_ahead_m beyond a non-stop goal along its heading, and the goal is reached within the
// lookahead of that point, so the robot advances it about at the goal itself. Stop goals and the
// end have none.
TEST(Localiser, AVirtualWaypointAheadOfNonStopGoals) {
  LocaliserConfig c = test_config();
  c.waypoint_ahead_m = 0.39;
  c.lookahead_fraction = 0.39 / c.goal_spacing_m;
  Localiser l = make(straight(20, {9}), c);
  start_at(l, 5, {1.0, 0.0, 0.0});
  ASSERT_EQ(l.goal().index, 6u);  // at x = 1.2
  EXPECT_NEAR(l.target().x_m, 1.59, 1e-12);
  EXPECT_NEAR(l.target().y_m, 0.0, 1e-12);
  l.advance({1.19, 0.0, 0.0});  // 0.40 m from the waypoint: not yet
  EXPECT_EQ(l.goal().index, 6u);
  l.advance({1.21, 0.0, 0.0});  // 0.38 m
  EXPECT_EQ(l.goal().index, 7u);
  EXPECT_NEAR(l.target().x_m, 1.79, 1e-12);
  l.advance({1.41, 0.0, 0.0});
  l.advance({1.61, 0.0, 0.0});
  ASSERT_EQ(l.goal().index, 9u);  // a turning goal: driven to itself
  EXPECT_TRUE(l.goal().stop);
  EXPECT_NEAR(l.target().x_m, l.goal().T_odom_goal.x_m, 1e-12);
  EXPECT_NEAR(l.target().yaw_rad, l.goal().T_odom_goal.yaw_rad, 1e-12);
  // Without it the target is the goal and the goal is reached within the lookahead of itself.
  Localiser plain = make(straight(20));
  start_at(plain, 5, {1.0, 0.0, 0.0});
  EXPECT_NEAR(plain.target().x_m, plain.goal().T_odom_goal.x_m, 1e-12);
}

// Our addition: a goal the base drove past counts as reached whatever the heading. Off (the
// paper's goal chain, `repeat.driven_past: false`), only the lookahead and the heading count.
TEST(Localiser, ADrivenPastGoalIsReachedOnlyWithTheRule) {
  for (bool rule : {true, false}) {
    LocaliserConfig c = test_config();
    c.driven_past = rule;
    Localiser l = make(straight(20), c);
    start_at(l, 5, {1.0, 0.0, 0.0});
    ASSERT_EQ(l.goal().index, 6u);  // at x = 1.2
    l.advance({1.25, 0.01, 8.0 * kDeg});  // 0.05 m beyond it, heading 8 deg off: not within the tolerance
    EXPECT_EQ(l.goal().index, rule ? 7u : 6u) << "driven_past " << rule;
  }
}

TEST(Localiser, TurningGoalsAreReachedAtThePose) {
  Localiser l = make(straight(20, {6, 7}));
  start_at(l, 5, {1.0, 0.0, 0.0});
  ASSERT_TRUE(l.goal().stop);
  EXPECT_NEAR(l.goal().T_odom_goal.yaw_rad, 15.0 * kDeg, 1e-12);
  l.advance({1.0, 0.0, 8.0 * kDeg});  // at the position, heading 7 deg short
  EXPECT_EQ(l.goal().index, 6u);
  l.advance({1.0, 0.0, 11.0 * kDeg});
  EXPECT_EQ(l.goal().index, 7u);
  EXPECT_NEAR(l.goal().T_odom_goal.yaw_rad, 30.0 * kDeg, 1e-12);
  l.advance({1.11, 0.0, 30.0 * kDeg});  // heading right but 0.11 m away: no lookahead for turning goals
  EXPECT_EQ(l.goal().index, 7u);
  l.advance({1.05, 0.0, 30.0 * kDeg});
  EXPECT_EQ(l.goal().index, 8u);
  EXPECT_FALSE(l.goal().stop);
}

TEST(Localiser, StartRefusesANodeOutsideTheMap) {
  Localiser l = make(straight(10));
  auto bad = l.start(10, {}, 0);
  ASSERT_FALSE(bad.has_value());
  EXPECT_NE(bad.error().message.find("node 10"), std::string::npos) << bad.error().message;
  EXPECT_EQ(l.state(), LocaliserState::idle);
  ASSERT_TRUE(l.start(3, {}, 0));
  EXPECT_EQ(l.state(), LocaliserState::repeating);
  EXPECT_EQ(l.goal().index, 4u);
}

TEST(Localiser, LostAfterTheDistanceAndResumeInAWindow) {
  Localiser l = make(straight(100));
  start_at(l, 10, {2.0, 0.0, 0.0});
  // Weak matches (0.05 < lost_score 0.08) while driving 0.1 m per frame.
  double x = 2.0;
  for (int i = 1; i <= 9; ++i) {
    x += 0.1;
    EXPECT_EQ(l.update({x, 0.0, 0.0}, i * 100'000, matches_for(l, 0.05)), LocaliserState::repeating) << i;
  }
  // A good frame resets the distance.
  l.update({x, 0.0, 0.0}, 1'000'000, matches_for(l, 0.5));
  for (int i = 1; i <= 9; ++i) {
    x += 0.1;
    EXPECT_EQ(l.update({x, 0.0, 0.0}, 1'000'000 + i * 100'000, matches_for(l, 0.05)), LocaliserState::repeating);
  }
  x += 0.1;
  EXPECT_EQ(l.update({x, 0.0, 0.0}, 2'000'000, matches_for(l, 0.05)), LocaliserState::lost);
  // Lost: further frames change nothing.
  EXPECT_EQ(l.update({x + 1.0, 0.0, 0.0}, 2'100'000, matches_for(l, 0.5)), LocaliserState::lost);
  // Resume: localise in a window of +-20 nodes around the last goal.
  const std::size_t k = l.goal().index;
  const auto cand = l.relocalise_candidates();
  ASSERT_EQ(cand.size(), 41u);
  EXPECT_EQ(cand.front(), k - 20);
  EXPECT_EQ(cand.back(), k + 20);
  // Global localisation over that window found the robot at node k + 5.
  ASSERT_TRUE(l.start(cand[25], {x, 0.0, 0.0}, 2'200'000));
  EXPECT_EQ(l.goal().index, k + 6);
  EXPECT_EQ(l.state(), LocaliserState::repeating);
}

TEST(Localiser, FinishesAtTheEndOfTheRoute) {
  Localiser l = make(straight(10));
  start_at(l, 8, {1.6, 0.0, 0.0});
  EXPECT_EQ(l.goal().index, 9u);
  EXPECT_TRUE(l.goal().stop);                                           // the last goal is driven to
  EXPECT_EQ(l.advance({1.68, 0.0, 0.0}), LocaliserState::repeating);    // 0.12 m: no lookahead at the end
  EXPECT_EQ(l.advance({1.75, 0.0, 0.0}), LocaliserState::finished);
  start_at(l, 9, {});
  EXPECT_EQ(l.state(), LocaliserState::finished);
}

TEST(Localiser, CircularRoutesWrap) {
  // Twelve nodes on a circle of radius 1 (a closed route); every increment is the same.
  std::vector<MapNode> nodes;
  for (std::uint32_t i = 0; i < 12; ++i) {
    const double a = 2.0 * std::numbers::pi * i / 12.0;
    nodes.push_back({i, i * 100'000, {std::cos(a), std::sin(a), wrap_angle(a + std::numbers::pi / 2)}, NodeKind::normal});
  }
  LocaliserConfig cfg = test_config();
  cfg.circular = true;
  Localiser l = make(nodes, cfg);
  const Pose2 start{5.0, -1.0, 0.3};
  start_at(l, 11, start);
  EXPECT_EQ(l.goal().index, 0u);
  EXPECT_FALSE(l.goal().stop);
  const Pose2 want = start * (nodes[0].T_odom_base.inverse() * nodes[1].T_odom_base);
  EXPECT_NEAR(l.goal().T_odom_goal.x_m, want.x_m, 1e-12);
  EXPECT_NEAR(l.goal().T_odom_goal.y_m, want.y_m, 1e-12);
  EXPECT_NEAR(l.goal().T_odom_goal.yaw_rad, want.yaw_rad, 1e-12);
  EXPECT_EQ(window_of(l), (std::vector<std::uint32_t>{8, 9, 10, 11, 0, 1, 2, 3, 4}));
  // The wrapped window's k-1 is node 11: its theta drives the lateral correction (u ~ 0 just
  // after the start).
  const auto m = matches_for(l, 0.05, {{11, cm(0.5, 0.2)}, {0, cm(0.5, 0.0)}});
  l.update(start * Pose2{0.02, 0.0, 0.0}, 10'000, m);
  ASSERT_TRUE(l.last_correction().applied);
  const double u = l.last_correction().u;
  EXPECT_GT(u, 0.0);
  EXPECT_LT(u, 0.2);
  EXPECT_NEAR(l.last_correction().dtheta_rad, (1.0 - u) * 0.2, 1e-12);
  // Driving on, node 0 is followed by node 1, not the end (the goal itself as the pose: aliasing is fine).
  l.advance(l.goal().T_odom_goal);
  EXPECT_EQ(l.goal().index, 1u);
  EXPECT_EQ(l.state(), LocaliserState::repeating);
}

TEST(Localiser, ClosingStepAndEndOfACircularRoute) {
  // A 12-node circle whose taught odometry drifted: the last node sits 0.5 m off where the loop
  // closes. set_closure() gives the true step, set_end() ends the last lap.
  std::vector<MapNode> nodes;
  for (std::uint32_t i = 0; i < 12; ++i) {
    const double a = 2.0 * std::numbers::pi * i / 12.0;
    nodes.push_back({i, i * 100'000, {std::cos(a), std::sin(a), wrap_angle(a + std::numbers::pi / 2)}, NodeKind::normal});
  }
  const Pose2 true_step = nodes[11].T_odom_base.inverse() * nodes[0].T_odom_base;
  nodes[11].T_odom_base.x_m += 0.5;
  LocaliserConfig cfg = test_config();
  Localiser open = make(nodes, cfg);
  EXPECT_FALSE(open.set_closure(true_step));
  EXPECT_FALSE(open.set_end(11));
  cfg.circular = true;
  Localiser l = make(nodes, cfg);
  ASSERT_TRUE(l.set_closure(true_step));
  EXPECT_FALSE(l.set_end(12));
  const Pose2 start{5.0, -1.0, 0.3};
  start_at(l, 10, start);
  ASSERT_EQ(l.goal().index, 11u);
  EXPECT_FALSE(l.goal().stop);
  const Pose2 at11 = l.goal().T_odom_goal;
  l.advance(at11);  // reached: node 0 follows by the closing step, not by the drifted odometry
  ASSERT_EQ(l.goal().index, 0u);
  const Pose2 want = at11 * true_step;
  EXPECT_NEAR(l.goal().T_odom_goal.x_m, want.x_m, 1e-12);
  EXPECT_NEAR(l.goal().T_odom_goal.y_m, want.y_m, 1e-12);
  EXPECT_NEAR(l.goal().T_odom_goal.yaw_rad, want.yaw_rad, 1e-12);
  // Round again to node 11, now the end: a stop goal, and reaching it finishes.
  for (std::size_t k = 1; k <= 11; ++k) {
    l.advance(l.goal().T_odom_goal);
    ASSERT_EQ(l.goal().index, k);
    if (k == 5) {
      ASSERT_TRUE(l.set_end(11));
      EXPECT_EQ(l.end(), std::optional<std::size_t>(11));
    }
  }
  EXPECT_TRUE(l.goal().stop);
  EXPECT_EQ(l.advance(l.goal().T_odom_goal), LocaliserState::finished);
  // Setting the end while driving to it makes the current goal a stop goal at once.
  Localiser m = make(nodes, cfg);
  start_at(m, 3, start);
  ASSERT_EQ(m.goal().index, 4u);
  EXPECT_FALSE(m.goal().stop);
  ASSERT_TRUE(m.set_end(4));
  EXPECT_TRUE(m.goal().stop);
  ASSERT_TRUE(m.set_end(std::nullopt));
  EXPECT_FALSE(m.goal().stop);
}

TEST(Localiser, TurnCorrectionByHand) {
  // Node 6 is a turning node: the same place as node 5, turned 15 degrees left.
  LocaliserConfig cfg = test_config();
  cfg.turn_correction = true;
  Localiser l = make(straight(20, {6}), cfg);
  start_at(l, 5, {1.0, 0.0, 0.0});
  ASSERT_TRUE(l.goal().stop);
  const double goal_yaw = l.goal().T_odom_goal.yaw_rad;
  ASSERT_NEAR(goal_yaw, 15.0 * kDeg, 1e-12);
  // Odometry: the robot has turned 10 degrees (5 to go). The goal node's frame says the robot is
  // 8 degrees right of the taught heading (theta = -8 deg): it has really turned 7 degrees, so
  // odometry over-reports the turn by 3 degrees and the goal must turn 3 degrees further left.
  const Pose2 pose{1.0, 0.0, 10.0 * kDeg};
  l.update(pose, 100'000, matches_for(l, 0.05, {{5, cm(0.5, 0.0)}, {6, cm(0.5, -8.0 * kDeg)}}));
  const Correction& c = l.last_correction();
  ASSERT_TRUE(c.applied);
  EXPECT_TRUE(c.turning);
  EXPECT_NEAR(c.dtheta_rad, -8.0 * kDeg - (-5.0 * kDeg), 1e-12);  // err = theta - (yaw - goal yaw)
  EXPECT_NEAR(c.dt_s, 0.1, 1e-12);
  EXPECT_NEAR(c.rotation_rad, -kK_theta * (-3.0 * kDeg) * 0.1, 1e-15);
  EXPECT_NEAR(l.goal().T_odom_goal.yaw_rad, goal_yaw + c.rotation_rad, 1e-12);
  EXPECT_NEAR(l.goal().T_odom_goal.x_m, 1.0, 1e-12);  // only the heading changes
  EXPECT_NEAR(l.goal().T_odom_goal.y_m, 0.0, 1e-12);
  // Away from the turning goal nothing is corrected.
  Localiser far = make(straight(20, {6}), cfg);
  start_at(far, 5, {1.0, 0.0, 0.0});
  far.update({0.8, 0.0, 10.0 * kDeg}, 100'000, matches_for(far, 0.05, {{5, cm(0.5, 0.0)}, {6, cm(0.5, -8.0 * kDeg)}}));
  EXPECT_FALSE(far.last_correction().applied);
}

}  // namespace
}  // namespace evtr
