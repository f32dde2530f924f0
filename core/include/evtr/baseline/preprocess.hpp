#pragma once
/// Dall'Osto et al.'s image preprocessing for the NCC baselines (reference/baselines.md;
/// QVPR/teach-repeat, image_processing.py: patch_normalise_image / patch_normalise_pad):
/// grayscale, area-interpolated resize to 115 x 44, then patch normalisation per pixel,
///   out = clip((I - mean_k) / std_k, -1, 1),  NaN -> 0,
/// over the k x k window centred on the pixel (k = 9), shrunk at the borders, population std.

#include <cstdint>
#include <span>
#include <vector>

#include "evtr/common/result.hpp"
#include "evtr/frames/frame.hpp"
#include "evtr/frames/gray_source.hpp"

namespace evtr {

/// Preprocessing parameters (defaults: Dall'Osto et al.'s launch files).
struct NccPreprocessConfig {
  int width = 115;  ///< columns after the resize
  int height = 44;  ///< rows after the resize
  int patch = 9;    ///< k: side of the normalisation window, odd
};

/// Patch normalisation of an 8-bit image into `out` (width x height floats in [-1, 1]), with
/// numpy's semantics: x / 0 is +inf for x > 0 (clipped to 1), -inf for x < 0 (clipped to -1) and
/// NaN for 0 / 0 (set to 0; what a flat window gives). Window sums are exact integers, so the
/// result equals the per-pixel two-pass numpy computation to rounding. `integral` is scratch
/// (reused; allocation-free once it has capacity). `patch` must be odd and >= 1.
void patch_normalise(std::span<const std::uint8_t> image, int width, int height, int patch, FloatImage& out,
                     std::vector<std::int64_t>& integral) noexcept;

/// Grayscale frames in, patch-normalised images out. Single-threaded; one per thread.
class NccPreprocessor {
 public:
  /// Validates the config (sizes >= 1, patch odd and >= 1).
  static Result<NccPreprocessor> make(const NccPreprocessConfig& config = {});

  /// Resizes `frame` with area interpolation (OpenCV INTER_AREA, 8-bit result as cv2.resize gives)
  /// and patch-normalises it into `out`. Errors for an empty frame or a data size that does not
  /// match width x height. Allocation-free after the first call with `out`.
  Result<void> process(const GrayFrame& frame, FloatImage& out);

  /// The 8-bit resized image of the last process() (width x height; the "full" teach image).
  std::span<const std::uint8_t> resized() const noexcept { return resized_; }
  /// The configuration.
  const NccPreprocessConfig& config() const noexcept { return config_; }

 private:
  explicit NccPreprocessor(const NccPreprocessConfig& config);
  NccPreprocessConfig config_;
  std::vector<std::uint8_t> resized_;
  std::vector<std::int64_t> integral_;
};

}  // namespace evtr
