#pragma once
/// The threaded live driver of a repeat (DESIGN.md section 4, docs/runtime.md), on devices (the
/// simulator in real time, a recording paced or as fast as it goes): a source thread steps the
/// devices and frames their events, a matcher thread takes the newest frame from a single slot
/// and matches it, and the control loop (the caller's thread) runs at a fixed rate of the
/// devices' time: operator commands, the pipeline's command, the safety rules, the base.
/// The pipeline (RepeatPipeline) and the observer (RepeatObserver) are the stepped driver's.

#include <atomic>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <thread>

#include "evtr/hw/clock.hpp"
#include "evtr/app/config.hpp"
#include "evtr/app/devices.hpp"
#include "evtr/app/runtime_commands.hpp"
#include "evtr/app/sim_runs.hpp"
#include "evtr/app/snapshot.hpp"

namespace evtr::app {

/// What `evtr repeat` does beyond `sim repeat`'s options.
struct LiveRepeatOptions {
  SimRepeatOptions run;              ///< method, seed, speed, start, localisation, off-route bound, budget
  double control_rate_hz = 50.0;     ///< control loop rate
  double teleop_timeout_s = 0.25;    ///< a teleop command stops the robot this long after it was sent
  double match_slow_s = 0.5;         ///< while repeating, no fresh match for this long halves the speed ...
  double match_stop_s = 1.5;         ///< ... and this long stops the robot (the reason says so)
  double camera_stall_s = 0.5;       ///< no data from the camera for this long: fault (event methods)
  /// A fault (camera stall, base link lost) ends the run at once (headless: nobody can reset it);
  /// false: it latches until a reset, which then ends the run (a front-end's operator).
  bool end_on_fault = true;
  /// A refused start ends the run as not_localised (headless); false: the robot waits, stopped,
  /// for the operator's localise_at or abort (a front-end's operator).
  bool end_on_refusal = true;
  const std::atomic<bool>* interrupt = nullptr;  ///< when set (Ctrl-C), the repeat is aborted
  /// Called on the control loop with every published snapshot (a front-end that must react at a
  /// given tick, such as a test; it must not block).
  std::function<void(const RuntimeSnapshot&)> on_snapshot;
};

/// Errors for options the live driver cannot run with, named by their flags.
Result<void> check(const LiveRepeatOptions& options);

/// The simulator devices of a repeat of `map` (its world, the options' seed and start pose).
Result<std::unique_ptr<SimDevices>> repeat_sim_devices(const SimMap& map, const LiveRepeatOptions& options);

/// The devices of `spec` for a repeat of `map`: the simulator of the map's world (refused when
/// `spec` names another world or route, or the map has none), a recording, paced when
/// `realtime` (refused for the simulator and the robot: they always are), or the robot on
/// `clock` (which must outlive them). Errors name the flag.
Result<std::unique_ptr<Devices>> repeat_devices(const DeviceSpec& spec, const SimMap& map, const LiveRepeatOptions& options,
                                                bool realtime, const OpenOptions& open, const Clock* clock = nullptr);

/// The driver's own timing figures of a finished run (`evtr bench live`, docs/performance.md).
struct LiveRunStats {
  std::uint64_t events = 0;               ///< events the source delivered
  std::uint64_t frames = 0;               ///< frames made
  QueueStats frame_slot;                  ///< the newest-wins frame slot (replaced = frames the matcher never saw)
  QueueStats command_ring;                ///< the operator command ring (dropped = refused when full)
  std::uint64_t corrections = 0;          ///< corrections applied
  double frame_to_correction_p50_us = 0;  ///< wall clock, a frame's last event -> its correction applied
  double frame_to_correction_p99_us = 0;
  double frame_to_correction_max_us = 0;
  double correction_to_command_p50_us = 0;  ///< devices' time, a correction -> the control tick that used it
  double correction_to_command_p99_us = 0;
  double wall_s = 0;                      ///< wall-clock time of the run
  double devices_s = 0;                   ///< devices' time the run covered
};

/// One live repeat. Thread contract: run() on one thread (it is the control loop and owns the
/// other two threads, which it joins before returning); post() and snapshot() from any thread.
class LiveRepeat {
 public:
  /// A repeat of `map` on the simulator (repeat_sim_devices), timed by `clock` (steady live,
  /// manual in tests). The run directory `out` (created) gets trajectory.csv and corrections.csv
  /// streamed while the run goes, and result.json when run() returns; the plots are the caller's.
  static Result<std::unique_ptr<LiveRepeat>> make(const SimMap& map, const Config& config, const LiveRepeatOptions& options,
                                                  const std::filesystem::path& out, const Clock& clock);
  /// A repeat of `map` on `devices` (they need ground truth: the observer checks the run with it).
  static Result<std::unique_ptr<LiveRepeat>> make(const SimMap& map, const Config& config, const LiveRepeatOptions& options,
                                                  const std::filesystem::path& out, const Clock& clock,
                                                  std::unique_ptr<Devices> devices);
  ~LiveRepeat();
  LiveRepeat(const LiveRepeat&) = delete;
  LiveRepeat& operator=(const LiveRepeat&) = delete;

  /// Sends an operator command; the control loop carries it out (or refuses it, logged in the
  /// snapshot) at its next tick.
  void post(RuntimeCommand command);
  /// The newest snapshot.
  std::shared_ptr<const RuntimeSnapshot> snapshot() const { return board_.get(); }
  /// Runs the repeat to its end (success, failure, abort) and returns what `sim repeat` returns.
  Result<SimRepeatResult> run(const RunProgress& progress = {});
  /// The devices.
  Devices& devices() noexcept;
  /// Timing figures, once run() has returned.
  LiveRunStats stats() const;

 private:
  struct Impl;
  explicit LiveRepeat(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
  SnapshotBoard board_;
};

}  // namespace evtr::app
