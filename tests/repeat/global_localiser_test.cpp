// Global localisation by creeping: hypotheses over synthetic match scores with a known answer.

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include <fmt/format.h>

#include "evtr/repeat/global_localiser.hpp"

namespace evtr {
namespace {

// A straight route along x, one node per 0.2 m, heading 0.
std::vector<MapNode> line(std::size_t n) {
  std::vector<MapNode> v(n);
  for (std::size_t i = 0; i < n; ++i) v[i] = {static_cast<std::uint32_t>(i), 0, {0.2 * static_cast<double>(i), 0.0, 0.0}, NodeKind::normal};
  return v;
}

// The matches of the nodes `g` asks for at `pose`, taken from a whole-map frame `all`.
std::vector<CandidateMatch> pick(GlobalLocaliser& g, const Pose2& pose, const std::vector<CandidateMatch>& all) {
  std::vector<CandidateMatch> m;
  for (std::uint32_t node : g.nodes_for(pose)) m.push_back(all[node]);
  return m;
}

std::vector<std::uint32_t> nodes(std::size_t n) {
  std::vector<std::uint32_t> v(n);
  for (std::size_t i = 0; i < n; ++i) v[i] = static_cast<std::uint32_t>(i);
  return v;
}

// A frame taken at route node `at`: `peak` against that node, `alias` against node at + alias_shift
// (a repeating wall), `floor` elsewhere.
std::vector<CandidateMatch> frame_at(std::size_t n, std::size_t at, double peak, double floor, long alias_shift = 0,
                                     double alias = 0.0) {
  std::vector<CandidateMatch> m(n);
  for (std::size_t i = 0; i < n; ++i) m[i].score = floor;
  if (at < n) m[at].score = peak;
  const long a = static_cast<long>(at) + alias_shift;
  if (alias_shift != 0 && a >= 0 && a < static_cast<long>(n)) m[static_cast<std::size_t>(a)].score = alias;
  return m;
}

GlobalLocaliserConfig config() {
  GlobalLocaliserConfig c;
  c.node_spacing_m = 0.2;
  c.step_m = 0.019;  // every 2 cm step of the tests below is scored
  c.min_creep_m = 0.3;
  c.min_score = 0.3;
  c.margin = 0.02;
  return c;
}

// Creeps from route node `start` (x = 0.2 m per node) in steps of 2 cm, feeding one frame per step.
GlobalFix creep(GlobalLocaliser& g, std::size_t n, std::size_t start, double distance_m, double peak, double floor,
                long alias_shift = 0, double alias = 0.0) {
  GlobalFix last;
  for (int i = 0; i * 0.02 <= distance_m + 1e-9; ++i) {
    const double s = i * 0.02;
    const Pose2 pose{s, 0.0, 0.0};
    if (!g.wants(pose)) continue;
    const auto at = start + static_cast<std::size_t>(std::llround(s / 0.2));
    auto f = g.add(pose, pick(g, pose, frame_at(n, at, peak, floor, alias_shift, alias)));
    EXPECT_TRUE(f) << f.error().message;
    last = *f;
    if (last.status == FixStatus::localised) break;
  }
  return last;
}

TEST(GlobalLocaliser, FindsTheStartNodeAfterTheMinimumCreep) {
  auto g = GlobalLocaliser::make(nodes(50), line(50), config());
  ASSERT_TRUE(g);
  const GlobalFix f = creep(*g, 50, 12, 2.0, 0.7, 0.2);
  EXPECT_EQ(f.status, FixStatus::localised);
  EXPECT_GE(f.crept_m, 0.3 - 1e-9);
  EXPECT_LT(f.crept_m, 0.34);
  // The node the robot is at now: the start plus the nodes crept.
  EXPECT_EQ(f.node, 12u + static_cast<std::size_t>(std::llround(f.crept_m / 0.2)));
  EXPECT_NEAR(f.score, 0.7, 1e-12);
  EXPECT_NEAR(f.margin, 0.5, 1e-12);
  EXPECT_GE(f.frames, 16);
  EXPECT_LE(f.frames, 17);
  EXPECT_NE(f.describe().find("started"), std::string::npos) << f.describe();
}

TEST(GlobalLocaliser, KeepsCreepingBeforeTheMinimumDistance) {
  auto g = GlobalLocaliser::make(nodes(50), line(50), config());
  ASSERT_TRUE(g);
  const GlobalFix f = creep(*g, 50, 5, 0.2, 0.9, 0.1);
  EXPECT_EQ(f.status, FixStatus::creeping);
  EXPECT_NE(f.describe().find("still creeping"), std::string::npos);
}

TEST(GlobalLocaliser, OnlyScoresOneFramePerStep) {
  auto g = GlobalLocaliser::make(nodes(10), line(10), config());
  ASSERT_TRUE(g);
  EXPECT_TRUE(g->wants({0.0, 0.0, 0.0}));
  ASSERT_TRUE(g->add({0.0, 0.0, 0.0}, pick(*g, {0.0, 0.0, 0.0}, frame_at(10, 0, 0.5, 0.1))));
  EXPECT_FALSE(g->wants({0.018, 0.0, 0.0}));
  EXPECT_TRUE(g->wants({0.0, 0.0191, 0.0}));  // distance, in any direction
  EXPECT_NEAR(g->crept_m({0.0, 0.03, 0.0}), 0.03, 1e-12);
  g->reset();
  EXPECT_EQ(g->last().frames, 0);
  EXPECT_EQ(g->crept_m({5.0, 0.0, 0.0}), 0.0);
}

TEST(GlobalLocaliser, RefusesAnAliasThatScoresAsWell) {
  // A wall that repeats every 24 nodes: the frame at node k looks as much like node k + 24.
  auto g = GlobalLocaliser::make(nodes(60), line(60), config());
  ASSERT_TRUE(g);
  const GlobalFix f = creep(*g, 60, 3, 2.0, 0.6, 0.2, 24, 0.595);
  EXPECT_EQ(f.status, FixStatus::not_distinct);
  EXPECT_LT(f.margin, 0.02);
  EXPECT_EQ(f.runner_up_node, f.node + 24);
  EXPECT_NE(f.describe().find("not distinct (margin"), std::string::npos) << f.describe();
  // A clearly weaker alias is no rival.
  auto h = GlobalLocaliser::make(nodes(60), line(60), config());
  ASSERT_TRUE(h);
  EXPECT_EQ(creep(*h, 60, 3, 2.0, 0.6, 0.2, 24, 0.5).status, FixStatus::localised);
}

TEST(GlobalLocaliser, AnEarlyMarginHoldsUntilTheEarlyCreepThenTheMargin) {
  // An alias 24 nodes on scores 0.03 below the truth on every frame: enough for a margin of
  // 0.025, not for an early margin of 0.04, which holds over the first metre.
  GlobalLocaliserConfig c = config();
  c.margin = 0.025;
  c.early_margin = 0.04;
  c.early_creep_m = 1.0;
  auto g = GlobalLocaliser::make(nodes(80), line(80), c);
  ASSERT_TRUE(g);
  EXPECT_NEAR(g->margin_at(0.99), 0.04, 1e-12);
  EXPECT_NEAR(g->margin_at(1.0), 0.025, 1e-12);
  EXPECT_NEAR(g->last().margin_needed, 0.04, 1e-12);
  const GlobalFix early = creep(*g, 80, 3, 0.98, 0.6, 0.2, 24, 0.57);
  EXPECT_EQ(early.status, FixStatus::not_distinct) << early.describe();
  EXPECT_NEAR(early.margin_needed, 0.04, 1e-12);
  EXPECT_NE(early.describe().find("< 0.040"), std::string::npos) << early.describe();
  g->reset();
  const GlobalFix f = creep(*g, 80, 3, 2.0, 0.6, 0.2, 24, 0.57);
  EXPECT_EQ(f.status, FixStatus::localised) << f.describe();
  EXPECT_GE(f.crept_m, 1.0 - 1e-9);
  EXPECT_LT(f.crept_m, 1.04);
  EXPECT_NEAR(f.margin_needed, 0.025, 1e-12);
  EXPECT_EQ(f.node, 3u + static_cast<std::size_t>(std::llround(f.crept_m / 0.2)));
  // Without an early phase the same frames start at the minimum creep.
  c.early_creep_m = 0.0;
  auto h = GlobalLocaliser::make(nodes(80), line(80), c);
  ASSERT_TRUE(h);
  const GlobalFix at_once = creep(*h, 80, 3, 2.0, 0.6, 0.2, 24, 0.57);
  EXPECT_EQ(at_once.status, FixStatus::localised);
  EXPECT_LT(at_once.crept_m, 0.34);
}

TEST(GlobalLocaliser, NeighboursAreNotRivals) {
  // The frame scores almost as well against the next nodes (it is between them): no refusal.
  auto g = GlobalLocaliser::make(nodes(40), line(40), config());
  ASSERT_TRUE(g);
  const GlobalFix f = creep(*g, 40, 10, 2.0, 0.6, 0.2, 2, 0.599);
  EXPECT_EQ(f.status, FixStatus::localised);
}

TEST(GlobalLocaliser, RefusesBelowTheMinimumScore) {
  auto g = GlobalLocaliser::make(nodes(40), line(40), config());
  ASSERT_TRUE(g);
  const GlobalFix f = creep(*g, 40, 10, 2.0, 0.25, 0.05);
  EXPECT_EQ(f.status, FixStatus::below_min_score);
  EXPECT_NE(f.describe().find("below global_min_score 0.30"), std::string::npos) << f.describe();
}

TEST(GlobalLocaliser, RefusesTheEndOfAnOpenRoute) {
  auto g = GlobalLocaliser::make(nodes(20), line(20), config());
  ASSERT_TRUE(g);
  const GlobalFix f = creep(*g, 20, 18, 0.6, 0.7, 0.1);
  EXPECT_EQ(f.status, FixStatus::end_of_route);
  EXPECT_EQ(f.node, 19u);
}

TEST(GlobalLocaliser, AWholeRouteSearchRefusesABestWithinAMetreOfAnOpenRoutesEnd) {
  GlobalLocaliserConfig e = config();
  e.end_of_route_m = GlobalLocaliser::kEndOfRouteM;
  // From node 40 of 50, 0.3 m of creeping puts the robot at node 41 or 42: 1.4 m or more from the last node.
  auto far = GlobalLocaliser::make(nodes(50), line(50), e);
  ASSERT_TRUE(far);
  EXPECT_EQ(creep(*far, 50, 40, 0.4, 0.7, 0.1).status, FixStatus::localised);
  // From node 44: node 45 or 46, within 1 m of it.
  auto g = GlobalLocaliser::make(nodes(50), line(50), e);
  ASSERT_TRUE(g);
  const GlobalFix f = creep(*g, 50, 44, 0.4, 0.7, 0.1);
  EXPECT_EQ(f.status, FixStatus::end_of_route);
  EXPECT_NE(f.describe().find("the end of the route"), std::string::npos) << f.describe();
  // Without it (a start prior the operator gave) only the last node is the end: a short route starts.
  auto local = GlobalLocaliser::make(nodes(50), line(50), config());
  ASSERT_TRUE(local);
  EXPECT_EQ(creep(*local, 50, 44, 0.4, 0.7, 0.1).status, FixStatus::localised);
  // A closed route has no end.
  GlobalLocaliserConfig c = e;
  c.circular = true;
  auto loop = GlobalLocaliser::make(nodes(50), line(50), c);
  ASSERT_TRUE(loop);
  EXPECT_EQ(creep(*loop, 50, 47, 0.4, 0.7, 0.1).status, FixStatus::localised);
}

TEST(GlobalLocaliser, WrapsAroundAClosedRoute) {
  GlobalLocaliserConfig c = config();
  c.circular = true;
  auto g = GlobalLocaliser::make(nodes(20), line(20), c);
  ASSERT_TRUE(g);
  // Starting at node 18 and creeping 0.6 m (3 nodes) on a loop: the robot is at node 1.
  GlobalFix last;
  for (int i = 0; i <= 30; ++i) {
    const double s = i * 0.02;
    const Pose2 pose{s, 0.0, 0.0};
    if (!g->wants(pose)) continue;
    const std::size_t at = (18 + static_cast<std::size_t>(std::llround(s / 0.2))) % 20;
    auto f = g->add(pose, pick(*g, pose, frame_at(20, at, 0.7, 0.1)));
    ASSERT_TRUE(f);
    last = *f;
    if (last.status == FixStatus::localised) break;
  }
  EXPECT_EQ(last.status, FixStatus::localised);
  EXPECT_EQ(last.node, (18 + static_cast<std::size_t>(std::llround(last.crept_m / 0.2))) % 20);
}

TEST(GlobalLocaliser, ASubsetOfNodesNamesMapNodes) {
  // Relocalisation: a window of nodes 30..40 of a 100-node map.
  std::vector<std::uint32_t> window;
  for (std::uint32_t i = 30; i <= 40; ++i) window.push_back(i);
  auto g = GlobalLocaliser::make(window, line(100), config());
  ASSERT_TRUE(g);
  GlobalFix last;
  for (int i = 0; i <= 50; ++i) {
    const double s = i * 0.02;
    const Pose2 pose{s, 0.0, 0.0};
    if (!g->wants(pose)) continue;
    const std::size_t crept = static_cast<std::size_t>(std::llround(s / 0.2));
    // Matched: the window shifted by the nodes crept (each hypothesis's node now).
    const auto want = g->nodes_for(pose);
    ASSERT_EQ(want.size(), window.size());
    EXPECT_EQ(want.front(), 30u + crept);
    std::vector<CandidateMatch> m(want.size());
    for (std::size_t k = 0; k < want.size(); ++k) m[k].score = want[k] == 32u + crept ? 0.6 : 0.1;
    auto f = g->add(pose, m);
    ASSERT_TRUE(f);
    last = *f;
    if (last.status == FixStatus::localised) break;
  }
  EXPECT_EQ(last.status, FixStatus::localised);
  EXPECT_EQ(last.node, 32u + static_cast<std::size_t>(std::llround(last.crept_m / 0.2)));
}

TEST(GlobalLocaliser, BadInputsAreErrors) {
  EXPECT_FALSE(GlobalLocaliser::make({}, line(10), config()));
  EXPECT_FALSE(GlobalLocaliser::make({3, 12}, line(10), config()));
  GlobalLocaliserConfig c = config();
  c.node_spacing_m = 0.0;
  auto bad = GlobalLocaliser::make(nodes(5), line(5), c);
  ASSERT_FALSE(bad);
  EXPECT_NE(bad.error().message.find("node_spacing_m"), std::string::npos);
  c = config();
  c.margin = -0.1;
  EXPECT_FALSE(GlobalLocaliser::make(nodes(5), line(5), c));
  c = config();
  c.end_of_route_m = -1.0;
  auto end = GlobalLocaliser::make(nodes(5), line(5), c);
  ASSERT_FALSE(end);
  EXPECT_NE(end.error().message.find("end_of_route_m"), std::string::npos);
  c = config();
  c.early_margin = 1.5;
  auto early = GlobalLocaliser::make(nodes(5), line(5), c);
  ASSERT_FALSE(early);
  EXPECT_NE(early.error().message.find("early_margin"), std::string::npos);
  c = config();
  c.early_creep_m = -0.5;
  auto early_m = GlobalLocaliser::make(nodes(5), line(5), c);
  ASSERT_FALSE(early_m);
  EXPECT_NE(early_m.error().message.find("early_creep_m"), std::string::npos);
  auto g = GlobalLocaliser::make(nodes(5), line(5), config());
  ASSERT_TRUE(g);
  auto unprepared = g->add({0.0, 0.0, 0.0}, frame_at(5, 0, 0.5, 0.1));
  ASSERT_FALSE(unprepared);
  EXPECT_NE(unprepared.error().message.find("needs nodes_for()"), std::string::npos);
  (void)g->nodes_for({0.0, 0.0, 0.0});
  auto wrong = g->add({0.0, 0.0, 0.0}, frame_at(4, 0, 0.5, 0.1));
  ASSERT_FALSE(wrong);
  EXPECT_NE(wrong.error().message.find("5 nodes to match but 4 matches"), std::string::npos);
}

TEST(GlobalLocaliser, AHypothesisInTheSamePlaceIsNoRival) {
  // The route comes back: nodes 24..39 lie 0.3 m beside nodes 0..15, heading the same way.
  auto route = line(40);
  for (std::size_t i = 24; i < 40; ++i) route[i].T_odom_base = {0.2 * static_cast<double>(i - 24), 0.3, 0.0};  // beside 0..15
  auto g = GlobalLocaliser::make(nodes(40), route, config());
  ASSERT_TRUE(g);
  // A frame at node k scores as well against node k + 24 (the same place): no rival, so it starts.
  const GlobalFix f = creep(*g, 40, 2, 2.0, 0.6, 0.2, 24, 0.6);
  EXPECT_EQ(f.status, FixStatus::localised) << f.describe();
  // With no distance allowed, the same aliases are rivals and it refuses.
  GlobalLocaliserConfig c = config();
  c.rival_distance_m = 0.0;
  auto h = GlobalLocaliser::make(nodes(40), route, c);
  ASSERT_TRUE(h);
  EXPECT_EQ(creep(*h, 40, 2, 2.0, 0.6, 0.2, 24, 0.6).status, FixStatus::not_distinct);
  // The same place heading the other way is somewhere else.
  for (std::size_t i = 24; i < 40; ++i) route[i].T_odom_base.yaw_rad = 3.14159;
  auto k = GlobalLocaliser::make(nodes(40), route, config());
  ASSERT_TRUE(k);
  EXPECT_EQ(creep(*k, 40, 2, 2.0, 0.6, 0.2, 24, 0.6).status, FixStatus::not_distinct);
}

TEST(GlobalLocaliser, ListsTheBestHypothesesApart) {
  auto g = GlobalLocaliser::make(nodes(60), line(60), config());
  ASSERT_TRUE(g);
  const GlobalFix f = creep(*g, 60, 3, 2.0, 0.6, 0.2, 24, 0.595);
  ASSERT_GE(f.top_count, 2u);
  EXPECT_EQ(f.top[0].node, f.node);
  EXPECT_EQ(f.top[1].node, f.node + 24);
  EXPECT_NEAR(f.top[0].score, f.score, 1e-12);
  for (std::size_t i = 1; i < f.top_count; ++i) EXPECT_LE(f.top[i].score, f.top[i - 1].score + 1e-12);
  EXPECT_NE(f.describe_top().find(fmt::format("node {} (", f.node + 24)), std::string::npos) << f.describe_top();
  EXPECT_EQ(f.hypotheses, 60u);
}

TEST(GlobalLocaliser, TheRoomAheadEndsWhereAHypothesisInTheRunningTurns) {
  // Straight on to a turning node at 20: from node 3 that is 3.4 m less the distance crept.
  auto route = line(60);
  route[20].kind = NodeKind::turning;
  auto g = GlobalLocaliser::make(nodes(60), route, config());
  ASSERT_TRUE(g);
  const GlobalFix f = creep(*g, 60, 3, 0.5, 0.7, 0.2);
  ASSERT_EQ(f.status, FixStatus::localised);
  EXPECT_NEAR(f.room_m, 3.4 - f.crept_m, 1e-9);
  EXPECT_EQ(f.room_node, 20u);
  // An alias 24 nodes on, as good as the truth, turns sooner (at 40, 2.6 m from 27): it bounds the room.
  route[20].kind = NodeKind::normal;
  route[40].kind = NodeKind::turning;
  auto h = GlobalLocaliser::make(nodes(60), route, config());
  ASSERT_TRUE(h);
  const GlobalFix a = creep(*h, 60, 3, 1.0, 0.6, 0.2, 24, 0.6);
  ASSERT_EQ(a.status, FixStatus::not_distinct);
  EXPECT_NEAR(a.room_m, 2.6 - a.crept_m, 0.2 + 1e-9);  // the alias's own start node is 26-28
  EXPECT_EQ(a.room_node, 40u);
  // A weak alias is out of the running: the truth's straight route (to the end at 59) is the room.
  auto k = GlobalLocaliser::make(nodes(60), route, config());
  ASSERT_TRUE(k);
  const GlobalFix b = creep(*k, 60, 3, 1.0, 0.6, 0.2, 24, 0.3);
  EXPECT_GT(b.room_m, 2.6);
  // A route that steps 0.8 m sideways at node 30 leaves the straight line there: the chord from
  // node 3 to a node past 30 passes more than kStraightLateralM from the route half way.
  auto bend = line(60);
  for (std::size_t i = 30; i < 60; ++i) bend[i].T_odom_base.y_m = 0.8;
  auto m = GlobalLocaliser::make(nodes(60), bend, config());
  ASSERT_TRUE(m);
  const GlobalFix c = creep(*m, 60, 3, 0.5, 0.7, 0.2);
  EXPECT_NEAR(c.room_m, 0.2 * 26 - c.crept_m, 1e-9);  // the last node on the line is 29
  EXPECT_EQ(c.room_node, 29u);
}

TEST(GlobalLocaliser, WithAnEarlyMarginTheRunningIsWithinHalfOfTheLargerMargin) {
  // An alias 24 nodes on, 0.015 below the truth, turns at node 40. The smaller margin (0.025)
  // would put it out of the running after the first metre (0.015 > 0.0125); half the early
  // margin (0.02) keeps it in, and it bounds the room as before.
  auto route = line(60);
  route[40].kind = NodeKind::turning;
  GlobalLocaliserConfig c = config();
  c.margin = 0.025;
  c.early_margin = 0.04;
  c.early_creep_m = 1.0;
  auto g = GlobalLocaliser::make(nodes(60), route, c);
  ASSERT_TRUE(g);
  const GlobalFix f = creep(*g, 60, 3, 1.3, 0.6, 0.2, 24, 0.585);
  ASSERT_EQ(f.status, FixStatus::not_distinct) << f.describe();
  EXPECT_NEAR(f.margin_needed, 0.025, 1e-12);
  EXPECT_EQ(f.room_node, 40u);
  EXPECT_NEAR(f.room_m, 2.6 - f.crept_m, 0.2 + 1e-9);
}

TEST(GlobalLocaliser, AHypothesisWhoseRouteTurnsWhileTheRobotCreepsStraightIsOut) {
  // Nodes 27..33 are an in-place turn (15 degrees a node), then the route goes on at 90 degrees.
  auto route = line(60);
  for (std::size_t i = 27; i < 60; ++i) {
    const bool turning = i <= 33;
    route[i].T_odom_base = turning ? Pose2{0.2 * 27, 0.0, 0.2618 * static_cast<double>(i - 27)}
                                   : Pose2{0.2 * 27, 0.2 * static_cast<double>(i - 33), 1.5708};
    route[i].kind = turning ? NodeKind::turning : NodeKind::normal;
  }
  // The frames at 3.. look as much like the turn's nodes 27.. (a corner seen from afar): with the
  // odometry's straight creep, the turn's hypotheses cannot be where the robot is.
  auto g = GlobalLocaliser::make(nodes(60), route, config());
  ASSERT_TRUE(g);
  const GlobalFix f = creep(*g, 60, 3, 2.0, 0.6, 0.2, 24, 0.6);
  EXPECT_EQ(f.status, FixStatus::localised) << f.describe();
  EXPECT_LT(f.node, 10u);
  for (std::size_t i = 0; i < f.top_count; ++i) EXPECT_LT(f.top[i].node, 27u) << f.describe_top();
  // On a straight route the same alias is a rival, and it refuses.
  auto h = GlobalLocaliser::make(nodes(60), line(60), config());
  ASSERT_TRUE(h);
  EXPECT_EQ(creep(*h, 60, 3, 2.0, 0.6, 0.2, 24, 0.6).status, FixStatus::not_distinct);
}

// A route along x to an in-place left turn at node 27 (nodes 27..33, 15 degrees a node), then on
// along y: one corner.
std::vector<MapNode> corner_route(std::size_t n) {
  auto route = line(n);
  for (std::size_t i = 27; i < n; ++i) {
    const bool turning = i <= 33;
    route[i].T_odom_base = turning ? Pose2{0.2 * 27, 0.0, 0.2618 * static_cast<double>(i - 26)}
                                   : Pose2{0.2 * 27, 0.2 * static_cast<double>(i - 33), 1.5708};
    route[i].kind = turning ? NodeKind::turning : NodeKind::normal;
  }
  return route;
}

// Creeps from node 20 to the corner at 27 with the frames almost as good against an alias 15
// nodes on (on the leg after the turn) as against the truth, then turns in place as the pipeline does,
// the turning frames scoring `turning_peak` against the node the truth's turn has reached.
GlobalFix turn_test(double turning_peak, double* turn_rad = nullptr) {
  const auto route = corner_route(60);
  auto made = GlobalLocaliser::make(nodes(60), route, config());
  EXPECT_TRUE(made);
  GlobalLocaliser& g = *made;
  GlobalFix f;
  Pose2 stop;
  for (int i = 0; i * 0.02 <= 1.5 + 1e-9; ++i) {  // as the pipeline creeps: until the room ends
    stop = Pose2{0.2 * 20 + i * 0.02, 0.0, 0.0};
    if (!g.wants(stop)) continue;
    const auto at = 20 + static_cast<std::size_t>(std::llround(i * 0.02 / 0.2));
    f = *g.add(stop, pick(g, stop, frame_at(60, at, 0.6, 0.2, 15, 0.59)));
    if (f.crept_m >= 0.3 && f.room_m <= 0.0) break;
  }
  EXPECT_EQ(f.status, FixStatus::not_distinct);
  EXPECT_LE(f.room_m, 0.0);
  EXPECT_NEAR(f.crept_m, 1.4, 0.03);  // at the turning node 27 (past kTurnMinCreepM: it stays in the running)
  EXPECT_EQ(f.room_node, 27u);
  auto turn = g.begin_turn_test(stop);
  EXPECT_TRUE(turn) << turn.error().message;
  if (!turn) return f;
  if (turn_rad) *turn_rad = *turn;
  EXPECT_TRUE(g.turn_testing());
  for (double yaw = 0.0; yaw <= *turn + 1e-9; yaw += 0.01) {
    const Pose2 pose{stop.x_m, 0.0, yaw};
    if (!g.turn_wants(pose)) continue;
    std::vector<CandidateMatch> m;
    for (std::uint32_t node : g.turn_nodes_for(pose)) {
      CandidateMatch c;
      // The truth's turning node at this yaw (26 + yaw / 15 degrees, the last straight node 26 first).
      c.score = node == 26 + static_cast<std::uint32_t>(std::llround(yaw / 0.2618)) ? turning_peak : 0.2;
      m.push_back(c);
    }
    EXPECT_TRUE(g.add_turn(pose, m));
  }
  return g.finish_turn_test();
}

TEST(GlobalLocaliser, ATurnInPlaceWhereTheRouteTurnsConfirmsTheCorner) {
  double turn = 0.0;
  const GlobalFix f = turn_test(0.6, &turn);
  EXPECT_NEAR(turn, 1.5708, 1e-3);  // from node 26 (heading 0) to 34 (90 degrees)
  EXPECT_EQ(f.status, FixStatus::localised) << f.describe();
  EXPECT_EQ(f.node, 34u);  // the first node after the turn
  EXPECT_GE(f.turn_tested, 1u);  // the truth, and its neighbours within reach of the corner
  EXPECT_NEAR(f.turn_score, 0.6, 1e-9);
  EXPECT_NE(f.describe().find("turned in place"), std::string::npos) << f.describe();
}

TEST(GlobalLocaliser, ATurnWhoseFramesDoNotMatchRefutesIt) {
  const GlobalFix f = turn_test(0.25);
  EXPECT_EQ(f.status, FixStatus::turn_refuted) << f.describe();
  EXPECT_NE(f.describe().find("deny it"), std::string::npos) << f.describe();
}

TEST(GlobalLocaliser, ALeaderAtItsCornerBeforeAMetreOfCreepIsOutAsBefore) {
  // From node 25 the truth reaches its corner (27) after 0.3-0.4 m: too little evidence to turn
  // for. It drops out as the robot creeps on straight, and the creep's room is the alias's.
  auto g = GlobalLocaliser::make(nodes(60), corner_route(60), config());
  ASSERT_TRUE(g);
  GlobalFix f;
  for (int i = 0; i * 0.02 <= 0.5 + 1e-9; ++i) {
    const Pose2 pose{0.2 * 25 + i * 0.02, 0.0, 0.0};
    if (!g->wants(pose)) continue;
    const auto at = 25 + static_cast<std::size_t>(std::llround(i * 0.02 / 0.2));
    f = *g->add(pose, pick(*g, pose, frame_at(60, at, 0.6, 0.2, 15, 0.59)));
  }
  EXPECT_GT(f.room_m, 0.0);
  EXPECT_NE(f.room_node, 27u);
  EXPECT_FALSE(g->begin_turn_test(Pose2{0.2 * 25 + 0.5, 0.0, 0.0}));
}

TEST(GlobalLocaliser, NoTurnTestWhileTheCreepHasRoom) {
  auto g = GlobalLocaliser::make(nodes(60), corner_route(60), config());
  ASSERT_TRUE(g);
  EXPECT_FALSE(g->begin_turn_test(Pose2{}));  // no frame yet
  (void)creep(*g, 60, 2, 0.5, 0.6, 0.2, 40, 0.6);
  auto t = g->begin_turn_test(Pose2{});
  ASSERT_FALSE(t);
  EXPECT_NE(t.error().message.find("room"), std::string::npos) << t.error().message;
  EXPECT_FALSE(g->turn_testing());
}

TEST(StartPrior, AtStartIsTheNodesWithinTheRadiusAlongTheRoute) {
  const auto route = line(50);
  auto a = prior_hypotheses(route, StartPrior::at_start, 17, 1.0, false, 0.0);  // at-start ignores the node
  ASSERT_TRUE(a);
  EXPECT_EQ(*a, (std::vector<std::uint32_t>{0, 1, 2, 3, 4, 5}));
  auto n = prior_hypotheses(route, StartPrior::near, 20, 0.41, false, 0.0);
  ASSERT_TRUE(n);
  EXPECT_EQ(*n, (std::vector<std::uint32_t>{18, 19, 20, 21, 22}));
  auto all = prior_hypotheses(route, StartPrior::anywhere, 0, 0.0, false, 0.0);
  ASSERT_TRUE(all);
  EXPECT_EQ(all->size(), 50u);
  // A closed route: around the loop from the last node (0.2 m closing step) and in space.
  auto loop = prior_hypotheses(route, StartPrior::at_start, 0, 0.41, true, 0.2);
  ASSERT_TRUE(loop);
  EXPECT_EQ(*loop, (std::vector<std::uint32_t>{0, 1, 2, 48, 49}));
  EXPECT_FALSE(prior_hypotheses(route, StartPrior::near, 50, 1.0, false, 0.0));
  EXPECT_FALSE(prior_hypotheses({}, StartPrior::anywhere, 0, 1.0, false, 0.0));
  EXPECT_FALSE(prior_hypotheses(route, StartPrior::at_start, 0, -1.0, false, 0.0));
}

TEST(StartPrior, ParsesTheThreeForms) {
  StartPrior p{};
  std::size_t node = 9;
  ASSERT_TRUE(parse_start_prior("at-start", p, node));
  EXPECT_EQ(p, StartPrior::at_start);
  EXPECT_EQ(node, 0u);
  ASSERT_TRUE(parse_start_prior("near:123", p, node));
  EXPECT_EQ(p, StartPrior::near);
  EXPECT_EQ(node, 123u);
  ASSERT_TRUE(parse_start_prior("anywhere", p, node));
  EXPECT_EQ(p, StartPrior::anywhere);
  for (const char* bad : {"", "near:", "near:-1", "near:1x", "start", "near 3"}) {
    auto r = parse_start_prior(bad, p, node);
    ASSERT_FALSE(r) << bad;
    EXPECT_NE(r.error().message.find("at-start, anywhere or near:NODE"), std::string::npos);
  }
}

}  // namespace
}  // namespace evtr
