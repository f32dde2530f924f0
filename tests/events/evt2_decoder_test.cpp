// EVT 2.0 and EVT 2.1 (normal and legacy) on streams from the test-side encoders.

#include <gtest/gtest.h>

#include <cstdint>
#include <random>
#include <vector>

#include "events_test_util.hpp"

namespace evtr {
namespace {

using test::decode_bytes;

Event ev(TimeUs t, int x, int y, int p) {
  return Event{t, static_cast<std::uint16_t>(x), static_cast<std::uint16_t>(y), static_cast<std::uint8_t>(p)};
}

std::string evt2_header(int w = 640, int h = 480) {
  return "% evt 2.0\n% geometry " + std::to_string(w) + "x" + std::to_string(h) + "\n";
}

test::Decoded decode2(const std::vector<std::uint32_t>& words, std::size_t chunk = 1 << 20,
                      std::size_t out = 4096) {
  return decode_bytes(evt2_header() + test::bytes32(words), FileKind::raw, chunk, out);
}

TEST(Evt2Decoder, EventsCombineTimeHighAndLowBits) {
  using namespace test::evt2;
  const auto d = decode2({time_high(1'000'000), cd(1, 5, 10, 20), cd(0, 63, 639, 479),
                          time_high(1'000'064), cd(1, 0, 1, 2), ext_trigger(9, 17, 1)});
  ASSERT_FALSE(d.error) << d.error->message;
  const TimeUs base = (1'000'000 >> 6) << 6;
  EXPECT_EQ(d.events, (std::vector<Event>{ev(base + 5, 10, 20, 1), ev(base + 63, 639, 479, 0),
                                          ev(base + 64, 1, 2, 1)}));
  EXPECT_EQ(d.triggers, (std::vector<TriggerEvent>{{base + 64 + 9, 17, 1}}));
  EXPECT_EQ(d.encoding, Encoding::evt2);
}

TEST(Evt2Decoder, ThirtyFourBitTimeWraps) {
  using namespace test::evt2;
  const std::uint64_t top = (std::uint64_t{1} << 34) - 64;
  const auto d = decode2({time_high(top), cd(1, 1, 0, 0), time_high(0), cd(1, 2, 0, 0),
                          time_high(64), cd(1, 3, 0, 0),
                          // a small step back is not a wrap
                          time_high(0), cd(1, 4, 0, 0)});
  ASSERT_FALSE(d.error);
  ASSERT_EQ(d.events.size(), 4u);
  const TimeUs loop = TimeUs{1} << 34;
  EXPECT_EQ(d.events[0].t_us, static_cast<TimeUs>(top) + 1);
  EXPECT_EQ(d.events[1].t_us, loop + 2);
  EXPECT_EQ(d.events[2].t_us, loop + 64 + 3);
  EXPECT_EQ(d.events[3].t_us, loop + 4);
}

TEST(Evt2Decoder, DropsWordsBeforeTimeHighAndOutOfGeometry) {
  using namespace test::evt2;
  const auto d = decode2({cd(1, 0, 1, 1), others(), time_high(128), cd(1, 0, 640, 0), cd(1, 0, 0, 480),
                          others(), continued(), cd(0, 1, 3, 4)});
  ASSERT_FALSE(d.error);
  EXPECT_EQ(d.events, (std::vector<Event>{ev(129, 3, 4, 0)}));
  EXPECT_EQ(d.stats.out_of_geometry, 2u);
  EXPECT_EQ(d.stats.skipped_words, 4u);
}

TEST(Evt2Decoder, ChunkSizesDoNotChangeTheResult) {
  using namespace test::evt2;
  std::vector<std::uint32_t> words;
  std::mt19937 engine(7);
  auto rng = [&] { return static_cast<unsigned>(engine()); };
  for (unsigned i = 0; i < 3000; ++i) {
    if (i % 50 == 0) words.push_back(time_high(std::uint64_t{i} * 64 * 3));
    words.push_back(cd(rng() & 1, rng() & 63, rng() % 640, rng() % 480));
  }
  const auto reference = decode2(words);
  ASSERT_EQ(reference.events.size(), 3000u);
  for (std::size_t chunk : {1u, 2u, 3u, 7u, 64u}) {
    const auto d = decode2(words, chunk, 7);
    EXPECT_EQ(d.events, reference.events) << chunk;
  }
}

// An independent EVT 2.1 encoder: groups events of one (t, y, polarity) into 32-pixel masks.
std::vector<std::uint64_t> encode21(const std::vector<Event>& events) {
  using namespace test::evt21;
  std::vector<std::uint64_t> words;
  std::int64_t th = -1;
  std::size_t i = 0;
  while (i < events.size()) {
    const Event& e = events[i];
    if ((e.t_us >> 6) != th) {
      th = e.t_us >> 6;
      words.push_back(time_high(static_cast<std::uint64_t>(e.t_us)));
    }
    const unsigned base = e.x;
    std::uint32_t mask = 0;
    std::size_t j = i;
    while (j < events.size() && events[j].t_us == e.t_us && events[j].y == e.y &&
           events[j].polarity == e.polarity && events[j].x >= base && events[j].x < base + 32 &&
           (j == i || events[j].x > events[j - 1].x)) {
      mask |= 1u << (events[j].x - base);
      ++j;
    }
    words.push_back(cd(e.polarity, static_cast<unsigned>(e.t_us & 63), base, e.y, mask));
    i = j;
  }
  return words;
}

std::vector<Event> sample_events() {
  std::vector<Event> events;
  std::mt19937 rng(21);
  TimeUs t = 5'000'000;
  for (int i = 0; i < 2000; ++i) {
    t += static_cast<TimeUs>(rng() % 40);
    const auto y = static_cast<std::uint16_t>(rng() % 720);
    const auto p = static_cast<std::uint8_t>(rng() & 1);
    auto x = static_cast<std::uint16_t>(rng() % 1200);
    const int run = static_cast<int>(rng() % 6) + 1;
    for (int k = 0; k < run; ++k) {
      events.push_back(Event{t, x, y, p});
      x = static_cast<std::uint16_t>(x + 1 + rng() % 5);
    }
  }
  return events;
}

class Evt21Decoder : public ::testing::TestWithParam<bool> {};

TEST_P(Evt21Decoder, DecodesMasksFromAnIndependentEncoder) {
  const bool legacy = GetParam();
  const auto events = sample_events();
  const std::string header = legacy ? "% format EVT21;height=720;width=1280;endianness=legacy\n"
                                    : "% format EVT21;height=720;width=1280\n";
  const std::string bytes = header + "% end\n" + test::bytes21(encode21(events), legacy);
  const auto d = decode_bytes(bytes, FileKind::raw);
  ASSERT_FALSE(d.error) << d.error->message;
  EXPECT_EQ(d.encoding, legacy ? Encoding::evt21_legacy : Encoding::evt21);
  EXPECT_EQ(d.events, events);
  for (std::size_t chunk : {1u, 3u, 7u, 64u}) {
    for (std::size_t out : {1u, 31u, 32u, 33u}) {
      const auto c = decode_bytes(bytes, FileKind::raw, chunk, out);
      ASSERT_FALSE(c.error);
      EXPECT_EQ(c.events, events) << "chunk " << chunk << " out " << out;
    }
  }
}

TEST_P(Evt21Decoder, WrapTriggersAndGeometry) {
  using namespace test::evt21;
  const bool legacy = GetParam();
  const std::uint64_t top = (std::uint64_t{1} << 34) - 64;
  const std::vector<std::uint64_t> words = {
      cd(1, 0, 0, 0, 1),  // before TIME_HIGH: dropped
      time_high(top), cd(1, 2, 620, 5, 0xFFFF'FFFFu),  // 620..651 on 640 wide: 20 inside
      ext_trigger(3, 7, 1), others(),
      time_high(0), cd(0, 1, 0, 480, 0b101),  // y outside: 2 dropped
      cd(0, 4, 8, 9, 0b1001)};
  const std::string header = std::string("% evt 2.1\n% geometry 640x480\n");
  const std::string bytes =
      (legacy ? std::string("% format EVT21;endianness=legacy\n% geometry 640x480\n") : header) +
      test::bytes21(words, legacy);
  const auto d = decode_bytes(bytes, FileKind::raw);
  ASSERT_FALSE(d.error) << d.error->message;
  EXPECT_EQ(d.geometry, (Geometry{640, 480}));
  ASSERT_EQ(d.events.size(), 22u);
  for (std::size_t i = 0; i < 20; ++i) EXPECT_EQ(d.events[i], ev(static_cast<TimeUs>(top) + 2, static_cast<int>(620 + i), 5, 1));
  const TimeUs loop = TimeUs{1} << 34;
  EXPECT_EQ(d.events[20], ev(loop + 4, 8, 9, 0));
  EXPECT_EQ(d.events[21], ev(loop + 4, 11, 9, 0));
  EXPECT_EQ(d.stats.out_of_geometry, 12u + 2u);
  EXPECT_EQ(d.triggers, (std::vector<TriggerEvent>{{static_cast<TimeUs>(top) + 3, 7, 1}}));
}

std::string layout_name(const ::testing::TestParamInfo<bool>& param) {
  return param.param ? "legacy" : "normal";
}

INSTANTIATE_TEST_SUITE_P(Layouts, Evt21Decoder, ::testing::Values(false, true), layout_name);

}  // namespace
}  // namespace evtr
