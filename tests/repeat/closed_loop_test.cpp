// Localiser + polar controller + a kinematic unicycle whose odometry over-reports every turn
// (a yaw-rate bias): without corrections the robot leaves the route, with the paper's gains
// (per second) synthetic visual offsets keep it on the route.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include "evtr/control/polar_controller.hpp"
#include "evtr/repeat/localiser.hpp"

namespace evtr {
namespace {

// Largest |y| of the true robot over a 10 m straight route; g_scale multiplies the paper's gains.
double worst_cross_track(double g_scale) {
  std::vector<MapNode> nodes;
  for (std::uint32_t i = 0; i < 51; ++i) nodes.push_back({i, i * 400'000, {0.2 * i, 0.0, 0.0}, NodeKind::normal});
  LocaliserConfig cfg;
  cfg.g_theta *= g_scale;
  cfg.g_rho *= g_scale;
  auto made = Localiser::make(nodes, cfg);
  EXPECT_TRUE(made);
  Localiser& l = *made;
  Pose2 truth, odom;
  EXPECT_TRUE(l.start(0, odom, 0));
  PolarController polar({}, {});
  const double dt = 0.005, bias_radps = 0.02, depth_m = 3.0;  // frames at 200 Hz
  double worst = 0.0;
  std::vector<CandidateMatch> m;
  for (int i = 1; i < 20000 && l.state() == LocaliserState::repeating; ++i) {
    // Synthetic matches: the view is turned by the true heading error plus the bearing shift of
    // scene points depth_m ahead; the best score is at the node nearest the true position.
    m.clear();
    for (auto j : l.window()) {
      CandidateMatch c;
      const double dn = std::abs(truth.x_m / 0.2 - j);
      c.score = std::max(0.05, 0.6 - 0.15 * dn);
      c.theta_rad = truth.yaw_rad + truth.y_m / depth_m;
      m.push_back(c);
    }
    l.update(odom, from_seconds(i * dt), m);
    const auto cmd = polar.update(odom, l.goal().T_odom_goal, l.goal().stop, dt);
    truth = truth * Pose2{cmd.v_mps * dt, 0.0, cmd.w_radps * dt};
    odom = odom * Pose2{cmd.v_mps * dt, 0.0, (cmd.w_radps + bias_radps) * dt};
    l.advance(odom);
    worst = std::max(worst, std::abs(truth.y_m));
  }
  EXPECT_EQ(l.state(), LocaliserState::finished);
  return worst;
}

TEST(ClosedLoop, CorrectionsHoldTheRouteAgainstOdometryDrift) {
  const double without = worst_cross_track(0.0);
  const double with = worst_cross_track(1.0);
  std::printf("worst |y|: without corrections %.3f m, with %.3f m\n", without, with);
  EXPECT_GT(without, 0.5);
  EXPECT_LT(with, 0.25);
  EXPECT_LT(with, without / 5.0);
}

}  // namespace
}  // namespace evtr
