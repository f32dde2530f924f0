#pragma once
/// What a repeat run leaves behind, recorded while it goes (DESIGN.md section 4: memory is bounded
/// however long a run): trajectory.csv and corrections.csv are streamed into the run directory,
/// the per-match figures of result.json (latency percentiles, median best rho and score) are kept
/// exactly in bounded memory (SpilledValues), and the evaluation (XTE, progress, the summary) is
/// computed sample by sample (RunEvaluator). What stays in memory for plots is a decimated series
/// of the trajectory, the corrections and the XTE. Every driver records through one of these.

#include <cstdint>
#include <filesystem>
#include <memory>
#include <span>

#include "evtr/app/sim_runs.hpp"
#include "evtr/common/result.hpp"
#include "evtr/match/matcher.hpp"
#include "evtr/metrics/summary.hpp"

namespace evtr::app {

/// The recorder of one run. Single-threaded: the live driver calls it under its pipeline mutex.
class RunRecorder {
 public:
  /// Records into `dir` (created if needed): trajectory.csv and corrections.csv are written to
  /// their `.partial` files as rows come and renamed into place by finish(). The evaluation is
  /// against the teach's ground truth `teach_truth`, driven `laps` times (docs/repeat.md). With
  /// no ground truth (empty `teach_truth`: the robot) there is no XTE: the verdict is the
  /// mission's, and `route_m` (the map's length) is the route's length.
  static Result<RunRecorder> make(const std::filesystem::path& dir, std::span<const TrackSample> teach_truth,
                                  std::uint32_t laps = 1, double route_m = 0.0);
  RunRecorder(RunRecorder&&) noexcept;
  RunRecorder& operator=(RunRecorder&&) noexcept;
  ~RunRecorder();

  /// One control step (a row of trajectory.csv; its ground truth enters the XTE).
  void trajectory(const TrajectoryRow& row) noexcept;
  /// One applied correction (a row of corrections.csv).
  void correction(const CorrectionRow& row) noexcept;
  /// The compute latency of one match.
  void latency(double latency_us) noexcept;
  /// The matches of one completed match: the best candidate's (highest score's) rho and score.
  void best(std::span<const CandidateMatch> matches) noexcept;
  /// Ends the run: the CSVs are complete and in place, and res gets the evaluation, the median
  /// best rho and score, and the series for plots. Errors: the first write that failed, a
  /// non-finite ground truth, the renames.
  Result<void> finish(const RunOutcome& outcome, std::int64_t corrections, SimRepeatResult& res);
  /// The run directory.
  const std::filesystem::path& dir() const noexcept;

 private:
  struct Impl;
  explicit RunRecorder(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace evtr::app
