#include "evtr/metrics/run_evaluator.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include <fmt/format.h>

namespace evtr {

Result<ProgressTracker> ProgressTracker::make(std::span<const TrackSample> teach, double window_m, bool closed) {
  if (teach.size() < 2) return fail(ErrorCode::invalid_argument, "route progress: fewer than two teach samples");
  if (!(window_m > 0.0) || !std::isfinite(window_m))
    return fail(ErrorCode::invalid_argument, fmt::format("route progress: window of {} m", window_m));
  ProgressTracker t;
  t.window_m_ = window_m;
  t.closed_ = closed;
  t.points_.reserve(teach.size() + 1);
  for (std::size_t i = 0; i < teach.size(); ++i) {
    if (!std::isfinite(teach[i].x_m) || !std::isfinite(teach[i].y_m))
      return fail(ErrorCode::invalid_argument, fmt::format("teach sample {} has a non-finite position", i));
    t.points_.emplace_back(teach[i].x_m, teach[i].y_m);
  }
  if (closed) t.points_.push_back(t.points_.front());  // the closing segment, last -> first
  t.arc_.assign(t.points_.size(), 0.0);
  for (std::size_t i = 1; i < t.points_.size(); ++i) t.arc_[i] = t.arc_[i - 1] + (t.points_[i] - t.points_[i - 1]).norm();
  if (closed && !(t.arc_.back() > 0.0)) return fail(ErrorCode::invalid_argument, "route progress: a closed teach path of no length");
  return t;
}

// Segments whose arc range [arc[i], arc[i + 1]] meets [lo, hi]; their projections count as
// `offset` + the arc length.
void ProgressTracker::search(double lo, double hi, double offset, const Eigen::Vector2d& p, double& best_d2,
                             double& best_arc) const noexcept {
  const std::size_t segments = points_.size() - 1;
  const auto lo_it = std::lower_bound(arc_.begin(), arc_.end(), lo);
  const auto hi_it = std::upper_bound(arc_.begin(), arc_.end(), hi);
  if (hi_it == arc_.begin()) return;  // the whole range lies before this lap (closed paths only)
  const std::size_t first = lo_it == arc_.begin() ? 0 : static_cast<std::size_t>(lo_it - arc_.begin()) - 1;
  const std::size_t last = std::min(segments - 1, static_cast<std::size_t>(hi_it - arc_.begin()) - 1);
  for (std::size_t i = first; i <= last; ++i) {
    const Eigen::Vector2d a = points_[i], ab = points_[i + 1] - a;
    const double len2 = ab.squaredNorm();
    const double t = len2 > 0.0 ? std::clamp((p - a).dot(ab) / len2, 0.0, 1.0) : 0.0;
    const double d2 = (a + t * ab - p).squaredNorm();
    double s = arc_[i] + t * (arc_[i + 1] - arc_[i]);
    if (offset != 0.0) s += offset;
    // Equally close: the projection nearest the previous one, so a robot standing where the teach
    // turned in place does not jump to the end of the turn.
    if (d2 < best_d2 || (d2 == best_d2 && std::abs(s - current_) < std::abs(best_arc - current_))) {
      best_d2 = d2;
      best_arc = s;
    }
  }
}

double ProgressTracker::add(const Eigen::Vector2d& p) noexcept {
  double best_d2 = std::numeric_limits<double>::infinity(), best_arc = current_;
  if (!closed_) {
    search(current_ - window_m_, current_ + window_m_, 0.0, p, best_d2, best_arc);
  } else {
    // Every lap whose copy of the loop meets the window.
    const double length = arc_.back();
    const double first_lap = std::floor((current_ - window_m_) / length), last_lap = std::floor((current_ + window_m_) / length);
    for (double lap = first_lap; lap <= last_lap; lap += 1.0)
      search(current_ - window_m_ - lap * length, current_ + window_m_ - lap * length, lap * length, p, best_d2, best_arc);
  }
  current_ = best_arc;
  furthest_ = std::max(furthest_, current_);
  return current_;
}

Result<RunEvaluator> RunEvaluator::make(std::span<const TrackSample> teach, const EvaluationConfig& config, std::uint32_t laps) {
  if (teach.size() < 2) return fail(ErrorCode::invalid_argument, "run evaluation: fewer than two teach samples");
  if (laps == 0) return fail(ErrorCode::invalid_argument, "run evaluation: 0 laps");
  const double length = path_length_m(teach);
  if (!(length > 0.0)) return fail(ErrorCode::invalid_argument, "run evaluation: the teach path has no length");
  if (!(config.series_bin_m > 0.0) || !std::isfinite(config.series_bin_m))
    return fail(ErrorCode::invalid_argument, fmt::format("XTE by distance: bin of {} m", config.series_bin_m));
  auto progress = ProgressTracker::make(teach, config.progress_window_m, laps > 1);
  if (!progress) return std::unexpected(std::move(progress.error()));
  const std::vector<Eigen::Vector2d> points = positions(teach);
  auto index = NearestPointIndex::make(points);
  if (!index) return std::unexpected(std::move(index.error()));
  return RunEvaluator(std::move(*index), std::move(*progress), config, laps, length);
}

Result<XteSample> RunEvaluator::add(const TrackSample& s) {
  if (!std::isfinite(s.x_m) || !std::isfinite(s.y_m))
    return fail(ErrorCode::invalid_argument, fmt::format("repeat sample {} has a non-finite position", count_));
  const Eigen::Vector2d p{s.x_m, s.y_m};
  const double travelled = count_ > 0 ? travelled_m_ + (p - last_p_).norm() : travelled_m_;
  const double bin = config_.series_bin_m;
  // The travelled distance never decreases, so each sample's bin is the last one so far.
  const double bins = std::floor(travelled / bin) + 1.0;
  if (bins > 1e7) return fail(ErrorCode::invalid_argument, fmt::format("XTE by distance: {} bins of {} m", bins, bin));
  const NearestHit hit = index_.nearest(p);
  const XteSample x{s.t_us, travelled, hit.distance_m, hit.index};
  travelled_m_ = travelled;
  last_p_ = p;
  if (count_ == 0) first_us_ = s.t_us;
  last_us_ = s.t_us;
  ++count_;
  sum_m_ += x.xte_m;
  max_m_ = std::max(max_m_, x.xte_m);
  const auto b = static_cast<std::size_t>(std::max(0.0, travelled) / bin);
  while (bins_.size() <= b) {
    XteBin nb;
    nb.from_m = static_cast<double>(bins_.size()) * bin;
    nb.to_m = static_cast<double>(bins_.size() + 1) * bin;
    bins_.push_back(nb);
  }
  bins_[b].mean_m += x.xte_m;
  bins_[b].max_m = std::max(bins_[b].max_m, x.xte_m);
  ++bins_[b].count;
  progress_.add(p);
  series_.push(x);
  return x;
}

Result<RunEvaluation> RunEvaluator::finish(const RunOutcome& outcome, std::int64_t corrections, double latency_p50_us,
                                           double latency_p99_us, const XteReplay& replay) const {
  if (corrections < 0) return fail(ErrorCode::invalid_argument, fmt::format("run evaluation: {} corrections", corrections));
  RunEvaluation ev;
  ev.teach_length_m = teach_length_m_;
  ev.xte.count = count_;
  if (count_ > 0) {
    ev.xte.max_m = max_m_;
    ev.xte.mean_m = sum_m_ / static_cast<double>(count_);
    double sq = 0.0;
    const double mean = ev.xte.mean_m;
    if (auto ok = replay([&](double x) { sq += (x - mean) * (x - mean); }); !ok) return std::unexpected(std::move(ok.error()));
    ev.xte.std_m = std::sqrt(sq / static_cast<double>(count_));
  }
  ev.samples = series_.series();
  ev.by_distance = bins_;
  for (XteBin& b : ev.by_distance)
    if (b.count > 0) b.mean_m /= static_cast<double>(b.count);
  ev.progress_m = progress_.furthest_m();
  ev.travelled_m = count_ > 0 ? travelled_m_ : 0.0;
  ev.duration_s = count_ < 2 ? 0.0 : to_seconds(last_us_ - first_us_);

  RunSummary& s = ev.summary;
  const Verdict verdict = judge(outcome);
  s.success = verdict.success;
  s.failure_reason = verdict.failure_reason;
  // A finished run completed its route by definition; the projection of its last samples can fall
  // a few centimetres short of the teach's last sample, which is not a shortfall worth reporting.
  const double route_m = laps_ == 1 ? teach_length_m_ : static_cast<double>(laps_) * teach_length_m_;
  s.length_fraction = s.success ? 1.0 : std::clamp(ev.progress_m / route_m, 0.0, 1.0);
  s.xte_mean_m = ev.xte.mean_m;
  s.xte_std_m = ev.xte.std_m;
  s.xte_max_m = ev.xte.max_m;
  s.corrections = corrections;
  s.correction_rate_hz = ev.duration_s > 0.0 ? static_cast<double>(corrections) / ev.duration_s : 0.0;
  s.match_latency_us_p50 = latency_p50_us;
  s.match_latency_us_p99 = latency_p99_us;
  return ev;
}

}  // namespace evtr
