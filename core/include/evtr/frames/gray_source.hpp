#pragma once
/// Conventional grayscale frames and the source interface shared by video files, the simulator
/// and live cameras (feeds the NCC baselines).

#include <cstdint>
#include <string>
#include <vector>

#include "evtr/common/result.hpp"
#include "evtr/common/time.hpp"

namespace evtr {

/// An 8-bit grayscale image with its capture time.
struct GrayFrame {
  TimeUs t_us = 0;                 ///< exposure mid-point
  int width = 0;                   ///< columns
  int height = 0;                  ///< rows
  std::vector<std::uint8_t> data;  ///< row-major, width * height bytes
};

/// A stream of grayscale frames. Single-threaded: the thread that reads owns the source.
class GrayFrameSource {
 public:
  virtual ~GrayFrameSource() = default;

  /// Fills `out` with the next frame (reusing its capacity); false at end of stream.
  virtual Result<bool> read(GrayFrame& out) = 0;

  /// Nominal frame rate.
  virtual double rate_hz() const noexcept = 0;

  /// A name for messages: the file path, "simulator", a camera serial.
  virtual const std::string& name() const noexcept = 0;
};

}  // namespace evtr
