#include "evtr/metrics/summary.hpp"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include "evtr/metrics/run_evaluator.hpp"

namespace evtr {

Verdict judge(const RunOutcome& outcome) {
  Verdict v;
  if (outcome.collided) v.failure_reason = "collision";
  else if (outcome.not_localised) v.failure_reason = "not_localised";
  else if (outcome.lost) v.failure_reason = "lost";
  else if (outcome.off_route) v.failure_reason = "off_route";
  else if (outcome.timed_out) v.failure_reason = "timeout";
  else if (outcome.fault) v.failure_reason = "fault";
  else if (outcome.aborted) v.failure_reason = "aborted";
  else if (!outcome.reached_end) v.failure_reason = "incomplete";
  v.success = !v.failure_reason.has_value();
  return v;
}

std::size_t nearest_rank_index(std::size_t count, double p) noexcept {
  if (count == 0) return 0;
  const double n = static_cast<double>(count);
  const double rank = std::clamp(std::ceil(std::clamp(p, 0.0, 100.0) / 100.0 * n), 1.0, n);
  return static_cast<std::size_t>(rank) - 1;
}

double percentile_nearest_rank(std::span<double> values, double p) noexcept {
  if (values.empty()) return 0.0;
  const auto k = static_cast<std::ptrdiff_t>(nearest_rank_index(values.size(), p));
  std::nth_element(values.begin(), values.begin() + k, values.end());
  return values[static_cast<std::size_t>(k)];
}

std::vector<SummaryField> summary_fields(const RunSummary& s) {
  std::vector<SummaryField> f;
  f.reserve(10);
  f.push_back({"success", s.success});
  f.push_back({"failure_reason", s.failure_reason ? SummaryValue{*s.failure_reason} : SummaryValue{}});
  f.push_back({"length_fraction", s.length_fraction});
  f.push_back({"xte_mean_m", s.xte_mean_m});
  f.push_back({"xte_std_m", s.xte_std_m});
  f.push_back({"xte_max_m", s.xte_max_m});
  f.push_back({"corrections", s.corrections});
  f.push_back({"correction_rate_hz", s.correction_rate_hz});
  f.push_back({"match_latency_us_p50", s.match_latency_us_p50});
  f.push_back({"match_latency_us_p99", s.match_latency_us_p99});
  return f;
}

Result<RunEvaluation> evaluate_run(const RunRecord& record, const EvaluationConfig& config) {
  if (record.teach.size() < 2) return fail(ErrorCode::invalid_argument, "run evaluation: fewer than two teach samples");
  if (record.corrections < 0)
    return fail(ErrorCode::invalid_argument, fmt::format("run evaluation: {} corrections", record.corrections));
  auto evaluator = RunEvaluator::make(record.teach, config);
  if (!evaluator) return std::unexpected(std::move(evaluator.error()));
  std::vector<XteSample> samples;
  samples.reserve(record.repeat.size());
  for (const TrackSample& r : record.repeat) {
    auto x = evaluator->add(r);
    if (!x) return std::unexpected(std::move(x.error()));
    samples.push_back(*x);
  }
  std::vector<double> latencies(record.match_latencies_us.begin(), record.match_latencies_us.end());
  const double p50 = percentile_nearest_rank(latencies, 50.0);
  const double p99 = percentile_nearest_rank(latencies, 99.0);
  auto ev = evaluator->finish(record.outcome, record.corrections, p50, p99, [&](const std::function<void(double)>& f) -> Result<void> {
    for (const XteSample& x : samples) f(x.xte_m);
    return {};
  });
  if (!ev) return std::unexpected(std::move(ev.error()));
  ev->samples = std::move(samples);
  return ev;
}

}  // namespace evtr
