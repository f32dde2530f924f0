#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "evtr/hw/sim/robot.hpp"
#include "evtr/hw/sim/scene.hpp"
#include "evtr/hw/sim/simulator.hpp"
#include "evtr/hw/sim/world.hpp"

namespace {

using namespace evtr::sim;
using evtr::Pose2;
using evtr::TimeUs;

std::vector<Surface> one_surface(double left, double right, double yaw_slip = 0.0) {
  Surface s;
  s.name = "test";
  s.scale_left = left;
  s.scale_right = right;
  s.yaw_slip = yaw_slip;
  return {s};
}

// Drives straight at 1 m/s for `seconds` with 1 ms physics steps and 50 Hz odometry.
void drive(SimRobot& r, double v, double w, double seconds, TimeUs& t) {
  r.set_command({v, w});
  const auto steps = static_cast<int>(seconds * 1000);
  for (int i = 0; i < steps; ++i) {
    r.advance(0.001, 0);
    t += 1000;
    if (t % 20000 == 0) r.odometry_tick(t, 0);
  }
}

TEST(Robot, LimitsClampCommandsAndAcceleration) {
  SimRobot r(RobotConfig{}, one_surface(0, 0), 1);
  r.reset(Pose2{}, 0);
  r.set_command({9.0, -9.0});
  EXPECT_DOUBLE_EQ(r.command().v_mps, 2.5);
  EXPECT_DOUBLE_EQ(r.command().w_radps, -2.5);
  r.set_command({1.0, 0.0});
  r.advance(0.1, 0);  // 1.5 m/s^2 for 0.1 s
  EXPECT_NEAR(r.true_v_mps(), 0.075, 1e-9);  // midpoint of the 0 -> 0.15 ramp
}

TEST(Robot, PerfectOdometryWithoutErrors) {
  RobotConfig cfg;
  SimRobot r(cfg, one_surface(0, 0), 1);
  r.reset(Pose2{1, 2, 0.3}, 0);
  TimeUs t = 0;
  drive(r, 1.0, 0.2, 5.0, t);
  drive(r, 0.0, 0.0, 1.0, t);
  const Pose2& a = r.truth();
  const Pose2& b = r.odometry().T_odom_base;
  EXPECT_NEAR(a.x_m, b.x_m, 1e-3);
  EXPECT_NEAR(a.y_m, b.y_m, 1e-3);
  EXPECT_NEAR(a.yaw_rad, b.yaw_rad, 1e-4);
}

TEST(Robot, OdometryHeadingErrorGrowsWithDistanceAsConfigured) {
  // Left wheel reads 1 % short, right 1 % long: a straight drive looks like a left turn of
  // (eR - eL) / B_eff radians per metre to the odometry.
  RobotConfig cfg;
  SimRobot r(cfg, one_surface(-0.01, 0.01), 1);
  r.reset(Pose2{}, 0);
  TimeUs t = 0;
  drive(r, 1.0, 0.0, 0.7, t);  // ramp up
  const double d0 = r.distance_m();
  const double yaw0 = r.odometry().T_odom_base.yaw_rad;
  drive(r, 1.0, 0.0, 5.0, t);
  const double d5 = r.distance_m() - d0, yaw5 = r.odometry().T_odom_base.yaw_rad - yaw0;
  drive(r, 1.0, 0.0, 5.0, t);
  const double d10 = r.distance_m() - d0, yaw10 = r.odometry().T_odom_base.yaw_rad - yaw0;
  const double rate = 0.02 / cfg.b_eff_m;
  EXPECT_NEAR(yaw5 / d5, rate, 0.02 * rate);
  EXPECT_NEAR(yaw10 / d10, rate, 0.02 * rate);
  EXPECT_NEAR(yaw10 / yaw5, d10 / d5, 0.02);
  EXPECT_NEAR(r.truth().y_m, 0.0, 1e-9);     // the robot itself went straight
  EXPECT_NEAR(r.truth().yaw_rad, 0.0, 1e-12);
  // The position error grows quadratically: y_odom ~ rate * d^2 / 2.
  EXPECT_NEAR(r.odometry().T_odom_base.y_m, 0.5 * rate * r.distance_m() * r.distance_m(), 0.1);
}

TEST(Robot, YawSlipMakesTheBodyTurnLessThanTheOdometrySays) {
  SimRobot r(RobotConfig{}, one_surface(0, 0, 0.1), 1);
  r.reset(Pose2{}, 0);
  TimeUs t = 0;
  drive(r, 0.0, 1.0, 2.0, t);
  drive(r, 0.0, 0.0, 1.0, t);
  const double odo = r.odometry().T_odom_base.yaw_rad;
  EXPECT_NEAR(r.truth().yaw_rad, 0.9 * odo, 1e-3);
}

TEST(Robot, RunToRunErrorsDifferBySeedAndScaleWithErrorScale) {
  std::vector<Surface> s = one_surface(0, 0);
  s[0].scale_sigma = 0.01;
  s[0].noise_mps = 0.02;
  auto yaw_after = [&](std::uint64_t seed, double scale) {
    RobotConfig cfg;
    cfg.error_scale = scale;
    SimRobot r(cfg, s, seed);
    r.reset(Pose2{}, 0);
    TimeUs t = 0;
    drive(r, 1.0, 0.0, 10.0, t);
    return r.odometry().T_odom_base.yaw_rad;
  };
  EXPECT_NE(yaw_after(1, 1.0), yaw_after(2, 1.0));
  EXPECT_EQ(yaw_after(3, 1.0), yaw_after(3, 1.0));
  EXPECT_NEAR(yaw_after(4, 0.0), 0.0, 1e-9);
}

TEST(Robot, OdomScaleStretchesMeasuredTravelOnTopOfTheSurfaceErrors) {
  // Both encoders read 1 % long on the surface; odom_scale 1.1 on top: a straight drive
  // measures 1.1 * 1.01 of the true distance and stays straight, an in-place turn 1.1 * 1.01
  // of the true angle.
  auto run = [](double odom_scale, double v, double w) {
    RobotConfig cfg;
    cfg.odom_scale = odom_scale;
    SimRobot r(cfg, one_surface(0.01, 0.01), 7);
    r.reset(Pose2{}, 0);
    TimeUs t = 0;
    drive(r, v, w, 4.0, t);
    drive(r, 0.0, 0.0, 1.0, t);
    return r;
  };
  const SimRobot straight = run(1.1, 1.0, 0.0);
  const double d = straight.distance_m();
  ASSERT_GT(d, 3.0);
  EXPECT_NEAR(straight.truth().x_m, d, 1e-9);
  EXPECT_NEAR(straight.odometry().T_odom_base.x_m, 1.1 * 1.01 * d, 1e-3);
  EXPECT_NEAR(straight.odometry().T_odom_base.y_m, 0.0, 1e-9);
  EXPECT_NEAR(straight.odometry().T_odom_base.yaw_rad, 0.0, 1e-12);
  const SimRobot nominal = run(1.0, 1.0, 0.0);
  EXPECT_NEAR(straight.odometry().T_odom_base.x_m / nominal.odometry().T_odom_base.x_m, 1.1, 1e-9);
  EXPECT_NEAR(nominal.truth().x_m, d, 1e-12);  // the knob changes the measurement, not the motion

  const SimRobot turn = run(0.9, 0.0, 0.5);
  EXPECT_NEAR(turn.odometry().T_odom_base.yaw_rad, 0.9 * 1.01 * turn.truth().yaw_rad, 1e-4);
}

World box_world() {
  auto w = parse_world(R"(
format: evtr-world/1
name: box
walls:
  - {from: [-5, 1], to: [5, 1]}
props:
  - {type: cylinder, center: [3, -1], radius_m: 0.2}
  - {type: box, center: [-3, -1], size: [0.4, 0.4]}
  - {type: tree, center: [0, -3], canopy_base_m: 2.0}
routes:
  r: {start: [0, 0, 0], steps: [[1, 0]]}
)",
                       "box.yaml");
  EXPECT_TRUE(w.has_value()) << w.error().message;
  return *w;
}

