// Success criteria, nearest-rank percentiles, the result.json fields and whole-run evaluation.
#include <gtest/gtest.h>

#include <algorithm>
#include <numeric>
#include <random>
#include <string>
#include <vector>

#include "evtr/metrics/summary.hpp"
#include "path_util.hpp"

namespace evtr {
namespace {

using test::sample_polyline;

TEST(Verdict, SuccessNeedsTheEndAndNoFailure) {
  EXPECT_TRUE(judge({.reached_end = true}).success);
  EXPECT_FALSE(judge({.reached_end = true}).failure_reason);
  EXPECT_EQ(judge({}).failure_reason, "incomplete");
  EXPECT_EQ(judge({.reached_end = true, .collided = true}).failure_reason, "collision");
  EXPECT_EQ(judge({.lost = true}).failure_reason, "lost");
  // A refused start is its own reason, so tables tell it from losing the route.
  EXPECT_EQ(judge({.not_localised = true}).failure_reason, "not_localised");
  EXPECT_EQ(judge({.not_localised = true, .timed_out = true}).failure_reason, "not_localised");
  EXPECT_EQ(judge({.reached_end = true, .timed_out = true}).failure_reason, "timeout");
  EXPECT_EQ(judge({.aborted = true}).failure_reason, "aborted");
  // Several failures: the most serious.
  EXPECT_EQ(judge({.collided = true, .lost = true, .timed_out = true}).failure_reason, "collision");
  EXPECT_EQ(judge({.lost = true, .timed_out = true, .aborted = true}).failure_reason, "lost");
  EXPECT_EQ(judge({.reached_end = true, .off_route = true}).failure_reason, "off_route");
  EXPECT_FALSE(judge({.reached_end = true, .off_route = true}).success);
  EXPECT_EQ(judge({.lost = true, .off_route = true}).failure_reason, "lost");
  EXPECT_EQ(judge({.off_route = true, .timed_out = true}).failure_reason, "off_route");
  EXPECT_FALSE(judge({.reached_end = true, .lost = true}).success);
}

double pct(std::vector<double> v, double p) { return percentile_nearest_rank(v, p); }

TEST(Percentile, NearestRank) {
  // The textbook example: 15, 20, 35, 40, 50.
  const std::vector<double> v{50, 15, 40, 20, 35};
  EXPECT_EQ(pct(v, 5), 15);
  EXPECT_EQ(pct(v, 30), 20);
  EXPECT_EQ(pct(v, 40), 20);
  EXPECT_EQ(pct(v, 50), 35);
  EXPECT_EQ(pct(v, 100), 50);
  EXPECT_EQ(pct(v, 0), 15);
  EXPECT_EQ(pct(v, 150), 50);  // clamped
  std::vector<double> hundred(100);
  std::iota(hundred.begin(), hundred.end(), 1.0);
  std::shuffle(hundred.begin(), hundred.end(), std::mt19937(1));
  EXPECT_EQ(pct(hundred, 50), 50);
  EXPECT_EQ(pct(hundred, 99), 99);
  EXPECT_EQ(pct(hundred, 99.5), 100);
  EXPECT_EQ(pct({7.5}, 99), 7.5);
  EXPECT_EQ(pct({}, 50), 0.0);
  // Against sorting on random data.
  std::mt19937 rng(2);
  std::exponential_distribution<double> e(0.001);
  for (int n : {3, 10, 999, 1000, 1001}) {
    std::vector<double> r(static_cast<std::size_t>(n));
    for (auto& x : r) x = e(rng);
    std::vector<double> sorted = r;
    std::sort(sorted.begin(), sorted.end());
    for (double p : {1.0, 50.0, 90.0, 99.0}) {
      const auto rank = static_cast<std::size_t>(std::ceil(p / 100.0 * n));
      EXPECT_EQ(pct(r, p), sorted[rank - 1]) << "n " << n << " p " << p;
    }
  }
}

TEST(Summary, FieldsInResultJsonOrderWithTypes) {
  RunSummary s;
  s.success = false;
  s.failure_reason = "lost";
  s.length_fraction = 0.25;
  s.corrections = 12;
  const auto f = summary_fields(s);
  const std::vector<std::string> keys{"success", "failure_reason", "length_fraction", "xte_mean_m",
                                      "xte_std_m", "xte_max_m", "corrections", "correction_rate_hz",
                                      "match_latency_us_p50", "match_latency_us_p99"};
  ASSERT_EQ(f.size(), keys.size());
  for (std::size_t i = 0; i < keys.size(); ++i) EXPECT_EQ(f[i].key, keys[i]);
  EXPECT_EQ(std::get<bool>(f[0].value), false);
  EXPECT_EQ(std::get<std::string>(f[1].value), "lost");
  EXPECT_EQ(std::get<double>(f[2].value), 0.25);
  EXPECT_EQ(std::get<std::int64_t>(f[6].value), 12);
  for (std::size_t i : {3u, 4u, 5u, 7u, 8u, 9u}) EXPECT_TRUE(std::holds_alternative<double>(f[i].value)) << keys[i];
  s.success = true;
  s.failure_reason.reset();
  EXPECT_TRUE(std::holds_alternative<std::monostate>(summary_fields(s)[1].value));  // JSON null
}

TEST(Evaluate, SuccessfulRun) {
  const auto teach = sample_polyline({{0.0, 0.0}, {20.0, 0.0}, {20.0, 10.0}}, 0.01);
  // 0.05 m to the left all the way, sampled every 0.02 m at 50 Hz (1 m/s): 30 s.
  const auto repeat = sample_polyline({{0.0, 0.05}, {19.95, 0.05}, {19.95, 10.0}}, 0.02);
  std::vector<double> latencies(1000);
  std::iota(latencies.begin(), latencies.end(), 1.0);
  RunRecord rec{teach, repeat, {.reached_end = true}, 300, latencies};
  auto ev = evaluate_run(rec);
  ASSERT_TRUE(ev) << ev.error().message;
  const RunSummary& s = ev->summary;
  EXPECT_TRUE(s.success);
  EXPECT_FALSE(s.failure_reason);
  EXPECT_EQ(s.length_fraction, 1.0);
  EXPECT_NEAR(s.xte_mean_m, 0.05, 1e-3);
  EXPECT_LT(s.xte_std_m, 2e-3);
  // Past the corner the nearest teach sample of (19.95, y < 0.05) is on the first leg.
  EXPECT_NEAR(s.xte_max_m, 0.05, 1e-3);
  EXPECT_EQ(s.corrections, 300);
  const double duration = to_seconds(repeat.back().t_us - repeat.front().t_us);
  EXPECT_NEAR(ev->duration_s, duration, 1e-12);
  EXPECT_NEAR(s.correction_rate_hz, 300.0 / duration, 1e-9);
  EXPECT_EQ(s.match_latency_us_p50, 500.0);
  EXPECT_EQ(s.match_latency_us_p99, 990.0);
  EXPECT_NEAR(ev->teach_length_m, 30.0, 1e-6);
  EXPECT_NEAR(ev->progress_m, 30.0, 0.06);
  EXPECT_NEAR(ev->travelled_m, 29.9, 0.01);  // 19.95 + 9.95; samples cut the corner
  EXPECT_EQ(ev->samples.size(), repeat.size());
  EXPECT_EQ(ev->xte.count, repeat.size());
  EXPECT_EQ(ev->by_distance.size(), 60u);  // 0.5 m bins over 29.95 m
}

TEST(Evaluate, FailedRunReportsTheFractionCompleted) {
  const auto teach = sample_polyline({{0.0, 0.0}, {100.0, 0.0}}, 0.01);
  const auto repeat = sample_polyline({{0.0, 0.0}, {37.0, 0.3}}, 0.02);
  RunRecord rec{teach, repeat, {.lost = true}, 0, {}};
  auto ev = evaluate_run(rec);
  ASSERT_TRUE(ev);
  EXPECT_FALSE(ev->summary.success);
  EXPECT_EQ(ev->summary.failure_reason, "lost");
  EXPECT_NEAR(ev->summary.length_fraction, 0.37, 1e-6);
  EXPECT_NEAR(ev->summary.xte_max_m, 0.3, 1e-4);
  EXPECT_EQ(ev->summary.match_latency_us_p50, 0.0);
  EXPECT_EQ(ev->summary.correction_rate_hz, 0.0);
  // Finishing geometrically is not success when the mission reports a collision.
  RunRecord hit{teach, teach, {.reached_end = true, .collided = true}, 0, {}};
  auto ev2 = evaluate_run(hit);
  ASSERT_TRUE(ev2);
  EXPECT_FALSE(ev2->summary.success);
  EXPECT_EQ(ev2->summary.failure_reason, "collision");
  EXPECT_NEAR(ev2->summary.length_fraction, 1.0, 1e-9);
}

TEST(Evaluate, EmptyRepeatAndBadInput) {
  const auto teach = sample_polyline({{0.0, 0.0}, {10.0, 0.0}}, 0.1);
  auto ev = evaluate_run({teach, {}, {}, 0, {}});
  ASSERT_TRUE(ev);
  EXPECT_EQ(ev->summary.failure_reason, "incomplete");
  EXPECT_EQ(ev->summary.length_fraction, 0.0);
  EXPECT_EQ(ev->summary.xte_mean_m, 0.0);
  EXPECT_FALSE(evaluate_run({std::span(teach).first(1), teach, {}, 0, {}}));
  const std::vector<TrackSample> still(5, TrackSample{0, 1.0, 1.0});
  auto zero = evaluate_run({still, teach, {}, 0, {}});
  ASSERT_FALSE(zero);
  EXPECT_EQ(zero.error().code, ErrorCode::invalid_argument);
  EXPECT_FALSE(evaluate_run({teach, teach, {}, -1, {}}));
  EXPECT_FALSE(evaluate_run({teach, teach, {}, 0, {}}, {.progress_window_m = 2.0, .series_bin_m = -1.0}));
}

}  // namespace
}  // namespace evtr
