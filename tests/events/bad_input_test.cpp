// Bad input: every problem is an Error naming the file, the problem and the byte offset; the
// source then ends. Nothing crashes, hangs or throws.

#include <gtest/gtest.h>

#include <cstdint>
#include <random>
#include <vector>

#include "events_test_util.hpp"
#include "evtr/events/file_reader.hpp"

namespace evtr {
namespace {

using namespace test::evt3;
using test::decode_bytes;

const std::string kEvt3Header = "% evt 3.0\n% format EVT3;height=720;width=1280\n% end\n";
const std::string kEvt2Header = "% evt 2.0\n% geometry 640x480\n% end\n";

void expect_error(const test::Decoded& d, ErrorCode code, const std::string& name,
                  const std::string& says) {
  ASSERT_TRUE(d.error) << "expected an error saying: " << says;
  EXPECT_EQ(d.error->code, code) << d.error->message;
  EXPECT_EQ(d.error->message.rfind(name + ": ", 0), 0u) << d.error->message;
  EXPECT_NE(d.error->message.find(says), std::string::npos) << d.error->message;
  EXPECT_NE(d.error->message.find(" at byte "), std::string::npos) << d.error->message;
}

TEST(BadInput, MissingFile) {
  auto src = open_event_file("/nonexistent/dir/rec.raw");
  ASSERT_FALSE(src);
  EXPECT_EQ(src.error().code, ErrorCode::not_found);
  EXPECT_EQ(src.error().message, "/nonexistent/dir/rec.raw: no such file");
  auto dir = open_event_file("/tmp");
  ASSERT_FALSE(dir);
  EXPECT_NE(dir.error().message.find("is a directory"), std::string::npos);
}

TEST(BadInput, UnknownEncoding) {
  expect_error(decode_bytes("% evt 4.0\n" + test::bytes16({time_high(1)}), FileKind::raw),
               ErrorCode::unsupported, "test.raw", "unknown encoding `% evt 4.0` at byte 0");
  expect_error(decode_bytes("% serial 1\n% format FOO;width=10;height=10\n", FileKind::raw),
               ErrorCode::unsupported, "test.raw", "at byte 11");
}

TEST(BadInput, TruncatedLastWordDeliversTheEventsBeforeIt) {
  const std::string data = test::bytes16({time_high(1), addr_y(2), addr_x(3, 1)}) + "\x01";
  for (std::size_t chunk : {1u, 2u, 1u << 20}) {
    const auto d = decode_bytes(kEvt3Header + data, FileKind::raw, chunk);
    EXPECT_EQ(d.events.size(), 1u);
    expect_error(d, ErrorCode::truncated, "test.raw",
                 "truncated EVT3 word (1 of 2 bytes) at byte " + std::to_string(kEvt3Header.size() + 6));
  }
  const auto d2 = decode_bytes(kEvt2Header + test::bytes32({test::evt2::time_high(64)}) + "\x01\x02\x03",
                               FileKind::raw, 2);
  expect_error(d2, ErrorCode::truncated, "test.raw",
               "truncated EVT2.0 word (3 of 4 bytes) at byte " + std::to_string(kEvt2Header.size() + 4));
  const auto d21 = decode_bytes("% evt 2.1\n% geometry 640x480\n" +
                                    test::bytes21({test::evt21::time_high(64)}, false) + "12345",
                                FileKind::raw, 3);
  expect_error(d21, ErrorCode::truncated, "test.raw", "truncated EVT2.1 word (5 of 8 bytes) at byte 37");
}

TEST(BadInput, TruncatedDatRecord) {
  std::string s = "% Width 640\n% Height 480\n% end\n";
  const std::size_t header = s.size() + 2;
  s.push_back(12);
  s.push_back(8);
  test::put_le(s, 5, 4);
  test::put_le(s, 1, 4);
  s += std::string("\x07\x00\x00", 3);
  const auto d = decode_bytes(s, FileKind::dat, 1 << 20, 4096, "t.dat");
  EXPECT_EQ(d.events.size(), 1u);
  expect_error(d, ErrorCode::truncated, "t.dat",
               "truncated DAT record (3 of 8 bytes) at byte " + std::to_string(header + 8));
}

TEST(BadInput, DatHeaderProblems) {
  auto open = [](const std::string& s) {
    return open_event_stream(std::make_unique<std::istringstream>(s), "b.dat", FileKind::dat);
  };
  auto r = open("% Width 640\n% Height 480\n");
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::truncated);
  EXPECT_NE(r.error().message.find("b.dat: DAT header is not followed by the event type"), std::string::npos);
  r = open("% Width 640\n% Height 480\n" + std::string("\x63\x08", 2));
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("unsupported DAT event type 99"), std::string::npos) << r.error().message;
  r = open("% Width 640\n% Height 480\n" + std::string("\x0c\x10", 2));
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("unsupported DAT event size 16"), std::string::npos);
  r = open("% Width wide\n% Height 480\n");
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("non-numeric `% Width wide` in DAT header at byte 0"), std::string::npos)
      << r.error().message;
  r = open("% Width 0\n% Height 480\n");
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("impossible DAT geometry 0x480"), std::string::npos);
  r = open("% Height 480\n");
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("not the other dimension"), std::string::npos);
}

