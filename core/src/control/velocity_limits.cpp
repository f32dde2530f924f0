#include "evtr/control/velocity_limits.hpp"

#include <algorithm>
#include <cmath>

namespace evtr {

VelocityLimits tighter(const VelocityLimits& limits, const BaseLimits& base) noexcept {
  return {std::min(limits.v_max_mps, base.v_max_mps), std::min(limits.w_max_radps, base.w_max_radps),
          std::min(limits.a_max_mps2, base.a_max_mps2), std::min(limits.alpha_max_radps2, base.alpha_max_radps2)};
}

VelocityCommand clamp_command(const VelocityCommand& want, const VelocityCommand& previous, double dt_s,
                              const VelocityLimits& limits) noexcept {
  double scale = 1.0;
  if (std::abs(want.v_mps) > limits.v_max_mps) scale = std::min(scale, limits.v_max_mps / std::abs(want.v_mps));
  if (std::abs(want.w_radps) > limits.w_max_radps)
    scale = std::min(scale, limits.w_max_radps / std::abs(want.w_radps));
  const double dt = std::max(dt_s, 0.0);
  const double dv = limits.a_max_mps2 * dt, dw = limits.alpha_max_radps2 * dt;
  return {std::clamp(want.v_mps * scale, previous.v_mps - dv, previous.v_mps + dv),
          std::clamp(want.w_radps * scale, previous.w_radps - dw, previous.w_radps + dw)};
}

}  // namespace evtr
