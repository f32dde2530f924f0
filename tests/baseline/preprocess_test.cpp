// Dall'Osto et al.'s preprocessing: patch normalisation against a naive per-pixel recomputation
// with numpy's semantics (borders, flat windows, clipping), and the resize + normalise pipeline.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <tuple>
#include <opencv2/imgproc.hpp>

#include "alloc_counter.hpp"
#include "baseline_util.hpp"
#include "evtr/baseline/preprocess.hpp"

namespace evtr {
namespace {

// patch_normalise_pad, per pixel: the window clipped to the image, nanmean, nanstd (two passes,
// population), IEEE division, NaN -> 0, clip to [-1, 1].
FloatImage naive_patch_normalise(const std::vector<std::uint8_t>& img, int w, int h, int k) {
  FloatImage out;
  out.reset(w, h);
  const int r = k / 2;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      double sum = 0.0;
      int n = 0;
      for (int yy = std::max(0, y - r); yy < std::min(h, y + r + 1); ++yy)
        for (int xx = std::max(0, x - r); xx < std::min(w, x + r + 1); ++xx) {
          sum += img[static_cast<std::size_t>(yy * w + xx)];
          ++n;
        }
      const double mu = sum / n;
      double sq = 0.0;
      for (int yy = std::max(0, y - r); yy < std::min(h, y + r + 1); ++yy)
        for (int xx = std::max(0, x - r); xx < std::min(w, x + r + 1); ++xx) {
          const double d = img[static_cast<std::size_t>(yy * w + xx)] - mu;
          sq += d * d;
        }
      double v = (img[static_cast<std::size_t>(y * w + x)] - mu) / std::sqrt(sq / n);
      if (std::isnan(v)) v = 0.0;
      v = std::clamp(v, -1.0, 1.0);
      out.row(y)[static_cast<std::size_t>(x)] = static_cast<float>(v);
    }
  return out;
}

void expect_equal_to_naive(const std::vector<std::uint8_t>& img, int w, int h, int k) {
  FloatImage fast;
  std::vector<std::int64_t> scratch;
  patch_normalise(img, w, h, k, fast, scratch);
  const FloatImage naive = naive_patch_normalise(img, w, h, k);
  ASSERT_EQ(fast.width, w);
  ASSERT_EQ(fast.height, h);
  ASSERT_EQ(fast.data.size(), naive.data.size());
  int wrong = 0;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const float a = fast.at(x, y), b = naive.at(x, y);
      if (!(std::abs(a - b) <= 1e-6f) && ++wrong <= 5)
        ADD_FAILURE() << w << "x" << h << " k " << k << " at (" << x << ", " << y << "): " << a << " vs naive " << b;
    }
  EXPECT_EQ(wrong, 0);
}

TEST(PatchNormalise, EqualsNaiveOnRandomImages) {
  for (const int k : {1, 3, 9, 15})
    for (const auto& [w, h] : {std::pair{115, 44}, {1, 1}, {7, 3}, {4, 20}, {50, 9}}) {
      expect_equal_to_naive(test::random_bytes(w, h, static_cast<std::uint32_t>(k * 1000 + w * 10 + h)), w, h, k);
      // Few grey levels: many windows nearly flat, many values clipped.
      expect_equal_to_naive(test::random_bytes(w, h, static_cast<std::uint32_t>(k + w + h), 100, 102), w, h, k);
    }
}

TEST(PatchNormalise, FlatWindowsAreZeroAndBordersShrink) {
  // Flat blocks: windows entirely inside are 0 / 0 -> 0; windows over their edges are not.
  expect_equal_to_naive(test::blocky_bytes(115, 44, 3), 115, 44, 9);
  const std::vector<std::uint8_t> flat(115 * 44, 77);
  FloatImage out;
  std::vector<std::int64_t> scratch;
  patch_normalise(flat, 115, 44, 9, out, scratch);
  for (const float v : out.data) ASSERT_EQ(v, 0.0f);
  // k = 1: every window is its own pixel, so every value is 0 / 0.
  const auto rnd = test::random_bytes(20, 10, 4);
  patch_normalise(rnd, 20, 10, 1, out, scratch);
  for (const float v : out.data) ASSERT_EQ(v, 0.0f);
}

