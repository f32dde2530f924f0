#pragma once
/// Frame types: binary event frames (0/1 activity masks) and float images for correlation.

#include <cstdint>
#include <span>
#include <vector>

namespace evtr {

/// A read-only view of a binary frame: row-major, one byte per pixel, 0 inactive / 1 active.
struct FrameView {
  int width = 0;                     ///< columns
  int height = 0;                    ///< rows
  const std::uint8_t* data = nullptr;  ///< width * height bytes

  /// The pixel at column x, row y.
  std::uint8_t at(int x, int y) const noexcept { return data[static_cast<std::size_t>(y) * static_cast<std::size_t>(width) + static_cast<std::size_t>(x)]; }
  /// Number of pixels.
  std::size_t size() const noexcept { return static_cast<std::size_t>(width) * static_cast<std::size_t>(height); }
};

/// An owning binary frame (what the teach map stores).
struct BinaryFrame {
  int width = 0;                   ///< columns
  int height = 0;                  ///< rows
  std::vector<std::uint8_t> data;  ///< row-major, 0 or 1

  /// A view of this frame.
  FrameView view() const noexcept { return {width, height, data.data()}; }
  /// An owning copy of a view.
  static BinaryFrame from(FrameView v) { return {v.width, v.height, std::vector<std::uint8_t>(v.data, v.data + v.size())}; }
};

/// A row-major float image: frame values after the value mapping and row compression.
struct FloatImage {
  int width = 0;            ///< columns
  int height = 0;           ///< rows
  std::vector<float> data;  ///< width * height values

  /// Resizes (keeping capacity) and zero-fills.
  void reset(int w, int h) { width = w; height = h; data.assign(static_cast<std::size_t>(w) * static_cast<std::size_t>(h), 0.0f); }
  /// Row r as a span.
  std::span<float> row(int r) noexcept { return {data.data() + static_cast<std::size_t>(r) * static_cast<std::size_t>(width), static_cast<std::size_t>(width)}; }
  /// Row r as a read-only span.
  std::span<const float> row(int r) const noexcept { return {data.data() + static_cast<std::size_t>(r) * static_cast<std::size_t>(width), static_cast<std::size_t>(width)}; }
  /// The value at column x, row y.
  float at(int x, int y) const noexcept { return data[static_cast<std::size_t>(y) * static_cast<std::size_t>(width) + static_cast<std::size_t>(x)]; }
};

/// The numbers an active / inactive pixel becomes before correlation.
enum class FrameValues {
  zero_one,   ///< active 1, inactive 0 (default)
  signed_pm1, ///< active +1, inactive -1 (the paper's Eq. 2)
};

}  // namespace evtr
