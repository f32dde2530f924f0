#pragma once
// Shared helpers of the map tests: small parameter sets, seeded frames, node comparison.

#include <gtest/gtest.h>

#include <cstdint>
#include <random>
#include <vector>

#include "evtr/map/map_store.hpp"

namespace evtr::test {

/// Parameters of a small map (64x36 frames from a 256x144 sensor) so tests stay fast.
inline MapParameters small_parameters() {
  MapParameters p;
  p.sensor = {256, 144};
  p.binning = 4;
  p.frame = {64, 36};
  p.compress = 4;
  return p;
}

/// A seeded random binary frame of the given size.
inline BinaryFrame random_frame(int w, int h, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::bernoulli_distribution on(0.2);
  BinaryFrame f{w, h, std::vector<std::uint8_t>(static_cast<std::size_t>(w) * static_cast<std::size_t>(h))};
  for (auto& v : f.data) v = on(rng) ? 1 : 0;
  return f;
}

/// A node with a pose that is not exactly representable in short decimals.
inline MapNode test_node(std::uint32_t id) {
  const double k = static_cast<double>(id);
  return {id, 1000 + 50'000 * static_cast<TimeUs>(id), Pose2{0.2 * k + 1e-7, -0.1 * k / 3.0, 0.01 * k - 0.3},
          id % 3 == 2 ? NodeKind::turning : NodeKind::normal};
}

/// Exact equality of two nodes.
inline void expect_same_node(const MapNode& a, const MapNode& b) {
  EXPECT_EQ(a.id, b.id);
  EXPECT_EQ(a.t_us, b.t_us);
  EXPECT_EQ(a.T_odom_base.x_m, b.T_odom_base.x_m);
  EXPECT_EQ(a.T_odom_base.y_m, b.T_odom_base.y_m);
  EXPECT_EQ(a.T_odom_base.yaw_rad, b.T_odom_base.yaw_rad);
  EXPECT_EQ(a.kind, b.kind);
}

}  // namespace evtr::test
