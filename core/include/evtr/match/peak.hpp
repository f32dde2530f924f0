#pragma once
/// Peak of a correlation curve, sub-pixel refinement, normalised score, and the angle it means.

#include <span>

namespace evtr {

/// The maximum of one correlation curve.
struct Peak {
  int offset_px = 0;          ///< d_j = argmax P_j (ties: the smaller |d|, then the negative one)
  double offset_subpx = 0.0;  ///< parabolic refinement of d_j through its two neighbours (= d_j at the ends)
  double rho = 0.0;           ///< rho_j = max P_j
};

/// Finds the peak of a curve whose element i is P(i - half).
Peak find_peak(std::span<const float> curve, int half) noexcept;

/// rho / sqrt(energy_repeat * energy_teach), 0 when either energy is 0. In [0, 1] for {0,1} frames.
double normalised_score(double rho, double energy_repeat, double energy_teach) noexcept;

/// theta_j = FOV * d / w in radians (w in the same columns as d).
double offset_to_angle(double offset_px, int width, double fov_rad) noexcept;

}  // namespace evtr
