// Controllers: the polar law and the SMC on hand-computed cases, the limits over step sequences,
// and convergence on a kinematic unicycle from a lateral and heading error.

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "evtr/control/polar_controller.hpp"
#include "evtr/control/sliding_mode_controller.hpp"
#include "evtr/control/velocity_limits.hpp"

namespace evtr {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

TEST(VelocityLimits, DefaultsAreTheScoutMini) {
  const VelocityLimits l;
  EXPECT_EQ(l.v_max_mps, 2.5);
  EXPECT_EQ(l.w_max_radps, 2.5);
  EXPECT_EQ(l.a_max_mps2, 1.0);
  EXPECT_EQ(l.alpha_max_radps2, 3.0);
}

TEST(VelocityLimits, SpeedClampKeepsCurvature) {
  const VelocityLimits l{1.0, 1.0, 100.0, 100.0};
  const auto c = clamp_command({2.0, 0.5}, {0.0, 0.0}, 1.0, l);  // scale 0.5 from v
  EXPECT_DOUBLE_EQ(c.v_mps, 1.0);
  EXPECT_DOUBLE_EQ(c.w_radps, 0.25);
  const auto d = clamp_command({0.5, -4.0}, {0.0, 0.0}, 1.0, l);  // scale 0.25 from w
  EXPECT_DOUBLE_EQ(d.v_mps, 0.125);
  EXPECT_DOUBLE_EQ(d.w_radps, -1.0);
}

TEST(VelocityLimits, AccelerationClampFromPrevious) {
  const VelocityLimits l{2.5, 2.5, 1.0, 2.0};
  const auto c = clamp_command({2.0, -2.0}, {0.5, 0.0}, 0.1, l);
  EXPECT_DOUBLE_EQ(c.v_mps, 0.6);
  EXPECT_DOUBLE_EQ(c.w_radps, -0.2);
  const auto z = clamp_command({2.0, 2.0}, {0.5, 0.1}, 0.0, l);  // no time: no change
  EXPECT_DOUBLE_EQ(z.v_mps, 0.5);
  EXPECT_DOUBLE_EQ(z.w_radps, 0.1);
}

TEST(VelocityLimits, TighterOfControllerAndBase) {
  const auto t = tighter(VelocityLimits{2.5, 1.0, 1.0, 4.0}, BaseLimits{2.0, 2.5, 1.5, 3.0});
  EXPECT_EQ(t.v_max_mps, 2.0);
  EXPECT_EQ(t.w_max_radps, 1.0);
  EXPECT_EQ(t.a_max_mps2, 1.0);
  EXPECT_EQ(t.alpha_max_radps2, 3.0);
}

TEST(Polar, StraightAheadGoalDrivesStraight) {
  const PolarController c({}, {});
  const auto cmd = c.law({1.0, 2.0, 0.3}, Pose2{1.0, 2.0, 0.3} * Pose2{0.5, 0.0, 0.0}, true);
  EXPECT_NEAR(cmd.v_mps, 0.25, 1e-12);  // k_rho * 0.5 m
  EXPECT_NEAR(cmd.w_radps, 0.0, 1e-12);
  const auto moving = c.law({}, {0.2, 0.0, 0.0}, false);  // non-stop goal: the repeat speed
  EXPECT_NEAR(moving.v_mps, 0.5, 1e-12);
  EXPECT_NEAR(moving.w_radps, 0.0, 1e-12);
}

TEST(Polar, HandComputedLaw) {
  PolarConfig cfg;
  cfg.speed_mps = 10.0;  // no speed cap: the raw law
  cfg.max_w_radps = 10.0;  // nor a turn-rate cap
  const PolarController c(cfg, VelocityLimits{10.0, 10.0, 1.0, 1.0});
  // Goal at (1, 1) heading 0 from the origin heading 0: rho = sqrt 2, alpha = pi/4,
  // beta = -0 - pi/4 + 0 = -pi/4; v = 0.5 sqrt 2, w = 5 pi/4 + 3 pi/4 = 2 pi.
  const auto cmd = c.law({}, {1.0, 1.0, 0.0}, true);
  EXPECT_NEAR(cmd.v_mps, 0.5 * std::sqrt(2.0), 1e-12);
  EXPECT_NEAR(cmd.w_radps, 2.0 * std::numbers::pi, 1e-12);
}

TEST(Polar, GoalToTheLeftTurnsLeft) {
  const PolarController c({}, {});
  EXPECT_GT(c.law({}, {1.0, 0.3, 0.0}, false).w_radps, 0.0);
  EXPECT_LT(c.law({}, {1.0, -0.3, 0.0}, false).w_radps, 0.0);
}

TEST(Polar, TurnsOnTheSpotNearTheGoal) {
  const PolarController c({}, {});
  const auto cmd = c.law({}, {0.05, 0.0, 0.1}, true);
  EXPECT_EQ(cmd.v_mps, 0.0);
  EXPECT_NEAR(cmd.w_radps, 7.0 * 0.1, 1e-12);
  const auto small = c.law({}, {0.0, 0.0, -0.01}, true);  // 0.07 rad/s raised to min_w
  EXPECT_NEAR(small.w_radps, -0.15, 1e-12);
  const auto big = c.law({}, {0.0, 0.0, -0.5}, true);  // 3.5 rad/s capped to their max_w
  EXPECT_NEAR(big.w_radps, -0.93, 1e-12);
}

// Their max_w (0.93 rad/s) bounds the turn rate below the base's limit (the Scout's 2.5). With
// the base's limit instead, the constant-speed mode turned at 2.5 rad/s near each goal after an
// in-place turn, overshot by a radian under the angular acceleration limit and circled there
// (Dall'Osto on indoor-1: every repeat collided at the first corner; docs/results.md).
TEST(Polar, TheTurnRateIsBoundByTheirMaxWAndTheBaseLimit) {
  PolarConfig cfg;
  const auto theirs = PolarController(cfg, {}).law({}, {0.2, 0.15, 0.0}, false);
  EXPECT_NEAR(std::abs(theirs.w_radps), 0.93, 1e-12);
  cfg.max_w_radps = 10.0;
  const auto base = PolarController(cfg, {}).law({}, {0.2, 0.15, 0.0}, false);
  EXPECT_NEAR(std::abs(base.w_radps), VelocityLimits{}.w_max_radps, 1e-12);
  EXPECT_NEAR(theirs.w_radps / theirs.v_mps, base.w_radps / base.v_mps, 1e-9);  // the same arc, slower
}

TEST(Polar, NonStopGoalsKeepTheRatioAtTheRepeatSpeed) {
  const PolarController c({}, {});
  const auto stop = c.law({}, {1.0, 0.1, 0.0}, true);
  const auto go = c.law({}, {1.0, 0.1, 0.0}, false);
  EXPECT_NEAR(go.v_mps, 0.5, 1e-12);
  EXPECT_NEAR(go.w_radps / go.v_mps, stop.w_radps / stop.v_mps, 1e-9);
  // A sharper turn would need w > w_max at the repeat speed: w = w_max, v slower, same ratio.
  const auto sharp_stop = c.law({}, {1.0, 0.5, 0.0}, true);
  const auto sharp = c.law({}, {1.0, 0.5, 0.0}, false);
  EXPECT_NEAR(sharp.w_radps, 0.93, 1e-12);  // their max_w
  EXPECT_LT(sharp.v_mps, 0.5);
  EXPECT_NEAR(sharp.w_radps / sharp.v_mps, sharp_stop.w_radps / sharp_stop.v_mps, 1e-9);
}

TEST(Polar, TheirMaxVCapsTheRepeatSpeed) {
  PolarConfig cfg;
  cfg.speed_mps = 0.6;
  cfg.max_v_mps = 0.35;  // their Jackal launch file
  const auto go = PolarController(cfg, {}).law({}, {1.0, 0.05, 0.0}, false);
  EXPECT_NEAR(go.v_mps, 0.35, 1e-12);
  cfg.max_v_mps = 2.5;
  EXPECT_NEAR(PolarController(cfg, {}).law({}, {1.0, 0.05, 0.0}, false).v_mps, 0.6, 1e-12);
}

TEST(Polar, LimitsAndAccelerationsHoldOverASequence) {
  const VelocityLimits lim{1.0, 0.8, 1.0, 2.0};
  PolarConfig cfg;
  cfg.speed_mps = 1.7;
  PolarController c(cfg, lim);
  VelocityCommand prev;
  const double dt = 0.02;
  for (int i = 0; i < 400; ++i) {
    // A goal that jumps around: every step, the clamp must hold.
    const double a = 0.37 * i;
    const Pose2 goal{3.0 * std::cos(a), 3.0 * std::sin(1.7 * a), std::sin(a)};
    const auto cmd = c.update({}, goal, i % 3 == 0, dt);
    EXPECT_LE(std::abs(cmd.v_mps), lim.v_max_mps + 1e-12);
    EXPECT_LE(std::abs(cmd.w_radps), lim.w_max_radps + 1e-12);
    EXPECT_LE(std::abs(cmd.v_mps - prev.v_mps), lim.a_max_mps2 * dt + 1e-12);
    EXPECT_LE(std::abs(cmd.w_radps - prev.w_radps), lim.alpha_max_radps2 * dt + 1e-12);
    prev = cmd;
  }
}

TEST(Smc, HandComputedSurfacesOnTheGoal) {
  const SlidingModeController c({}, {});
  // On the desired pose, moving at v_d with w = 0: e = 0, s1 = v_d - v = 0, s2 = -w_d x0 = 0.
  const auto t = c.law({2.0, 1.0, 0.4}, {2.0, 1.0, 0.4}, 0.5, 0.0, 0.5, 0.0);
  EXPECT_NEAR(t.e1_m, 0.0, 1e-12);
  EXPECT_NEAR(t.e2_m, 0.0, 1e-12);
  EXPECT_NEAR(t.s1, 0.0, 1e-12);
  EXPECT_NEAR(t.s2, 0.0, 1e-12);
  // Error in the base frame: goal 1 m ahead and 0.5 m left of a base heading +90 deg.
  const auto e = c.law({0.0, 0.0, std::numbers::pi / 2}, {-0.5, 1.0, std::numbers::pi / 2 + 0.1}, 0.0, 0.0, 0.0, 0.0);
  EXPECT_NEAR(e.e1_m, 1.0, 1e-12);
  EXPECT_NEAR(e.e2_m, 0.5, 1e-12);
  EXPECT_NEAR(e.e3_rad, 0.1, 1e-12);
  EXPECT_NEAR(e.s1, 1.2 * 1.0, 1e-12);            // l1 e1
  EXPECT_NEAR(e.s2, 2.6 * 0.5, 1e-12);            // l2 e2
}

TEST(Smc, GoalAheadDrivesForwardAndLeftTurnsLeft) {
  const SlidingModeController c({}, {});
  EXPECT_GT(c.law({}, {0.3, 0.0, 0.0}, 0.5, 0.0, 0.0, 0.0).raw.v_mps, 0.0);
  EXPECT_GT(c.law({}, {0.3, 0.2, 0.0}, 0.5, 0.0, 0.5, 0.0).raw.w_radps, 0.0);
  EXPECT_LT(c.law({}, {0.3, -0.2, 0.0}, 0.5, 0.0, 0.5, 0.0).raw.w_radps, 0.0);
}

TEST(Smc, TurnsOnTheSpotAtAStopGoal) {
  SlidingModeController c({}, {});
  Pose2 pose{1.0, 2.0, 0.0};
  const Pose2 goal{1.02, 2.0, 30.0 * kDeg};  // a turning node: same place, 30 deg to the left
  VelocityCommand cmd;
  for (int i = 0; i < 500; ++i) {
    cmd = c.update(pose, goal, true, cmd.v_mps, cmd.w_radps, 0.02);
    EXPECT_EQ(cmd.v_mps, 0.0);
    pose = pose * Pose2{0.0, 0.0, cmd.w_radps * 0.02};
  }
  EXPECT_NEAR(pose.yaw_rad, goal.yaw_rad, 1.0 * kDeg);
}

// Their controller.py saturates each output at its threshold (default.yaml: 0.4 m/s, 0.9425
// rad/s) independently; 0 (the default) saturates nothing, the base's limits still apply.
TEST(Smc, TheirOutputSaturationBoundsEachCommand) {
  SmcConfig cfg;
  const Pose2 far_left{2.0, 1.5, 1.0};
  const auto open = SlidingModeController(cfg, {}).law({}, far_left, 0.6, 0.0, 0.3, 0.0).raw;
  ASSERT_GT(std::abs(open.w_radps), 0.9425);
  ASSERT_GT(std::abs(open.v_mps), 0.4);
  cfg.max_v_mps = 0.4;
  cfg.max_w_radps = 0.9425;
  const auto theirs = SlidingModeController(cfg, {}).law({}, far_left, 0.6, 0.0, 0.3, 0.0).raw;
  EXPECT_NEAR(std::abs(theirs.v_mps), 0.4, 1e-12);
  EXPECT_NEAR(std::abs(theirs.w_radps), 0.9425, 1e-12);
  EXPECT_EQ(std::signbit(theirs.w_radps), std::signbit(open.w_radps));
  // v_d is capped to max_v too: on the goal, moving at the cap, s1 = v_d - v has nothing to
  // correct; without the cap v_d is the repeat speed, 0.2 m/s above.
  cfg.speed_mps = 0.6;
  SlidingModeController capped(cfg, {});
  (void)capped.update({}, {0.0, 0.0, 0.0}, false, 0.4, 0.0, 0.02);
  EXPECT_NEAR(capped.last().s1, 0.0, 1e-12);
  cfg.max_v_mps = 0.0;
  SlidingModeController uncapped(cfg, {});
  (void)uncapped.update({}, {0.0, 0.0, 0.0}, false, 0.4, 0.0, 0.02);
  EXPECT_NEAR(uncapped.last().s1, 0.2, 1e-12);
}

TEST(Smc, LimitsAndAccelerationsHoldOverASequence) {
  const VelocityLimits lim{1.0, 0.8, 1.0, 2.0};
  SlidingModeController c({}, lim);
  VelocityCommand prev;
  const double dt = 0.02;
  for (int i = 0; i < 400; ++i) {
    const double a = 0.37 * i;
    const Pose2 goal{3.0 * std::cos(a), 3.0 * std::sin(1.7 * a), std::sin(a)};
    const auto cmd = c.update({}, goal, i % 3 == 0, prev.v_mps, prev.w_radps, dt);
    EXPECT_LE(std::abs(cmd.v_mps), lim.v_max_mps + 1e-12);
    EXPECT_LE(std::abs(cmd.w_radps), lim.w_max_radps + 1e-12);
    EXPECT_LE(std::abs(cmd.v_mps - prev.v_mps), lim.a_max_mps2 * dt + 1e-12);
    EXPECT_LE(std::abs(cmd.w_radps - prev.w_radps), lim.alpha_max_radps2 * dt + 1e-12);
    prev = cmd;
  }
}

// A kinematic unicycle following a straight taught route (nodes every 0.2 m along x) through a
// Dall'Osto goal chain: the goal advances within 0.65 * 0.2 m with heading within 5 deg. It starts
// 0.3 m to the left with 10 deg heading error. Returns the largest |y| over the last 5 m and
// writes where |y| first stayed below 5 cm.
template <class Step>
double follow_line(Step&& step, double& settled_x_m, Pose2 pose = {0.0, 0.3, 10.0 * kDeg}) {
  VelocityCommand cmd;
  const double dt = 0.02;
  int k = 1;
  settled_x_m = -1.0;
  double worst_tail = 0.0;
  for (int i = 0; i < 20000 && pose.x_m < 15.0; ++i) {
    Pose2 goal{0.2 * k, 0.0, 0.0};
    while ((goal.t() - pose.t()).norm() < 0.13 && std::abs(wrap_angle(goal.yaw_rad - pose.yaw_rad)) < 5.0 * kDeg)
      goal = {0.2 * ++k, 0.0, 0.0};
    cmd = step(pose, goal, cmd, dt);
    pose = pose * Pose2{cmd.v_mps * dt, 0.0, cmd.w_radps * dt};
    if (std::abs(pose.y_m) >= 0.05) settled_x_m = -1.0;
    else if (settled_x_m < 0.0) settled_x_m = pose.x_m;
    if (pose.x_m > 10.0) worst_tail = std::max(worst_tail, std::abs(pose.y_m));
  }
  EXPECT_GE(pose.x_m, 15.0) << "the robot did not get along the route";
  return worst_tail;
}

TEST(Polar, ConvergesOnAUnicycle) {
  PolarController c({}, {});
  double settled = 0.0;
  const double tail = follow_line(
      [&](const Pose2& p, const Pose2& g, const VelocityCommand&, double dt) { return c.update(p, g, false, dt); },
      settled);
  EXPECT_GE(settled, 0.0);
  EXPECT_LT(settled, 10.0);
  EXPECT_LT(tail, 0.05);
}

TEST(Smc, ConvergesOnAUnicycle) {
  // The SMC tracks a reference moving along the route at v_d (its design case); the goal chain of
  // follow_line() only drives the loop here.
  SlidingModeController c({}, {});
  double settled = 0.0, t_s = 0.0;
  const double tail = follow_line(
      [&](const Pose2& p, const Pose2&, const VelocityCommand& last, double dt) {
        t_s += dt;
        return c.track(p, {0.2 + 0.5 * t_s, 0.0, 0.0}, 0.5, 0.0, last.v_mps, last.w_radps, dt);
      },
      settled);
  EXPECT_GE(settled, 0.0);
  EXPECT_LT(settled, 10.0);
  EXPECT_LT(tail, 0.05);
}

TEST(Smc, FollowsAGoalChainFromASmallOffset) {
  // The repeat's use: goals of the chain, v_d = the repeat speed. The localiser moves goals in
  // small steps, so the offsets it meets are small.
  SlidingModeController c({}, {});
  double settled = 0.0;
  const double tail = follow_line(
      [&](const Pose2& p, const Pose2& g, const VelocityCommand& last, double dt) {
        return c.update(p, g, false, last.v_mps, last.w_radps, dt);
      },
      settled, Pose2{0.0, 0.04, 2.0 * kDeg});
  EXPECT_GE(settled, 0.0);
  EXPECT_LT(tail, 0.05);
}

}  // namespace
}  // namespace evtr
