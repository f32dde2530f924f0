#pragma once
/// The plots of repeat runs: the route (teach ground truth and each repeat) and the cross-track
/// error along it, for one run (`evtr sim repeat`) or several methods side by side (the suite).

#include <filesystem>
#include <string>
#include <vector>

#include "evtr/app/sim_runs.hpp"
#include "evtr/common/result.hpp"

namespace evtr::app {

/// One repeat to draw: its legend label and its result.
struct LabelledRun {
  std::string label;             ///< e.g. "event (seed 2)"
  const SimRepeatResult* run;    ///< not owned
};

/// Trajectory plot: the teach's ground truth and each run's, with start and end markers.
Result<void> write_trajectory_plot(const std::filesystem::path& png, const std::string& title,
                                   const std::vector<TrackSample>& teach, const std::vector<LabelledRun>& runs);

/// Cross-track error (cm) against distance travelled (m), one line per run.
Result<void> write_xte_plot(const std::filesystem::path& png, const std::string& title,
                            const std::vector<LabelledRun>& runs);

/// Lateral offset and applied corrections over time for one run (what the localiser saw).
Result<void> write_corrections_plot(const std::filesystem::path& png, const SimRepeatResult& run);

/// trajectory.png, xte.png and corrections.png of one run into `dir`.
Result<void> write_run_plots(const SimRepeatResult& run, const std::filesystem::path& dir);

}  // namespace evtr::app
