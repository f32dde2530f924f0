#pragma once
// Random event streams and from-scratch frame recomputation for the window tests.

#include <algorithm>
#include <cstdint>
#include <random>
#include <vector>

#include "evtr/events/event.hpp"
#include "evtr/frames/binning.hpp"
#include "evtr/frames/frame.hpp"

namespace evtr::test {

/// A seeded stream on `sensor`: mostly clustered around a wandering centre (so pixels are hit
/// repeatedly and switch on and off), some uniform, a few outside the sensor; time never decreases.
inline std::vector<Event> random_stream(Geometry sensor, std::size_t n, std::uint32_t seed, int max_dt_us = 3) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  std::uniform_int_distribution<int> dt(0, max_dt_us);
  std::normal_distribution<double> spread(0.0, 3.0);
  double cx = sensor.width / 2.0, cy = sensor.height / 2.0;
  std::vector<Event> events;
  events.reserve(n);
  TimeUs t = 1'000'000;
  for (std::size_t i = 0; i < n; ++i) {
    t += dt(rng);
    cx = std::clamp(cx + (u01(rng) - 0.5) * 2.0, 0.0, sensor.width - 1.0);
    cy = std::clamp(cy + (u01(rng) - 0.5) * 2.0, 0.0, sensor.height - 1.0);
    const double kind = u01(rng);
    int x, y;
    if (kind < 0.6) {
      x = static_cast<int>(cx + spread(rng));
      y = static_cast<int>(cy + spread(rng));
      x = std::clamp(x, 0, sensor.width - 1);
      y = std::clamp(y, 0, sensor.height - 1);
    } else if (kind < 0.995) {
      x = static_cast<int>(u01(rng) * sensor.width);
      y = static_cast<int>(u01(rng) * sensor.height);
      x = std::min(x, sensor.width - 1);
      y = std::min(y, sensor.height - 1);
    } else {  // outside the sensor: decoders drop these, but the framer must not break on them
      x = sensor.width + static_cast<int>(u01(rng) * 100);
      y = static_cast<int>(u01(rng) * sensor.height);
    }
    events.push_back({t, static_cast<std::uint16_t>(x), static_cast<std::uint16_t>(y),
                      static_cast<std::uint8_t>(u01(rng) < 0.5)});
  }
  return events;
}

/// The frame of a set of in-frame pixel indices: 1 where any was hit.
inline std::vector<std::uint8_t> mask_of(const std::vector<std::int32_t>& pixels, std::size_t begin, std::size_t end,
                                         std::size_t frame_pixels) {
  std::vector<std::uint8_t> mask(frame_pixels, 0);
  for (std::size_t i = begin; i < end; ++i) mask[static_cast<std::size_t>(pixels[i])] = 1;
  return mask;
}

/// True when a view holds exactly `mask`.
inline bool same(FrameView v, const std::vector<std::uint8_t>& mask) {
  return v.size() == mask.size() && std::equal(mask.begin(), mask.end(), v.data);
}

}  // namespace evtr::test
