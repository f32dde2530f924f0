#pragma once
/// The clock the live runtime and the device drivers run on, injected (DESIGN.md section 4): the
/// steady clock live, a manual clock in tests and stepped runs, so that no test sleeps through a
/// timeout.

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <mutex>
#include <thread>

#include "evtr/common/time.hpp"

namespace evtr {

/// Microseconds since the clock's start. Thread-safe: any thread may read it.
class Clock {
 public:
  virtual ~Clock() = default;
  /// Time now.
  virtual TimeUs now_us() const noexcept = 0;
  /// Blocks until now_us() >= t_us or `cancel` is set (checked at least every 10 ms of real time).
  virtual void wait_until(TimeUs t_us, const std::atomic<bool>& cancel) const = 0;
};

/// std::chrono::steady_clock from construction.
class SteadyClock final : public Clock {
 public:
  SteadyClock() : t0_(std::chrono::steady_clock::now()) {}
  TimeUs now_us() const noexcept override {
    return std::chrono::duration_cast<std::chrono::microseconds>(std::chrono::steady_clock::now() - t0_).count();
  }
  void wait_until(TimeUs t_us, const std::atomic<bool>& cancel) const override {
    for (TimeUs now = now_us(); now < t_us && !cancel.load(std::memory_order_relaxed); now = now_us())
      std::this_thread::sleep_for(std::chrono::microseconds(std::min<TimeUs>(t_us - now, 10'000)));
  }

 private:
  std::chrono::steady_clock::time_point t0_;
};

/// A clock that moves only when told (tests, stepped runs). Thread-safe: waiters wake when it is
/// advanced or when they are cancelled (cancel is polled every millisecond of real time).
class ManualClock final : public Clock {
 public:
  TimeUs now_us() const noexcept override { return now_.load(std::memory_order_acquire); }
  /// Sets the time (never backwards).
  void set(TimeUs t_us) {
    {
      std::lock_guard lock(mutex_);
      if (t_us > now_.load()) now_.store(t_us, std::memory_order_release);
    }
    cv_.notify_all();
  }
  /// Moves the time on by dt_us.
  void advance(TimeUs dt_us) { set(now_us() + dt_us); }
  void wait_until(TimeUs t_us, const std::atomic<bool>& cancel) const override {
    std::unique_lock lock(mutex_);
    while (now_.load() < t_us && !cancel.load(std::memory_order_relaxed)) cv_.wait_for(lock, std::chrono::milliseconds(1));
  }

 private:
  std::atomic<TimeUs> now_{0};
  mutable std::mutex mutex_;
  mutable std::condition_variable cv_;
};

}  // namespace evtr
