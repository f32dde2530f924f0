// The teach recorder on hand-made trajectories: node spacing, heading steps and turning nodes.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <vector>

#include "evtr/map/teach_recorder.hpp"

namespace evtr {
namespace {

constexpr double kPi = std::numbers::pi;

// A recorder with default thresholds whose sink collects the nodes.
struct Fixture {
  std::vector<MapNode> nodes;
  std::vector<std::uint8_t> first_pixels;
  TeachRecorder recorder = *TeachRecorder::make({}, [this](const MapNode& n, FrameView f) -> Result<void> {
    nodes.push_back(n);
    first_pixels.push_back(f.data[0]);
    return {};
  });
};

BinaryFrame frame_with(std::uint8_t v) { return {4, 2, std::vector<std::uint8_t>(8, v)}; }

TEST(TeachRecorder, StraightLineStoresEveryDeltaD) {
  Fixture fx;
  const BinaryFrame f = frame_with(1);
  // 1 cm per frame over 2.05 m: nodes at 0, 0.20, ..., 2.00 m.
  for (int i = 0; i <= 205; ++i) {
    auto r = fx.recorder.add(f.view(), Pose2{0.01 * i, 0.0, 0.0}, 1000 * i);
    ASSERT_TRUE(r) << r.error().message;
  }
  ASSERT_EQ(fx.nodes.size(), 11u);
  for (std::size_t k = 0; k < fx.nodes.size(); ++k) {
    EXPECT_EQ(fx.nodes[k].id, k);
    EXPECT_NEAR(fx.nodes[k].T_odom_base.x_m, 0.2 * static_cast<double>(k), 1e-9);
    EXPECT_EQ(fx.nodes[k].kind, NodeKind::normal);
    EXPECT_EQ(fx.nodes[k].t_us, 20'000 * static_cast<TimeUs>(k));
  }
  EXPECT_EQ(fx.recorder.nodes(), 11u);
}

TEST(TeachRecorder, FirstFrameIsNodeZeroAndStandingStillAddsNothing) {
  Fixture fx;
  const BinaryFrame f = frame_with(1);
  for (int i = 0; i < 100; ++i) {
    auto r = fx.recorder.add(f.view(), Pose2{1.0, 2.0, 0.5}, 10 * i);
    ASSERT_TRUE(r);
    EXPECT_EQ(*r, i == 0);
  }
  ASSERT_EQ(fx.nodes.size(), 1u);
  EXPECT_EQ(fx.nodes[0].id, 0u);
  EXPECT_EQ(fx.nodes[0].kind, NodeKind::normal);
  EXPECT_EQ(fx.first_pixels[0], 1);
}

TEST(TeachRecorder, InPlaceTurnMakesTurningNodesEveryDeltaAlpha) {
  Fixture fx;
  const BinaryFrame f = frame_with(0);
  // A full turn on the spot in 1 degree steps, through the +-pi wrap.
  for (int i = 0; i <= 360; ++i) {
    const double yaw = wrap_angle(i * kPi / 180.0);
    ASSERT_TRUE(fx.recorder.add(f.view(), Pose2{0.0, 0.0, yaw}, i));
  }
  // 0, 15, ..., 360 degrees.
  ASSERT_EQ(fx.nodes.size(), 25u);
  EXPECT_EQ(fx.nodes[0].kind, NodeKind::normal);
  for (std::size_t k = 1; k < fx.nodes.size(); ++k) {
    EXPECT_EQ(fx.nodes[k].kind, NodeKind::turning) << k;
    EXPECT_NEAR(std::fabs(wrap_angle(fx.nodes[k].T_odom_base.yaw_rad - fx.nodes[k - 1].T_odom_base.yaw_rad)),
                15.0 * kPi / 180.0, 1e-9);
  }
}

TEST(TeachRecorder, ArcSplitsBetweenDistanceAndHeadingSteps) {
  // Radius 0.5 m: 0.2 m of arc turn 22.9 deg, so the heading decides: a node every 15 deg,
  // 0.131 m apart, which is more than half a step: normal nodes.
  {
    Fixture fx;
    const BinaryFrame f = frame_with(1);
    const double r = 0.5;
    for (int i = 0; i <= 900; ++i) {
      const double a = i * 0.001;  // 0.5 mm of arc per frame, 0.9 rad in total
      ASSERT_TRUE(fx.recorder.add(f.view(), Pose2{r * std::sin(a), r * (1 - std::cos(a)), a}, i));
    }
    const double step_deg = 15.0;
    EXPECT_EQ(fx.nodes.size(), static_cast<std::size_t>(0.9 * 180.0 / kPi / step_deg) + 1);
    for (std::size_t k = 1; k < fx.nodes.size(); ++k) {
      EXPECT_EQ(fx.nodes[k].kind, NodeKind::normal);
      const double d = (fx.nodes[k].T_odom_base.t() - fx.nodes[k - 1].T_odom_base.t()).norm();
      EXPECT_NEAR(d, 2 * r * std::sin(7.5 * kPi / 180.0), 1e-3);
    }
  }
  // Radius 0.3 m: 15 deg of arc is 0.079 m, less than half a step: turning nodes.
  {
    Fixture fx;
    const BinaryFrame f = frame_with(1);
    const double r = 0.3;
    for (int i = 0; i <= 1000; ++i) {
      const double a = i * 0.001;
      ASSERT_TRUE(fx.recorder.add(f.view(), Pose2{r * std::sin(a), r * (1 - std::cos(a)), a}, i));
    }
    ASSERT_GE(fx.nodes.size(), 3u);
    for (std::size_t k = 1; k < fx.nodes.size(); ++k) EXPECT_EQ(fx.nodes[k].kind, NodeKind::turning);
  }
  // Radius 5 m: the distance decides (0.2 m = 2.3 deg).
  {
    Fixture fx;
    const BinaryFrame f = frame_with(1);
    const double r = 5.0;
    for (int i = 0; i <= 1000; ++i) {
      const double a = i * 0.0002;  // 1 mm of arc per frame, 1 m in total
      ASSERT_TRUE(fx.recorder.add(f.view(), Pose2{r * std::sin(a), r * (1 - std::cos(a)), a}, i));
    }
    EXPECT_EQ(fx.nodes.size(), 5u);  // chord 0.2 m needs 0.201 m of arc: 0, 0.201, ..., 0.804
    for (const auto& n : fx.nodes) EXPECT_EQ(n.kind, NodeKind::normal);
  }
}

TEST(TeachRecorder, CustomThresholdsAndHalfStepBoundary) {
  std::vector<MapNode> nodes;
  auto rec = TeachRecorder::make({1.0, kPi / 2}, [&](const MapNode& n, FrameView) -> Result<void> {
    nodes.push_back(n);
    return {};
  });
  ASSERT_TRUE(rec);
  const BinaryFrame f = frame_with(1);
  ASSERT_TRUE(rec->add(f.view(), Pose2{0, 0, 0}, 0));
  ASSERT_TRUE(rec->add(f.view(), Pose2{0.49, 0, kPi / 2}, 1));  // turned 90 deg, moved 0.49 < 0.5: turning
  ASSERT_TRUE(rec->add(f.view(), Pose2{0.49, 0.51, kPi}, 2));   // turned, moved 0.51: normal
  ASSERT_TRUE(rec->add(f.view(), Pose2{0.49, 1.0, kPi}, 3));    // 0.49 m, no turn: nothing
  ASSERT_TRUE(rec->add(f.view(), Pose2{0.49, 1.51, kPi}, 4));   // 1.0 m: normal
  ASSERT_EQ(nodes.size(), 4u);
  EXPECT_EQ(nodes[1].kind, NodeKind::turning);
  EXPECT_EQ(nodes[2].kind, NodeKind::normal);
  EXPECT_EQ(nodes[3].kind, NodeKind::normal);
  EXPECT_EQ(nodes[3].t_us, 4);
}

TEST(TeachRecorder, RejectsBadInputAndKeepsStateOnSinkFailure) {
  EXPECT_FALSE(TeachRecorder::make({0.0, 0.1}, [](const MapNode&, FrameView) -> Result<void> { return {}; }));
  EXPECT_FALSE(TeachRecorder::make({0.2, -1.0}, [](const MapNode&, FrameView) -> Result<void> { return {}; }));
  EXPECT_FALSE(TeachRecorder::make({}, NodeSink{}));

  bool fail_next = true;
  std::vector<MapNode> nodes;
  auto rec = TeachRecorder::make({}, [&](const MapNode& n, FrameView) -> Result<void> {
    if (fail_next) return fail(ErrorCode::io, "disk full");
    nodes.push_back(n);
    return {};
  });
  ASSERT_TRUE(rec);
  const BinaryFrame f = frame_with(1);
  auto r = rec->add(f.view(), Pose2{}, 0);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().message, "disk full");
  EXPECT_EQ(rec->nodes(), 0u);
  fail_next = false;
  ASSERT_TRUE(rec->add(f.view(), Pose2{}, 0));
  ASSERT_EQ(nodes.size(), 1u);
  EXPECT_EQ(nodes[0].id, 0u);

  EXPECT_FALSE(rec->add(FrameView{}, Pose2{}, 1));                           // empty
  const BinaryFrame other{2, 2, std::vector<std::uint8_t>(4, 1)};
  EXPECT_FALSE(rec->add(other.view(), Pose2{1, 0, 0}, 2));                   // other size
  EXPECT_FALSE(rec->add(f.view(), Pose2{1, 0, 0}, -5));                      // time goes back
  EXPECT_EQ(rec->nodes(), 1u);
  rec->reset();
  ASSERT_TRUE(rec->add(other.view(), Pose2{5, 5, 0}, -10));
  EXPECT_EQ(nodes.back().id, 0u);
}

}  // namespace
}  // namespace evtr
