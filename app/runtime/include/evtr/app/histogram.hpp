#pragma once
/// A latency histogram in bounded memory: 1 us bins up to a ceiling, and a count above it, so a
/// run of any length keeps its percentiles exact to the microsecond (live bench, long repeats).

#include <cstdint>
#include <vector>

namespace evtr::app {

/// Counts of non-negative durations in whole microseconds. Single-threaded.
class LatencyHistogram {
 public:
  /// Bins for 0 .. ceiling_us - 1; longer durations count as `ceiling_us` (above()).
  explicit LatencyHistogram(std::uint32_t ceiling_us = 100'000) : bins_(ceiling_us, 0) {}
  /// Adds one duration (rounded to the nearest microsecond; negative counts as 0).
  void add(double us);
  /// Durations added.
  std::uint64_t count() const noexcept { return n_; }
  /// Durations at or above the ceiling.
  std::uint64_t above() const noexcept { return above_; }
  /// The nearest-rank percentile (0 < p <= 100) in microseconds; the ceiling when it falls above
  /// it, 0 when empty.
  double percentile(double p) const noexcept;
  /// The largest duration added (exact, also above the ceiling).
  double max() const noexcept { return max_; }
  /// The mean of the durations added (exact).
  double mean() const noexcept { return n_ == 0 ? 0.0 : sum_ / static_cast<double>(n_); }

 private:
  std::vector<std::uint32_t> bins_;
  std::uint64_t n_ = 0, above_ = 0;
  double max_ = 0.0, sum_ = 0.0;
};

}  // namespace evtr::app
