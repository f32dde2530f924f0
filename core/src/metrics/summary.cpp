#include "evtr/metrics/summary.hpp"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

namespace evtr {

Verdict judge(const RunOutcome& outcome) {
  Verdict v;
  if (outcome.collided) v.failure_reason = "collision";
  else if (outcome.lost) v.failure_reason = "lost";
  else if (outcome.off_route) v.failure_reason = "off_route";
  else if (outcome.timed_out) v.failure_reason = "timeout";
  else if (outcome.fault) v.failure_reason = "fault";
  else if (outcome.aborted) v.failure_reason = "aborted";
  else if (!outcome.reached_end) v.failure_reason = "incomplete";
  v.success = !v.failure_reason.has_value();
  return v;
}

double percentile_nearest_rank(std::span<double> values, double p) noexcept {
  if (values.empty()) return 0.0;
  const double n = static_cast<double>(values.size());
  const double rank = std::clamp(std::ceil(std::clamp(p, 0.0, 100.0) / 100.0 * n), 1.0, n);
  const auto k = static_cast<std::ptrdiff_t>(rank) - 1;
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
  RunEvaluation ev;
  ev.teach_length_m = path_length_m(record.teach);
  if (!(ev.teach_length_m > 0.0)) return fail(ErrorCode::invalid_argument, "run evaluation: the teach path has no length");

  auto samples = cross_track_errors(record.teach, record.repeat);
  if (!samples) return std::unexpected(std::move(samples.error()));
  ev.samples = std::move(*samples);
  auto bins = xte_by_distance(ev.samples, config.series_bin_m);
  if (!bins) return std::unexpected(std::move(bins.error()));
  ev.by_distance = std::move(*bins);
  auto progress = furthest_progress_m(record.teach, record.repeat, config.progress_window_m);
  if (!progress) return std::unexpected(std::move(progress.error()));
  ev.progress_m = *progress;
  ev.xte = xte_stats(ev.samples);
  ev.travelled_m = ev.samples.empty() ? 0.0 : ev.samples.back().travelled_m;
  ev.duration_s = record.repeat.size() < 2 ? 0.0 : to_seconds(record.repeat.back().t_us - record.repeat.front().t_us);

  RunSummary& s = ev.summary;
  const Verdict verdict = judge(record.outcome);
  s.success = verdict.success;
  s.failure_reason = verdict.failure_reason;
  // A finished run completed its route by definition; the projection of its last samples can fall
  // a few centimetres short of the teach's last sample, which is not a shortfall worth reporting.
  s.length_fraction = s.success ? 1.0 : std::clamp(ev.progress_m / ev.teach_length_m, 0.0, 1.0);
  s.xte_mean_m = ev.xte.mean_m;
  s.xte_std_m = ev.xte.std_m;
  s.xte_max_m = ev.xte.max_m;
  s.corrections = record.corrections;
  s.correction_rate_hz = ev.duration_s > 0.0 ? static_cast<double>(record.corrections) / ev.duration_s : 0.0;
  std::vector<double> latencies(record.match_latencies_us.begin(), record.match_latencies_us.end());
  s.match_latency_us_p50 = percentile_nearest_rank(latencies, 50.0);
  s.match_latency_us_p99 = percentile_nearest_rank(latencies, 99.0);
  return ev;
}

}  // namespace evtr
