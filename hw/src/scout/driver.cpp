#include "evtr/hw/scout/driver.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>

#include <fmt/format.h>

namespace evtr::scout {

namespace {

constexpr TimeUs kEnableRetryUs = 100'000;  // 0x421 again at most this often while in standby
constexpr std::size_t kOdometryHistory = 256;  // readings odometry_at() looks back over: 5 s at 50 Hz

TimeUs us(double seconds) { return static_cast<TimeUs>(std::llround(seconds * 1e6)); }

std::string_view to_string(Protocol p) {
  switch (p) {
    case Protocol::v1: return "V1";
    case Protocol::v2: return "V2";
    case Protocol::unknown: break;
  }
  return "protocol unknown";
}

std::string joined(const std::vector<std::string>& names) {
  std::string out;
  for (const auto& n : names) out += (out.empty() ? "" : ", ") + n;
  return out;
}

}  // namespace

Result<void> check(const ScoutOptions& o) {
  auto positive = [](double v, const char* key, double max) -> Result<void> {
    if (!(v > 0.0) || v > max) return fail(ErrorCode::invalid_argument, fmt::format("scout.{}: {} is not in (0, {}]", key, v, max));
    return {};
  };
  if (auto ok = positive(o.link_timeout_s, "link_timeout_s", 10.0); !ok) return ok;
  if (auto ok = positive(o.command_timeout_s, "command_timeout_s", 0.5); !ok) return ok;  // the robot's own is 500 ms
  if (auto ok = positive(o.tx_period_s, "tx_period_s", 0.1); !ok) return ok;
  if (auto ok = positive(o.detect_timeout_s, "detect_timeout_s", 60.0); !ok) return ok;
  if (auto ok = positive(o.b_eff_m, "b_eff_m", 2.0); !ok) return ok;
  if (o.link_timeout_s < 2.0 * 0.02)
    return fail(ErrorCode::invalid_argument, fmt::format("scout.link_timeout_s: {} s is under two 0x221 periods (0.04 s)", o.link_timeout_s));
  return {};
}

// ---------------------------------------------------------------------------------------------
// ScoutLink

ScoutLink::ScoutLink(ScoutOptions options) : options_(options) {}

std::string ScoutStatus::line() const {
  if (protocol == Protocol::unknown) return "no feedback from the robot yet";
  std::string s{to_string(protocol)};
  if (system) {
    s += fmt::format(", {}, {}, {:.1f} V", scout::to_string(system->control_mode), scout::to_string(system->vehicle_state),
                     system->battery_v);
    if (system->error_code != 0) s += ", errors: " + joined(system_error_names(system->error_code));
  }
  if (bms) s += fmt::format(", battery {}%", bms->soc_pct);
  if (!hold.empty()) s += "; held: " + hold;
  if (!link_ok) s += "; link lost (no 0x221)";
  return s;
}

void ScoutLink::receive(const CanEvent& event, TimeUs t_us) {
  if (const auto* err = std::get_if<BusError>(&event)) {
    ++status_.bus_errors;
    status_.last_bus_error = err->classes;
    return;
  }
  const CanFrame& frame = std::get<CanFrame>(event);
  if (frame.id == can_id::v1_motion_state) {
    if (status_.protocol == Protocol::unknown) status_.protocol = Protocol::v1;
    return;
  }
  auto message = decode(frame);
  if (!message) return;  // not ours (other nodes share the bus)
  if (const auto* m = std::get_if<MotionState>(&*message)) {
    status_.protocol = Protocol::v2;
    if (options_.odometry == OdometryFeed::motion_state) integrate(m->linear_mps, m->angular_radps, t_us);
    last_motion_us_ = t_us;
  } else if (const auto* s = std::get_if<SystemState>(&*message)) {
    status_.protocol = Protocol::v2;
    status_.system = *s;
  } else if (const auto* w = std::get_if<Odometry>(&*message)) {
    if (options_.odometry == OdometryFeed::wheels) integrate_wheels(*w, t_us);
  } else if (const auto* b = std::get_if<BmsState>(&*message)) {
    status_.bms = *b;
  } else if (const auto* v = std::get_if<VersionReply>(&*message)) {
    if (status_.version.size() < 256) status_.version += v->text;
  } else if (std::holds_alternative<RcState>(*message)) {
    status_.protocol = Protocol::v2;
  }
}

void ScoutLink::integrate(double v_mps, double w_radps, TimeUs t_us) {
  if (odom_started_ && t_us > odom_.t_us) {
    // The reading is the mean velocity since the previous one; across a gap longer than the link
    // timeout (the link was lost) nobody knows what happened, so the pose holds.
    const TimeUs dt = t_us - odom_.t_us;
    if (dt <= us(options_.link_timeout_s)) {
      const double dt_s = to_seconds(dt);
      Pose2& p = odom_.T_odom_base;
      const double dth = w_radps * dt_s, mid = p.yaw_rad + 0.5 * dth;
      p.x_m += v_mps * dt_s * std::cos(mid);
      p.y_m += v_mps * dt_s * std::sin(mid);
      p.yaw_rad = wrap_angle(p.yaw_rad + dth);
    }
  }
  odom_started_ = true;
  odom_.t_us = std::max(odom_.t_us, t_us);
  odom_.v_mps = v_mps;
  odom_.w_radps = w_radps;
  if (!history_.empty() && history_.back().t_us == odom_.t_us) history_.back() = odom_;
  else history_.push_back(odom_);
  if (history_.size() > kOdometryHistory) history_.pop_front();
}

void ScoutLink::integrate_wheels(const Odometry& wheels, TimeUs t_us) {
  if (last_wheels_ && t_us > last_wheels_us_) {
    const double dl = odometry_delta_mm(last_wheels_->left_mm, wheels.left_mm) / 1000.0;
    const double dr = odometry_delta_mm(last_wheels_->right_mm, wheels.right_mm) / 1000.0;
    const double dt_s = to_seconds(t_us - last_wheels_us_);
    integrate(0.5 * (dl + dr) / dt_s, (dr - dl) / options_.b_eff_m / dt_s, t_us);
  } else if (!last_wheels_) {
    integrate(0.0, 0.0, t_us);
  }
  last_wheels_ = wheels;
  last_wheels_us_ = t_us;
}

OdometrySample ScoutLink::odometry_at(TimeUs t_us) const noexcept {
  OdometrySample o = odom_;
  if (!odom_started_ || t_us == o.t_us) return o;
  if (t_us < o.t_us) {
    // In the recent past (camera events arrive after the readings of their time): between the
    // two readings around t; before the oldest kept, the oldest.
    auto it = std::lower_bound(history_.begin(), history_.end(), t_us, [](const OdometrySample& s, TimeUs t) { return s.t_us < t; });
    if (it == history_.begin()) return history_.empty() ? o : history_.front();
    if (it == history_.end()) return o;
    const OdometrySample& a = *(it - 1);
    const OdometrySample& b = *it;
    const double f = static_cast<double>(t_us - a.t_us) / static_cast<double>(b.t_us - a.t_us);
    o = b;
    o.t_us = t_us;
    o.T_odom_base.x_m = a.T_odom_base.x_m + f * (b.T_odom_base.x_m - a.T_odom_base.x_m);
    o.T_odom_base.y_m = a.T_odom_base.y_m + f * (b.T_odom_base.y_m - a.T_odom_base.y_m);
    o.T_odom_base.yaw_rad = wrap_angle(a.T_odom_base.yaw_rad + f * wrap_angle(b.T_odom_base.yaw_rad - a.T_odom_base.yaw_rad));
    return o;
  }
  const double dt_s = std::min(to_seconds(t_us - o.t_us), options_.link_timeout_s);
  const double dth = o.w_radps * dt_s, mid = o.T_odom_base.yaw_rad + 0.5 * dth;
  o.T_odom_base.x_m += o.v_mps * dt_s * std::cos(mid);
  o.T_odom_base.y_m += o.v_mps * dt_s * std::sin(mid);
  o.T_odom_base.yaw_rad = wrap_angle(o.T_odom_base.yaw_rad + dth);
  o.t_us = t_us;
  return o;
}

bool ScoutLink::link_ok(TimeUs t_us) const noexcept {
  return last_motion_us_ >= 0 && t_us - last_motion_us_ <= us(options_.link_timeout_s);
}

std::string ScoutLink::hold() const {
  if (!status_.system) return {};
  const SystemState& s = *status_.system;
  if (s.vehicle_state == VehicleState::estop) return "e-stop on the robot";
  if (s.control_mode == ControlMode::rc) return "RC override";
  if (s.vehicle_state == VehicleState::exception) {
    const auto names = system_error_names(s.error_code);
    return names.empty() ? "robot exception" : "robot exception (" + joined(names) + ")";
  }
  if (s.control_mode == ControlMode::uart) return "the robot is in UART mode";
  return {};
}

ScoutStatus ScoutLink::status(TimeUs t_us) const {
  ScoutStatus s = status_;
  s.link_ok = link_ok(t_us);
  s.hold = hold();
  return s;
}

CanFrame ScoutLink::command(const VelocityCommand& command, TimeUs t_us) {
  newest_ = {command.v_mps, command.w_radps};
  newest_us_ = t_us;
  return hold().empty() ? encode(newest_, options_.limits) : encode(MotionCommand{});
}

CanFrame ScoutLink::stop() {
  newest_ = {};
  newest_us_ = -1;
  return encode(MotionCommand{});
}

std::vector<CanFrame> ScoutLink::tick(TimeUs t_us) {
  std::vector<CanFrame> out;
  if (reset_pending_) {
    out.push_back(encode(ErrorClear{ErrorClearTarget::all}));
    out.push_back(encode(ControlModeCommand{HostMode::can}));
    ++status_.enables;
    last_enable_us_ = t_us;
    reset_pending_ = false;
  }
  // Standby: at start, after the robot's e-stop or the RC gave control back. Not under RC
  // (do not fight it) nor while the e-stop is pressed.
  const bool standby = status_.system && status_.system->control_mode == ControlMode::standby &&
                       status_.system->vehicle_state != VehicleState::estop;
  if (standby && (last_enable_us_ < 0 || t_us - last_enable_us_ >= kEnableRetryUs)) {
    out.push_back(encode(ControlModeCommand{HostMode::can}));
    ++status_.enables;
    last_enable_us_ = t_us;
  }
  const bool fresh = newest_us_ >= 0 && t_us - newest_us_ <= us(options_.command_timeout_s);
  out.push_back(fresh && hold().empty() ? encode(newest_, options_.limits) : encode(MotionCommand{}));
  return out;
}

Result<ScoutStatus> probe_scout(CanTransport& link, const Clock& clock, double listen_s) {
  ScoutLink state;
  if (auto sent = link.send(encode(VersionRequest{})); !sent) return std::unexpected(sent.error());
  const TimeUs until = clock.now_us() + us(listen_s);
  const auto real_until = std::chrono::steady_clock::now() + std::chrono::microseconds(us(listen_s));
  // The whole time (the version text comes in pieces of unknown number), unless it is a V1 robot.
  while (state.status(clock.now_us()).protocol != Protocol::v1 && clock.now_us() < until &&
         std::chrono::steady_clock::now() < real_until) {
    auto event = link.receive(20);
    if (!event) return std::unexpected(event.error());
    if (*event) state.receive(**event, clock.now_us());
  }
  return state.status(clock.now_us());
}

// ---------------------------------------------------------------------------------------------
// CanLog

Result<std::unique_ptr<CanLog>> CanLog::open(const std::filesystem::path& path, std::string interface) {
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (f == nullptr) return fail(ErrorCode::io, fmt::format("{}: cannot write the CAN log", path.string()));
  return std::unique_ptr<CanLog>(new CanLog(f, std::move(interface)));
}

CanLog::~CanLog() {
  if (file_ != nullptr) std::fclose(file_);
}

void CanLog::write(const CanEvent& event, std::int64_t epoch_us) {
  std::string id, data;
  if (const auto* f = std::get_if<CanFrame>(&event)) {
    id = f->extended ? fmt::format("{:08X}", f->id) : fmt::format("{:03X}", f->id);
    data = format_hex(payload(*f));
  } else {
    const auto& e = std::get<BusError>(event);
    id = fmt::format("{:08X}", 0x20000000u | e.classes);  // candump's error frames: CAN_ERR_FLAG | class
    data = format_hex(e.data);
  }
  const std::string line = fmt::format("({}.{:06d}) {} {}#{}\n", epoch_us / 1'000'000, epoch_us % 1'000'000, interface_, id, data);
  std::lock_guard lock(mutex_);
  std::fputs(line.c_str(), file_);
}

// ---------------------------------------------------------------------------------------------
// ScoutBase

ScoutBase::ScoutBase(std::unique_ptr<CanTransport> transport, const Clock& clock, const ScoutOptions& options,
                     std::unique_ptr<CanLog> log)
    : transport_(std::move(transport)), clock_(clock), options_(options), log_(std::move(log)), link_(options) {
  name_ = "scout " + transport_->name();
  const auto epoch_now =
      std::chrono::duration_cast<std::chrono::microseconds>(std::chrono::system_clock::now().time_since_epoch()).count();
  epoch0_us_ = epoch_now - clock_.now_us();
}

Result<std::unique_ptr<ScoutBase>> ScoutBase::open(std::unique_ptr<CanTransport> transport, const Clock& clock,
                                                   const ScoutOptions& options, std::unique_ptr<CanLog> log) {
  if (auto ok = check(options); !ok) return std::unexpected(ok.error());
  if (!transport) return fail(ErrorCode::invalid_argument, "scout: no CAN link");
  std::unique_ptr<ScoutBase> base(new ScoutBase(std::move(transport), clock, options, std::move(log)));
  ScoutBase& b = *base;
  if (auto ok = b.send(encode(VersionRequest{})); !ok) return std::unexpected(ok.error());
  // Protocol detection: the robot's periodic frames say which protocol it speaks.
  // Bounded by the clock and by real time alike (a manual clock that nobody moves).
  const TimeUs deadline = clock.now_us() + us(options.detect_timeout_s);
  const auto real_deadline = std::chrono::steady_clock::now() + std::chrono::microseconds(us(options.detect_timeout_s));
  Protocol protocol = Protocol::unknown;
  while (protocol == Protocol::unknown && clock.now_us() < deadline && std::chrono::steady_clock::now() < real_deadline) {
    auto event = b.transport_->receive(20);
    if (!event) return fail(ErrorCode::io, fmt::format("{}: {}", b.name_, event.error().message));
    if (!*event) continue;
    if (b.log_) b.log_->write(**event, b.epoch0_us_ + clock.now_us());
    std::lock_guard lock(b.mutex_);
    b.link_.receive(**event, clock.now_us());
    b.handled_.fetch_add(1, std::memory_order_acq_rel);
    protocol = b.link_.status(clock.now_us()).protocol;
  }
  if (protocol == Protocol::v1)
    return fail(ErrorCode::unsupported, fmt::format("{}: the robot speaks CAN protocol V1 (0x151), which evtr does not support; "
                                                    "it needs V2 firmware (docs/hardware.md)",
                                                    b.name_));
  if (protocol == Protocol::unknown)
    return fail(ErrorCode::not_found, fmt::format("{}: no frames from the robot in {:.1f} s: is it on, in CAN mode, and is the bus "
                                                "up at 500 kbit/s? (docs/hardware.md)",
                                                b.name_, options.detect_timeout_s));
  if (auto ok = b.send(encode(ControlModeCommand{HostMode::can})); !ok) return std::unexpected(ok.error());
  b.reader_ = std::jthread([&b] { b.reader_loop(); });
  b.tx_ = std::jthread([&b] { b.tx_loop(); });
  return base;
}

ScoutBase::~ScoutBase() {
  cancel_.store(true);
  if (tx_.joinable()) tx_.join();
  if (reader_.joinable()) reader_.join();
  (void)send(encode(MotionCommand{}));  // zeros on shutdown
}

Result<void> ScoutBase::send(const CanFrame& frame) {
  std::lock_guard lock(send_mutex_);
  return send_locked(frame);
}

Result<void> ScoutBase::send_locked(const CanFrame& frame) {
  auto sent = transport_->send(frame);
  if (!sent) return std::unexpected(sent.error());
  if (*sent == SendOutcome::sent && log_) log_->write(frame, epoch0_us_ + clock_.now_us());
  return {};  // a dropped frame (nothing ACKs) is counted; the next tick sends the newest command
}

void ScoutBase::reader_loop() {
  while (!cancel_.load(std::memory_order_relaxed)) {
    auto event = transport_->receive(20);
    if (!event) {
      std::lock_guard lock(mutex_);
      error_ = event.error();
      return;  // the other end is gone: link_ok() says so from now on
    }
    if (!*event) continue;
    const TimeUs t = clock_.now_us();
    if (log_) log_->write(**event, epoch0_us_ + t);
    {
      std::lock_guard lock(mutex_);
      link_.receive(**event, t);
    }
    handled_.fetch_add(1, std::memory_order_acq_rel);
  }
}

void ScoutBase::tx_loop() {
  const TimeUs period = std::max<TimeUs>(1, us(options_.tx_period_s));
  TimeUs next = clock_.now_us();
  while (!cancel_.load(std::memory_order_relaxed)) {
    clock_.wait_until(next, cancel_);
    if (cancel_.load(std::memory_order_relaxed)) break;
    const TimeUs now = clock_.now_us();
    // Frames go out in the order they were made: a command() between making this tick's frames
    // and sending them would otherwise be overtaken by the older command they carry.
    std::lock_guard order(send_mutex_);
    std::vector<CanFrame> frames;
    {
      std::lock_guard lock(mutex_);
      if (error_) return;
      frames = link_.tick(now);
    }
    for (const CanFrame& f : frames)
      if (!send_locked(f)) return;  // the link is gone; the reader reports it
    last_tick_us_.store(now, std::memory_order_release);
    next += period;
    if (next <= now) next = now + period;  // fell behind (a stalled clock): no burst to catch up
  }
}

Result<void> ScoutBase::command(const VelocityCommand& cmd) {
  std::lock_guard order(send_mutex_);  // made and sent in order with the TX loop's frames
  CanFrame frame;
  {
    std::lock_guard lock(mutex_);
    if (error_) return fail(ErrorCode::io, fmt::format("{}: {}", name_, error_->message));
    frame = link_.command(cmd, clock_.now_us());
  }
  return send_locked(frame);  // at once; the TX loop keeps resending it
}

Result<void> ScoutBase::stop() {
  std::lock_guard order(send_mutex_);
  CanFrame frame;
  {
    std::lock_guard lock(mutex_);
    frame = link_.stop();
    if (error_) return fail(ErrorCode::io, fmt::format("{}: {}", name_, error_->message));
  }
  return send_locked(frame);
}

Result<OdometrySample> ScoutBase::odometry() {
  std::lock_guard lock(mutex_);
  if (error_) return fail(ErrorCode::io, fmt::format("{}: {}", name_, error_->message));
  // The pose now, not at the last 50 Hz reading: a caller asking more often than the robot
  // reports would see the base stand still between readings and jump at each (the localiser
  // takes the distance between its updates as the speed, and corrected a quarter as much).
  return link_.odometry_at(clock_.now_us());
}

OdometrySample ScoutBase::odometry_at(TimeUs t_us) const {
  std::lock_guard lock(mutex_);
  return link_.odometry_at(t_us);
}

bool ScoutBase::link_ok() const noexcept {
  std::lock_guard lock(mutex_);
  return !error_ && link_.link_ok(clock_.now_us());
}

std::string ScoutBase::hold() const {
  std::lock_guard lock(mutex_);
  return link_.hold();
}

Result<void> ScoutBase::reset() {
  std::lock_guard lock(mutex_);
  if (error_) return fail(ErrorCode::io, fmt::format("{}: {}", name_, error_->message));
  link_.request_reset();
  return {};
}

ScoutStatus ScoutBase::status() const {
  std::lock_guard lock(mutex_);
  ScoutStatus s = link_.status(clock_.now_us());
  if (error_) s.link_ok = false;
  return s;
}

}  // namespace evtr::scout
