#pragma once
/// Image helpers for the simulator's tools: linear intensity to 8-bit grayscale, PNG output.

#include <cstdint>
#include <filesystem>
#include <span>

#include "evtr/common/result.hpp"

namespace evtr::sim {

/// Maps linear intensity to 8-bit grayscale with an exposure gain and a 2.2 display gamma
/// (what a conventional camera's output looks like). Allocation-free.
void linear_to_gray8(std::span<const float> linear, float gain, std::span<std::uint8_t> out) noexcept;

/// Writes an 8-bit grayscale image as PNG.
Result<void> write_gray_png(const std::filesystem::path& path, int width, int height,
                            std::span<const std::uint8_t> data);

}  // namespace evtr::sim
