// NearestPointIndex against brute force on random point sets: uniform, clustered, on a line,
// with duplicates, with queries inside and far outside the grid, at automatic and forced cell sizes.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "evtr/metrics/nearest.hpp"

namespace evtr {
namespace {

NearestHit brute_force(const std::vector<Eigen::Vector2d>& points, const Eigen::Vector2d& q) {
  NearestHit best{0, std::numeric_limits<double>::infinity()};
  double best_d2 = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < points.size(); ++i) {
    const double d2 = (points[i] - q).squaredNorm();
    if (d2 < best_d2) {
      best_d2 = d2;
      best.index = i;
    }
  }
  best.distance_m = std::sqrt(best_d2);
  return best;
}

void expect_matches_brute_force(const std::vector<Eigen::Vector2d>& points, double cell_m, std::uint32_t seed,
                                double query_lo, double query_hi) {
  auto index = NearestPointIndex::make(points, cell_m);
  ASSERT_TRUE(index) << index.error().message;
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(query_lo, query_hi);
  int wrong = 0;
  for (int k = 0; k < 2000; ++k) {
    const Eigen::Vector2d q(u(rng), u(rng));
    const NearestHit expect = brute_force(points, q), got = index->nearest(q);
    // Equal up to rounding (the compiler may contract the distance differently in each loop);
    // another index only for a tie within that rounding.
    const double tol = 1e-12 * (1.0 + expect.distance_m);
    const bool ok = std::abs(got.distance_m - expect.distance_m) <= tol && (got.index == expect.index ||
                    std::abs((points[got.index] - q).norm() - expect.distance_m) <= tol);
    if (!ok && ++wrong <= 5)
      ADD_FAILURE() << "query (" << q.x() << ", " << q.y() << "): got " << got.index << " at " << got.distance_m
                    << ", brute force " << expect.index << " at " << expect.distance_m << " (cell " << index->cell_m() << ")";
  }
  EXPECT_EQ(wrong, 0);
}

TEST(NearestPointIndex, UniformRandomPointsMatchBruteForce) {
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> u(-50.0, 50.0);
  for (const std::size_t n : {1u, 2u, 17u, 1000u, 20000u}) {
    std::vector<Eigen::Vector2d> pts(n);
    for (auto& p : pts) p = {u(rng), u(rng)};
    SCOPED_TRACE(n);
    expect_matches_brute_force(pts, 0.0, 2, -60.0, 60.0);
  }
}

TEST(NearestPointIndex, QueriesFarOutsideTheGrid) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(0.0, 10.0);
  std::vector<Eigen::Vector2d> pts(500);
  for (auto& p : pts) p = {u(rng), u(rng)};
  expect_matches_brute_force(pts, 0.0, 4, -1000.0, 1000.0);
  expect_matches_brute_force(pts, 0.05, 5, -300.0, 300.0);
}

TEST(NearestPointIndex, ClusteredAndCollinearPoints) {
  std::mt19937 rng(6);
  std::normal_distribution<double> g(0.0, 0.2);
  std::vector<Eigen::Vector2d> clusters;
  for (int c = 0; c < 20; ++c) {
    const Eigen::Vector2d centre(7.0 * static_cast<double>(c), 3.0 * static_cast<double>(c % 4));
    for (int i = 0; i < 200; ++i) clusters.emplace_back(centre.x() + g(rng), centre.y() + g(rng));
  }
  expect_matches_brute_force(clusters, 0.0, 7, -10.0, 150.0);
  std::vector<Eigen::Vector2d> line;  // a straight corridor: zero height extent
  for (int i = 0; i < 5000; ++i) line.emplace_back(0.01 * static_cast<double>(i), 2.0);
  expect_matches_brute_force(line, 0.0, 8, -5.0, 55.0);
}

TEST(NearestPointIndex, DuplicatesGiveTheSmallestIndex) {
  std::vector<Eigen::Vector2d> pts;
  for (int rep = 0; rep < 3; ++rep)
    for (int i = 0; i < 50; ++i) pts.emplace_back(static_cast<double>(i % 7), static_cast<double>(i / 7));
  expect_matches_brute_force(pts, 0.0, 9, -3.0, 10.0);
  expect_matches_brute_force(pts, 1.0, 10, -3.0, 10.0);  // cell edges exactly on the points
  // Exact hits on duplicated points: brute force keeps the first.
  auto index = NearestPointIndex::make(pts);
  ASSERT_TRUE(index);
  for (std::size_t i = 0; i < 50; ++i) {
    const NearestHit hit = index->nearest(pts[i + 100]);
    EXPECT_EQ(hit.index, i);
    EXPECT_EQ(hit.distance_m, 0.0);
  }
}

TEST(NearestPointIndex, CoincidentPointsAndForcedCellSizes) {
  std::vector<Eigen::Vector2d> same(10, Eigen::Vector2d(3.0, -4.0));
  expect_matches_brute_force(same, 0.0, 11, -10.0, 10.0);
  std::mt19937 rng(12);
  std::uniform_real_distribution<double> u(-5.0, 5.0);
  std::vector<Eigen::Vector2d> pts(800);
  for (auto& p : pts) p = {u(rng), u(rng)};
  for (const double cell : {0.01, 0.3, 100.0}) {
    SCOPED_TRACE(cell);
    expect_matches_brute_force(pts, cell, 13, -8.0, 8.0);
  }
}

TEST(NearestPointIndex, RejectsBadInput) {
  EXPECT_FALSE(NearestPointIndex::make({}));
  std::vector<Eigen::Vector2d> nan{{0.0, 0.0}, {std::nan(""), 1.0}};
  EXPECT_FALSE(NearestPointIndex::make(nan));
  auto ok = NearestPointIndex::make(std::vector<Eigen::Vector2d>{{0.0, 0.0}, {1.0, 1.0}});
  ASSERT_TRUE(ok);
  EXPECT_TRUE(std::isnan(ok->nearest({std::nan(""), 0.0}).distance_m));  // defined, not UB
  EXPECT_EQ(ok->nearest({1e6, -1e6}).index, 0u);     // far away: still exact
  EXPECT_LT(ok->nearest({1e300, 1e300}).index, 2u);  // beyond the cell clamp: still a valid answer
  std::vector<Eigen::Vector2d> wide{{0.0, 0.0}, {1e6, 1e6}};
  auto r = NearestPointIndex::make(wide, 1e-3);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::invalid_argument);
}

}  // namespace
}  // namespace evtr
