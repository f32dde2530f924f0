#pragma once
/// SE(2) poses on Eigen. `T_a_b` is frame b expressed in frame a; angles in radians, CCW positive.

#include <Eigen/Core>
#include <cmath>
#include <numbers>

namespace evtr {

/// Wraps an angle to (-pi, pi].
inline double wrap_angle(double a_rad) noexcept {
  a_rad = std::remainder(a_rad, 2.0 * std::numbers::pi);
  return a_rad <= -std::numbers::pi ? a_rad + 2.0 * std::numbers::pi : a_rad;
}

/// A rigid planar transform: rotation by yaw, then translation.
struct Pose2 {
  double x_m = 0.0;    ///< translation x
  double y_m = 0.0;    ///< translation y
  double yaw_rad = 0.0;  ///< rotation, CCW positive

  /// The translation as a vector.
  Eigen::Vector2d t() const noexcept { return {x_m, y_m}; }

  /// Composition: (T_a_b * T_b_c) = T_a_c.
  Pose2 operator*(const Pose2& o) const noexcept {
    const double c = std::cos(yaw_rad), s = std::sin(yaw_rad);
    return {x_m + c * o.x_m - s * o.y_m, y_m + s * o.x_m + c * o.y_m, wrap_angle(yaw_rad + o.yaw_rad)};
  }

  /// Inverse: T_a_b.inverse() = T_b_a.
  Pose2 inverse() const noexcept {
    const double c = std::cos(yaw_rad), s = std::sin(yaw_rad);
    return {-c * x_m - s * y_m, s * x_m - c * y_m, wrap_angle(-yaw_rad)};
  }

  /// Applies the transform to a point.
  Eigen::Vector2d apply(const Eigen::Vector2d& p) const noexcept {
    const double c = std::cos(yaw_rad), s = std::sin(yaw_rad);
    return {x_m + c * p.x() - s * p.y(), y_m + s * p.x() + c * p.y()};
  }
};

}  // namespace evtr
