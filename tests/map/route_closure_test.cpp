// The closed-route rule (route_closure): a loop back onto its start closes; an open route, an
// out-and-back, a loop that ends too far away or turned, and a tiny manoeuvre do not.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <vector>

#include "evtr/map/route_closure.hpp"

namespace evtr {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;
constexpr double kDeltaD = 0.2;
constexpr double kDeltaAlpha = 15.0 * kDeg;

// A 4 x 3 m rectangle driven counter-clockwise from (0.05, 0), a node every 0.2 m, turning on
// the spot at the corners in 15 degree nodes, ending `end_gap_m` short of its start.
std::vector<Pose2> rectangle(double end_gap_m) {
  std::vector<Pose2> p;
  Pose2 at{0.05, 0.0, 0.0};
  p.push_back(at);
  const double legs[4] = {4.0, 3.0, 4.0, 3.0};
  for (int leg = 0; leg < 4; ++leg) {
    const int steps = static_cast<int>(std::lround(legs[leg] / kDeltaD));
    for (int i = 0; i < steps; ++i) p.push_back(at = at * Pose2{kDeltaD, 0.0, 0.0});
    if (leg < 3)
      for (int t = 0; t < 6; ++t) p.push_back(at = at * Pose2{0.0, 0.0, 15.0 * kDeg});
  }
  // Then 90 degrees left to the start's heading and back along the first leg, short of it by end_gap_m.
  for (int t = 0; t < 6; ++t) p.push_back(at = at * Pose2{0.0, 0.0, 15.0 * kDeg});
  p.back() = at = at * Pose2{-end_gap_m, 0.0, 0.0};
  return p;
}

TEST(RouteClosure, ALoopBackOntoItsStartCloses) {
  const auto poses = rectangle(0.05);
  const RouteClosure c = route_closure(poses, kDeltaD, kDeltaAlpha);
  EXPECT_TRUE(c.closed) << c.why;
  EXPECT_NEAR(c.gap_m, 0.05, 1e-9);
  EXPECT_NEAR(c.length_m, 14.0 + 0.05, 1e-9);  // the last node steps back from the corner
  EXPECT_NEAR(c.heading_rad, 0.0, 1e-9);
  // The closing step takes the last node onto node 0.
  const Pose2 first = poses.back() * c.T_last_first;
  EXPECT_NEAR(first.x_m, poses.front().x_m, 1e-12);
  EXPECT_NEAR(first.y_m, poses.front().y_m, 1e-12);
  EXPECT_NEAR(wrap_angle(first.yaw_rad - poses.front().yaw_rad), 0.0, 1e-12);
  EXPECT_NEAR(c.T_last_first.x_m, 0.05, 1e-9);  // 5 cm straight ahead
}

TEST(RouteClosure, TheGapBoundIsOneAndAHalfSteps) {
  EXPECT_TRUE(route_closure(rectangle(0.29), kDeltaD, kDeltaAlpha).closed);
  const RouteClosure far = route_closure(rectangle(0.31), kDeltaD, kDeltaAlpha);
  EXPECT_FALSE(far.closed);
  EXPECT_NE(far.why.find("0.31 m from node 0, more than 1.5 Delta_d = 0.30 m"), std::string::npos) << far.why;
}

TEST(RouteClosure, AnOpenRouteDoesNotClose) {
  std::vector<Pose2> line;
  for (int i = 0; i < 50; ++i) line.push_back({0.2 * i, 0.0, 0.0});
  const RouteClosure c = route_closure(line, kDeltaD, kDeltaAlpha);
  EXPECT_FALSE(c.closed);
  EXPECT_NEAR(c.gap_m, 9.8, 1e-9);
}

TEST(RouteClosure, AnOutAndBackEndsAtTheStartFacingTheOtherWay) {
  std::vector<Pose2> p;
  for (int i = 0; i <= 20; ++i) p.push_back({0.2 * i, 0.0, 0.0});
  for (int t = 1; t <= 12; ++t) p.push_back({4.0, 0.0, 15.0 * kDeg * t});
  for (int i = 19; i >= 0; --i) p.push_back({0.2 * i, 0.0, std::numbers::pi});
  const RouteClosure c = route_closure(p, kDeltaD, kDeltaAlpha);
  EXPECT_FALSE(c.closed);
  EXPECT_LT(c.gap_m, 1e-9);
  EXPECT_NE(c.why.find("heads 180 deg away"), std::string::npos) << c.why;
}

TEST(RouteClosure, ATurnedEndDoesNotCloseAndAManoeuvreIsNoLoop) {
  auto poses = rectangle(0.05);
  poses.back().yaw_rad = 20.0 * kDeg;  // one Delta_alpha is 15
  EXPECT_FALSE(route_closure(poses, kDeltaD, kDeltaAlpha).closed);
  poses.back().yaw_rad = 14.0 * kDeg;
  EXPECT_TRUE(route_closure(poses, kDeltaD, kDeltaAlpha).closed);
  // A turn on the spot ends where it began, heading the same way: not a route to lap.
  std::vector<Pose2> spin;
  for (int t = 0; t <= 24; ++t) spin.push_back({0.0, 0.0, wrap_angle(15.0 * kDeg * t)});
  const RouteClosure s = route_closure(spin, kDeltaD, kDeltaAlpha);
  EXPECT_FALSE(s.closed);
  EXPECT_NE(s.why.find("less than 10 Delta_d"), std::string::npos) << s.why;
  const std::vector<Pose2> two{{0, 0, 0}, {0.1, 0, 0}};
  EXPECT_FALSE(route_closure(two, kDeltaD, kDeltaAlpha).closed);
}

}  // namespace
}  // namespace evtr
