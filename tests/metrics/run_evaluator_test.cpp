// The evaluation one sample at a time (RunEvaluator, ProgressTracker) against the whole-run
// functions it must agree with to the last bit (cross_track_errors, xte_stats, xte_by_distance),
// its bounded XTE series, and route progress lap after lap on a closed path.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "evtr/common/decimated.hpp"
#include "evtr/metrics/run_evaluator.hpp"
#include "path_util.hpp"

namespace evtr {
namespace {

using test::sample_polyline;

// A repeat that wanders about the teach path: seeded noise on a path offset from it.
std::vector<TrackSample> wandering(const std::vector<Eigen::Vector2d>& corners, double step_m, unsigned seed) {
  auto r = sample_polyline(corners, step_m);
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, 0.03);
  for (auto& s : r) s.x_m += noise(rng), s.y_m += 0.02 + noise(rng);
  return r;
}

XteReplay replay_of(const std::vector<XteSample>& samples) {
  return [&samples](const std::function<void(double)>& f) -> Result<void> {
    for (const XteSample& x : samples) f(x.xte_m);
    return {};
  };
}

TEST(RunEvaluator, AgreesBitForBitWithTheWholeRunFunctions) {
  const auto teach = sample_polyline({{0.0, 0.0}, {20.0, 0.0}, {20.0, 10.0}, {5.0, 10.0}}, 0.01);
  const auto repeat = wandering({{0.0, 0.0}, {20.0, 0.0}, {20.0, 10.0}, {12.0, 10.0}}, 0.01, 3);
  auto ev = RunEvaluator::make(teach);
  ASSERT_TRUE(ev) << ev.error().message;
  std::vector<XteSample> online;
  for (const auto& s : repeat) {
    auto x = ev->add(s);
    ASSERT_TRUE(x) << x.error().message;
    online.push_back(*x);
  }
  auto done = ev->finish({.lost = true}, 1234, 25.0, 99.0, replay_of(online));
  ASSERT_TRUE(done) << done.error().message;

  auto whole = cross_track_errors(teach, repeat);
  ASSERT_TRUE(whole);
  ASSERT_EQ(whole->size(), online.size());
  for (std::size_t i = 0; i < online.size(); ++i) {
    ASSERT_EQ(online[i].xte_m, (*whole)[i].xte_m) << i;
    ASSERT_EQ(online[i].travelled_m, (*whole)[i].travelled_m) << i;
    ASSERT_EQ(online[i].teach_index, (*whole)[i].teach_index) << i;
  }
  const XteStats stats = xte_stats(*whole);
  EXPECT_EQ(done->xte.mean_m, stats.mean_m);
  EXPECT_EQ(done->xte.std_m, stats.std_m);
  EXPECT_EQ(done->xte.max_m, stats.max_m);
  EXPECT_EQ(done->summary.xte_std_m, stats.std_m);
  auto bins = xte_by_distance(*whole, 0.5);
  ASSERT_TRUE(bins);
  ASSERT_EQ(done->by_distance.size(), bins->size());
  for (std::size_t b = 0; b < bins->size(); ++b) {
    EXPECT_EQ(done->by_distance[b].mean_m, (*bins)[b].mean_m) << b;
    EXPECT_EQ(done->by_distance[b].max_m, (*bins)[b].max_m) << b;
    EXPECT_EQ(done->by_distance[b].count, (*bins)[b].count) << b;
  }
  auto progress = furthest_progress_m(teach, repeat);
  ASSERT_TRUE(progress);
  EXPECT_EQ(done->progress_m, *progress);
  EXPECT_NEAR(done->progress_m, 38.0, 0.1);
  EXPECT_EQ(done->summary.length_fraction, *progress / path_length_m(teach));
  EXPECT_EQ(done->summary.failure_reason, "lost");
  EXPECT_EQ(done->summary.corrections, 1234);
  EXPECT_EQ(done->summary.match_latency_us_p50, 25.0);
  EXPECT_EQ(done->summary.match_latency_us_p99, 99.0);
  EXPECT_EQ(done->travelled_m, whole->back().travelled_m);
  EXPECT_EQ(done->duration_s, to_seconds(repeat.back().t_us - repeat.front().t_us));
  EXPECT_EQ(done->summary.correction_rate_hz, 1234.0 / done->duration_s);
}

TEST(RunEvaluator, KeepsABoundedEvenlySpacedSeries) {
  const auto teach = sample_polyline({{0.0, 0.0}, {100.0, 0.0}}, 0.05);
  const auto repeat = wandering({{0.0, 0.0}, {100.0, 0.0}}, 0.005, 4);  // 20,001 samples
  ASSERT_GT(repeat.size(), 4 * RunEvaluator::kSeries);
  auto ev = RunEvaluator::make(teach);
  ASSERT_TRUE(ev);
  std::vector<XteSample> all;
  for (const auto& s : repeat) all.push_back(*ev->add(s));
  auto done = ev->finish({.reached_end = true}, 0, 0.0, 0.0, replay_of(all));
  ASSERT_TRUE(done);
  const auto& series = done->samples;
  ASSERT_LE(series.size(), RunEvaluator::kSeries + 1);
  ASSERT_GE(series.size(), RunEvaluator::kSeries / 2);
  // Every k-th sample from the first, then the last.
  const std::size_t k = all.size() / (series.size() - 1) >= 4 ? 8 : 4;
  for (std::size_t i = 0; i + 1 < series.size(); ++i) ASSERT_EQ(series[i].t_us, all[i * k].t_us) << i;
  EXPECT_EQ(series.back().t_us, all.back().t_us);
  // A replay that fails fails the evaluation.
  auto bad = ev->finish({}, 0, 0.0, 0.0, [](const std::function<void(double)>&) -> Result<void> {
    return fail(ErrorCode::io, "scratch: read failed");
  });
  ASSERT_FALSE(bad);
  EXPECT_EQ(bad.error().message, "scratch: read failed");
}

TEST(RunEvaluator, RejectsBadSamplesAndInput) {
  const auto teach = sample_polyline({{0.0, 0.0}, {10.0, 0.0}}, 0.1);
  auto ev = RunEvaluator::make(teach);
  ASSERT_TRUE(ev);
  auto nan = ev->add({0, std::nan(""), 0.0});
  ASSERT_FALSE(nan);
  EXPECT_EQ(nan.error().message, "repeat sample 0 has a non-finite position");
  EXPECT_EQ(ev->count(), 0u);
  EXPECT_FALSE(RunEvaluator::make(std::span(teach).first(1)));
  EXPECT_FALSE(RunEvaluator::make(teach, {}, 0));
  EXPECT_FALSE(RunEvaluator::make(teach, {.progress_window_m = 2.0, .series_bin_m = 0.0}));
  EXPECT_FALSE(ev->finish({}, -1, 0.0, 0.0, replay_of({})));
}

// A 10 x 5 m rectangle (30 m), taught counter-clockwise from (0, 0) back to it.
std::vector<Eigen::Vector2d> rectangle_laps(int laps, double extra_m = 0.0) {
  std::vector<Eigen::Vector2d> c{{0.0, 0.0}};
  for (int i = 0; i < laps; ++i) {
    c.push_back({10.0, 0.0});
    c.push_back({10.0, 5.0});
    c.push_back({0.0, 5.0});
    c.push_back({0.0, 0.0});
  }
  if (extra_m > 0.0) c.push_back({extra_m, 0.0});
  return c;
}

TEST(ProgressTracker, CountsLapAfterLapOnAClosedPath) {
  const auto teach = sample_polyline(rectangle_laps(1), 0.01);
  const auto two = wandering(rectangle_laps(2), 0.02, 5);
  auto closed = ProgressTracker::make(teach, 2.0, true);
  ASSERT_TRUE(closed) << closed.error().message;
  for (const auto& s : two) closed->add({s.x_m, s.y_m});
  EXPECT_NEAR(closed->furthest_m(), 60.0, 0.1);
  // The open tracker stops at the end of the path: the second lap is not progress there.
  auto open = ProgressTracker::make(teach, 2.0, false);
  ASSERT_TRUE(open);
  for (const auto& s : two) open->add({s.x_m, s.y_m});
  EXPECT_NEAR(open->furthest_m(), 30.0, 0.1);

  // Half way round the second of two laps: length_fraction is over both laps.
  const auto part = wandering(rectangle_laps(1, 7.5), 0.02, 6);
  auto ev = RunEvaluator::make(teach, {}, 2);
  ASSERT_TRUE(ev);
  std::vector<XteSample> all;
  for (const auto& s : part) all.push_back(*ev->add(s));
  auto done = ev->finish({.collided = true}, 0, 0.0, 0.0, replay_of(all));
  ASSERT_TRUE(done);
  EXPECT_NEAR(done->progress_m, 37.5, 0.1);
  EXPECT_NEAR(done->summary.length_fraction, 37.5 / 60.0, 0.002);
  EXPECT_NEAR(done->teach_length_m, 30.0, 1e-6);
  EXPECT_FALSE(ProgressTracker::make(std::vector<TrackSample>(3, TrackSample{0, 1.0, 1.0}), 2.0, true));
}

TEST(Decimated, KeepsEveryKthItemWithinItsCapacity) {
  Decimated<int> d(8);
  for (int i = 0; i < 5; ++i) d.push(i);
  EXPECT_EQ(d.series(), (std::vector<int>{0, 1, 2, 3, 4}));
  for (int i = 5; i < 100; ++i) d.push(i);
  // Capacity 8 over 100 items: every 16th, then the last.
  EXPECT_EQ(d.stride(), 16u);
  EXPECT_EQ(d.series(), (std::vector<int>{0, 16, 32, 48, 64, 80, 96, 99}));
  Decimated<int> exact(8);
  for (int i = 0; i <= 96; ++i) exact.push(i);
  EXPECT_EQ(exact.series(), (std::vector<int>{0, 16, 32, 48, 64, 80, 96}));  // the last was kept: not twice
  EXPECT_TRUE(Decimated<int>(8).series().empty());
}

}  // namespace
}  // namespace evtr
