#pragma once
/// Velocity and acceleration limits that every controller clamps its commands to.

#include "evtr/control/robot_base.hpp"

namespace evtr {

/// What a controller may command (defaults: the Scout Mini's speeds, gentle accelerations).
struct VelocityLimits {
  double v_max_mps = 2.5;         ///< |v| limit
  double w_max_radps = 2.5;       ///< |w| limit
  double a_max_mps2 = 1.0;        ///< |dv/dt| limit
  double alpha_max_radps2 = 3.0;  ///< |dw/dt| limit (below ~3 the polar gains limit-cycle)
};

/// The tighter of a controller's limits and what the base itself enforces.
VelocityLimits tighter(const VelocityLimits& limits, const BaseLimits& base) noexcept;

/// Clamps `want` to the speed limits, keeping its curvature w / v (so the path does not change,
/// only the pace), then limits the change from `previous` to the accelerations over `dt_s`.
VelocityCommand clamp_command(const VelocityCommand& want, const VelocityCommand& previous, double dt_s,
                              const VelocityLimits& limits) noexcept;

}  // namespace evtr
