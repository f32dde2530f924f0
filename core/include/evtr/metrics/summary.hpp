#pragma once
/// The evaluation of one repeat run: success criteria (the paper's: reached the end without
/// collision, getting lost or timing out), the fraction of the route a failed run completed,
/// XTE statistics, correction rate and match latency percentiles, gathered in RunSummary (the
/// fields of a run's result.json). core has no JSON: summary_fields() lists the fields as typed
/// key/value pairs, in result.json order, for the app to write.

#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

#include "evtr/common/result.hpp"
#include "evtr/metrics/xte.hpp"

namespace evtr {

/// How a repeat ended, as the mission reported it.
struct RunOutcome {
  bool reached_end = false;  ///< the mission reached the last goal of the route
  bool collided = false;     ///< the robot hit something (simulator contact, bumper, operator's e-stop for a collision)
  bool lost = false;         ///< lost detection stopped the repeat
  bool not_localised = false;  ///< global localisation refused to start the repeat
  bool off_route = false;    ///< the robot left the taught path by more than the run's bound (it would need an operator)
  bool timed_out = false;    ///< the run exceeded its time budget
  bool aborted = false;      ///< the operator aborted the repeat
  bool fault = false;        ///< a device failed (camera stall, base link lost) and the runtime stopped the robot
};

/// Whether a run succeeded and, if not, why.
struct Verdict {
  bool success = false;                        ///< reached the end, no collision, not lost, no timeout
  std::optional<std::string> failure_reason;   ///< "collision", "not_localised", "lost", "off_route", "timeout", "fault", "aborted" or "incomplete"
};

/// Applies the success criteria. A run with several failures reports the first of collision,
/// lost, off_route, timeout, aborted, incomplete (did not reach the end): the most serious one.
Verdict judge(const RunOutcome& outcome);

/// Nearest-rank percentile: the smallest value with at least p percent of the values at or below
/// it (sorted[ceil(p / 100 * n) - 1]); p is clamped to [0, 100] (0 gives the minimum). 0 for no
/// values. Sorts `values` in place (partially).
double percentile_nearest_rank(std::span<double> values, double p) noexcept;

/// The 0-based index in sorted order of the nearest-rank p-th percentile of `count` values
/// (ceil(p / 100 * count) - 1, p clamped to [0, 100]); 0 for no values.
std::size_t nearest_rank_index(std::size_t count, double p) noexcept;

/// One run's result: exactly the fields of result.json.
struct RunSummary {
  bool success = false;                       ///< see Verdict
  std::optional<std::string> failure_reason;  ///< null on success
  double length_fraction = 0.0;  ///< 1 on success; else furthest progress along the teach path / teach length, in [0, 1]
  double xte_mean_m = 0.0;       ///< mean cross-track error over the repeat samples
  double xte_std_m = 0.0;        ///< its population standard deviation
  double xte_max_m = 0.0;        ///< its maximum
  std::int64_t corrections = 0;  ///< visual corrections applied to the goal
  double correction_rate_hz = 0.0;    ///< corrections per second of repeat (first to last ground-truth sample)
  double match_latency_us_p50 = 0.0;  ///< median match latency (nearest rank)
  double match_latency_us_p99 = 0.0;  ///< 99th percentile match latency (nearest rank)
};

/// A value of result.json: null, bool, integer, number or string.
using SummaryValue = std::variant<std::monostate, bool, std::int64_t, double, std::string>;

/// One key/value pair of result.json.
struct SummaryField {
  std::string_view key;  ///< the JSON key (a string literal)
  SummaryValue value;    ///< its value
};

/// The summary's fields in result.json order (failure_reason is null on success).
std::vector<SummaryField> summary_fields(const RunSummary& summary);

/// Everything a run leaves for its evaluation.
struct RunRecord {
  std::span<const TrackSample> teach;   ///< ground truth of the teach run, in time order
  std::span<const TrackSample> repeat;  ///< ground truth of the repeat run, in time order
  RunOutcome outcome;                   ///< how the mission ended
  std::int64_t corrections = 0;         ///< visual corrections applied
  std::span<const double> match_latencies_us;  ///< compute latency of every match
};

/// Evaluation parameters.
struct EvaluationConfig {
  double progress_window_m = 2.0;  ///< arc-length window of the progress tracking (furthest_progress_m)
  double series_bin_m = 0.5;       ///< bin of the XTE-vs-distance series
};

/// The summary plus what plots and tables need beyond it.
struct RunEvaluation {
  RunSummary summary;              ///< result.json
  XteStats xte;                    ///< XTE statistics (with the sample count)
  std::vector<XteSample> samples;  ///< XTE of every repeat sample (RunEvaluator: a decimated series)
  std::vector<XteBin> by_distance; ///< XTE vs distance travelled
  double teach_length_m = 0.0;     ///< length of the teach path
  double progress_m = 0.0;         ///< furthest progress along the teach path
  double travelled_m = 0.0;        ///< distance the repeat drove
  double duration_s = 0.0;         ///< repeat duration, first to last sample
};

/// Evaluates one run. Errors for fewer than two teach samples, a teach path of zero length,
/// non-finite positions or a bad config; a repeat with no samples evaluates to zeros (and fails
/// as incomplete unless the outcome says it reached the end).
Result<RunEvaluation> evaluate_run(const RunRecord& record, const EvaluationConfig& config = {});

}  // namespace evtr
