#include "evtr/metrics/xte.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include <fmt/format.h>

#include "evtr/metrics/run_evaluator.hpp"

namespace evtr {

namespace {

Eigen::Vector2d position(const TrackSample& s) noexcept { return {s.x_m, s.y_m}; }

Result<void> check_finite(std::span<const TrackSample> samples, const char* what) {
  for (std::size_t i = 0; i < samples.size(); ++i)
    if (!std::isfinite(samples[i].x_m) || !std::isfinite(samples[i].y_m))
      return fail(ErrorCode::invalid_argument, fmt::format("{} sample {} has a non-finite position", what, i));
  return {};
}

}  // namespace

std::vector<Eigen::Vector2d> positions(std::span<const TrackSample> samples) {
  std::vector<Eigen::Vector2d> out;
  out.reserve(samples.size());
  for (const TrackSample& s : samples) out.push_back(position(s));
  return out;
}

void cross_track_errors(const NearestPointIndex& teach, std::span<const TrackSample> repeat,
                        std::vector<XteSample>& out) {
  out.resize(repeat.size());
  double travelled = 0.0;
  for (std::size_t i = 0; i < repeat.size(); ++i) {
    const Eigen::Vector2d p = position(repeat[i]);
    if (i > 0) travelled += (p - position(repeat[i - 1])).norm();
    const NearestHit hit = teach.nearest(p);
    out[i] = {repeat[i].t_us, travelled, hit.distance_m, hit.index};
  }
}

Result<std::vector<XteSample>> cross_track_errors(std::span<const TrackSample> teach,
                                                  std::span<const TrackSample> repeat) {
  if (teach.empty()) return fail(ErrorCode::invalid_argument, "cross-track error: no teach samples");
  if (auto ok = check_finite(repeat, "repeat"); !ok) return std::unexpected(std::move(ok.error()));
  const std::vector<Eigen::Vector2d> points = positions(teach);
  auto index = NearestPointIndex::make(points);
  if (!index) return std::unexpected(std::move(index.error()));
  std::vector<XteSample> out;
  cross_track_errors(*index, repeat, out);
  return out;
}

XteStats xte_stats(std::span<const XteSample> samples) noexcept {
  XteStats stats;
  stats.count = samples.size();
  if (samples.empty()) return stats;
  double sum = 0.0;
  for (const XteSample& s : samples) {
    sum += s.xte_m;
    stats.max_m = std::max(stats.max_m, s.xte_m);
  }
  stats.mean_m = sum / static_cast<double>(samples.size());
  // Two passes, as numpy.std: the one-pass form loses digits when the spread is small against the mean.
  double sq = 0.0;
  for (const XteSample& s : samples) sq += (s.xte_m - stats.mean_m) * (s.xte_m - stats.mean_m);
  stats.std_m = std::sqrt(sq / static_cast<double>(samples.size()));
  return stats;
}

Result<std::vector<XteBin>> xte_by_distance(std::span<const XteSample> samples, double bin_m) {
  if (!(bin_m > 0.0) || !std::isfinite(bin_m))
    return fail(ErrorCode::invalid_argument, fmt::format("XTE by distance: bin of {} m", bin_m));
  std::vector<XteBin> bins;
  if (samples.empty()) return bins;
  double last = 0.0;
  for (const XteSample& s : samples) last = std::max(last, s.travelled_m);
  const double count = std::floor(last / bin_m) + 1.0;
  if (count > 1e7) return fail(ErrorCode::invalid_argument, fmt::format("XTE by distance: {} bins of {} m", count, bin_m));
  bins.resize(static_cast<std::size_t>(count));
  for (std::size_t b = 0; b < bins.size(); ++b) {
    bins[b].from_m = static_cast<double>(b) * bin_m;
    bins[b].to_m = static_cast<double>(b + 1) * bin_m;
  }
  for (const XteSample& s : samples) {
    const auto b = std::min(static_cast<std::size_t>(std::max(0.0, s.travelled_m) / bin_m), bins.size() - 1);
    bins[b].mean_m += s.xte_m;  // a sum until the division below
    bins[b].max_m = std::max(bins[b].max_m, s.xte_m);
    ++bins[b].count;
  }
  for (XteBin& b : bins)
    if (b.count > 0) b.mean_m /= static_cast<double>(b.count);
  return bins;
}

double path_length_m(std::span<const TrackSample> samples) noexcept {
  double length = 0.0;
  for (std::size_t i = 1; i < samples.size(); ++i) length += (position(samples[i]) - position(samples[i - 1])).norm();
  return length;
}

Result<double> furthest_progress_m(std::span<const TrackSample> teach, std::span<const TrackSample> repeat,
                                   double window_m) {
  auto tracker = ProgressTracker::make(teach, window_m);
  if (!tracker) return std::unexpected(std::move(tracker.error()));
  if (auto ok = check_finite(repeat, "repeat"); !ok) return std::unexpected(std::move(ok.error()));
  for (const TrackSample& r : repeat) tracker->add(position(r));
  return tracker->furthest_m();
}

}  // namespace evtr