TEST(Collision, FootprintAgainstWallsAndProps) {
  auto scene = Scene::make(box_world());
  ASSERT_TRUE(scene.has_value());
  const Scene& s = **scene;
  // The wall is at y = 1; the footprint is 0.61 x 0.58 (half width 0.29).
  EXPECT_FALSE(s.collides(Footprint{Pose2{0, 0.70, 0}}));
  EXPECT_TRUE(s.collides(Footprint{Pose2{0, 0.72, 0}}));
  // Turned 90 degrees the half extent towards the wall is 0.305.
  EXPECT_FALSE(s.collides(Footprint{Pose2{0, 0.69, std::numbers::pi / 2}}));
  EXPECT_TRUE(s.collides(Footprint{Pose2{0, 0.70, std::numbers::pi / 2}}));
  // Cylinder of radius 0.2 at (3, -1): touching when the box edge is within 0.2.
  EXPECT_FALSE(s.collides(Footprint{Pose2{3, -1 + 0.2 + 0.29 + 0.01, 0}}));
  EXPECT_TRUE(s.collides(Footprint{Pose2{3, -1 + 0.2 + 0.29 - 0.01, 0}}));
  // Box prop of 0.4 at (-3, -1), approached along x.
  EXPECT_FALSE(s.collides(Footprint{Pose2{-3 + 0.2 + 0.305 + 0.01, -1, 0}}));
  EXPECT_TRUE(s.collides(Footprint{Pose2{-3 + 0.2 + 0.305 - 0.01, -1, 0}}));
  // A corner: rotated 45 degrees, the corner reaches 0.42 m from the centre.
  EXPECT_TRUE(s.collides(Footprint{Pose2{0, 0.60, std::numbers::pi / 4}}));
  // The tree trunk collides, its canopy (above the robot) does not.
  EXPECT_TRUE(s.collides(Footprint{Pose2{0, -3 + 0.15 + 0.2, 0}}));
  EXPECT_FALSE(s.collides(Footprint{Pose2{0, -3 + 1.0, 0}}));
}

