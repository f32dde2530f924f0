#pragma once
// A robot base for tests of the Scout driver and firmware: it does exactly what it is told, with
// an odometry reading every 20 ms of the time it is advanced to.
#include <cmath>
#include <string>

#include "evtr/common/pose.hpp"
#include "evtr/control/robot_base.hpp"

namespace evtr::test {

// A plant that does exactly what it is told, with 50 Hz odometry.
class TestPlant final : public RobotBase {
 public:
  Result<void> command(const VelocityCommand& cmd) override {
    cmd_ = cmd;
    return {};
  }
  Result<OdometrySample> odometry() override { return odom_; }
  BaseLimits limits() const noexcept override { return {}; }
  bool link_ok() const noexcept override { return true; }
  Result<void> stop() override { return command({}); }
  const std::string& name() const noexcept override { return name_; }

  // Moves to t_us with the command in force; an odometry reading every 20 ms.
  void advance_to(TimeUs t_us) {
    while (odom_.t_us + 20'000 <= t_us) {
      const double dt = 0.02, dth = cmd_.w_radps * dt, mid = odom_.T_odom_base.yaw_rad + 0.5 * dth;
      odom_.T_odom_base.x_m += cmd_.v_mps * dt * std::cos(mid);
      odom_.T_odom_base.y_m += cmd_.v_mps * dt * std::sin(mid);
      odom_.T_odom_base.yaw_rad = wrap_angle(odom_.T_odom_base.yaw_rad + dth);
      odom_.v_mps = cmd_.v_mps;
      odom_.w_radps = cmd_.w_radps;
      odom_.t_us += 20'000;
    }
  }
  const VelocityCommand& commanded() const { return cmd_; }
  const OdometrySample& truth() const { return odom_; }

 private:
  VelocityCommand cmd_{};
  OdometrySample odom_{};
  std::string name_ = "test plant";
};

}  // namespace evtr::test
