#include "evtr/app/histogram.hpp"

#include <algorithm>
#include <cmath>

namespace evtr::app {

void LatencyHistogram::add(double us) {
  const double v = std::max(0.0, us);
  ++n_;
  sum_ += v;
  max_ = std::max(max_, v);
  const double r = std::round(v);
  if (r >= static_cast<double>(bins_.size())) ++above_;
  else ++bins_[static_cast<std::size_t>(r)];
}

double LatencyHistogram::percentile(double p) const noexcept {
  if (n_ == 0) return 0.0;
  const auto rank = static_cast<std::uint64_t>(std::max(1.0, std::ceil(std::clamp(p, 0.0, 100.0) / 100.0 * static_cast<double>(n_))));
  std::uint64_t seen = 0;
  for (std::size_t i = 0; i < bins_.size(); ++i) {
    seen += bins_[i];
    if (seen >= rank) return static_cast<double>(i);
  }
  return static_cast<double>(bins_.size());
}

}  // namespace evtr::app
