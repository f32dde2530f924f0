#pragma once
/// The change-detection event and the sensor geometry it lives in.

#include <cstdint>

#include "evtr/common/time.hpp"

namespace evtr {

/// One change-detection (CD) event: time, pixel, polarity (1 = brighter, 0 = darker).
struct Event {
  TimeUs t_us = 0;          ///< timestamp as stored in the recording (no time shift)
  std::uint16_t x = 0;      ///< column, 0 .. width-1, grows to the right
  std::uint16_t y = 0;      ///< row, 0 .. height-1, grows downwards
  std::uint8_t polarity = 0;  ///< 1 = ON (brighter), 0 = OFF (darker)

  friend bool operator==(const Event&, const Event&) = default;
};

/// An external trigger edge (EVT2/EVT2.1 EXT_TRIGGER, EVT3 EXT_TRIGGER, DAT type 14).
struct TriggerEvent {
  TimeUs t_us = 0;        ///< timestamp
  std::uint8_t id = 0;    ///< trigger channel
  std::uint8_t value = 0; ///< edge: 1 rising, 0 falling

  friend bool operator==(const TriggerEvent&, const TriggerEvent&) = default;
};

/// Sensor size in pixels.
struct Geometry {
  int width = 0;   ///< columns
  int height = 0;  ///< rows

  friend bool operator==(const Geometry&, const Geometry&) = default;
};

/// The EVK4 HD's IMX636 pixel array.
inline constexpr Geometry kImx636Geometry{1280, 720};

}  // namespace evtr
