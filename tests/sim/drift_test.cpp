#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <vector>

#include "evtr/hw/sim/drift.hpp"
#include "evtr/hw/sim/world.hpp"

namespace {

namespace fs = std::filesystem;
using namespace evtr::sim;

// The default error model is calibrated so that an odometry-only repeat leaves the 1.35 m
// hallways after 5-20 % of the route, as the paper's Table II reports (17, 14 and 5 % for the
// 65, 100 and 200 m trajectories). The median over seeds is the robust figure: one run may
// drive far, as one of the paper's might have.
TEST(Drift, OdometryOnlyRepeatLeavesTheHallwayEarlyAsInThePaper) {
  struct Case { const char* world; double lo, hi; };
  for (const Case c : {Case{"indoor-1", 0.05, 0.25}, Case{"indoor-2", 0.04, 0.20}, Case{"indoor-3", 0.02, 0.12}}) {
    auto w = load_world(fs::path(EVTR_SOURCE_DIR) / "assets" / "worlds" / (std::string(c.world) + ".yaml"));
    ASSERT_TRUE(w.has_value()) << w.error().message;
    std::vector<double> fractions;
    for (std::uint64_t s = 1; s <= 5; ++s) {
      auto r = odometry_only_repeat(*w, w->routes.front(), 100 + s, 200 + s);
      ASSERT_TRUE(r.has_value()) << r.error().message;
      EXPECT_TRUE(r->collided) << c.world << " seed " << s;
      fractions.push_back(r->fraction);
    }
    std::sort(fractions.begin(), fractions.end());
    const double median = fractions[fractions.size() / 2];
    EXPECT_GE(median, c.lo) << c.world;
    EXPECT_LE(median, c.hi) << c.world;
  }
}

TEST(Drift, WithoutRunToRunErrorsTheRepeatFollowsTheTeach) {
  auto w = load_world(fs::path(EVTR_SOURCE_DIR) / "assets" / "worlds" / "smoke.yaml");
  ASSERT_TRUE(w.has_value());
  RobotConfig robot;
  robot.error_scale = 0.0;  // systematic errors only: they cancel between teach and repeat
  auto r = odometry_only_repeat(*w, w->routes.front(), 1, 2, robot);
  ASSERT_TRUE(r.has_value()) << r.error().message;
  EXPECT_FALSE(r->collided);
  EXPECT_DOUBLE_EQ(r->fraction, 1.0);
  EXPECT_LT(r->final_error_m, 0.1);
}

}  // namespace
