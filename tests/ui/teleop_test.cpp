// Teleop from keys and a synthesised GLFW gamepad state, and the 20 Hz resend that keeps the
// runtime's 250 ms teleop expiry from stuttering.
#include <gtest/gtest.h>

#include <cstring>
#include <vector>

#include "evtr/ui/teleop.hpp"

namespace evtr::ui {
namespace {

GLFWgamepadstate pad(float left_y, float right_x, bool deadman) {
  GLFWgamepadstate p;
  std::memset(&p, 0, sizeof p);
  p.axes[GLFW_GAMEPAD_AXIS_LEFT_Y] = left_y;
  p.axes[GLFW_GAMEPAD_AXIS_RIGHT_X] = right_x;
  p.buttons[kDeadmanButton] = deadman ? GLFW_PRESS : GLFW_RELEASE;
  return p;
}

TEST(Teleop, KeysDriveAndTurnAtTheLimits) {
  const TeleopLimits lim{0.5, 1.0};
  EXPECT_FALSE(keyboard_teleop({}, lim).active);
  const auto fwd_left = keyboard_teleop({.forward = true, .left = true}, lim);
  EXPECT_TRUE(fwd_left.active);
  EXPECT_DOUBLE_EQ(fwd_left.v_mps, 0.5);
  EXPECT_DOUBLE_EQ(fwd_left.w_radps, 1.0);  // left is CCW positive
  const auto back_right = keyboard_teleop({.back = true, .right = true}, lim);
  EXPECT_DOUBLE_EQ(back_right.v_mps, -0.5);
  EXPECT_DOUBLE_EQ(back_right.w_radps, -1.0);
  const auto both = keyboard_teleop({.forward = true, .back = true}, lim);
  EXPECT_TRUE(both.active);  // held, so it is a (zero) command, not a release
  EXPECT_DOUBLE_EQ(both.v_mps, 0.0);
}

TEST(Teleop, GamepadNeedsTheDeadmanAndHasADeadzone) {
  const TeleopLimits lim{0.5, 1.0};
  // Full stick without the dead-man: nothing.
  EXPECT_FALSE(gamepad_teleop(pad(-1.0f, 1.0f, false), lim).active);
  // GLFW's stick up is -1: forwards; right stick right is +1: turning right (negative yaw rate).
  const auto full = gamepad_teleop(pad(-1.0f, 1.0f, true), lim);
  EXPECT_TRUE(full.active);
  EXPECT_DOUBLE_EQ(full.v_mps, 0.5);
  EXPECT_DOUBLE_EQ(full.w_radps, -1.0);
  // Resting a little off centre is zero, and just past the deadzone is barely moving.
  const auto rest = gamepad_teleop(pad(0.1f, -0.12f, true), lim);
  EXPECT_TRUE(rest.active);
  EXPECT_DOUBLE_EQ(rest.v_mps, 0.0);
  EXPECT_DOUBLE_EQ(rest.w_radps, 0.0);
  const auto half = gamepad_teleop(pad(0.575f, 0.0f, true), lim);  // halfway between deadzone and full, backwards
  EXPECT_NEAR(half.v_mps, -0.25, 1e-6);
  // Out-of-range axes are clamped.
  EXPECT_DOUBLE_EQ(gamepad_teleop(pad(-3.0f, 0.0f, true), lim).v_mps, 0.5);
  // Keys win over the pad while held.
  EXPECT_DOUBLE_EQ(combine(keyboard_teleop({.back = true}, lim), full).v_mps, -0.5);
  EXPECT_DOUBLE_EQ(combine(keyboard_teleop({}, lim), full).v_mps, 0.5);
}

TEST(Teleop, ResentAt20HzWhileHeldAndStoppedOnRelease) {
  TeleopRepeater r(50'000);
  const TeleopIntent go{true, 0.5, 0.0};
  EXPECT_FALSE(r.update({}, 0));  // idle: nothing
  // Held for one second at 60 frames per second.
  std::vector<TimeUs> sent;
  TimeUs t = 0;
  for (int f = 0; f < 60; ++f, t += 16'667)
    if (auto c = r.update(go, t)) {
      EXPECT_DOUBLE_EQ(c->v_mps, 0.5);
      sent.push_back(t);
    }
  ASSERT_GE(sent.size(), 15u);
  EXPECT_LE(sent.size(), 21u);
  EXPECT_EQ(sent.front(), 0);  // at once
  for (std::size_t i = 1; i < sent.size(); ++i) {
    EXPECT_GE(sent[i] - sent[i - 1], 50'000);
    EXPECT_LE(sent[i] - sent[i - 1], 66'668);  // well inside the 250 ms expiry
  }
  // A change goes out at once, not at the next period.
  auto turn = r.update({true, 0.5, 1.0}, t);
  ASSERT_TRUE(turn);
  EXPECT_DOUBLE_EQ(turn->w_radps, 1.0);
  // Release: one zero command, then silence.
  auto stop = r.update({}, t + 1000);
  ASSERT_TRUE(stop);
  EXPECT_DOUBLE_EQ(stop->v_mps, 0.0);
  EXPECT_DOUBLE_EQ(stop->w_radps, 0.0);
  EXPECT_FALSE(r.update({}, t + 60'000));
  EXPECT_FALSE(r.update({}, t + 500'000));
  EXPECT_EQ(r.sent(), sent.size() + 2);
}

}  // namespace
}  // namespace evtr::ui
