#pragma once
/// PNG export and import of binary frames (8-bit grayscale, active = 255, inactive = 0).

#include <cstdint>
#include <filesystem>
#include <vector>

#include "evtr/common/result.hpp"
#include "evtr/frames/frame.hpp"

namespace evtr {

/// Writes a binary frame as an 8-bit grayscale PNG (active 255).
Result<void> write_frame_png(FrameView frame, const std::filesystem::path& path);

/// The PNG bytes write_frame_png() writes (the web server's live frame).
Result<std::vector<std::uint8_t>> encode_frame_png(FrameView frame);

/// Reads a PNG (any depth/channels) as a binary frame: nonzero pixel = active.
Result<BinaryFrame> read_frame_png(const std::filesystem::path& path);

/// Writes a float image as an 8-bit grayscale PNG scaled so min -> 0 and max -> 255.
Result<void> write_image_png(const FloatImage& image, const std::filesystem::path& path);

}  // namespace evtr
