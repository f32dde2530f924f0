#include <gtest/gtest.h>

#include <ostream>
#include <random>
#include <tuple>

#include "evtr/frames/window.hpp"
#include "stream_util.hpp"
#include "window_check.hpp"

namespace evtr {
namespace {

using test::random_stream;

// ---------------------------------------------------------------------------------------------
// Count window against recomputation

struct CountCase {
  std::size_t n, m;
  Geometry sensor;
  int factor;
};

void PrintTo(const CountCase& c, std::ostream* os) {
  *os << "N" << c.n << "_M" << c.m << "_" << c.sensor.width << "x" << c.sensor.height << "_by" << c.factor;
}

class CountWindowRandom : public ::testing::TestWithParam<CountCase> {};

TEST_P(CountWindowRandom, EqualsRecomputationAtEveryStride) {
  const CountCase c = GetParam();
  auto b = Binning::make(c.sensor, c.factor);
  ASSERT_TRUE(b.has_value());
  for (std::uint32_t seed : {1u, 2u, 3u}) {
    SCOPED_TRACE(::testing::Message() << "seed " << seed);
    const auto events = random_stream(c.sensor, 6 * c.n + 1234, seed);
    const auto r = test::check_count_window(events, *b, c.n, c.m, seed, 2 * c.n + 7);
    EXPECT_GT(r.frames, 0u);
  }
}

INSTANTIATE_TEST_SUITE_P(
    Windows, CountWindowRandom,
    ::testing::Values(CountCase{300, 50, {128, 72}, 4},     // N a multiple of M
                      CountCase{300, 70, {128, 72}, 4},     // N not a multiple of M
                      CountCase{300, 300, {128, 72}, 4},    // M = N
                      CountCase{300, 1, {128, 72}, 4},      // M = 1
                      CountCase{1, 1, {128, 72}, 4},        // the smallest window
                      CountCase{1000, 999, {130, 70}, 4},   // cropping: 130 x 70 -> 32 x 17
                      CountCase{500, 64, {1283, 722}, 4},   // cropping on the HD-sized frame
                      CountCase{400, 33, {61, 47}, 3},      // odd factor, cropping both ways
                      CountCase{200, 10, {40, 30}, 1}));    // no binning

TEST(CountWindow, FewerThanNEventsGiveNoFrame) {
  auto b = Binning::make({128, 72}, 4);
  ASSERT_TRUE(b.has_value());
  auto f = CountWindowFramer::make(*b, 1000, 100);
  ASSERT_TRUE(f.has_value());
  EXPECT_EQ(f->n_events(), 1000u);
  EXPECT_EQ(f->stride(), 100u);
  // In-sensor events only, so that exactly 999 are in the frame.
  auto events = random_stream({128, 72}, 5000, 7);
  std::erase_if(events, [](const Event& e) { return e.x >= 128; });
  events.resize(999);
  EXPECT_EQ(f->push(events), 999u);
  EXPECT_FALSE(f->frame_ready());
  EXPECT_EQ(f->frames(), 0u);
  EXPECT_EQ(f->size(), 999u);
  EXPECT_EQ(f->push({}), 0u);
  EXPECT_FALSE(f->frame_ready());
}

TEST(CountWindow, TheNthEventCompletesTheFirstFrameAndIsConsumed) {
  auto b = Binning::make({128, 72}, 4);
  ASSERT_TRUE(b.has_value());
  auto f = CountWindowFramer::make(*b, 10, 4);
  ASSERT_TRUE(f.has_value());
  std::vector<Event> events;
  for (int i = 0; i < 30; ++i) events.push_back({100 + i, static_cast<std::uint16_t>(4 * i), 0, 1});
  EXPECT_EQ(f->push(events), 10u);
  EXPECT_TRUE(f->frame_ready());
  EXPECT_EQ(f->frame_time_us(), 109);
  EXPECT_EQ(f->size(), 10u);
  std::span<const Event> rest(events);
  rest = rest.subspan(10);
  EXPECT_EQ(f->push(rest), 4u);
  EXPECT_TRUE(f->frame_ready());
  EXPECT_EQ(f->frame_time_us(), 113);
  EXPECT_EQ(f->frames(), 2u);
  // Frame 1 = events 4..13: columns 4..13 of row 0.
  const FrameView v = f->frame();
  for (int x = 0; x < 32; ++x) EXPECT_EQ(v.at(x, 0), (x >= 4 && x <= 13) ? 1 : 0) << "column " << x;
}

TEST(CountWindow, CroppedEventsAreCountedAndNotInTheWindow) {
  auto b = Binning::make({1283, 722}, 4);  // 320 x 180; x >= 1280 or y >= 720 are cropped
  ASSERT_TRUE(b.has_value());
  auto f = CountWindowFramer::make(*b, 3, 3);
  ASSERT_TRUE(f.has_value());
  const std::vector<Event> events{{1, 1280, 0, 1}, {2, 0, 721, 0}, {3, 1282, 721, 1}, {4, 0, 0, 1},
                                  {5, 2000, 10, 1}, {6, 4, 0, 0},  {7, 1281, 3, 1},   {8, 8, 0, 1}};
  EXPECT_EQ(f->push(events), events.size());
  EXPECT_TRUE(f->frame_ready());
  EXPECT_EQ(f->cropped(), 5u);
  EXPECT_EQ(f->frame_time_us(), 8);
  const FrameView v = f->frame();
  EXPECT_EQ(v.width, 320);
  EXPECT_EQ(v.height, 180);
  std::size_t active = 0;
  for (std::size_t i = 0; i < v.size(); ++i) active += v.data[i];
  EXPECT_EQ(active, 3u);
  EXPECT_EQ(v.at(0, 0) + v.at(1, 0) + v.at(2, 0), 3);
}

TEST(CountWindow, InvalidParametersAreErrors) {
  auto b = Binning::make({128, 72}, 4);
  ASSERT_TRUE(b.has_value());
  for (auto [n, m] : {std::pair<std::size_t, std::size_t>{0, 0}, {0, 1}, {10, 0}, {10, 11}}) {
    auto f = CountWindowFramer::make(*b, n, m);
    ASSERT_FALSE(f.has_value()) << n << " " << m;
    EXPECT_EQ(f.error().code, ErrorCode::invalid_argument);
    EXPECT_FALSE(f.error().message.empty());
  }
  EXPECT_TRUE(CountWindowFramer::make(*b, 10, 10).has_value());
}

TEST(CountWindow, FrameIsAViewThatStaysPut) {
  auto b = Binning::make({128, 72}, 4);
  ASSERT_TRUE(b.has_value());
  auto f = CountWindowFramer::make(*b, 200, 20);
  ASSERT_TRUE(f.has_value());
  const std::uint8_t* data = f->frame().data;
  const auto events = random_stream({128, 72}, 2000, 4);
  std::span<const Event> rest(events);
  while (!rest.empty()) {
    rest = rest.subspan(f->push(rest));
    EXPECT_EQ(f->frame().data, data);
  }
  EXPECT_GT(f->frames(), 50u);
}

TEST(CountWindow, ResetForgetsEverything) {
  auto b = Binning::make({130, 70}, 4);
  ASSERT_TRUE(b.has_value());
  auto used = CountWindowFramer::make(*b, 250, 40);
  auto fresh = CountWindowFramer::make(*b, 250, 40);
  ASSERT_TRUE(used.has_value() && fresh.has_value());
  const auto first = random_stream({130, 70}, 1777, 5);
  std::span<const Event> rest(first);
  while (!rest.empty()) rest = rest.subspan(used->push(rest));
  ASSERT_GT(used->frames(), 0u);
  used->reset();
  EXPECT_EQ(used->frames(), 0u);
  EXPECT_EQ(used->cropped(), 0u);
  EXPECT_EQ(used->size(), 0u);
  EXPECT_FALSE(used->frame_ready());
  for (std::size_t i = 0; i < used->frame().size(); ++i) ASSERT_EQ(used->frame().data[i], 0);
  // Afterwards it behaves exactly like a new framer.
  const auto second = random_stream({130, 70}, 3000, 6);
  std::span<const Event> a(second), c(second);
  while (!a.empty()) {
    const std::size_t na = used->push(a), nc = fresh->push(c);
    ASSERT_EQ(na, nc);
    ASSERT_EQ(used->frame_ready(), fresh->frame_ready());
    if (used->frame_ready()) {
      ASSERT_TRUE(std::equal(used->frame().data, used->frame().data + used->frame().size(), fresh->frame().data));
      ASSERT_EQ(used->frame_time_us(), fresh->frame_time_us());
    }
    a = a.subspan(na);
    c = c.subspan(nc);
  }
  EXPECT_EQ(used->frames(), fresh->frames());
  EXPECT_EQ(used->cropped(), fresh->cropped());
}

// ---------------------------------------------------------------------------------------------
// Time window against recomputation

struct TimeCase {
  TimeUs duration, stride;
};

void PrintTo(const TimeCase& c, std::ostream* os) { *os << "D" << c.duration << "us_S" << c.stride << "us"; }

class TimeWindowRandom : public ::testing::TestWithParam<TimeCase> {};

TEST_P(TimeWindowRandom, EqualsRecomputationForEveryWindow) {
  const TimeCase c = GetParam();
  const Geometry sensor{130, 70};
  auto b = Binning::make(sensor, 4);
  ASSERT_TRUE(b.has_value());
  for (std::uint32_t seed : {11u, 12u}) {
    SCOPED_TRACE(::testing::Message() << "seed " << seed);
    const auto events = random_stream(sensor, 8000, seed);
    const auto r = test::check_time_window(events, *b, c.duration, c.stride, seed, 500);
    EXPECT_GT(r.frames, 0u);
  }
}

INSTANTIATE_TEST_SUITE_P(Windows, TimeWindowRandom,
                         ::testing::Values(TimeCase{100, 100},  // back to back
                                           TimeCase{100, 30},   // overlapping, not a divisor
                                           TimeCase{250, 1},    // stride 1 us
                                           TimeCase{1, 1},      // the shortest window
                                           TimeCase{997, 13}));

TEST(TimeWindow, GapsGiveEmptyFrames) {
  auto b = Binning::make({128, 72}, 4);
  ASSERT_TRUE(b.has_value());
  auto f = TimeWindowFramer::make(*b, 10, 10);
  ASSERT_TRUE(f.has_value());
  const std::vector<Event> events{{100, 0, 0, 1}, {105, 4, 0, 1}, {142, 8, 0, 1}};
  std::span<const Event> rest(events);
  std::vector<std::pair<TimeUs, std::size_t>> frames;
  while (!rest.empty()) {
    rest = rest.subspan(f->push(rest));
    if (f->frame_ready()) frames.emplace_back(f->frame_time_us(), f->size());
  }
  // [100,110) has 2 events, [110,120), [120,130), [130,140) none; [140,150) never completes.
  const std::vector<std::pair<TimeUs, std::size_t>> expected{{110, 2}, {120, 0}, {130, 0}, {140, 0}};
  EXPECT_EQ(frames, expected);
  EXPECT_EQ(f->frames(), 4u);
}

TEST(TimeWindow, CompletingEventIsNotConsumed) {
  auto b = Binning::make({128, 72}, 4);
  ASSERT_TRUE(b.has_value());
  auto f = TimeWindowFramer::make(*b, 10, 5);
  ASSERT_TRUE(f.has_value());
  const std::vector<Event> events{{0, 0, 0, 1}, {4, 4, 0, 1}, {9, 8, 0, 1}, {10, 12, 0, 1}, {20, 16, 0, 1}};
  EXPECT_EQ(f->push(events), 3u);
  ASSERT_TRUE(f->frame_ready());
  EXPECT_EQ(f->frame_time_us(), 10);
  EXPECT_EQ(f->size(), 3u);
  std::span<const Event> rest(events);
  rest = rest.subspan(3);
  EXPECT_EQ(f->push(rest), 1u);  // [5, 15): events at 9 and 10
  ASSERT_TRUE(f->frame_ready());
  EXPECT_EQ(f->frame_time_us(), 15);
  EXPECT_EQ(f->size(), 2u);
  EXPECT_EQ(f->frame().at(2, 0), 1);
  EXPECT_EQ(f->frame().at(3, 0), 1);
  EXPECT_EQ(f->frame().at(0, 0), 0);
  EXPECT_EQ(f->frame().at(1, 0), 0);
}

TEST(TimeWindow, InvalidParametersAreErrors) {
  auto b = Binning::make({128, 72}, 4);
  ASSERT_TRUE(b.has_value());
  for (auto [d, s] : {std::pair<TimeUs, TimeUs>{0, 0}, {0, 1}, {10, 0}, {10, -1}, {-10, -10}, {10, 11}}) {
    auto f = TimeWindowFramer::make(*b, d, s);
    ASSERT_FALSE(f.has_value()) << d << " " << s;
    EXPECT_EQ(f.error().code, ErrorCode::invalid_argument);
  }
  EXPECT_TRUE(TimeWindowFramer::make(*b, 10, 10).has_value());
}

TEST(TimeWindow, ResetStartsOverAtTheNextEvent) {
  auto b = Binning::make({128, 72}, 4);
  ASSERT_TRUE(b.has_value());
  auto f = TimeWindowFramer::make(*b, 10, 10);
  ASSERT_TRUE(f.has_value());
  const std::vector<Event> first{{0, 0, 0, 1}, {12, 4, 0, 1}};
  EXPECT_EQ(f->push(first), 1u);
  EXPECT_TRUE(f->frame_ready());
  f->reset();
  EXPECT_EQ(f->frames(), 0u);
  EXPECT_FALSE(f->frame_ready());
  const std::vector<Event> second{{1000, 8, 0, 1}, {1009, 12, 0, 1}, {1010, 0, 0, 1}};
  EXPECT_EQ(f->push(second), 2u);
  ASSERT_TRUE(f->frame_ready());
  EXPECT_EQ(f->frame_time_us(), 1010);
  EXPECT_EQ(f->size(), 2u);
  EXPECT_EQ(f->frame().at(0, 0), 0);
  EXPECT_EQ(f->frame().at(1, 0), 0);
  EXPECT_EQ(f->frame().at(2, 0), 1);
}

}  // namespace
}  // namespace evtr
