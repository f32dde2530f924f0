// EVT 3.0 decoding rules on hand-built word streams (what the real recordings do not cover).

#include <gtest/gtest.h>

#include <cstdint>
#include <vector>

#include "events_test_util.hpp"

namespace evtr {
namespace {

using namespace test::evt3;
using test::bytes16;
using test::decode_bytes;

std::string header(int width = 1280, int height = 720) {
  return "% evt 3.0\n% format EVT3;height=" + std::to_string(height) + ";width=" + std::to_string(width) +
         "\n% end\n";
}

test::Decoded decode(const std::vector<std::uint16_t>& words, int width = 1280, int height = 720,
                     std::size_t chunk = 1 << 20, std::size_t out = 4096) {
  return decode_bytes(header(width, height) + bytes16(words), FileKind::raw, chunk, out);
}

Event ev(TimeUs t, int x, int y, int p) {
  return Event{t, static_cast<std::uint16_t>(x), static_cast<std::uint16_t>(y), static_cast<std::uint8_t>(p)};
}

TEST(Evt3Decoder, SingleEventsUseCurrentTimeAndRow) {
  const auto d = decode({time_high(0x123), time_low(0x456), addr_y(10), addr_x(20, 1), addr_x(21, 0),
                         time_low(0x457), addr_y(11), addr_x(5, 1)});
  ASSERT_FALSE(d.error) << d.error->message;
  const TimeUs t = (0x123 << 12) | 0x456;
  EXPECT_EQ(d.events, (std::vector<Event>{ev(t, 20, 10, 1), ev(t, 21, 10, 0), ev(t + 1, 5, 11, 1)}));
  EXPECT_EQ(d.encoding, Encoding::evt3);
  EXPECT_EQ(d.stats.events, 3u);
}

TEST(Evt3Decoder, TimeHighDropOfAtLeast2048IsALoop) {
  const auto d = decode({time_high(0xFFF), time_low(0x10), addr_y(0), addr_x(1, 1),
                         time_high(0x000), time_low(0x20), addr_x(2, 1),
                         // 2048 + 5 -> 5: exactly the threshold, another loop
                         time_high(2048 + 5), addr_x(3, 1), time_high(5), addr_x(4, 1),
                         // 2047 + 5 -> 5: below the threshold, no loop (time goes back)
                         time_high(2047 + 5), addr_x(5, 1), time_high(5), addr_x(6, 1)});
  ASSERT_FALSE(d.error);
  ASSERT_EQ(d.events.size(), 6u);
  const TimeUs loop = TimeUs{1} << 24;
  EXPECT_EQ(d.events[0].t_us, (0xFFF << 12) | 0x10);
  EXPECT_EQ(d.events[1].t_us, loop + 0x20);
  EXPECT_EQ(d.events[2].t_us, loop + ((2048 + 5) << 12));
  EXPECT_EQ(d.events[3].t_us, 2 * loop + (5 << 12));
  EXPECT_EQ(d.events[4].t_us, 2 * loop + ((2047 + 5) << 12));
  EXPECT_EQ(d.events[5].t_us, 2 * loop + (5 << 12));
}

TEST(Evt3Decoder, TimeLowGoingBackIsNeverAWrap) {
  const auto d = decode({time_high(0x100), time_low(0xFF0), addr_y(1), addr_x(1, 0), time_low(0x001),
                         addr_x(2, 0)});
  ASSERT_FALSE(d.error);
  ASSERT_EQ(d.events.size(), 2u);
  EXPECT_EQ(d.events[0].t_us, (0x100 << 12) | 0xFF0);
  EXPECT_EQ(d.events[1].t_us, (0x100 << 12) | 0x001);
}

TEST(Evt3Decoder, RepeatedTimeHighKeepsTimeLow) {
  const auto d = decode({time_high(0x200), time_low(0x0AB), time_high(0x200), addr_y(3), addr_x(7, 1),
                         // and a TIME_LOW stepping back right after a repeated TIME_HIGH, as in
                         // evt3_sample.raw, stays in the same loop
                         time_high(0x200), time_low(0x0A8), addr_x(8, 1),
                         // a new TIME_HIGH starts its period at TIME_LOW 0
                         time_high(0x201), addr_x(9, 1)});
  ASSERT_FALSE(d.error);
  ASSERT_EQ(d.events.size(), 3u);
  EXPECT_EQ(d.events[0].t_us, (0x200 << 12) | 0x0AB);
  EXPECT_EQ(d.events[1].t_us, (0x200 << 12) | 0x0A8);
  EXPECT_EQ(d.events[2].t_us, 0x201 << 12);
}

TEST(Evt3Decoder, VectorMasksAreLsbFirstAndAdvanceEvenWhenEmpty) {
  const TimeUs t = 0x10 << 12;
  const auto d = decode({time_high(0x10), addr_y(4), vect_base_x(100, 1),
                         vect_12(0b1000'0000'0101),  // 100, 102, 111
                         vect_8(0),                  // empty: base 112 -> 120
                         vect_8(0b1000'0001),        // 120, 127
                         vect_12(0),                 // empty: 128 -> 140
                         vect_12(1),                 // 140
                         vect_base_x(10, 0), vect_8(0b10)});  // 11, polarity from the base
  ASSERT_FALSE(d.error);
  EXPECT_EQ(d.events, (std::vector<Event>{ev(t, 100, 4, 1), ev(t, 102, 4, 1), ev(t, 111, 4, 1),
                                          ev(t, 120, 4, 1), ev(t, 127, 4, 1), ev(t, 140, 4, 1),
                                          ev(t, 11, 4, 0)}));
}

TEST(Evt3Decoder, FullVectorTripleOf32) {
  const auto d = decode({time_high(1), addr_y(0), vect_base_x(0, 1), vect_12(0xFFF), vect_12(0xFFF),
                         vect_8(0xFF)});
  ASSERT_FALSE(d.error);
  ASSERT_EQ(d.events.size(), 32u);
  for (int i = 0; i < 32; ++i) EXPECT_EQ(d.events[static_cast<std::size_t>(i)].x, i);
}

TEST(Evt3Decoder, PaddingOthersImuAndContinuedAreSkipped) {
  const auto d = decode({time_high(1), kPadding, addr_y(2), kPadding, others(0x014), continued_12(0xABC),
                         continued_12(0x123), continued_4(0x5), others(0x016), continued_12(1),
                         continued_12(2), continued_4(3), imu(), continued_12(0), continued_12(0),
                         addr_x(3, 1), kPadding});
  ASSERT_FALSE(d.error) << d.error->message;
  EXPECT_EQ(d.events, (std::vector<Event>{ev(1 << 12, 3, 2, 1)}));
  EXPECT_EQ(d.stats.skipped_words, 14u);
}

TEST(Evt3Decoder, TriggersAreDecodedAndKept) {
  const auto d = decode({time_high(5), time_low(7), ext_trigger(3, 1), addr_y(1), addr_x(1, 1),
                         time_low(9), ext_trigger(0, 0)});
  ASSERT_FALSE(d.error);
  EXPECT_EQ(d.triggers, (std::vector<TriggerEvent>{{(5 << 12) | 7, 3, 1}, {(5 << 12) | 9, 0, 0}}));
  EXPECT_EQ(d.stats.triggers, 2u);
  EXPECT_EQ(d.events.size(), 1u);
}

TEST(Evt3Decoder, WordsBeforeTheFirstTimeHighAreDropped) {
  const auto d = decode({addr_y(1), addr_x(5, 1), time_low(3), ext_trigger(1, 1), time_high(2),
                         addr_x(6, 1), addr_y(1), addr_x(7, 0)});
  ASSERT_FALSE(d.error);
  // After TIME_HIGH, EVT_ADDR_X before any EVT_ADDR_Y has no row either.
  EXPECT_EQ(d.events, (std::vector<Event>{ev(2 << 12, 7, 1, 0)}));
  EXPECT_TRUE(d.triggers.empty());
  EXPECT_EQ(d.stats.skipped_words, 5u);
}

TEST(Evt3Decoder, OutOfGeometryEventsAreDroppedAndCounted) {
  const auto d = decode({time_high(1), addr_y(479), addr_x(639, 1), addr_x(640, 1), addr_y(480),
                         addr_x(1, 1), vect_base_x(0, 1), vect_12(0xFFF),  // whole row outside
                         addr_y(0), vect_base_x(630, 0), vect_12(0xFFF)},  // 630..641: 10 inside
                        640, 480);
  ASSERT_FALSE(d.error);
  ASSERT_EQ(d.events.size(), 11u);
  EXPECT_EQ(d.events[0], ev(1 << 12, 639, 479, 1));
  for (std::size_t i = 1; i < 11; ++i) EXPECT_EQ(d.events[i].x, 629 + i);
  EXPECT_EQ(d.stats.out_of_geometry, 1u + 1u + 12u + 2u);
}

// Every split of this stream into chunks and output spans must give the same result.
TEST(Evt3Decoder, ChunkAndSpanSizesDoNotChangeTheResult) {
  std::vector<std::uint16_t> words;
  for (unsigned th = 0; th < 40; ++th) {
    words.push_back(time_high((th * 300) & 0xFFF));  // loops as well
    words.push_back(time_low(th * 7));
    words.push_back(addr_y(th % 700));
    words.push_back(vect_base_x(th * 3, th & 1));
    words.push_back(vect_12(0xA5A ^ th));
    words.push_back(vect_12(0xFFF));
    words.push_back(vect_8(0x3C));
    words.push_back(kPadding);
    words.push_back(others(0x14));
    words.push_back(continued_12(1));
    words.push_back(ext_trigger(th & 0xF, th & 1));
    words.push_back(addr_x(1200 + th, 1));
    words.push_back(time_high((th * 300) & 0xFFF));  // repeated
    words.push_back(addr_x(1300 + th, 0));
  }
  const auto reference = decode(words);
  ASSERT_FALSE(reference.error);
  ASSERT_GT(reference.events.size(), 500u);
  for (std::size_t chunk : {1u, 2u, 3u, 7u, 64u}) {
    for (std::size_t out : {1u, 3u, 13u, 4096u}) {
      const auto d = decode(words, 1280, 720, chunk, out);
      ASSERT_FALSE(d.error);
      EXPECT_EQ(d.events, reference.events) << "chunk " << chunk << " out " << out;
      EXPECT_EQ(d.triggers, reference.triggers);
      EXPECT_EQ(d.stats.skipped_words, reference.stats.skipped_words);
      EXPECT_EQ(d.stats.bytes, reference.stats.bytes);
    }
  }
}

TEST(Evt3Decoder, EmptyDataIsNoEventsAndNoError) {
  const auto d = decode({});
  EXPECT_FALSE(d.error);
  EXPECT_TRUE(d.events.empty());
}

}  // namespace
}  // namespace evtr
