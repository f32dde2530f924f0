#pragma once
/// The threaded live driver of a repeat (DESIGN.md section 4, docs/runtime.md), on the simulator
/// in real time: a source thread steps the world and frames its events, a matcher thread takes
/// the newest frame from a single slot and matches it, and the control loop (the caller's thread)
/// runs at a fixed rate: operator commands, the pipeline's command, the safety rules, the base.
/// The pipeline (RepeatPipeline) and the observer (RepeatObserver) are the stepped driver's.

#include <atomic>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <thread>

#include "evtr/app/clock.hpp"
#include "evtr/app/config.hpp"
#include "evtr/app/runtime_commands.hpp"
#include "evtr/app/sim_runs.hpp"
#include "evtr/app/snapshot.hpp"
#include "evtr/hw/sim/live_sim.hpp"

namespace evtr::app {

/// What `evtr repeat` does beyond `sim repeat`'s options.
struct LiveRepeatOptions {
  SimRepeatOptions run;              ///< method, seed, speed, start, localisation, off-route bound, budget
  double control_rate_hz = 50.0;     ///< control loop rate
  double teleop_timeout_s = 0.25;    ///< a teleop command stops the robot this long after it was sent
  double match_slow_s = 0.5;         ///< while repeating, no fresh match for this long halves the speed ...
  double match_stop_s = 1.5;         ///< ... and this long stops the robot (the reason says so)
  double camera_stall_s = 0.5;       ///< no data from the camera for this long: fault (event methods)
  const std::atomic<bool>* interrupt = nullptr;  ///< when set (Ctrl-C), the repeat is aborted
  /// Called on the control loop with every published snapshot (a front-end that must react at a
  /// given tick, such as a test; it must not block).
  std::function<void(const RuntimeSnapshot&)> on_snapshot;
};

/// Errors for options the live driver cannot run with, named by their flags.
Result<void> check(const LiveRepeatOptions& options);

/// One live repeat. Thread contract: run() on one thread (it is the control loop and owns the
/// other two threads, which it joins before returning); post() and snapshot() from any thread.
class LiveRepeat {
 public:
  /// A repeat of `map` on the simulator, timed by `clock` (steady live, manual in tests). The
  /// run directory `out` (created) gets trajectory.csv and corrections.csv streamed while the
  /// run goes, and result.json when run() returns; the plots are the caller's.
  static Result<std::unique_ptr<LiveRepeat>> make(const SimMap& map, const Config& config, const LiveRepeatOptions& options,
                                                  const std::filesystem::path& out, const Clock& clock);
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
  /// The simulated devices, to unplug the camera or cut the base link (tests, demonstrations).
  sim::LiveSim& devices() noexcept;

 private:
  struct Impl;
  explicit LiveRepeat(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
  SnapshotBoard board_;
};

}  // namespace evtr::app
