// The windows on the shared real recordings (decoded with open_event_file).
#include <gtest/gtest.h>

#include "evtr/events/file_reader.hpp"
#include "test_data.hpp"
#include "window_check.hpp"

namespace evtr {
namespace {

std::vector<Event> read_all(const std::string& name, Geometry& geometry) {
  std::vector<Event> all;
  auto src = open_event_file(test::shared_file(name));
  EXPECT_TRUE(src.has_value()) << (src ? "" : src.error().message);
  if (!src) return all;
  geometry = (*src)->geometry();
  std::vector<Event> buf(8192);
  while (true) {
    auto n = (*src)->read(buf);
    EXPECT_TRUE(n.has_value()) << (n ? "" : n.error().message);
    if (!n || *n == 0) break;
    all.insert(all.end(), buf.begin(), buf.begin() + static_cast<std::ptrdiff_t>(*n));
  }
  return all;
}

TEST(RealStream, Evt3CountWindowEqualsRecomputationAtEveryStride) {
  EVTR_REQUIRE_SHARED("evt3_sample.raw");
  Geometry g;
  const auto events = read_all("evt3_sample.raw", g);
  ASSERT_EQ(events.size(), 219'596u);
  ASSERT_EQ(g, kImx636Geometry);
  auto b = Binning::make(g, 4);
  ASSERT_TRUE(b.has_value());
  // The paper's N and M: (219,596 - 100,000) / 1,000 + 1 frames, each checked.
  const auto r = test::check_count_window(events, *b, 100'000, 1'000, 1, 70'000);
  EXPECT_EQ(r.frames, 120u);
  // A stride that does not divide N, and small chunks.
  const auto r2 = test::check_count_window(events, *b, 20'000, 3'001, 2, 5'000);
  EXPECT_EQ(r2.frames, (219'596u - 20'000u) / 3'001u + 1u);
}

TEST(RealStream, Evt3WithCroppingBinning) {
  EVTR_REQUIRE_SHARED("evt3_sample.raw");
  Geometry g;
  const auto events = read_all("evt3_sample.raw", g);
  ASSERT_FALSE(events.empty());
  // Factor 7 does not divide 1280 x 720: columns >= 1274 and rows >= 714 are cropped.
  auto b = Binning::make(g, 7);
  ASSERT_TRUE(b.has_value());
  EXPECT_EQ(b->frame(), (Geometry{182, 102}));
  const auto r = test::check_count_window(events, *b, 50'000, 7'000, 3, 30'000);
  EXPECT_GT(r.frames, 20u);
}

TEST(RealStream, Evt3TimeWindowEqualsRecomputation) {
  EVTR_REQUIRE_SHARED("evt3_sample.raw");
  Geometry g;
  const auto events = read_all("evt3_sample.raw", g);
  ASSERT_FALSE(events.empty());
  auto b = Binning::make(g, 4);
  ASSERT_TRUE(b.has_value());
  // The burst lasts 8.8 ms.
  const auto r = test::check_time_window(events, *b, 2'000, 250, 4, 20'000);
  EXPECT_EQ(r.frames, (11'727'457u - 11'718'656u - 2'000u) / 250u + 1u);
}

TEST(RealStream, Evt2CountWindowEqualsRecomputation) {
  EVTR_REQUIRE_SHARED("evt2_sample.raw");
  Geometry g;
  const auto events = read_all("evt2_sample.raw", g);
  ASSERT_EQ(events.size(), 539'481u);
  ASSERT_EQ(g, (Geometry{640, 480}));
  auto b = Binning::make(g, 4);
  ASSERT_TRUE(b.has_value());
  const auto r = test::check_count_window(events, *b, 100'000, 1'000, 5, 65'536);
  EXPECT_EQ(r.frames, (539'481u - 100'000u) / 1'000u + 1u);
  const auto t = test::check_time_window(events, *b, 10'000, 1'000, 6, 65'536);
  EXPECT_GT(t.frames, 30u);
}

}  // namespace
}  // namespace evtr
