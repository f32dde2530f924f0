#include <gtest/gtest.h>

#include <random>

#include "evtr/frames/compression.hpp"

namespace evtr {
namespace {

BinaryFrame random_frame(int w, int h, double density, std::uint32_t seed, std::uint8_t active_value = 1) {
  std::mt19937 rng(seed);
  std::bernoulli_distribution on(density);
  BinaryFrame f{w, h, std::vector<std::uint8_t>(static_cast<std::size_t>(w) * static_cast<std::size_t>(h))};
  for (auto& p : f.data) p = on(rng) ? active_value : 0;
  return f;
}

// Brute force: the value of every pixel, summed over each complete group of ck columns.
FloatImage expected_compression(const BinaryFrame& f, int ck, FrameValues values) {
  FloatImage out;
  out.reset(f.width / ck, f.height);
  for (int y = 0; y < f.height; ++y)
    for (int c = 0; c < out.width; ++c) {
      int sum = 0;
      for (int i = 0; i < ck; ++i) {
        const bool active = f.view().at(c * ck + i, y) != 0;
        sum += values == FrameValues::zero_one ? (active ? 1 : 0) : (active ? 1 : -1);
      }
      out.row(y)[static_cast<std::size_t>(c)] = static_cast<float>(sum);
    }
  return out;
}

TEST(Compression, SumsExactlyForEveryFactorAndValueMapping) {
  for (auto [w, h] : {std::pair{320, 180}, std::pair{321, 7}, std::pair{37, 5}, std::pair{8, 1}, std::pair{1, 3}})
    for (int ck : {1, 2, 3, 4, 5, 7, 8, 9, 16, 17, 37})
      for (FrameValues values : {FrameValues::zero_one, FrameValues::signed_pm1})
        for (double density : {0.0, 0.1, 0.5, 1.0}) {
          if (ck > w) continue;
          SCOPED_TRACE(::testing::Message() << w << "x" << h << " ck " << ck << " signed "
                                            << (values == FrameValues::signed_pm1) << " density " << density);
          const BinaryFrame f = random_frame(w, h, density, static_cast<std::uint32_t>(w * 131 + ck));
          FloatImage got;
          compress_into(f.view(), ck, values, got);
          const FloatImage want = expected_compression(f, ck, values);
          ASSERT_EQ(got.width, w / ck);
          ASSERT_EQ(got.height, h);
          ASSERT_EQ(got.data, want.data);
        }
}

TEST(Compression, DefaultTurnsQuarterHdIntoFortyColumnsOfCounts) {
  const BinaryFrame f = random_frame(320, 180, 0.3, 9);
  auto c = compress(f.view(), 8, FrameValues::zero_one);
  ASSERT_TRUE(c.has_value());
  EXPECT_EQ(c->width, 40);
  EXPECT_EQ(c->height, 180);
  double total = 0;
  for (float v : c->data) {
    EXPECT_GE(v, 0.0f);
    EXPECT_LE(v, 8.0f);
    total += v;
  }
  double active = 0;
  for (auto p : f.data) active += p;
  EXPECT_EQ(total, active);  // no partial group: every pixel counted once
}

TEST(Compression, AnyNonzeroByteIsActive) {
  // Frames read from elsewhere may use 255 for active; the 8-column path must not overflow.
  const BinaryFrame f255 = random_frame(64, 4, 0.5, 3, 255);
  BinaryFrame f1 = f255;
  for (auto& p : f1.data) p = p != 0 ? 1 : 0;
  for (int ck : {1, 3, 8, 16}) {
    FloatImage a, b;
    compress_into(f255.view(), ck, FrameValues::zero_one, a);
    compress_into(f1.view(), ck, FrameValues::zero_one, b);
    EXPECT_EQ(a.data, b.data) << "ck " << ck;
  }
}

TEST(Compression, ReusesTheOutputWithoutAllocating) {
  const BinaryFrame f = random_frame(320, 180, 0.2, 4);
  FloatImage out;
  compress_into(f.view(), 8, FrameValues::zero_one, out);
  const float* data = out.data.data();
  compress_into(f.view(), 8, FrameValues::signed_pm1, out);
  EXPECT_EQ(out.data.data(), data);
}

TEST(Compression, InvalidFactorsAreErrors) {
  const BinaryFrame f = random_frame(40, 4, 0.2, 5);
  for (int ck : {0, -3, 41}) {
    auto c = compress(f.view(), ck, FrameValues::zero_one);
    ASSERT_FALSE(c.has_value()) << ck;
    EXPECT_EQ(c.error().code, ErrorCode::invalid_argument);
  }
  auto whole = compress(f.view(), 40, FrameValues::zero_one);
  ASSERT_TRUE(whole.has_value());
  EXPECT_EQ(whole->width, 1);
}

}  // namespace
}  // namespace evtr
