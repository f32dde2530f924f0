#pragma once
/// Camera time onto the host's clock (docs/hardware.md, "One time base"). The EVK4 stamps events
/// in microseconds since it started; the Scout's odometry is stamped with the host's clock when
/// its frames arrive. The runtime works in host time, so every event is moved by an offset:
/// - the first batch gives it: the host time it arrived at minus the camera time of its newest
///   event;
/// - it is then tracked. A batch cannot arrive before its newest event happened, so each batch's
///   (arrival - camera time) is the offset plus a transport delay that is never negative. The
///   offset is the lowest of these over a sliding window of host time: the batch that came
///   fastest. A camera clock that runs fast or slow against the host's (crystals differ by tens
///   to hundreds of ppm: 100 ppm is 6 ms a minute) is followed within a window's worth of drift,
///   and the delay's jitter (USB, the SDK's buffering) is not.
/// Mapped times never go backwards. Pure: no clock, no threads (its owner serialises the calls).

#include <cstdint>
#include <deque>
#include <utility>

#include "evtr/events/event.hpp"

namespace evtr::evk4 {

class CameraTimeSync {
 public:
  /// Tracks over `window_us` of host time (at least 1 ms).
  explicit CameraTimeSync(TimeUs window_us = 2'000'000);

  /// A batch whose newest event has camera time `camera_us` arrived at host time `host_us`.
  void observe(TimeUs camera_us, TimeUs host_us);
  /// Camera time to host time (the offset now, never before the last time returned); camera
  /// time as it is before the first observe().
  TimeUs to_host(TimeUs camera_us) noexcept;
  /// True once a batch was observed.
  bool started() const noexcept { return started_; }
  /// host = camera + offset.
  TimeUs offset_us() const noexcept { return offset_us_; }
  /// The camera started again (it was plugged back in): its clock starts from 0 again.
  void reset() noexcept;

 private:
  TimeUs window_us_;
  bool started_ = false;
  TimeUs offset_us_ = 0;
  TimeUs last_host_us_ = 0;  // the latest time to_host() returned
  std::deque<std::pair<TimeUs, TimeUs>> lows_;  // (host time, candidate offset), offsets increasing: a monotonic minimum queue
};

}  // namespace evtr::evk4
