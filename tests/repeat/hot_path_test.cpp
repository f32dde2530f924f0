// The per-frame localiser calls (window, update, advance) and the controllers do not allocate.
#include <gtest/gtest.h>

#include <vector>

#include "alloc_counter.hpp"
#include "evtr/control/polar_controller.hpp"
#include "evtr/control/sliding_mode_controller.hpp"
#include "evtr/repeat/localiser.hpp"

namespace evtr {
namespace {

TEST(HotPath, LocaliserAndControllersDoNotAllocate) {
  std::vector<MapNode> nodes;
  for (std::uint32_t i = 0; i < 200; ++i) nodes.push_back({i, i * 1000, {0.2 * i, 0.0, 0.0}, NodeKind::normal});
  auto made = Localiser::make(nodes, LocaliserConfig{});
  ASSERT_TRUE(made);
  Localiser& l = *made;
  ASSERT_TRUE(l.start(10, {2.0, 0.0, 0.0}, 0));
  std::vector<CandidateMatch> matches(9);
  for (std::size_t i = 0; i < matches.size(); ++i) {
    matches[i].score = 0.2 + 0.05 * static_cast<double>(i);
    matches[i].theta_rad = 0.01;
  }
  PolarController polar({}, {});
  SlidingModeController smc({}, {});
  Pose2 pose{2.0, 0.0, 0.0};
  const std::size_t before = test::allocations();
  int applied = 0;
  for (int i = 1; i <= 2000; ++i) {
    ASSERT_EQ(l.window().size(), matches.size());
    l.update(pose, i * 2000, matches);
    applied += l.last_correction().applied ? 1 : 0;
    const auto cmd = polar.update(pose, l.goal().T_odom_goal, l.goal().stop, 0.002);
    smc.update(pose, l.goal().T_odom_goal, l.goal().stop, cmd.v_mps, cmd.w_radps, 0.002);
    pose = pose * Pose2{cmd.v_mps * 0.002, 0.0, cmd.w_radps * 0.002};
    l.advance(pose);
  }
  EXPECT_EQ(test::allocations(), before);
  EXPECT_GT(applied, 500);  // corrections apply while u is in [0, 1] (about a third of each step here)
  EXPECT_GT(l.goal().index, 12u);  // it moved along the route
}

}  // namespace
}  // namespace evtr