TEST(Collision, SimulatorStopsTheRobotAndTheBaseReportsIt) {
  SimConfig cfg;
  cfg.events = false;
  cfg.gray = false;
  auto sim = Simulator::make(box_world(), cfg, Pose2{0, 0, std::numbers::pi / 2});
  ASSERT_TRUE(sim.has_value()) << sim.error().message;
  SimBase base(**sim);
  ASSERT_TRUE(base.command({0.5, 0.0}).has_value());
  (*sim)->advance_to(5'000'000);
  EXPECT_TRUE((*sim)->collided());
  EXPECT_GT((*sim)->collision_us(), 0);
  EXPECT_LT((*sim)->truth().y_m, 0.75);
  EXPECT_FALSE(base.command({0.5, 0.0}).has_value());
  EXPECT_DOUBLE_EQ((*sim)->robot().true_v_mps(), 0.0);
}

TEST(Surfaces, FloorRegionsSelectTheSurface) {
  auto w = parse_world(R"(
format: evtr-world/1
name: floors
floor:
  default: carpet
  regions:
    - {surface: tile, rect: [0, 0, 2, 2]}
    - {surface: grass, polygon: [[1, 1], [3, 1], [3, 3]]}
walls: [{from: [-5, 5], to: [5, 5]}]
routes:
  r: {start: [0, 0, 0], steps: [[1, 0]]}
)",
                       "f.yaml");
  ASSERT_TRUE(w.has_value()) << w.error().message;
  auto scene = Scene::make(*w);
  auto idx = [&](const char* n) {
    for (std::size_t i = 0; i < w->surfaces.size(); ++i)
      if (w->surfaces[i].name == n) return static_cast<int>(i);
    return -1;
  };
  EXPECT_EQ((*scene)->surface_at({0.5, 0.5}), idx("tile"));
  EXPECT_EQ((*scene)->surface_at({2.5, 1.5}), idx("grass"));
  EXPECT_EQ((*scene)->surface_at({1.9, 1.05}), idx("grass"));  // the later region covers the earlier
  EXPECT_EQ((*scene)->surface_at({-1, -1}), idx("carpet"));
}

}  // namespace