TEST(PatchNormalise, ClipsToUnitRange) {
  // One bright pixel in a dark field: (255 - mean) / std = (n - 1) / sqrt(n - 1) > 1 -> 1; its
  // neighbours are slightly below their mean.
  std::vector<std::uint8_t> img(21 * 21, 10);
  img[10 * 21 + 10] = 255;
  FloatImage out;
  std::vector<std::int64_t> scratch;
  patch_normalise(img, 21, 21, 9, out, scratch);
  EXPECT_EQ(out.at(10, 10), 1.0f);
  EXPECT_LT(out.at(9, 10), 0.0f);
  EXPECT_GT(out.at(9, 10), -1.0f);
  EXPECT_EQ(out.at(0, 0), 0.0f);  // the bright pixel is outside this corner's window
  img[10 * 21 + 10] = 0;          // dark pixel in a lighter field
  patch_normalise(img, 21, 21, 9, out, scratch);
  EXPECT_EQ(out.at(10, 10), -1.0f);
  expect_equal_to_naive(img, 21, 21, 9);
}

TEST(NccPreprocessor, ResizesWithAreaInterpolationThenNormalises) {
  auto pre = NccPreprocessor::make();
  ASSERT_TRUE(pre);
  for (const auto& [w, h] : {std::pair{640, 480}, {320, 180}, {115, 44}, {460, 176}, {100, 30}}) {
    const GrayFrame f = test::texture(w, h, static_cast<std::uint32_t>(w + h));
    FloatImage out;
    ASSERT_TRUE(pre->process(f, out));
    // cv2.resize(image, (115, 44), interpolation=cv2.INTER_AREA) on the 8-bit image.
    cv::Mat expect;
    cv::resize(cv::Mat(h, w, CV_8UC1, const_cast<std::uint8_t*>(f.data.data())), expect, cv::Size(115, 44), 0, 0,
               cv::INTER_AREA);
    const std::vector<std::uint8_t> resized(expect.datastart, expect.dataend);
    ASSERT_EQ(std::vector<std::uint8_t>(pre->resized().begin(), pre->resized().end()), resized) << w << "x" << h;
    FloatImage want;
    std::vector<std::int64_t> scratch;
    patch_normalise(resized, 115, 44, 9, want, scratch);
    EXPECT_EQ(out.data, want.data);
    EXPECT_EQ(out.width, 115);
    EXPECT_EQ(out.height, 44);
  }
}

// Our part (patch normalisation, buffers) never allocates after warm-up. OpenCV's INTER_AREA
// allocates one table per call for a non-integer scale (640 x 480 -> 115 x 44) and none for an
// integer one (460 x 176 -> 115 x 44).
TEST(NccPreprocessor, AllocationFreeAfterWarmUp) {
  auto pre = NccPreprocessor::make();
  ASSERT_TRUE(pre);
  for (const auto& [w, h, opencv_allocs] : {std::tuple{460, 176, 0}, {640, 480, 1}}) {
    const GrayFrame a = test::texture(w, h, 1), b = test::texture(w, h, 2);
    FloatImage out;
    ASSERT_TRUE(pre->process(a, out));
    const std::size_t before = test::allocations();
    for (int i = 0; i < 10; ++i) ASSERT_TRUE(pre->process(i % 2 ? a : b, out));
    EXPECT_LE(test::allocations() - before, static_cast<std::size_t>(10 * opencv_allocs)) << w << "x" << h;
  }
  std::vector<std::int64_t> scratch;
  FloatImage out;
  const auto img = test::random_bytes(115, 44, 3);
  patch_normalise(img, 115, 44, 9, out, scratch);
  const std::size_t before = test::allocations();
  for (int i = 0; i < 10; ++i) patch_normalise(img, 115, 44, 9, out, scratch);
  EXPECT_EQ(test::allocations(), before);
}

TEST(NccPreprocessor, RejectsBadConfigAndFrames) {
  EXPECT_FALSE(NccPreprocessor::make({.width = 115, .height = 44, .patch = 8}));
  EXPECT_FALSE(NccPreprocessor::make({.width = 0, .height = 44, .patch = 9}));
  auto pre = NccPreprocessor::make();
  ASSERT_TRUE(pre);
  FloatImage out;
  GrayFrame empty;
  EXPECT_FALSE(pre->process(empty, out));
  GrayFrame shortf = test::texture(64, 48, 1);
  shortf.data.pop_back();
  auto r = pre->process(shortf, out);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::invalid_argument);
}

}  // namespace
}  // namespace evtr
