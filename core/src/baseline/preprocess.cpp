#include "evtr/baseline/preprocess.hpp"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>
#include <opencv2/imgproc.hpp>

namespace evtr {

void patch_normalise(std::span<const std::uint8_t> image, int width, int height, int patch, FloatImage& out,
                     std::vector<std::int64_t>& integral) noexcept {
  out.width = width;
  out.height = height;
  const auto w = static_cast<std::size_t>(width), h = static_cast<std::size_t>(height), stride = w + 1;
  out.data.resize(w * h);
  // Integral images of I and I^2, (h + 1) x (w + 1) each, interleaved: exact in int64.
  integral.assign(2 * stride * (h + 1), 0);
  for (std::size_t y = 0; y < h; ++y) {
    std::int64_t s1 = 0, s2 = 0;
    const std::int64_t* above = integral.data() + 2 * y * stride;
    std::int64_t* row = integral.data() + 2 * (y + 1) * stride;
    for (std::size_t x = 0; x < w; ++x) {
      const std::int64_t v = image[y * w + x];
      s1 += v;
      s2 += v * v;
      row[2 * (x + 1)] = above[2 * (x + 1)] + s1;
      row[2 * (x + 1) + 1] = above[2 * (x + 1) + 1] + s2;
    }
  }
  const int r = patch / 2;
  for (int y = 0; y < height; ++y) {
    // The window shrinks at the borders: their NaN padding is ignored by nanmean / nanstd.
    const auto y0 = static_cast<std::size_t>(std::max(0, y - r)), y1 = static_cast<std::size_t>(std::min(height, y + r + 1));
    for (int x = 0; x < width; ++x) {
      const auto x0 = static_cast<std::size_t>(std::max(0, x - r)), x1 = static_cast<std::size_t>(std::min(width, x + r + 1));
      const std::int64_t* a = integral.data() + 2 * y0 * stride;
      const std::int64_t* b = integral.data() + 2 * y1 * stride;
      const std::int64_t s1 = b[2 * x1] - b[2 * x0] - a[2 * x1] + a[2 * x0];
      const std::int64_t s2 = b[2 * x1 + 1] - b[2 * x0 + 1] - a[2 * x1 + 1] + a[2 * x0 + 1];
      const auto n = static_cast<std::int64_t>((y1 - y0) * (x1 - x0));
      // (I - s1/n) / sqrt(s2/n - (s1/n)^2) = (n I - s1) / sqrt(n s2 - s1^2): numerator and radicand
      // are exact integers, so a flat window is exactly 0 / 0, never a rounding residue.
      const std::int64_t num = n * static_cast<std::int64_t>(image[static_cast<std::size_t>(y) * w + static_cast<std::size_t>(x)]) - s1;
      const double v = static_cast<double>(num) / std::sqrt(static_cast<double>(n * s2 - s1 * s1));
      out.data[static_cast<std::size_t>(y) * w + static_cast<std::size_t>(x)] =
          std::isnan(v) ? 0.0f : static_cast<float>(std::clamp(v, -1.0, 1.0));
    }
  }
}

NccPreprocessor::NccPreprocessor(const NccPreprocessConfig& config)
    : config_(config), resized_(static_cast<std::size_t>(config.width) * static_cast<std::size_t>(config.height)) {}

Result<NccPreprocessor> NccPreprocessor::make(const NccPreprocessConfig& config) {
  if (config.width < 1 || config.height < 1)
    return fail(ErrorCode::invalid_argument, fmt::format("NCC preprocessing: size {} x {}", config.width, config.height));
  if (config.patch < 1 || config.patch % 2 == 0)
    return fail(ErrorCode::invalid_argument, fmt::format("NCC preprocessing: patch size {} must be odd", config.patch));
  NccPreprocessor p(config);
  p.integral_.reserve(2 * static_cast<std::size_t>(config.width + 1) * static_cast<std::size_t>(config.height + 1));
  return p;
}

Result<void> NccPreprocessor::process(const GrayFrame& frame, FloatImage& out) {
  if (frame.width < 1 || frame.height < 1)
    return fail(ErrorCode::invalid_argument, fmt::format("NCC preprocessing: empty {} x {} frame", frame.width, frame.height));
  if (frame.data.size() != static_cast<std::size_t>(frame.width) * static_cast<std::size_t>(frame.height))
    return fail(ErrorCode::invalid_argument, fmt::format("NCC preprocessing: {} bytes for a {} x {} frame",
                                                         frame.data.size(), frame.width, frame.height));
  // Headers over our buffers: cv::resize writes into resized_ (same size and type, so no reallocation).
  const cv::Mat src(frame.height, frame.width, CV_8UC1, const_cast<std::uint8_t*>(frame.data.data()));
  cv::Mat dst(config_.height, config_.width, CV_8UC1, resized_.data());
  cv::resize(src, dst, dst.size(), 0.0, 0.0, cv::INTER_AREA);
  if (dst.data != resized_.data()) return fail(ErrorCode::state, "NCC preprocessing: OpenCV reallocated the resize target");
  patch_normalise(resized_, config_.width, config_.height, config_.patch, out, integral_);
  return {};
}

}  // namespace evtr
