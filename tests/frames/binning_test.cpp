#include <gtest/gtest.h>

#include "evtr/frames/binning.hpp"

namespace evtr {
namespace {

TEST(Binning, DefaultFactorMapsHdSensorToQuarterSize) {
  auto b = Binning::make(kImx636Geometry, 4);
  ASSERT_TRUE(b.has_value());
  EXPECT_EQ(b->frame(), (Geometry{320, 180}));
  EXPECT_EQ(b->sensor(), kImx636Geometry);
  EXPECT_EQ(b->factor(), 4);
  EXPECT_EQ(b->map(0, 0), 0);
  EXPECT_EQ(b->map(3, 3), 0);
  EXPECT_EQ(b->map(4, 0), 1);
  EXPECT_EQ(b->map(0, 4), 320);
  EXPECT_EQ(b->map(1279, 719), 179 * 320 + 319);
}

TEST(Binning, EveryFramePixelGetsFactorSquaredSensorPixels) {
  auto b = Binning::make({40, 24}, 4);
  ASSERT_TRUE(b.has_value());
  std::vector<int> hits(static_cast<std::size_t>(10 * 6), 0);
  for (int y = 0; y < 24; ++y)
    for (int x = 0; x < 40; ++x) {
      const auto p = b->map(static_cast<std::uint16_t>(x), static_cast<std::uint16_t>(y));
      ASSERT_EQ(p, (y / 4) * 10 + x / 4);
      ++hits[static_cast<std::size_t>(p)];
    }
  for (int h : hits) EXPECT_EQ(h, 16);
}

TEST(Binning, PartialBinsAreCropped) {
  // 1283 x 722 with factor 4: 320 x 180 frame; columns 1280..1282 and rows 720..721 are cropped.
  auto b = Binning::make({1283, 722}, 4);
  ASSERT_TRUE(b.has_value());
  EXPECT_EQ(b->frame(), (Geometry{320, 180}));
  EXPECT_EQ(b->map(1279, 719), 179 * 320 + 319);
  EXPECT_EQ(b->map(1280, 0), Binning::kCropped);
  EXPECT_EQ(b->map(1282, 5), Binning::kCropped);
  EXPECT_EQ(b->map(5, 720), Binning::kCropped);
  EXPECT_EQ(b->map(5, 721), Binning::kCropped);
  // Outside the sensor altogether.
  EXPECT_EQ(b->map(1283, 0), Binning::kCropped);
  EXPECT_EQ(b->map(0, 60000), Binning::kCropped);
}

TEST(Binning, FactorOneIsIdentity) {
  auto b = Binning::make({7, 5}, 1);
  ASSERT_TRUE(b.has_value());
  EXPECT_EQ(b->frame(), (Geometry{7, 5}));
  EXPECT_EQ(b->map(6, 4), 34);
}

TEST(Binning, InvalidParametersAreErrors) {
  for (int factor : {0, -1}) {
    auto b = Binning::make(kImx636Geometry, factor);
    ASSERT_FALSE(b.has_value());
    EXPECT_EQ(b.error().code, ErrorCode::invalid_argument);
    EXPECT_NE(b.error().message.find("factor"), std::string::npos) << b.error().message;
  }
  EXPECT_FALSE(Binning::make({0, 720}, 4).has_value());
  EXPECT_FALSE(Binning::make({1280, 0}, 4).has_value());
  EXPECT_FALSE(Binning::make({-5, 10}, 1).has_value());
  EXPECT_FALSE(Binning::make({3, 100}, 4).has_value());  // factor wider than the sensor
  EXPECT_FALSE(Binning::make({100, 3}, 4).has_value());  // factor taller than the sensor
  EXPECT_FALSE(Binning::make({70000, 10}, 1).has_value());
  EXPECT_TRUE(Binning::make({4, 4}, 4).has_value());
}

}  // namespace
}  // namespace evtr
