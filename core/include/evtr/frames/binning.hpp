#pragma once
/// Integer binning from sensor pixels to frame pixels (default factor 4: 1280x720 -> 320x180).

#include <cstdint>
#include <vector>

#include "evtr/common/result.hpp"
#include "evtr/events/event.hpp"

namespace evtr {

/// Maps sensor coordinates to frame pixel indices. When the sensor size is not a multiple of the
/// factor, the frame is floor(sensor / factor) and events in the partial last column/row of bins
/// are cropped (map() returns kCropped for them); this is documented in docs/parameters.md.
class Binning {
 public:
  /// Index returned by map() for an event outside the frame.
  static constexpr std::int32_t kCropped = -1;

  /// A binning for this sensor and factor; errors for factor < 1, an empty sensor, or a factor
  /// larger than the sensor.
  static Result<Binning> make(Geometry sensor, int factor);

  /// Frame pixel index (row-major) for a sensor pixel, or kCropped.
  std::int32_t map(std::uint16_t x, std::uint16_t y) const noexcept {
    if (x >= col_.size() || y >= row_.size()) return kCropped;
    const std::int32_t c = col_[x], r = row_[y];
    return (c < 0 || r < 0) ? kCropped : r * frame_.width + c;
  }

  /// Frame size.
  Geometry frame() const noexcept { return frame_; }
  /// Sensor size.
  Geometry sensor() const noexcept { return sensor_; }
  /// The factor.
  int factor() const noexcept { return factor_; }

 private:
  Binning() = default;
  Geometry sensor_{};
  Geometry frame_{};
  int factor_ = 1;
  std::vector<std::int32_t> col_;  // sensor x -> frame column or -1
  std::vector<std::int32_t> row_;  // sensor y -> frame row or -1
};

}  // namespace evtr
