// DAT and CSV/text readers on hand-built files.

#include <gtest/gtest.h>

#include <cstdint>
#include <vector>

#include "events_test_util.hpp"

namespace evtr {
namespace {

using test::decode_bytes;
using test::put_le;

Event ev(TimeUs t, int x, int y, int p) {
  return Event{t, static_cast<std::uint16_t>(x), static_cast<std::uint16_t>(y), static_cast<std::uint8_t>(p)};
}

std::string dat_header(int w = 640, int h = 480, int type = 12) {
  std::string s = "% Data file containing CD events.\n% Version 2\n% Date 2024-01-01 00:00:00\n% Width " +
                  std::to_string(w) + "\n% Height " + std::to_string(h) + "\n% end\n";
  s.push_back(static_cast<char>(type));
  s.push_back(8);
  return s;
}

void dat_record(std::string& s, std::uint32_t t, unsigned x, unsigned y, unsigned p) {
  put_le(s, t, 4);
  put_le(s, x | (y << 14) | (p << 28), 4);
}

TEST(DatReader, RecordsAndHeader) {
  std::string s = dat_header();
  dat_record(s, 10, 1, 2, 1);
  dat_record(s, 11, 639, 479, 0);
  dat_record(s, 12, 640, 0, 1);  // outside
  const auto d = decode_bytes(s, FileKind::dat, 1 << 20, 4096, "x.dat");
  ASSERT_FALSE(d.error) << d.error->message;
  EXPECT_EQ(d.encoding, Encoding::dat);
  EXPECT_EQ(d.geometry, (Geometry{640, 480}));
  EXPECT_EQ(d.events, (std::vector<Event>{ev(10, 1, 2, 1), ev(11, 639, 479, 0)}));
  EXPECT_EQ(d.stats.out_of_geometry, 1u);
}

TEST(DatReader, ThirtyTwoBitTimeIsUnwrapped) {
  std::string s = dat_header();
  dat_record(s, 0xFFFF'FFF0u, 1, 1, 1);
  dat_record(s, 0x0000'0005u, 2, 2, 1);   // wrapped
  dat_record(s, 0x0000'0003u, 3, 3, 1);   // a small step back is not a wrap
  dat_record(s, 0x8000'0000u, 4, 4, 1);
  dat_record(s, 0x0000'0001u, 5, 5, 1);   // drop of 2^31 - 1: not a wrap
  const auto d = decode_bytes(s, FileKind::dat);
  ASSERT_FALSE(d.error);
  ASSERT_EQ(d.events.size(), 5u);
  const TimeUs loop = TimeUs{1} << 32;
  EXPECT_EQ(d.events[0].t_us, 0xFFFF'FFF0);
  EXPECT_EQ(d.events[1].t_us, loop + 5);
  EXPECT_EQ(d.events[2].t_us, loop + 3);
  EXPECT_EQ(d.events[3].t_us, loop + 0x8000'0000);
  EXPECT_EQ(d.events[4].t_us, loop + 1);
}

TEST(DatReader, TriggerFiles) {
  std::string s = dat_header(640, 480, 14);
  put_le(s, 100, 4);
  put_le(s, (3u << 26) | 1u, 4);
  put_le(s, 200, 4);
  put_le(s, (3u << 26) | 0u, 4);
  const auto d = decode_bytes(s, FileKind::dat);
  ASSERT_FALSE(d.error);
  EXPECT_TRUE(d.events.empty());
  EXPECT_EQ(d.triggers, (std::vector<TriggerEvent>{{100, 3, 1}, {200, 3, 0}}));
}

TEST(DatReader, NoGeometryInHeaderUsesTheAssumedOne) {
  std::string s = "% Version 2\n";
  s.push_back(12);
  s.push_back(8);
  dat_record(s, 1, 1000, 700, 1);
  const auto d = decode_bytes(s, FileKind::dat);
  ASSERT_FALSE(d.error);
  EXPECT_EQ(d.geometry, kImx636Geometry);
  EXPECT_EQ(d.events.size(), 1u);
}

TEST(DatReader, ChunkSizesDoNotChangeTheResult) {
  std::string s = dat_header();
  for (std::uint32_t i = 0; i < 500; ++i) dat_record(s, i * 1000, i % 640, i % 480, i & 1);
  const auto reference = decode_bytes(s, FileKind::dat);
  ASSERT_EQ(reference.events.size(), 500u);
  for (std::size_t chunk : {1u, 2u, 3u, 7u, 64u}) EXPECT_EQ(decode_bytes(s, FileKind::dat, chunk, 3).events, reference.events);
}

TEST(CsvReader, LinesHeaderCommentsBlanksAndSeparators) {
  const std::string text =
      "# recorded by hand\n"
      "t,x,y,p\n"
      "\n"
      "10,1,2,1\n"
      "  11 , 3 , 4 , 0  \r\n"
      "12 5 6 1\n"
      "13\t7\t8\t0\n"
      "# trailing comment\n"
      "14,9,10,-1\n"
      "-5,1,1,1\n"
      "15,2000,1,1\n"  // outside 1280x720
      "16,11,12,1";    // no final newline
  const auto d = decode_bytes(text, FileKind::csv, 1 << 20, 4096, "e.csv");
  ASSERT_FALSE(d.error) << d.error->message;
  EXPECT_EQ(d.encoding, Encoding::csv);
  EXPECT_EQ(d.geometry, kImx636Geometry);
  EXPECT_EQ(d.events, (std::vector<Event>{ev(10, 1, 2, 1), ev(11, 3, 4, 0), ev(12, 5, 6, 1),
                                          ev(13, 7, 8, 0), ev(14, 9, 10, 0), ev(-5, 1, 1, 1),
                                          ev(16, 11, 12, 1)}));
  EXPECT_EQ(d.stats.out_of_geometry, 1u);
  for (std::size_t chunk : {1u, 2u, 3u, 7u, 64u})
    EXPECT_EQ(decode_bytes(text, FileKind::csv, chunk, 1).events, d.events) << chunk;
}

TEST(CsvReader, HeaderWithSpacesAndNoHeader) {
  auto d = decode_bytes("t x y p\n1 2 3 1\n", FileKind::csv);
  ASSERT_FALSE(d.error);
  EXPECT_EQ(d.events, (std::vector<Event>{ev(1, 2, 3, 1)}));
  d = decode_bytes("1,2,3,0\n", FileKind::csv);
  ASSERT_FALSE(d.error);
  EXPECT_EQ(d.events.size(), 1u);
  d = decode_bytes("", FileKind::csv);
  EXPECT_FALSE(d.error);
  EXPECT_TRUE(d.events.empty());
}

TEST(CsvReader, UsesTheAssumedGeometry) {
  const auto d = decode_bytes("1,100,100,1\n2,700,100,1\n", FileKind::csv, 1 << 20, 4096, "g.csv",
                              Geometry{640, 480});
  ASSERT_FALSE(d.error);
  EXPECT_EQ(d.geometry, (Geometry{640, 480}));
  EXPECT_EQ(d.events.size(), 1u);
  EXPECT_EQ(d.stats.out_of_geometry, 1u);
}

}  // namespace
}  // namespace evtr