// The offset of the first word with an undefined type, found independently of the decoder.
std::size_t first_undefined(const std::string& data, int word_bytes, bool (*undefined)(unsigned)) {
  for (std::size_t i = 0; i + static_cast<std::size_t>(word_bytes) <= data.size(); i += static_cast<std::size_t>(word_bytes)) {
    const auto top = static_cast<unsigned>(static_cast<unsigned char>(data[i + static_cast<std::size_t>(word_bytes) - 1])) >> 4;
    if (undefined(top)) return i;
  }
  return std::string::npos;
}

std::string random_bytes(std::uint32_t seed, std::size_t n) {
  std::mt19937 rng(seed);
  std::string s(n, '\0');
  for (auto& c : s) c = static_cast<char>(rng() & 0xFF);
  return s;
}

TEST(BadInput, RandomBytesAfterAValidHeaderStopAtTheFirstUndefinedWord) {
  for (std::uint32_t seed : {1u, 2u, 3u, 42u}) {
    const std::string data = random_bytes(seed, 4096);
    const auto at3 = first_undefined(data, 2, [](unsigned t) { return t == 0x1 || t == 0xB || t == 0xC; });
    ASSERT_NE(at3, std::string::npos);
    const auto d3 = decode_bytes(kEvt3Header + data, FileKind::raw, 5, 7, "bad.raw");
    expect_error(d3, ErrorCode::format, "bad.raw",
                 "undefined EVT3 word type 0x");
    EXPECT_NE(d3.error->message.find("at byte " + std::to_string(kEvt3Header.size() + at3)), std::string::npos)
        << d3.error->message;

    const auto at2 = first_undefined(data, 4, [](unsigned t) {
      return !(t == 0x0 || t == 0x1 || t == 0x8 || t == 0xA || t == 0xD || t == 0xE || t == 0xF);
    });
    const auto d2 = decode_bytes(kEvt2Header + data, FileKind::raw, 3, 1, "bad.raw");
    expect_error(d2, ErrorCode::format, "bad.raw", "undefined EVT2.0 word type");
    EXPECT_NE(d2.error->message.find("at byte " + std::to_string(kEvt2Header.size() + at2)), std::string::npos)
        << d2.error->message;

    for (bool legacy : {false, true}) {
      const std::string h21 = legacy ? "% format EVT21;width=640;height=480;endianness=legacy\n"
                                     : "% format EVT21;width=640;height=480\n";
      const auto d21 = decode_bytes(h21 + data, FileKind::raw, 1 << 20, 4096, "bad.raw");
      expect_error(d21, ErrorCode::format, "bad.raw", "undefined EVT2.1");
    }
  }
}

