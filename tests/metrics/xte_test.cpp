// Cross-track error and route progress on hand-made paths with known answers, and the fast XTE
// against brute force on a long route.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numbers>
#include <random>

#include "evtr/metrics/xte.hpp"
#include "path_util.hpp"

namespace evtr {
namespace {

using test::sample_arc;
using test::sample_polyline;

TEST(Xte, ParallelOffsetLineGivesTheOffset) {
  const auto teach = sample_polyline({{0.0, 0.0}, {100.0, 0.0}}, 0.01);
  const auto repeat = sample_polyline({{0.0, 0.25}, {100.0, 0.25}}, 0.013);
  auto xte = cross_track_errors(teach, repeat);
  ASSERT_TRUE(xte) << xte.error().message;
  ASSERT_EQ(xte->size(), repeat.size());
  // The nearest teach sample is at most half a teach step along the line from the foot point.
  for (const XteSample& s : *xte) {
    ASSERT_GE(s.xte_m, 0.25 - 1e-12);
    ASSERT_LE(s.xte_m, std::hypot(0.25, 0.005) + 1e-12);
  }
  const XteStats st = xte_stats(*xte);
  EXPECT_EQ(st.count, repeat.size());
  EXPECT_NEAR(st.mean_m, 0.25, 5e-5);
  EXPECT_LT(st.std_m, 5e-5);
  EXPECT_NEAR(st.max_m, 0.25, 5e-5);
  EXPECT_NEAR(xte->back().travelled_m, 100.0, 1e-9);
  EXPECT_EQ(xte->back().t_us, repeat.back().t_us);
}

TEST(Xte, ConcentricCircleGivesTheRadiusDifference) {
  const auto teach = sample_arc(10.0, 0.0, 1.0, 0.01);
  const auto repeat = sample_arc(10.4, 0.3, 1.0, 0.02);
  auto xte = cross_track_errors(teach, repeat);
  ASSERT_TRUE(xte);
  const XteStats st = xte_stats(*xte);
  EXPECT_NEAR(st.mean_m, 0.4, 1e-4);
  EXPECT_NEAR(st.max_m, 0.4, 1e-4);
  // Inside the circle as well: distance is unsigned.
  auto inner = cross_track_errors(teach, sample_arc(9.7, 0.1, 0.5, 0.02));
  ASSERT_TRUE(inner);
  EXPECT_NEAR(xte_stats(*inner).mean_m, 0.3, 1e-4);
}

TEST(Xte, StatsArePopulationStatistics) {
  std::vector<XteSample> s(4);
  for (int i = 0; i < 4; ++i) s[static_cast<std::size_t>(i)].xte_m = i + 1.0;
  const XteStats st = xte_stats(s);
  EXPECT_DOUBLE_EQ(st.mean_m, 2.5);
  EXPECT_DOUBLE_EQ(st.std_m, std::sqrt(1.25));  // numpy.std([1, 2, 3, 4])
  EXPECT_DOUBLE_EQ(st.max_m, 4.0);
  const XteStats none = xte_stats({});
  EXPECT_EQ(none.count, 0u);
  EXPECT_EQ(none.mean_m, 0.0);
}

TEST(Xte, SeriesByDistanceTravelled) {
  // The repeat drifts away linearly: XTE = 0.01 * x along a 10 m line.
  const auto teach = sample_polyline({{0.0, 0.0}, {10.0, 0.0}}, 0.001);
  std::vector<TrackSample> repeat;
  for (int i = 0; i <= 100; ++i) {
    const double x = 0.1 * i;
    repeat.push_back({i * 100'000, x, 0.01 * x});
  }
  auto xte = cross_track_errors(teach, repeat);
  ASSERT_TRUE(xte);
  auto bins = xte_by_distance(*xte, 1.0);
  ASSERT_TRUE(bins) << bins.error().message;
  // Travelled along the slanted line is x * sqrt(1 + 1e-4).
  const double k = std::sqrt(1.0 + 1e-4);
  ASSERT_EQ(bins->size(), static_cast<std::size_t>(std::floor(10.0 * k)) + 1);
  std::size_t total = 0;
  for (const XteBin& b : *bins) {
    total += b.count;
    if (b.count == 0) continue;
    // Samples in bin [from, to) have x in [from / k, to / k): XTE within that range.
    EXPECT_GE(b.mean_m, 0.01 * b.from_m / k - 1e-3);
    EXPECT_LE(b.max_m, 0.01 * b.to_m / k + 1e-3);
  }
  EXPECT_EQ(total, repeat.size());
  EXPECT_NEAR((*bins)[0].mean_m, 0.01 * 0.45, 1e-3);  // x = 0 .. 0.9
  EXPECT_FALSE(xte_by_distance(*xte, 0.0));
  EXPECT_FALSE(xte_by_distance(*xte, 1e-9));  // 10^10 bins
}

TEST(Xte, RejectsEmptyTeachAndNonFiniteRepeat) {
  const auto teach = sample_polyline({{0.0, 0.0}, {1.0, 0.0}}, 0.1);
  EXPECT_FALSE(cross_track_errors({}, teach));
  std::vector<TrackSample> bad{{0, 0.0, std::numeric_limits<double>::infinity()}};
  EXPECT_FALSE(cross_track_errors(teach, bad));
  auto empty = cross_track_errors(teach, {});
  ASSERT_TRUE(empty);
  EXPECT_TRUE(empty->empty());
}

TEST(Progress, RepeatThatStopsEarly) {
  const auto teach = sample_polyline({{0.0, 0.0}, {100.0, 0.0}}, 0.01);
  const auto repeat = sample_polyline({{0.0, 0.1}, {37.0, 0.12}}, 0.02);
  auto p = furthest_progress_m(teach, repeat);
  ASSERT_TRUE(p) << p.error().message;
  EXPECT_NEAR(*p, 37.0, 1e-6);
  EXPECT_NEAR(path_length_m(teach), 100.0, 1e-9);
}

TEST(Progress, CornerRouteMeasuresAlongThePath) {
  // L-shaped route, 30 m then 20 m; the repeat cuts the corner slightly and stops 5 m after it.
  const auto teach = sample_polyline({{0.0, 0.0}, {30.0, 0.0}, {30.0, 20.0}}, 0.01);
  const auto repeat = sample_polyline({{0.0, 0.05}, {29.8, 0.2}, {29.9, 5.0}}, 0.02);
  auto p = furthest_progress_m(teach, repeat);
  ASSERT_TRUE(p);
  EXPECT_NEAR(*p, 35.0, 1e-6);
}

TEST(Progress, CircularRouteIsNotFinishedAtItsStart) {
  // Start and end of the teach coincide: the nearest teach sample of the repeat's first samples
  // is as much the end as the start. Half way round is half the route.
  const auto teach = sample_arc(10.0, 0.0, 1.0, 0.01);
  const auto repeat = sample_arc(10.1, 0.0, 0.5, 0.02);
  auto p = furthest_progress_m(teach, repeat);
  ASSERT_TRUE(p);
  EXPECT_NEAR(*p / path_length_m(teach), 0.5, 1e-3);
}

TEST(Progress, OutAndBackRouteCountsTheWayBack) {
  // Out 50 m, a U-turn into the lane 1 m beside, and back; the repeat stops 30 m into the way
  // back, closer to the route's start than to its turn.
  const auto teach = sample_polyline({{0.0, 0.0}, {50.0, 0.0}, {50.0, 1.0}, {0.0, 1.0}}, 0.01);
  const auto repeat = sample_polyline({{0.0, 0.05}, {49.9, 0.05}, {49.9, 0.95}, {20.0, 0.95}}, 0.02);
  auto p = furthest_progress_m(teach, repeat);
  ASSERT_TRUE(p);
  EXPECT_NEAR(*p, 81.0, 1e-3);
  // Reversing before the turn is no progress: the way back's samples are out of the window.
  const auto reverse = sample_polyline({{0.0, 0.05}, {30.0, 0.05}, {10.0, 0.05}}, 0.02);
  auto q = furthest_progress_m(teach, reverse);
  ASSERT_TRUE(q);
  EXPECT_NEAR(*q, 30.0, 1e-3);
}

TEST(Progress, RejectsBadInput) {
  const auto teach = sample_polyline({{0.0, 0.0}, {1.0, 0.0}}, 0.1);
  EXPECT_FALSE(furthest_progress_m(std::span(teach).first(1), teach));
  EXPECT_FALSE(furthest_progress_m(teach, teach, 0.0));
  auto none = furthest_progress_m(teach, {});
  ASSERT_TRUE(none);
  EXPECT_EQ(*none, 0.0);
}

// A winding 381 m route (the longest outdoor route) with tens of thousands of samples: the
// fast XTE equals brute force, and takes milliseconds.
TEST(Xte, LongRouteMatchesBruteForce) {
  std::vector<Eigen::Vector2d> corners{{0.0, 0.0}};
  std::mt19937 rng(42);
  std::uniform_real_distribution<double> turn(-1.2, 1.2), leg(5.0, 25.0);
  double heading = 0.0, length = 0.0;
  while (length < 381.0) {
    heading += turn(rng);
    const double l = std::min(leg(rng), 381.0 - length);
    corners.push_back(corners.back() + l * Eigen::Vector2d(std::cos(heading), std::sin(heading)));
    length += l;
  }
  const auto teach = sample_polyline(corners, 0.01);   // ~38,000 samples
  auto repeat = sample_polyline(corners, 0.0095);      // ~40,000 samples, with lateral noise
  std::normal_distribution<double> noise(0.0, 0.1);
  for (TrackSample& s : repeat) {
    s.x_m += noise(rng);
    s.y_m += noise(rng);
  }
  ASSERT_GT(teach.size(), 30'000u);
  const auto t0 = std::chrono::steady_clock::now();
  auto xte = cross_track_errors(teach, repeat);
  const auto t1 = std::chrono::steady_clock::now();
  ASSERT_TRUE(xte);
  auto progress = furthest_progress_m(teach, repeat);
  const auto t2 = std::chrono::steady_clock::now();
  ASSERT_TRUE(progress);
  EXPECT_NEAR(*progress, path_length_m(teach), 0.5);
  std::printf("[ timing ] XTE of %zu repeat samples against %zu teach samples: %.1f ms; progress: %.1f ms\n",
              repeat.size(), teach.size(), std::chrono::duration<double, std::milli>(t1 - t0).count(),
              std::chrono::duration<double, std::milli>(t2 - t1).count());
  for (std::size_t i = 0; i < repeat.size(); i += 37) {
    double best = std::numeric_limits<double>::infinity();
    std::size_t best_i = 0;
    for (std::size_t j = 0; j < teach.size(); ++j) {
      const double d2 = std::pow(teach[j].x_m - repeat[i].x_m, 2) + std::pow(teach[j].y_m - repeat[i].y_m, 2);
      if (d2 < best) {
        best = d2;
        best_i = j;
      }
    }
    ASSERT_NEAR((*xte)[i].xte_m, std::sqrt(best), 1e-12) << "sample " << i;
    ASSERT_EQ((*xte)[i].teach_index, best_i) << "sample " << i;
  }
}

}  // namespace
}  // namespace evtr
