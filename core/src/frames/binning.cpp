#include "evtr/frames/binning.hpp"

#include <fmt/format.h>

namespace evtr {

Result<Binning> Binning::make(Geometry sensor, int factor) {
  if (factor < 1) return fail(ErrorCode::invalid_argument, fmt::format("binning factor {} must be at least 1", factor));
  // Event coordinates are 16-bit, so a larger sensor could not be addressed anyway.
  if (sensor.width < 1 || sensor.height < 1 || sensor.width > 65536 || sensor.height > 65536)
    return fail(ErrorCode::invalid_argument,
                fmt::format("sensor geometry {}x{} is empty or too large for 16-bit coordinates", sensor.width,
                            sensor.height));
  if (factor > sensor.width || factor > sensor.height)
    return fail(ErrorCode::invalid_argument, fmt::format("binning factor {} is larger than the {}x{} sensor", factor,
                                                         sensor.width, sensor.height));
  Binning b;
  b.sensor_ = sensor;
  b.factor_ = factor;
  b.frame_ = {sensor.width / factor, sensor.height / factor};
  b.col_.resize(static_cast<std::size_t>(sensor.width));
  b.row_.resize(static_cast<std::size_t>(sensor.height));
  for (int x = 0; x < sensor.width; ++x) {
    const int c = x / factor;
    b.col_[static_cast<std::size_t>(x)] = c < b.frame_.width ? c : kCropped;
  }
  for (int y = 0; y < sensor.height; ++y) {
    const int r = y / factor;
    b.row_[static_cast<std::size_t>(y)] = r < b.frame_.height ? r : kCropped;
  }
  return b;
}

}  // namespace evtr
