#pragma once
/// Time in evtr: int64 microseconds, Prophesee's unit, everywhere.

#include <cstdint>

namespace evtr {

/// A point in time or a duration, in microseconds.
using TimeUs = std::int64_t;

/// Microseconds in one second.
inline constexpr TimeUs kUsPerSecond = 1'000'000;

/// Converts microseconds to seconds.
constexpr double to_seconds(TimeUs t_us) noexcept { return static_cast<double>(t_us) * 1e-6; }

/// Converts seconds to microseconds, rounding to nearest.
constexpr TimeUs from_seconds(double t_s) noexcept {
  return static_cast<TimeUs>(t_s * 1e6 + (t_s >= 0 ? 0.5 : -0.5));
}

}  // namespace evtr
