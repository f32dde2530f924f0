#include "evtr/frames/png.hpp"

#include <algorithm>
#include <fstream>
#include <system_error>
#include <vector>

#include <fmt/format.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

namespace evtr {

namespace {

// Encoded in memory, so a file is a PNG whatever its extension says, and I/O errors are ours.
Result<std::vector<std::uint8_t>> encode_gray8(const cv::Mat& image, const std::string& what) {
  std::vector<std::uint8_t> bytes;
  try {
    if (!cv::imencode(".png", image, bytes)) return fail(ErrorCode::io, fmt::format("{}: cannot encode PNG", what));
  } catch (const cv::Exception& e) {  // OpenCV throws; nothing may escape core
    return fail(ErrorCode::io, fmt::format("{}: cannot encode PNG: {}", what, e.what()));
  }
  return bytes;
}

Result<void> write_gray8(const cv::Mat& image, const std::filesystem::path& path) {
  auto bytes = encode_gray8(image, path.string());
  if (!bytes) return std::unexpected(bytes.error());
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) return fail(ErrorCode::io, fmt::format("{}: cannot open for writing", path.string()));
  out.write(reinterpret_cast<const char*>(bytes->data()), static_cast<std::streamsize>(bytes->size()));
  out.close();
  if (!out) return fail(ErrorCode::io, fmt::format("{}: write failed", path.string()));
  return {};
}

cv::Mat frame_image(FrameView frame) {
  cv::Mat image(frame.height, frame.width, CV_8UC1);
  for (int y = 0; y < frame.height; ++y) {
    auto* dst = image.ptr<std::uint8_t>(y);
    for (int x = 0; x < frame.width; ++x) dst[x] = frame.at(x, y) != 0 ? 255 : 0;
  }
  return image;
}

}  // namespace

Result<void> write_frame_png(FrameView frame, const std::filesystem::path& path) {
  if (frame.width < 1 || frame.height < 1 || frame.data == nullptr)
    return fail(ErrorCode::invalid_argument, fmt::format("{}: cannot write an empty frame", path.string()));
  return write_gray8(frame_image(frame), path);
}

Result<std::vector<std::uint8_t>> encode_frame_png(FrameView frame) {
  if (frame.width < 1 || frame.height < 1 || frame.data == nullptr)
    return fail(ErrorCode::invalid_argument, "cannot encode an empty frame");
  return encode_gray8(frame_image(frame), "frame");
}

Result<BinaryFrame> read_frame_png(const std::filesystem::path& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec))
    return fail(ErrorCode::not_found, fmt::format("{}: no such file", path.string()));
  cv::Mat image;
  try {
    image = cv::imread(path.string(), cv::IMREAD_UNCHANGED);
  } catch (const cv::Exception& e) {
    return fail(ErrorCode::format, fmt::format("{}: cannot decode image: {}", path.string(), e.what()));
  }
  if (image.empty()) return fail(ErrorCode::format, fmt::format("{}: not a readable image", path.string()));
  // Alpha says nothing about activity: a pixel is active when any colour channel is nonzero.
  const int channels = image.channels();
  const int colour = channels == 4 ? 3 : channels == 2 ? 1 : channels;
  std::vector<cv::Mat> planes;
  cv::split(image, planes);
  cv::Mat active = planes[0] != 0;
  for (int c = 1; c < colour; ++c) active |= planes[static_cast<std::size_t>(c)] != 0;
  BinaryFrame frame{image.cols, image.rows, std::vector<std::uint8_t>(static_cast<std::size_t>(image.cols) *
                                                                       static_cast<std::size_t>(image.rows))};
  for (int y = 0; y < image.rows; ++y) {
    const auto* src = active.ptr<std::uint8_t>(y);
    auto* dst = frame.data.data() + static_cast<std::size_t>(y) * static_cast<std::size_t>(image.cols);
    for (int x = 0; x < image.cols; ++x) dst[x] = src[x] != 0 ? 1 : 0;
  }
  return frame;
}

Result<void> write_image_png(const FloatImage& image, const std::filesystem::path& path) {
  if (image.width < 1 || image.height < 1 ||
      image.data.size() != static_cast<std::size_t>(image.width) * static_cast<std::size_t>(image.height))
    return fail(ErrorCode::invalid_argument, fmt::format("{}: cannot write an empty or inconsistent image", path.string()));
  const auto [lo_it, hi_it] = std::minmax_element(image.data.begin(), image.data.end());
  const float lo = *lo_it, hi = *hi_it;
  // A constant image has no contrast to scale: it is written black.
  const float scale = hi > lo ? 255.0f / (hi - lo) : 0.0f;
  cv::Mat out(image.height, image.width, CV_8UC1);
  for (int y = 0; y < image.height; ++y) {
    auto* dst = out.ptr<std::uint8_t>(y);
    for (int x = 0; x < image.width; ++x)
      dst[x] = static_cast<std::uint8_t>(std::clamp((image.at(x, y) - lo) * scale + 0.5f, 0.0f, 255.0f));
  }
  return write_gray8(out, path);
}

}  // namespace evtr
