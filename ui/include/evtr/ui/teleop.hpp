#pragma once
/// Teleop from the keyboard and a gamepad (GLFW's gamepad API), and the 20 Hz resend that keeps
/// the runtime's 250 ms teleop expiry from ever stuttering while a key or stick is held. Pure: the
/// UI thread feeds it key and pad states and the time, and posts what it returns.

#include <cstdint>
#include <optional>

#include <GLFW/glfw3.h>

#include "evtr/app/runtime_commands.hpp"
#include "evtr/common/time.hpp"

namespace evtr::ui {

/// How fast teleop drives at full deflection (the runtime clamps to control.limits as well).
struct TeleopLimits {
  double v_max_mps = 0.5;    ///< forward speed at full stick or a held arrow key
  double w_max_radps = 1.0;  ///< yaw rate at full stick or a held arrow key
};

/// What the operator asks for now.
struct TeleopIntent {
  bool active = false;   ///< something is held (a key, or the dead-man button with the stick)
  double v_mps = 0.0;    ///< forward speed
  double w_radps = 0.0;  ///< yaw rate, CCW (left) positive
};

/// Keys held now (arrows or WASD).
struct TeleopKeys {
  bool forward = false;  ///< up arrow or W
  bool back = false;     ///< down arrow or S
  bool left = false;     ///< left arrow or A
  bool right = false;    ///< right arrow or D
};

/// The gamepad's dead-man button: held, the sticks drive; released, the robot stops.
inline constexpr int kDeadmanButton = GLFW_GAMEPAD_BUTTON_LEFT_BUMPER;
/// Stick deflections below this count as zero (pads rest a few percent off centre).
inline constexpr float kStickDeadzone = 0.15f;

/// The keyboard's intent: any key held is active (holding is the keyboard's dead-man).
TeleopIntent keyboard_teleop(const TeleopKeys& keys, const TeleopLimits& limits) noexcept;

/// The gamepad's intent (GLFW's standard mapping): the left stick's Y drives forwards (GLFW's
/// up is -1), the right stick's X turns (right is +1, so the yaw rate is its negative); only
/// while the dead-man button is held. Deflections within the deadzone are zero; beyond it they
/// are rescaled so the speed starts from zero.
TeleopIntent gamepad_teleop(const GLFWgamepadstate& pad, const TeleopLimits& limits) noexcept;

/// The keyboard's intent when a key is held, else the gamepad's.
TeleopIntent combine(const TeleopIntent& keyboard, const TeleopIntent& gamepad) noexcept;

/// Decides when to send teleop: at once when the intent changes or starts, then every period
/// while it is held; one zero command when it is released (so the robot stops now, not 250 ms
/// later); nothing while idle.
class TeleopRepeater {
 public:
  /// `period_us`: the resend period (50 ms: 20 Hz, five sends per 250 ms expiry).
  explicit TeleopRepeater(TimeUs period_us = 50'000) noexcept : period_us_(period_us) {}
  /// The command to post now, if any.
  std::optional<app::TeleopCommand> update(const TeleopIntent& intent, TimeUs now_us) noexcept;
  /// Commands returned so far.
  std::uint64_t sent() const noexcept { return sent_; }

 private:
  TimeUs period_us_;
  bool was_active_ = false;
  double last_v_ = 0.0, last_w_ = 0.0;
  TimeUs last_us_ = 0;
  std::uint64_t sent_ = 0;
};

}  // namespace evtr::ui
