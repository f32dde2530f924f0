#include "evtr/hw/sim/image_io.hpp"

#include <algorithm>
#include <array>
#include <cmath>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

namespace evtr::sim {

namespace {
// 4096-entry gamma table: a pow() per pixel would cost more than rendering the pixel.
const std::array<std::uint8_t, 4097>& gamma_table() {
  static const std::array<std::uint8_t, 4097> table = [] {
    std::array<std::uint8_t, 4097> t{};
    for (std::size_t i = 0; i < t.size(); ++i)
      t[i] = static_cast<std::uint8_t>(std::lround(255.0 * std::pow(static_cast<double>(i) / 4096.0, 1.0 / 2.2)));
    return t;
  }();
  return table;
}
}  // namespace

void linear_to_gray8(std::span<const float> linear, float gain, std::span<std::uint8_t> out) noexcept {
  const auto& t = gamma_table();
  const std::size_t n = std::min(linear.size(), out.size());
  for (std::size_t i = 0; i < n; ++i) {
    const float v = std::clamp(linear[i] * gain, 0.0f, 1.0f) * 4096.0f;
    out[i] = t[static_cast<std::size_t>(v)];
  }
}

Result<void> write_gray_png(const std::filesystem::path& path, int width, int height,
                            std::span<const std::uint8_t> data) {
  if (width <= 0 || height <= 0 || data.size() != static_cast<std::size_t>(width) * static_cast<std::size_t>(height))
    return fail(ErrorCode::invalid_argument, path.string() + ": image size does not match its data");
  const cv::Mat img(height, width, CV_8UC1, const_cast<std::uint8_t*>(data.data()));
  try {
    if (!cv::imwrite(path.string(), img)) return fail(ErrorCode::io, path.string() + ": cannot write PNG");
  } catch (const cv::Exception& e) {
    return fail(ErrorCode::io, path.string() + ": cannot write PNG: " + e.what());
  }
  return {};
}

}  // namespace evtr::sim
