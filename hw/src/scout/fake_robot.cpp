#include "evtr/hw/scout/fake_robot.hpp"

#include <algorithm>
#include <cmath>

namespace evtr::scout {

namespace {
constexpr TimeUs kStatePeriodUs = 100'000;   // 0x211, 0x241
constexpr TimeUs kBmsPeriodUs = 1'000'000;   // 0x361
}  // namespace

ScoutFirmware::ScoutFirmware(FirmwareOptions options) : options_(std::move(options)) {}

VehicleState ScoutFirmware::vehicle_state() const noexcept {
  if (estop_) return VehicleState::estop;
  // Warnings (battery low, RC signal) do not stop the motors; faults do.
  constexpr std::uint16_t kWarnings = system_error::battery_warning | system_error::rc_signal_lost;
  return (errors_ & ~kWarnings) != 0 ? VehicleState::exception : VehicleState::normal;
}

void ScoutFirmware::set_rc_authority(bool rc) noexcept {
  if (rc == rc_) return;
  rc_ = rc;
  mode_ = rc ? ControlMode::rc : ControlMode::standby;
}

void ScoutFirmware::set_estop(bool pressed) noexcept {
  if (pressed == estop_) return;
  estop_ = pressed;
  if (!pressed && !rc_) mode_ = ControlMode::standby;
}

void ScoutFirmware::receive(const CanFrame& frame, TimeUs t_us) {
  auto message = decode(frame);
  if (!message) return;
  if (const auto* m = std::get_if<ControlModeCommand>(&*message)) {
    if (rc_ || estop_) return;  // the transmitter, and the button, outrank the host
    mode_ = m->mode == HostMode::can ? ControlMode::can : m->mode == HostMode::uart ? ControlMode::uart : ControlMode::standby;
  } else if (const auto* c = std::get_if<MotionCommand>(&*message)) {
    command_ = *c;
    command_us_ = t_us;
  } else if (std::holds_alternative<ErrorClear>(*message)) {
    ++clears_;
    if (!estop_) errors_ = 0;
  } else if (std::holds_alternative<VersionRequest>(*message)) {
    version_requested_ = true;
  }
}

VelocityCommand ScoutFirmware::motors(TimeUs t_us) const {
  if (mode_ != ControlMode::can || vehicle_state() != VehicleState::normal) return {};
  const auto timeout = static_cast<TimeUs>(std::llround(options_.command_timeout_s * 1e6));
  if (command_us_ < 0 || t_us - command_us_ > timeout) return {};
  return {command_.linear_mps, command_.angular_radps};
}

std::vector<CanFrame> ScoutFirmware::feedback(TimeUs t_us, const OdometrySample& odometry) {
  std::vector<CanFrame> out;
  if (odometry.t_us != last_odom_us_) {
    // The reading's wheel travel since the last one, split back into the two sides.
    if (last_odom_us_ >= 0) {
      const Pose2 d = last_pose_.inverse() * odometry.T_odom_base;
      const double ds = std::hypot(d.x_m, d.y_m) * (d.x_m < 0 ? -1.0 : 1.0);
      const double dth = wrap_angle(odometry.T_odom_base.yaw_rad - last_pose_.yaw_rad);
      left_m_ += ds - 0.5 * dth * options_.b_eff_m;
      right_m_ += ds + 0.5 * dth * options_.b_eff_m;
    }
    last_odom_us_ = odometry.t_us;
    last_pose_ = odometry.T_odom_base;
    out.push_back(encode(MotionState{odometry.v_mps, odometry.w_radps}));
    auto mm = [](double m) { return static_cast<std::int32_t>(static_cast<std::int64_t>(std::llround(m * 1000.0))); };
    out.push_back(encode(Odometry{mm(left_m_), mm(right_m_)}));
  }
  if (t_us >= next_state_us_) {
    out.push_back(encode(SystemState{vehicle_state(), mode_, options_.battery_v, errors_, count_}));
    RcState rc;
    rc.swa = rc_ ? RcSwitch::down : RcSwitch::up;
    rc.swb = rc.swc = RcSwitch::middle;
    rc.swd = RcSwitch::up;
    rc.count = count_;
    out.push_back(encode(rc));
    ++count_;
    next_state_us_ = t_us + kStatePeriodUs;
  }
  if (t_us >= next_bms_us_) {
    out.push_back(encode(BmsState{85, 100, options_.battery_v, -2.0, 27.0}));
    next_bms_us_ = t_us + kBmsPeriodUs;
  }
  if (version_requested_) {
    for (std::size_t at = 0; at < options_.version.size(); at += kCanMaxDlc)
      out.push_back(encode(VersionReply{options_.version.substr(at, kCanMaxDlc)}));
    version_requested_ = false;
  }
  return out;
}

FakeScoutRobot::FakeScoutRobot(std::unique_ptr<CanTransport> link, RobotBase& plant, FirmwareOptions options)
    : link_(std::move(link)), plant_(plant), firmware_(std::move(options)) {}

Result<std::uint64_t> FakeScoutRobot::step(TimeUs t_us) {
  for (;;) {  // everything the host has sent so far (a muted cable hears nothing)
    auto event = link_->receive(0);
    if (!event) return std::unexpected(event.error());
    if (!*event) break;
    if (const auto* f = std::get_if<CanFrame>(&**event); f && !muted_) firmware_.receive(*f, t_us);
  }
  (void)plant_.command(firmware_.motors(t_us));  // a plant that refuses (collided) stands still
  auto odometry = plant_.odometry();
  if (!odometry || muted_) return std::uint64_t{0};
  std::uint64_t n = 0;
  for (const CanFrame& f : firmware_.feedback(t_us, *odometry)) {
    auto sent = link_->send(f);
    if (!sent) return std::unexpected(sent.error());
    if (*sent == SendOutcome::sent) ++n;
  }
  sent_ += n;
  return n;
}

}  // namespace evtr::scout
