#pragma once
// Hand-made ground-truth tracks for the metrics tests.

#include <cmath>
#include <numbers>
#include <vector>

#include "evtr/metrics/xte.hpp"

namespace evtr::test {

/// Samples every `step_m` along the polyline through `corners` (the last corner included),
/// one sample per `dt_us`.
inline std::vector<TrackSample> sample_polyline(const std::vector<Eigen::Vector2d>& corners, double step_m,
                                                TimeUs dt_us = 20'000) {
  std::vector<TrackSample> out;
  TimeUs t = 0;
  double carry = 0.0;  // distance into the current segment where the next sample falls
  for (std::size_t i = 0; i + 1 < corners.size(); ++i) {
    const Eigen::Vector2d a = corners[i], d = corners[i + 1] - corners[i];
    const double len = d.norm();
    double s = carry;
    for (; s < len; s += step_m) {
      const Eigen::Vector2d p = a + d * (s / len);
      out.push_back({t, p.x(), p.y()});
      t += dt_us;
    }
    carry = s - len;
  }
  out.push_back({t, corners.back().x(), corners.back().y()});
  return out;
}

/// A circle of radius r about the origin, from angle a0 through `turns` turns, every step_m.
inline std::vector<TrackSample> sample_arc(double r_m, double a0_rad, double turns, double step_m,
                                           TimeUs dt_us = 20'000) {
  std::vector<TrackSample> out;
  const double total = 2.0 * std::numbers::pi * turns;
  const auto n = static_cast<int>(std::floor(total * r_m / step_m));
  for (int i = 0; i <= n; ++i) {
    const double a = a0_rad + total * static_cast<double>(i) / static_cast<double>(n);
    out.push_back({static_cast<TimeUs>(i) * dt_us, r_m * std::cos(a), r_m * std::sin(a)});
  }
  return out;
}

}  // namespace evtr::test
