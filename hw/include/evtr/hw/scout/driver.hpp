#pragma once
/// The Scout Mini base driver (docs/hardware.md, "The Scout Mini"): the runtime's RobotBase over a
/// CAN link. Two parts:
/// - ScoutLink, the protocol's host side as a pure state machine: frames and commands in, with the
///   time they happened; frames to send, odometry and status out. No I/O, no clock, no threads.
/// - ScoutBase, the RobotBase: a ScoutLink behind a mutex, a reader thread and its own 50 Hz TX
///   thread that resends the newest command, both on an injected clock.

#include <atomic>
#include <cstdint>
#include <deque>
#include <filesystem>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "evtr/common/result.hpp"
#include "evtr/control/robot_base.hpp"
#include "evtr/hw/clock.hpp"
#include "evtr/hw/scout/can_transport.hpp"
#include "evtr/hw/scout/codec.hpp"

namespace evtr::scout {

/// Where the driver's odometry comes from.
enum class OdometryFeed {
  motion_state,  ///< 0x221's measured velocities, integrated (what the ROS drivers do)
  wheels,        ///< 0x311's cumulative wheel distances over `b_eff_m`
};

/// The driver's settings (config section `scout`, docs/parameters.md).
struct ScoutOptions {
  double link_timeout_s = 0.2;      ///< no 0x221 for this long: the link is lost (the reference: 100-200 ms)
  double command_timeout_s = 0.25;  ///< the TX loop sends zero this long after the last new command
  double tx_period_s = 0.02;        ///< the TX loop's period (the robot stops 500 ms after its last 0x111)
  double detect_timeout_s = 3.0;    ///< how long open() listens for the robot's protocol
  OdometryFeed odometry = OdometryFeed::motion_state;  ///< the odometry's source
  double b_eff_m = 0.60;            ///< effective track of wheel-distance odometry (calibrate by spinning in place)
  CommandLimits limits{};           ///< what every 0x111 is clamped to
  BaseLimits base_limits{};         ///< what the runtime's controllers are told
};

/// Errors in `options`, named by their config keys ("scout.link_timeout_s: ...").
Result<void> check(const ScoutOptions& options);

/// The protocol the robot speaks, as its frames show.
enum class Protocol { unknown, v1, v2 };

/// What the driver knows about the robot.
struct ScoutStatus {
  Protocol protocol = Protocol::unknown;    ///< from the first frames heard
  bool link_ok = false;                     ///< 0x221 heard within the link timeout
  std::optional<SystemState> system;        ///< the newest 0x211
  std::optional<BmsState> bms;              ///< the newest 0x361
  std::string version;                      ///< the firmware's version text (when it answered)
  std::uint64_t enables = 0;                ///< 0x421 sent (again after standby)
  std::uint64_t bus_errors = 0;             ///< error frames received
  std::uint32_t last_bus_error = 0;         ///< the newest error frame's classes
  std::string hold;                         ///< why the robot does not follow commands (empty: it does)

  /// One line for the snapshot: "V2, can, normal, 26.6 V" (and hold, errors, link state).
  std::string line() const;
};

/// The protocol's host side (see the file comment). Single-threaded; every call carries its time.
class ScoutLink {
 public:
  explicit ScoutLink(ScoutOptions options = {});

  /// A frame or bus error from the robot, received at t_us.
  void receive(const CanEvent& event, TimeUs t_us);
  /// The application's new command at t_us; returns the 0x111 to send now (zero while held).
  CanFrame command(const VelocityCommand& command, TimeUs t_us);
  /// What the TX loop sends at t_us: 0x441 and 0x421 after a reset, 0x421 while the robot is in
  /// standby (at most every 100 ms), and the motion command: the newest, or zero once it is
  /// older than the command timeout, while the robot is held (e-stop, RC) or after stop().
  std::vector<CanFrame> tick(TimeUs t_us);
  /// Zero from now until the next command; returns the 0x111 to send now.
  CanFrame stop();
  /// The next tick clears latched errors (0x441) and enables CAN mode again (the operator's reset).
  void request_reset() noexcept { reset_pending_ = true; }

  /// The newest odometry reading (stamped with the time its frame was received).
  OdometrySample odometry() const noexcept { return odom_; }
  /// Odometry at t_us: after the newest reading, that reading moved on by its velocity (at most
  /// the link timeout: camera frames between two 50 Hz readings); before it, interpolated between
  /// the two readings around t_us (the last 5 s are kept: a camera's events arrive after the
  /// readings of their time), the oldest kept before those.
  OdometrySample odometry_at(TimeUs t_us) const noexcept;
  /// True while 0x221 arrives within the link timeout.
  bool link_ok(TimeUs t_us) const noexcept;
  /// The status at t_us.
  ScoutStatus status(TimeUs t_us) const;
  /// Why the robot does not follow commands: "RC override", "e-stop on the robot", "robot
  /// exception (motor_driver)", "UART mode"; empty when it does (or says nothing yet).
  std::string hold() const;
  /// The settings.
  const ScoutOptions& options() const noexcept { return options_; }

