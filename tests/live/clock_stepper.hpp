#pragma once
// A live driver on the virtual clock (docs/runtime.md, "Safety rules"): run() goes on a thread of
// its own against a ManualClock that the test moves one control period at a time. After each
// move the stepper waits, on a condition variable that the driver's snapshot hook signals, until
// the control loop has published that tick; the wait is bounded by a wall-clock deadline. With
// the clock standing, the driver stands too (its devices never run ahead of the clock), so the
// test reads and reacts to every tick in turn: no sleeps, no polling, every loop bounded.

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <functional>
#include <mutex>
#include <optional>
#include <thread>
#include <utility>

#include "evtr/hw/clock.hpp"
#include "evtr/app/snapshot.hpp"
#include "evtr/common/result.hpp"

namespace evtr::test {

template <class Summary>
class ClockStepper {
 public:
  /// How long one tick may take on the wall clock before the test fails (TSan is slow).
  static constexpr std::chrono::seconds kTickDeadline{120};

  /// Steps `clock` (which the driver was made with) at the driver's control rate.
  ClockStepper(ManualClock& clock, double control_rate_hz)
      : clock_(clock), period_us_(std::max<TimeUs>(1, static_cast<TimeUs>(std::llround(1e6 / control_rate_hz)))) {}
  ClockStepper(const ClockStepper&) = delete;
  ClockStepper& operator=(const ClockStepper&) = delete;
  ~ClockStepper() { stop(); }

  /// For the options' `interrupt`: set by stop() to end a run the test leaves.
  const std::atomic<bool>* interrupt() const noexcept { return &interrupt_; }
  /// For the options' `on_snapshot`.
  std::function<void(const app::RuntimeSnapshot&)> hook() {
    return [this](const app::RuntimeSnapshot& s) {
      {
        std::lock_guard lock(mutex_);
        latest_ = s;
      }
      cv_.notify_all();
    };
  }
  /// One control period.
  TimeUs period_us() const noexcept { return period_us_; }

  /// Starts `run` (the driver's run()) and waits for its first tick (at the clock's start).
  /// Returns false (the test failed) when that tick does not come.
  bool start(std::function<Result<Summary>()> run) {
    thread_ = std::jthread([this, run = std::move(run)] {
      auto r = run();
      {
        std::lock_guard lock(mutex_);
        result_.emplace(std::move(r));
      }
      cv_.notify_all();
    });
    return wait_for(0);
  }

  /// Moves the clock one period on and waits for that tick. The tick's snapshot, or nullptr
  /// once the run has ended (or the tick did not come: then the test has failed).
  const app::RuntimeSnapshot* step() {
    if (ended()) return nullptr;
    clock_.advance(period_us_);
    ++ticks_;
    return wait_for(ticks_) ? &seen_ : nullptr;
  }

  /// Steps until `until(snapshot)` holds, at most `max_steps` times. The snapshot that held, or
  /// nullptr (the run ended first, or max_steps passed: both fail the test with `what`).
  const app::RuntimeSnapshot* step_until(const std::function<bool(const app::RuntimeSnapshot&)>& until, int max_steps,
                                         const char* what) {
    for (int i = 0; i < max_steps; ++i) {
      const app::RuntimeSnapshot* s = step();
      if (s == nullptr) {
        ADD_FAILURE() << what << ": the run ended first";
        return nullptr;
      }
      if (until(*s)) return s;
    }
    ADD_FAILURE() << what << ": not within " << max_steps << " control periods";
    return nullptr;
  }

  /// Steps `n` ticks, calling `each` with every tick's snapshot; false when the run ended first.
  bool steps(int n, const std::function<void(const app::RuntimeSnapshot&)>& each = {}) {
    for (int i = 0; i < n; ++i) {
      const app::RuntimeSnapshot* s = step();
      if (s == nullptr) return false;
      if (each) each(*s);
    }
    return true;
  }

  /// Steps until the run ends (at most `max_steps`) and returns run()'s result.
  std::optional<Result<Summary>> finish(int max_steps) {
    for (int i = 0; i < max_steps && !ended(); ++i) step();
    if (!ended()) {
      ADD_FAILURE() << "the run did not end within " << max_steps << " control periods";
      stop();
    }
    thread_ = {};
    std::lock_guard lock(mutex_);
    return std::move(result_);
  }

  /// The newest tick's snapshot.
  const app::RuntimeSnapshot& last() const noexcept { return seen_; }
  /// The clock's time since the start (so the devices' time of the newest tick, less their origin).
  TimeUs elapsed_us() const noexcept { return ticks_ * period_us_; }

 private:
  bool ended() {
    std::lock_guard lock(mutex_);
    return result_.has_value();
  }

  // Waits until the tick `tick` (counted from the first) is published or the run ends.
  bool wait_for(std::int64_t tick) {
    std::unique_lock lock(mutex_);
    const bool done = cv_.wait_for(lock, kTickDeadline, [&] {
      return result_.has_value() || (latest_ && t0_ >= 0 && latest_->t_us >= t0_ + tick * period_us_) || (tick == 0 && latest_);
    });
    if (!done) {
      ADD_FAILURE() << "the driver did not reach tick " << tick << " within " << kTickDeadline.count() << " s";
      return false;
    }
    if (!latest_) return false;  // the run ended before its first tick
    if (t0_ < 0) t0_ = latest_->t_us;
    seen_ = *latest_;
    return latest_->t_us >= t0_ + tick * period_us_;
  }

  // Ends a run the test leaves early: the interrupt aborts it at the next tick.
  void stop() {
    if (!thread_.joinable()) return;
    interrupt_.store(true);
    for (int i = 0; i < 1000 && !ended(); ++i) {
      clock_.advance(period_us_);
      std::unique_lock lock(mutex_);
      cv_.wait_for(lock, std::chrono::seconds(10), [&] { return result_.has_value() || (latest_ && latest_->t_us > seen_.t_us); });
      if (latest_) seen_ = *latest_;
    }
    thread_ = {};
  }

  ManualClock& clock_;
  TimeUs period_us_;
  std::atomic<bool> interrupt_{false};
  std::mutex mutex_;
  std::condition_variable cv_;
  std::optional<app::RuntimeSnapshot> latest_;  // the hook's newest (under mutex_)
  std::optional<Result<Summary>> result_;       // run()'s, once it returned (under mutex_)
  app::RuntimeSnapshot seen_;                   // the test thread's copy of the newest tick
  TimeUs t0_ = -1;                              // the first tick's time
  std::int64_t ticks_ = 0;
  std::jthread thread_;                         // last: joined first
};

}  // namespace evtr::test