TEST(BadInput, TextAfterTheHeaderIsNotSilentlyEmpty) {
  // ASCII words are all defined EVT3 types (2..7), but no TIME_HIGH ever comes.
  const std::string text = "this is not event data, it is a text file that got a RAW header\n";
  const auto d = decode_bytes(kEvt3Header + text, FileKind::raw, 1 << 20, 4096, "text.raw");
  EXPECT_TRUE(d.events.empty());
  expect_error(d, ErrorCode::format, "text.raw",
               "no EVT3 TIME_HIGH word in the " + std::to_string(text.size()) + " bytes of data at byte " +
                   std::to_string(kEvt3Header.size()));
  // Long text fails after the first MiB rather than reading it all.
  std::string long_text;
  while (long_text.size() < (std::size_t{3} << 20)) long_text += text;
  const auto l = decode_bytes(kEvt3Header + long_text, FileKind::raw, 1 << 16, 4096, "text.raw");
  expect_error(l, ErrorCode::format, "text.raw", "no EVT3 TIME_HIGH word in the first 1048576 bytes");
  EXPECT_LE(l.stats.bytes, (std::size_t{1} << 20) + (1 << 16));
  // In EVT2 ASCII is undefined word types straight away.
  expect_error(decode_bytes(kEvt2Header + text, FileKind::raw), ErrorCode::format, "test.raw",
               "undefined EVT2.0 word type 0x7 (word 0x73696874) at byte " + std::to_string(kEvt2Header.size()));
}

TEST(BadInput, BadCsvLines) {
  struct Case {
    std::string text;
    std::string says;
  };
  const std::vector<Case> cases = {
      {"t,x,y,p\n1,2,3\n", "line 2: expected `t,x,y,p` (integers, p 0 or 1), got '1,2,3' at byte 8"},
      {"1,2,3,4,5\n", "line 1: expected"},
      {"a,b,c,d\n", "line 1: expected"},
      {"1,2,3,2\n", "line 1: expected"},
      {"1.5,2,3,1\n", "line 1: expected"},
      {"1,2,3,1\n\n# c\n5,-1,3,1\n", "line 4: negative pixel coordinate at byte 13"},
      {"t,x,y,p\nt,x,y,p\n", "line 2: expected"},
  };
  for (const auto& c : cases) {
    const auto d = decode_bytes(c.text, FileKind::csv, 4, 3, "bad.csv");
    expect_error(d, ErrorCode::format, "bad.csv", c.says);
  }
  // A line longer than the carry limit is an error, not unbounded memory.
  const auto d = decode_bytes(std::string(100'000, '1'), FileKind::csv, 4096, 16, "bad.csv");
  expect_error(d, ErrorCode::format, "bad.csv", "line longer than 65536 bytes");
}

TEST(BadInput, InvalidOptions) {
  OpenOptions zero;
  zero.chunk_bytes = 0;
  auto r = open_event_stream(std::make_unique<std::istringstream>(kEvt3Header), "o.raw", FileKind::raw, zero);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::invalid_argument);
  OpenOptions bad_geometry;
  bad_geometry.csv_geometry = Geometry{0, 10};
  r = open_event_stream(std::make_unique<std::istringstream>("1,1,1,1\n"), "o.csv", FileKind::csv, bad_geometry);
  ASSERT_FALSE(r);
  r = open_event_stream(nullptr, "o.raw", FileKind::raw);
  ASSERT_FALSE(r);
}

TEST(BadInput, ErrorEndsTheStream) {
  const auto d = decode_bytes(kEvt3Header + test::bytes16({time_high(1), 0xB000, addr_y(1), addr_x(1, 1)}),
                              FileKind::raw, 1 << 20, 4096, "bad.raw");
  expect_error(d, ErrorCode::format, "bad.raw",
               "bad.raw: undefined EVT3 word type 0xB (word 0xB000) at byte " + std::to_string(kEvt3Header.size() + 2));
  EXPECT_TRUE(d.events.empty());  // nothing after the bad word
}

TEST(BadInput, EmptySpanChangesNothing) {
  auto src = open_event_stream(std::make_unique<std::istringstream>(kEvt3Header + test::bytes16({time_high(1), addr_y(1), addr_x(1, 1)})),
                               "e.raw", FileKind::raw);
  ASSERT_TRUE(src);
  auto r = (*src)->read({});
  ASSERT_TRUE(r);
  EXPECT_EQ(*r, 0u);
  EXPECT_FALSE((*src)->at_end());
  EXPECT_EQ(test::drain(**src).events.size(), 1u);
}

}  // namespace
}  // namespace evtr
