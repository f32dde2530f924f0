#pragma once
// What the live drivers share (docs/runtime.md): the snapshot's rates, and how the source thread
// and the control loop share the devices' time.
// The source thread steps the devices at most to the end of the control period whose command the
// base has (so every period runs with its own command, and a control loop that falls behind slows
// the devices' clock instead of leaving a command in force too long), and, when the devices are
// paced, no further than the clock. The control loop ticks when the devices have reached its tick.
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <condition_variable>
#include <functional>
#include <mutex>

#include "evtr/hw/clock.hpp"
#include "evtr/app/devices.hpp"

namespace evtr::app::detail {

// The snapshot's rates: a rate over the last second of a counter that only grows.
class Rate {
 public:
  double update(std::uint64_t count, TimeUs t_us) {
    if (t0_ < 0) t0_ = t_us, n0_ = count;
    if (t_us - t0_ >= 1'000'000) {
      rate_ = static_cast<double>(count - n0_) / to_seconds(t_us - t0_);
      t0_ = t_us;
      n0_ = count;
    }
    return rate_;
  }

 private:
  TimeUs t0_ = -1;
  std::uint64_t n0_ = 0;
  double rate_ = 0.0;
};


class Lockstep {
 public:
  Lockstep(Devices& devices, const Clock& clock) : dev_(devices), clock_(clock) {}

  /// Control thread, before the threads start: the clock's and the devices' time origins.
  void start() {
    clock0_us_ = clock_.now_us();
    dev0_us_ = dev_.now_us();
    until_us_.store(dev0_us_);
  }
  TimeUs clock0_us() const noexcept { return clock0_us_; }
  TimeUs dev0_us() const noexcept { return dev0_us_; }

  /// Source thread: steps the devices until `cancel` or their end, handing events to `sink`;
  /// a step's error goes to `on_error` and ends the loop.
  void source_loop(const Devices::EventSink& sink, const std::atomic<bool>& cancel, const std::function<void(Error)>& on_error) {
    constexpr TimeUs kChunkUs = 5'000;
    const bool paced = dev_.paced();
    while (!cancel.load(std::memory_order_relaxed) && !dev_.ended()) {
      const TimeUs limit = until_us_.load(std::memory_order_acquire);
      const TimeUs real = dev0_us_ + (clock_.now_us() - clock0_us_);
      const TimeUs now = dev_.now_us();
      const TimeUs target = paced ? std::min(real, limit) : limit;
      if (now < target) {
        if (auto ok = dev_.step_to(std::min(target, now + kChunkUs), sink); !ok) {
          on_error(ok.error());
          break;
        }
        cv_.notify_all();
        continue;
      }
      if (!paced || limit <= real) {  // waiting for the control loop's next command
        std::unique_lock lock(mutex_);
        cv_.wait_for(lock, std::chrono::milliseconds(10), [&] { return until_us_.load() != limit || cancel.load(); });
      } else {  // ahead of the clock
        clock_.wait_until(clock0_us_ + (std::min(limit, now + kChunkUs) - dev0_us_), cancel);
      }
    }
    cv_.notify_all();
  }

  /// Control thread: waits until the devices reach t_us; false when they ended before it.
  bool wait_for_tick(TimeUs t_us) {
    std::unique_lock lock(mutex_);
    while (dev_.now_us() < t_us && !dev_.ended()) cv_.wait_for(lock, std::chrono::milliseconds(10));
    return dev_.now_us() >= t_us;
  }

  /// Control thread: the command just sent holds until `t_us`; the source may step to it.
  void release(TimeUs t_us) {
    until_us_.store(t_us, std::memory_order_release);
    cv_.notify_all();
  }

  /// Devices' time over clock time since start().
  double realtime_factor(TimeUs t_us) const {
    const TimeUs wall = clock_.now_us() - clock0_us_;
    return wall > 0 ? static_cast<double>(t_us - dev0_us_) / static_cast<double>(wall) : 1.0;
  }

 private:
  Devices& dev_;
  const Clock& clock_;
  TimeUs clock0_us_ = 0, dev0_us_ = 0;
  std::atomic<TimeUs> until_us_{0};
  std::mutex mutex_;
  std::condition_variable cv_;
};

}  // namespace evtr::app::detail
