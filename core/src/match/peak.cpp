#include "evtr/match/peak.hpp"

#include <cmath>
#include <cstdlib>

namespace evtr {

Peak find_peak(std::span<const float> curve, int half) noexcept {
  Peak peak;
  if (curve.empty()) return peak;
  std::size_t best = 0;
  for (std::size_t i = 1; i < curve.size(); ++i) {
    const float v = curve[i], b = curve[best];
    if (v > b) {
      best = i;
    } else if (v == b) {
      // Ties: the smaller |d| (the least correction), then the negative offset.
      const int d = static_cast<int>(i) - half, db = static_cast<int>(best) - half;
      if (std::abs(d) < std::abs(db) || (std::abs(d) == std::abs(db) && d < db)) best = i;
    }
  }
  peak.offset_px = static_cast<int>(best) - half;
  peak.rho = curve[best];
  peak.offset_subpx = peak.offset_px;
  if (best > 0 && best + 1 < curve.size()) {
    const double l = curve[best - 1], c = curve[best], r = curve[best + 1];
    const double denom = l - 2.0 * c + r;
    // The vertex of the parabola through the peak and its neighbours lies within half a column of
    // the peak; three equal values (denominator 0) have none, and keep the integer peak.
    if (denom < 0.0) {
      const double delta = 0.5 * (l - r) / denom;
      if (std::isfinite(delta)) peak.offset_subpx += std::fmax(-0.5, std::fmin(0.5, delta));
    }
  }
  return peak;
}

double normalised_score(double rho, double energy_repeat, double energy_teach) noexcept {
  if (!(energy_repeat > 0.0) || !(energy_teach > 0.0)) return 0.0;
  return rho / std::sqrt(energy_repeat * energy_teach);
}

double offset_to_angle(double offset_px, int width, double fov_rad) noexcept {
  return width > 0 ? fov_rad * offset_px / static_cast<double>(width) : 0.0;
}

}  // namespace evtr
