#include "evtr/app/run_plots.hpp"

#include <cmath>
#include <limits>

#include <fmt/format.h>

#include "evtr/app/plots.hpp"

namespace evtr::app {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

std::string run_title(const SimRepeatResult& r) {
  return fmt::format("{} / {} at {:.2f} m/s, seed {}: {}", r.world, r.method, r.speed_mps, r.seed,
                     r.evaluation.summary.success ? "success" : "failed (" + r.detail + ")");
}

}  // namespace

Result<void> write_trajectory_plot(const std::filesystem::path& png, const std::string& title,
                                   const std::vector<TrackSample>& teach, const std::vector<LabelledRun>& runs) {
  LinePlot p;
  p.title = title;
  p.x_label = "x [m]";
  p.y_label = "y [m]";
  p.equal_aspect = true;
  Series t{"teach (ground truth)", {}, {}, {}};
  for (const auto& s : teach) t.x.push_back(s.x_m), t.y.push_back(s.y_m);
  p.series.push_back(std::move(t));
  for (const auto& lr : runs) {
    Series s{lr.label, {}, {}, {}};
    for (const auto& row : lr.run->trajectory_series) s.x.push_back(row.truth.x_m), s.y.push_back(row.truth.y_m);
    p.series.push_back(std::move(s));
  }
  if (!teach.empty()) {
    p.markers.push_back({"start", teach.front().x_m, teach.front().y_m});
    p.markers.push_back({"end", teach.back().x_m, teach.back().y_m});
  }
  return write_line_plot(png, p);
}

Result<void> write_xte_plot(const std::filesystem::path& png, const std::string& title,
                            const std::vector<LabelledRun>& runs) {
  LinePlot p;
  p.title = title;
  p.x_label = "distance travelled [m]";
  p.y_label = "cross-track error [cm]";
  p.width_px = 1200;
  p.height_px = 700;
  p.y_min = 0.0;
  for (const auto& lr : runs) {
    Series s{fmt::format("{} (mean {:.1f} cm)", lr.label, 100.0 * lr.run->evaluation.summary.xte_mean_m), {}, {}, {}};
    for (const auto& b : lr.run->evaluation.by_distance) {
      s.x.push_back(0.5 * (b.from_m + b.to_m));
      s.y.push_back(b.count > 0 ? 100.0 * b.mean_m : kNaN);
    }
    p.series.push_back(std::move(s));
  }
  return write_line_plot(png, p);
}

Result<void> write_corrections_plot(const std::filesystem::path& png, const SimRepeatResult& run) {
  LinePlot p;
  p.title = "lateral offset seen by the matcher: " + run_title(run);
  p.x_label = "time [s]";
  p.y_label = "angle [deg]";
  p.width_px = 1200;
  p.height_px = 700;
  Series off{"interpolated offset dtheta (applied corrections)", {}, {}, {}};
  Series xte{"cross-track error [cm] (ground truth)", {}, {}, {}};
  const double deg = 180.0 / 3.14159265358979323846;
  // The run's decimated series (at most ~4000 points): the plot is for reading, not for every correction.
  for (const auto& c : run.correction_series) {
    if (!c.correction.applied) continue;
    off.x.push_back(to_seconds(c.t_us));
    off.y.push_back(c.correction.dtheta_rad * deg);
  }
  for (const auto& s : run.evaluation.samples) {
    xte.x.push_back(to_seconds(s.t_us));
    xte.y.push_back(100.0 * s.xte_m);
  }
  p.series.push_back(std::move(off));
  p.series.push_back(std::move(xte));
  return write_line_plot(png, p);
}

Result<void> write_run_plots(const SimRepeatResult& run, const std::filesystem::path& dir) {
  const std::vector<LabelledRun> one{{fmt::format("{} repeat (ground truth)", run.method), &run}};
  if (run.has_truth) {  // the trajectory and XTE plots are ground truth's; without it only the corrections
    if (auto ok = write_trajectory_plot(dir / "trajectory.png", run_title(run), run.teach_truth, one); !ok) return ok;
    if (auto ok = write_xte_plot(dir / "xte.png", "cross-track error: " + run_title(run), one); !ok) return ok;
  }
  if (run.matches > 0)
    if (auto ok = write_corrections_plot(dir / "corrections.png", run); !ok) return ok;
  return {};
}

}  // namespace evtr::app
