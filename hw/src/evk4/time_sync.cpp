#include "evtr/hw/evk4/time_sync.hpp"

#include <algorithm>

namespace evtr::evk4 {

CameraTimeSync::CameraTimeSync(TimeUs window_us) : window_us_(std::max<TimeUs>(window_us, 1'000)) {}

void CameraTimeSync::observe(TimeUs camera_us, TimeUs host_us) {
  const TimeUs candidate = host_us - camera_us;
  // The minimum over the window: older candidates that are not lower than the new one can never
  // be the minimum again, and those that left the window no longer count.
  while (!lows_.empty() && lows_.back().second >= candidate) lows_.pop_back();
  lows_.emplace_back(host_us, candidate);
  while (lows_.front().first < host_us - window_us_) lows_.pop_front();
  offset_us_ = lows_.front().second;
  started_ = true;
}

TimeUs CameraTimeSync::to_host(TimeUs camera_us) noexcept {
  const TimeUs t = std::max(camera_us + offset_us_, last_host_us_);
  if (started_) last_host_us_ = t;
  return t;
}

void CameraTimeSync::reset() noexcept {
  // The host's time keeps going: mapped times stay monotonic across the restart (last_host_us_).
  started_ = false;
  offset_us_ = 0;
  lows_.clear();
}

}  // namespace evtr::evk4
