#pragma once
/// The evaluation of a repeat run one sample at a time (evaluate_run() for runs too long to keep
/// in memory): XTE, route progress (lap after lap on a closed route) and the summary, with memory
/// bounded by the teach path, the XTE-by-distance bins and a decimated XTE series.

#include <cstdint>
#include <functional>
#include <span>
#include <vector>

#include "evtr/common/decimated.hpp"
#include "evtr/common/result.hpp"
#include "evtr/metrics/nearest.hpp"
#include "evtr/metrics/summary.hpp"
#include "evtr/metrics/xte.hpp"

namespace evtr {

/// furthest_progress_m() one repeat sample at a time. On a closed teach path (a loop: its last
/// sample is followed by its first) the progress goes on counting past the end, so the second
/// lap of a loop of length L runs from L to 2 L.
class ProgressTracker {
 public:
  /// Over the teach path, searching `window_m` of arc length around the previous projection.
  /// Errors as furthest_progress_m() does; a closed path must have a length.
  static Result<ProgressTracker> make(std::span<const TrackSample> teach, double window_m = 2.0, bool closed = false);
  /// The next repeat sample (finite: the caller checks): returns the arc length of its projection.
  double add(const Eigen::Vector2d& p) noexcept;
  /// The furthest projection so far (0 before the first sample).
  double furthest_m() const noexcept { return furthest_; }

 private:
  ProgressTracker() = default;
  void search(double lo, double hi, double offset, const Eigen::Vector2d& p, double& best_d2, double& best_arc) const noexcept;
  std::vector<Eigen::Vector2d> points_;  // teach positions (closed: the first again at the end)
  std::vector<double> arc_;              // arc length at each point
  double window_m_ = 2.0;
  bool closed_ = false;
  double current_ = 0.0, furthest_ = 0.0;
};

/// Calls its argument with every XTE that RunEvaluator::add() returned, in order: the second
/// pass of the standard deviation (as numpy.std: one pass loses digits), over values the caller
/// kept where it could (a file, for a long run).
using XteReplay = std::function<Result<void>(const std::function<void(double)>&)>;

/// evaluate_run(), sample by sample. The same figures to the last bit: the same operations in the
/// same order. Single-threaded.
class RunEvaluator {
 public:
  /// Against the teach's ground truth. `laps` > 1: the repeat drives the (closed) teach path that
  /// many times; progress counts on past its end and length_fraction is over laps x its length.
  /// Errors for fewer than two teach samples, a teach path of zero length, non-finite teach
  /// positions, a bad config or laps 0.
  static Result<RunEvaluator> make(std::span<const TrackSample> teach, const EvaluationConfig& config = {},
                                   std::uint32_t laps = 1);
  /// The next repeat sample, in time order: its XTE. Errors for a non-finite position or more
  /// than 10^7 XTE-by-distance bins (the sample is not counted).
  Result<XteSample> add(const TrackSample& s);
  /// The evaluation of the samples added. `samples` holds a decimated series (every sample while
  /// there are fewer than kSeries). Errors from `replay`.
  Result<RunEvaluation> finish(const RunOutcome& outcome, std::int64_t corrections, double latency_p50_us,
                               double latency_p99_us, const XteReplay& replay) const;
  /// Samples added.
  std::size_t count() const noexcept { return count_; }
  /// Most XTE samples the decimated series keeps.
  static constexpr std::size_t kSeries = 4096;

 private:
  RunEvaluator(NearestPointIndex index, ProgressTracker progress, const EvaluationConfig& config, std::uint32_t laps,
               double teach_length_m)
      : index_(std::move(index)), progress_(std::move(progress)), config_(config), laps_(laps), teach_length_m_(teach_length_m) {}
  NearestPointIndex index_;
  ProgressTracker progress_;
  EvaluationConfig config_;
  std::uint32_t laps_ = 1;
  double teach_length_m_ = 0.0;
  std::size_t count_ = 0;
  Eigen::Vector2d last_p_{0.0, 0.0};
  double travelled_m_ = 0.0;
  double sum_m_ = 0.0, max_m_ = 0.0;
  TimeUs first_us_ = 0, last_us_ = 0;
  std::vector<XteBin> bins_;  // sums until finish() divides
  Decimated<XteSample> series_{kSeries};
};

}  // namespace evtr
