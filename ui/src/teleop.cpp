// Teleop intents and their resend (teleop.hpp).
#include "evtr/ui/teleop.hpp"

#include <algorithm>
#include <cmath>

namespace evtr::ui {

namespace {

// Zero inside the deadzone, then linear from 0 to 1 at full deflection, keeping the sign.
double shaped(float axis) noexcept {
  const double a = std::clamp(static_cast<double>(axis), -1.0, 1.0);
  const double mag = std::abs(a);
  if (mag <= kStickDeadzone) return 0.0;
  return std::copysign((mag - kStickDeadzone) / (1.0 - kStickDeadzone), a);
}

}  // namespace

TeleopIntent keyboard_teleop(const TeleopKeys& keys, const TeleopLimits& limits) noexcept {
  TeleopIntent t;
  t.active = keys.forward || keys.back || keys.left || keys.right;
  t.v_mps = limits.v_max_mps * ((keys.forward ? 1.0 : 0.0) - (keys.back ? 1.0 : 0.0));
  t.w_radps = limits.w_max_radps * ((keys.left ? 1.0 : 0.0) - (keys.right ? 1.0 : 0.0));
  return t;
}

TeleopIntent gamepad_teleop(const GLFWgamepadstate& pad, const TeleopLimits& limits) noexcept {
  TeleopIntent t;
  if (pad.buttons[kDeadmanButton] != GLFW_PRESS) return t;
  t.active = true;
  t.v_mps = -shaped(pad.axes[GLFW_GAMEPAD_AXIS_LEFT_Y]) * limits.v_max_mps;
  t.w_radps = -shaped(pad.axes[GLFW_GAMEPAD_AXIS_RIGHT_X]) * limits.w_max_radps;
  return t;
}

TeleopIntent combine(const TeleopIntent& keyboard, const TeleopIntent& gamepad) noexcept {
  return keyboard.active ? keyboard : gamepad;
}

std::optional<app::TeleopCommand> TeleopRepeater::update(const TeleopIntent& intent, TimeUs now_us) noexcept {
  std::optional<app::TeleopCommand> out;
  if (intent.active) {
    const bool changed = !was_active_ || intent.v_mps != last_v_ || intent.w_radps != last_w_;
    if (changed || now_us - last_us_ >= period_us_) out = app::TeleopCommand{intent.v_mps, intent.w_radps};
  } else if (was_active_) {
    out = app::TeleopCommand{0.0, 0.0};
  }
  was_active_ = intent.active;
  if (out) {
    last_v_ = out->v_mps;
    last_w_ = out->w_radps;
    last_us_ = now_us;
    ++sent_;
  }
  return out;
}

}  // namespace evtr::ui