 private:
  void integrate(double v_mps, double w_radps, TimeUs t_us);
  void integrate_wheels(const Odometry& wheels, TimeUs t_us);

  ScoutOptions options_;
  ScoutStatus status_;
  MotionCommand newest_{};
  TimeUs newest_us_ = -1;        // when the newest command came (-1: none yet, or stopped)
  TimeUs last_motion_us_ = -1;   // newest 0x221
  TimeUs last_enable_us_ = -1;   // newest 0x421 sent
  bool reset_pending_ = false;
  OdometrySample odom_{};
  bool odom_started_ = false;
  std::deque<OdometrySample> history_;  // the last readings (kHistory), for odometry_at() in the recent past
  std::optional<Odometry> last_wheels_;
  TimeUs last_wheels_us_ = -1;
};

/// Listens to a Scout without taking control (`evtr hw check`): asks for the firmware version and
/// reads for `listen_s` of `clock` time (bounded by real time too), sending nothing else. The
/// status says what was heard (protocol unknown: nothing). Errors: the link failed.
Result<ScoutStatus> probe_scout(CanTransport& link, const Clock& clock, double listen_s);

/// A candump -l log of a link's traffic, both ways: the same text `evtr can decode` reads.
/// Thread-safe (the reader and the TX thread both write).
class CanLog {
 public:
  /// Creates (truncates) the log; `interface` names the link in every line.
  static Result<std::unique_ptr<CanLog>> open(const std::filesystem::path& path, std::string interface);
  /// One frame at epoch time `epoch_us` ("(1700000000.123456) can0 221#01F4FF3800000000").
  void write(const CanEvent& event, std::int64_t epoch_us);
  ~CanLog();

 private:
  CanLog(std::FILE* file, std::string interface) : file_(file), interface_(std::move(interface)) {}
  std::mutex mutex_;
  std::FILE* file_;
  std::string interface_;
};

/// The Scout Mini as the runtime's base. Thread contract: as RobotBase, and every member may be
/// called from any thread (a mutex guards the link).
class ScoutBase final : public RobotBase {
 public:
  /// Opens the driver on `transport`: listens up to detect_timeout_s for the robot's protocol
  /// (V1 is `unsupported`; silence is `not_found`, naming the link), asks for the firmware
  /// version, enables CAN command mode, and starts the reader and the TX thread. `log`, when
  /// given, gets every frame both ways.
  static Result<std::unique_ptr<ScoutBase>> open(std::unique_ptr<CanTransport> transport, const Clock& clock,
                                                 const ScoutOptions& options, std::unique_ptr<CanLog> log = nullptr);
  /// Sends zero and stops the threads.
  ~ScoutBase() override;
  ScoutBase(const ScoutBase&) = delete;
  ScoutBase& operator=(const ScoutBase&) = delete;

  Result<void> command(const VelocityCommand& cmd) override;
  Result<OdometrySample> odometry() override;
  BaseLimits limits() const noexcept override { return options_.base_limits; }
  bool link_ok() const noexcept override;
  Result<void> stop() override;
  const std::string& name() const noexcept override { return name_; }
  std::string hold() const override;
  Result<void> reset() override;

  /// Odometry at t_us (clock time), moved on from the newest reading by its velocity.
  OdometrySample odometry_at(TimeUs t_us) const;
  /// What the driver knows now.
  ScoutStatus status() const;
  /// Events the reader has handled so far (a simulated robot waits for its feedback to be read).
  std::uint64_t handled() const noexcept { return handled_.load(std::memory_order_acquire); }
  /// The link's counters.
  CanStats can_stats() const { return transport_->stats(); }
  /// The clock time of the TX loop's newest tick (-1 before the first): tests that step a manual
  /// clock wait for it.
  TimeUs last_tick_us() const noexcept { return last_tick_us_.load(std::memory_order_acquire); }

 private:
  ScoutBase(std::unique_ptr<CanTransport> transport, const Clock& clock, const ScoutOptions& options,
            std::unique_ptr<CanLog> log);
  Result<void> send(const CanFrame& frame);
  Result<void> send_locked(const CanFrame& frame);  // send_mutex_ held
  void reader_loop();
  void tx_loop();

  std::unique_ptr<CanTransport> transport_;
  const Clock& clock_;
  ScoutOptions options_;
  std::unique_ptr<CanLog> log_;
  std::int64_t epoch0_us_ = 0;  // the log's epoch time at clock time 0
  std::string name_;
  mutable std::mutex mutex_;    // guards link_ and error_
  ScoutLink link_;
  std::optional<Error> error_;  // the transport failed (the other end is gone): the link is down
  std::mutex send_mutex_;       // one sender at a time (CanTransport's contract), frames in the order made; taken before mutex_
  std::atomic<std::uint64_t> handled_{0};
  std::atomic<TimeUs> last_tick_us_{-1};
  std::atomic<bool> cancel_{false};
  std::jthread reader_, tx_;
};

}  // namespace evtr::scout
